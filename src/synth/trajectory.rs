//! Hand-held scanning trajectories: smooth Catmull-Rom paths through keyframes at 0.5–2 m height,
//! looking around the room at surfaces 1–3 m away (as a person scanning a room does, which keeps
//! the visible volume in RIO10's range), with close-ups of objects (low context) and fast
//! segments. A rescan revisits some of the reference scan's viewpoints (perturbed), so that
//! some query frames have a training pose nearby (low pose novelty) and others do not.

use glam::{DMat4, DVec3};

use crate::camera::Pose;
use crate::synth::rng::Rng;
use crate::synth::scene::{ScanState, Scene};

/// One camera of a trajectory. The segment labels describe the path for the tests; the writer
/// uses only the pose.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) struct TrajectoryFrame {
    /// Camera-to-world pose (OpenCV camera frame).
    pub(crate) pose: Pose,
    /// The frame lies in a fast segment (motion blur expected).
    pub(crate) fast: bool,
    /// The frame lies in a close-up segment.
    pub(crate) closeup: bool,
}

/// A keyframe of a trajectory: where the camera is and what it looks at.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Key {
    eye: DVec3,
    target: DVec3,
    closeup: bool,
}

/// Probability that a rescan keyframe revisits one of the reference scan's keyframes.
pub(crate) const REVISIT: f64 = 0.35;

fn catmull(p0: DVec3, p1: DVec3, p2: DVec3, p3: DVec3, t: f64) -> DVec3 {
    let t2 = t * t;
    let t3 = t2 * t;
    0.5 * ((2.0 * p1)
        + (-p0 + p2) * t
        + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2
        + (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * t3)
}

fn free(scene: &Scene, obstacles: &[(DMat4, glam::DVec2, f64)], p: DVec3, margin: f64) -> bool {
    if p.x < 0.3 || p.y < 0.3 || p.x > scene.size.x - 0.3 || p.y > scene.size.y - 0.3 {
        return false;
    }
    obstacles.iter().all(|(m, half, height)| {
        let local = m.inverse().transform_point3(p);
        local.z > height + margin || local.x.abs() > half.x + margin || local.y.abs() > half.y + margin
    })
}

/// `n` camera poses for a scan of `scene` in state `scan`. `focus` lists instance ids the
/// close-ups prefer (e.g. the objects that moved in a rescan). `revisit`: the reference scan's
/// keyframes ([`keys`]), of which a rescan revisits some ([`REVISIT`]).
pub(crate) fn trajectory(
    rng: &mut Rng,
    scene: &Scene,
    scan: &ScanState,
    n: usize,
    focus: &[u32],
    revisit: &[Key],
) -> Vec<TrajectoryFrame> {
    let keys = keys(rng, scene, scan, n, focus, revisit);
    path(rng, scene, &keys, n)
}

/// The keyframes of an `n`-frame trajectory (see [`trajectory`]).
pub(crate) fn keys(
    rng: &mut Rng,
    scene: &Scene,
    scan: &ScanState,
    n: usize,
    focus: &[u32],
    revisit: &[Key],
) -> Vec<Key> {
    let obstacles = scene.obstacles(scan);
    let centres = scene.object_centres(scan);
    let n_keys = (n / 10).clamp(4, 400);
    let mut keys: Vec<Key> = Vec::with_capacity(n_keys);
    let eye_height = |rng: &mut Rng| if rng.chance(0.15) { rng.range(0.5, 0.9) } else { rng.range(1.1, 1.8) };
    let free_eye = |rng: &mut Rng| -> DVec3 {
        for _ in 0..200 {
            let z = eye_height(rng);
            let p = DVec3::new(rng.range(0.3, scene.size.x - 0.3), rng.range(0.3, scene.size.y - 0.3), z);
            if free(scene, &obstacles, p, 0.25) {
                return p;
            }
        }
        DVec3::new(scene.size.x * 0.5, scene.size.y * 0.5, 1.4)
    };
    while keys.len() < n_keys {
        if !revisit.is_empty() && rng.chance(REVISIT) {
            // Revisit a reference viewpoint, as a person rescanning the room would, a little off.
            let k = *rng.pick(revisit);
            let eye =
                k.eye + DVec3::new(rng.range(-0.12, 0.12), rng.range(-0.12, 0.12), rng.range(-0.08, 0.08));
            if free(scene, &obstacles, eye, 0.15) {
                let target = k.target
                    + DVec3::new(rng.range(-0.15, 0.15), rng.range(-0.15, 0.15), rng.range(-0.1, 0.1));
                keys.push(Key { eye, target, ..k });
                continue;
            }
        }
        if !centres.is_empty() && rng.chance(0.25) {
            // Close-up of an object: eye 0.5–1.0 m (scaled by the object's size) in front of it.
            let pool: Vec<_> = centres.iter().filter(|c| focus.contains(&c.0)).collect();
            let c = if !pool.is_empty() && rng.chance(0.6) { **rng.pick(&pool) } else { *rng.pick(&centres) };
            let mut placed = false;
            for _ in 0..40 {
                let az = rng.range(0.0, std::f64::consts::TAU);
                let dist = rng.range(0.45, 0.9) + 0.4 * c.2;
                let eye = c.1 + DVec3::new(az.cos() * dist, az.sin() * dist, rng.range(0.1, 0.6));
                let eye = DVec3::new(eye.x, eye.y, eye.z.clamp(0.5, 2.0));
                if free(scene, &obstacles, eye, 0.15) {
                    keys.push(Key { eye, target: c.1, closeup: true });
                    placed = true;
                    break;
                }
            }
            if placed {
                continue;
            }
        }
        // Look around: a target on an object or a wall, seen from a free eye 1–2.8 m away.
        let target = if !centres.is_empty() && rng.chance(0.5) {
            rng.pick(&centres).1
        } else {
            let z = rng.range(0.3, 2.0);
            match rng.below(4) {
                0 => DVec3::new(rng.range(0.0, scene.size.x), 0.0, z),
                1 => DVec3::new(scene.size.x, rng.range(0.0, scene.size.y), z),
                2 => DVec3::new(rng.range(0.0, scene.size.x), scene.size.y, z),
                _ => DVec3::new(0.0, rng.range(0.0, scene.size.y), z),
            }
        };
        let mut eye = None;
        for _ in 0..60 {
            let az = rng.range(0.0, std::f64::consts::TAU);
            let dist = rng.range(1.0, 2.8);
            let p = DVec3::new(target.x + az.cos() * dist, target.y + az.sin() * dist, eye_height(rng));
            if free(scene, &obstacles, p, 0.25) {
                eye = Some(p);
                break;
            }
        }
        let eye = eye.unwrap_or_else(|| free_eye(rng));
        keys.push(Key { eye, target, closeup: false });
    }
    keys
}

/// The camera path through `keys`: `n` frames with hand-held shake and fast segments.
fn path(rng: &mut Rng, scene: &Scene, keys: &[Key], n: usize) -> Vec<TrajectoryFrame> {
    // Segment durations: fast segments take 35% of the frames a normal one takes.
    let weights: Vec<(f64, bool)> =
        (0..keys.len() - 1).map(|_| if rng.chance(0.2) { (0.35, true) } else { (1.0, false) }).collect();
    let total: f64 = weights.iter().map(|w| w.0).sum();
    let mut bounds = vec![0.0];
    for w in &weights {
        bounds.push(bounds.last().unwrap() + w.0 / total);
    }
    // Hand-held shake: a few slow sines per axis.
    let shake: Vec<(f64, f64, f64)> = (0..9)
        .map(|_| (rng.range(0.004, 0.012), rng.range(0.02, 0.15), rng.range(0.0, std::f64::consts::TAU)))
        .collect();
    let roll_amp = rng.range(0.02, 0.07);
    let roll_f = rng.range(0.01, 0.04);
    let get = |i: isize| &keys[i.clamp(0, keys.len() as isize - 1) as usize];
    (0..n)
        .map(|f| {
            let u = if n > 1 { f as f64 / (n - 1) as f64 } else { 0.0 };
            let seg = bounds.partition_point(|&b| b <= u).saturating_sub(1).min(keys.len() - 2);
            let t = ((u - bounds[seg]) / (bounds[seg + 1] - bounds[seg])).clamp(0.0, 1.0);
            let t = t * t * (3.0 - 2.0 * t) * 0.5 + t * 0.5; // ease in/out a little
            let s = seg as isize;
            let eye = catmull(get(s - 1).eye, get(s).eye, get(s + 1).eye, get(s + 2).eye, t);
            let target = catmull(get(s - 1).target, get(s).target, get(s + 1).target, get(s + 2).target, t);
            let ff = f as f64;
            let wob = |k: usize| shake[k].0 * (shake[k].1 * ff + shake[k].2).sin();
            let eye = DVec3::new(
                (eye.x + wob(0)).clamp(0.25, scene.size.x - 0.25),
                (eye.y + wob(1)).clamp(0.25, scene.size.y - 0.25),
                (eye.z + wob(2)).clamp(0.45, scene.size.z - 0.3),
            );
            let target = target + DVec3::new(wob(3), wob(4), wob(5)) * 8.0;
            let pose = Pose::look_at(eye, target, DVec3::Z)
                .or_else(|| Pose::look_at(eye, target + DVec3::X * 0.1, DVec3::Z))
                .expect("a horizontal offset makes the view direction non-vertical");
            let roll = roll_amp * (roll_f * ff + shake[6].2).sin() + wob(7) * 2.0;
            let pose = Pose::new(pose.world_from_camera * DMat4::from_rotation_z(roll));
            let closeup = get(s).closeup && get(s + 1).closeup
                || (t < 0.5 && get(s).closeup)
                || (t >= 0.5 && get(s + 1).closeup);
            TrajectoryFrame { pose, fast: weights[seg].1, closeup }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Over a few rooms: the camera stays inside the room at hand-held height, fast segments move
    /// further per frame than the others, and close-up frames are nearer an object than the rest.
    #[test]
    fn trajectories_stay_in_the_room_with_fast_and_closeup_segments() {
        let (mut fast_step, mut slow_step) = (Vec::new(), Vec::new());
        let (mut near_close, mut near_other) = (Vec::new(), Vec::new());
        for seed in 0..4 {
            let mut rng = Rng::new(seed);
            let (scene, scan) = Scene::generate(&mut rng, 16, "seq01_01");
            let frames = trajectory(&mut rng, &scene, &scan, 300, &[], &[]);
            assert_eq!(frames.len(), 300);
            let centres = scene.object_centres(&scan);
            for (i, f) in frames.iter().enumerate() {
                let c = f.pose.center();
                assert!(c.x >= 0.25 && c.y >= 0.25 && c.x <= scene.size.x - 0.25, "seed {seed}: {c}");
                assert!(c.y <= scene.size.y - 0.25 && c.z >= 0.45 && c.z <= scene.size.z - 0.3, "{c}");
                let nearest = centres.iter().map(|o| (o.1 - c).length()).fold(f64::INFINITY, f64::min);
                if f.closeup {
                    near_close.push(nearest)
                } else {
                    near_other.push(nearest)
                }
                if i > 0 {
                    let step = (c - frames[i - 1].pose.center()).length();
                    if f.fast && frames[i - 1].fast {
                        fast_step.push(step)
                    } else {
                        slow_step.push(step)
                    }
                }
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        assert!(!fast_step.is_empty() && !near_close.is_empty(), "fast and close-up segments exist");
        assert!(mean(&fast_step) > mean(&slow_step), "{} vs {}", mean(&fast_step), mean(&slow_step));
        assert!(mean(&near_close) < mean(&near_other), "{} vs {}", mean(&near_close), mean(&near_other));
    }
}
