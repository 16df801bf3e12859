//! Hand-held scanning trajectories sampled at [`FPS`] (30 Hz, like RIO10's captures): a person
//! walks through the room at walking pace, stops to look at furniture (mostly looking down at it,
//! as in RIO10, where the median camera pitch is −31°), crouches now and then, and turns their
//! head; the phone shakes in the hand. Keyframes `(eye, target)` are joined by Catmull-Rom paths
//! whose duration follows from the distance walked and the angle turned at the sequence's pace, so
//! the per-frame step and rotation have RIO10's spread (millimetres and fractions of a degree per
//! frame, docs/synthetic.md). A rescan revisits some of the reference scan's viewpoints
//! (perturbed), so that some query frames have a training pose nearby (low pose novelty) and
//! others do not.
//!
//! The presets that write fewer frames take every `stride`-th frame of such a 30 Hz trajectory
//! (see [`SynthSize::stride`](crate::synth::SynthSize)); the motion blur of a written frame still
//! comes from its 30 Hz neighbours.

use glam::{DMat4, DVec3};

use crate::camera::Pose;
use crate::synth::scene::{ScanState, Scene};
use relocbench_rng::Rng;

/// Frames per second of every generated trajectory.
pub(crate) const FPS: f64 = 30.0;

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

/// A keyframe of a trajectory: where the camera is and what it looks at, and how many 30 Hz
/// frames the path from this keyframe to the next one takes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Key {
    eye: DVec3,
    target: DVec3,
    closeup: bool,
    fast: bool,
    frames: f64,
}

/// Probability that a rescan keyframe revisits one of the reference scan's keyframes.
pub(crate) const REVISIT: f64 = 0.1;

/// Median walking speed along the path, m/s, and median head turn rate, rad/s (per sequence
/// they are scaled by a log-normal factor, per segment by another; fast segments ×2.2).
const WALK: f64 = 0.38;
const TURN: f64 = 0.5;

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

/// `n` camera poses at 30 Hz for a scan of `scene` in state `scan`. `focus` lists instance ids the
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

/// The keyframes of an `n`-frame (30 Hz) trajectory (see [`trajectory`]): generated one after
/// the other, each near the previous one, until their segments last `n` frames.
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
    // The sequence's pace: some people scan slowly, some quickly.
    let pace = (0.3 * rng.normal()).exp();
    let (walk, turn, crouch) = (WALK, TURN, 0.3);
    // And their own height to hold the phone at, standing (σ 10 cm).
    let hseq = 0.1 * rng.normal();
    let eye_height = |rng: &mut Rng| {
        if rng.chance(crouch) {
            rng.range(0.45, 0.95)
        } else {
            (rng.range(1.3, 1.6) + hseq).clamp(1.0, 1.9)
        }
    };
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
    let mut keys: Vec<Key> = Vec::new();
    let mut total = 0.0;
    // Eyes 0.52–1.69 m from what they look at (RIO10's median context volume is 1.4 m³, and its
    // pose novelty needs views close enough that a step changes them).
    let (dist_scale, revisit_p): (f64, f64) = (0.65, REVISIT);
    // The focus objects (a rescan's moved ones) draw the eye: people look at what changed.
    let pool: Vec<_> = centres.iter().filter(|c| focus.contains(&c.0)).copied().collect();
    // A revisit follows a run of consecutive reference keyframes: (next index, keys left).
    let mut run: Option<(usize, usize)> = None;
    while keys.len() < 4 || total < n as f64 {
        let prev = keys.last().map(|k| k.eye);
        let near = |p: DVec3| prev.is_none_or(|q| (p - q).truncate().length() < 2.2);
        let mut key = None;
        if run.is_none() && !revisit.is_empty() && rng.chance(revisit_p) {
            run = Some((rng.below(revisit.len()), 1 + rng.below(3)));
        }
        if let Some((j, left)) = run {
            // Revisit a reference viewpoint, as a person rescanning the room would, off by up to
            // 30 cm (eye) and 35 cm (what it looks at).
            run = (left > 1 && j + 1 < revisit.len()).then_some((j + 1, left - 1));
            let k = revisit[j];
            let eye =
                k.eye + DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-0.5, 0.5)) * 0.3;
            if free(scene, &obstacles, eye, 0.15) {
                let target = k.target
                    + DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-0.6, 0.6)) * 0.35;
                key = Some(Key { eye, target, ..k });
            }
        }
        if key.is_none() && !centres.is_empty() && rng.chance(0.25) {
            // Close-up of an object (a focus object at 30%): eye (0.45–0.8 m plus 0.4× its size)
            // × 0.65 in front of it, 0.15–0.6 m above it (RIO10's context volume is below 0.27 m³
            // on 10% of the frames).
            let c = if !pool.is_empty() && rng.chance(0.3) { *rng.pick(&pool) } else { *rng.pick(&centres) };
            for _ in 0..40 {
                let az = rng.range(0.0, std::f64::consts::TAU);
                let dist = (rng.range(0.45, 0.8) + 0.4 * c.2) * dist_scale.min(1.0);
                let eye = c.1 + DVec3::new(az.cos() * dist, az.sin() * dist, rng.range(0.15, 0.6));
                let eye = DVec3::new(eye.x, eye.y, eye.z.clamp(0.5, 1.8));
                if free(scene, &obstacles, eye, 0.15) {
                    key = Some(Key { eye, target: c.1, closeup: true, fast: false, frames: 0.0 });
                    break;
                }
            }
        }
        if key.is_none() {
            // Look around: at furniture (mostly, seen from above), at the floor in front of it, or at
            // a wall, from a free eye 0.52–1.69 m away (0.8–2.6 m × 0.65), near the previous eye;
            // furniture: a focus object at 20%.
            let roll = rng.f64();
            let target = if !centres.is_empty() && roll < 0.55 {
                let c = if !pool.is_empty() && rng.chance(0.2) {
                    rng.pick(&pool).1
                } else {
                    rng.pick(&centres).1
                };
                DVec3::new(c.x, c.y, (c.z * rng.range(0.5, 1.3)).max(0.05))
            } else if !centres.is_empty() && roll < 0.66 {
                let c = rng.pick(&centres).1;
                DVec3::new(c.x + rng.range(-0.8, 0.8), c.y + rng.range(-0.8, 0.8), 0.0)
                    .clamp(DVec3::new(0.1, 0.1, 0.0), DVec3::new(scene.size.x - 0.1, scene.size.y - 0.1, 0.0))
            } else {
                // Walls up to 2.4 m (higher looks tilt the camera up more than RIO10's pitch p90 +5°).
                let z = rng.range(0.3, 2.4);
                match rng.below(4) {
                    0 => DVec3::new(rng.range(0.0, scene.size.x), 0.0, z),
                    1 => DVec3::new(scene.size.x, rng.range(0.0, scene.size.y), z),
                    2 => DVec3::new(rng.range(0.0, scene.size.x), scene.size.y, z),
                    _ => DVec3::new(0.0, rng.range(0.0, scene.size.y), z),
                }
            };
            let mut eye = None;
            for attempt in 0..80 {
                let az = rng.range(0.0, std::f64::consts::TAU);
                let dist = rng.range(0.8, 2.6) * dist_scale;
                let p = DVec3::new(target.x + az.cos() * dist, target.y + az.sin() * dist, eye_height(rng));
                if free(scene, &obstacles, p, 0.25) && (attempt >= 50 || near(p)) {
                    eye = Some(p);
                    break;
                }
            }
            let eye = eye.unwrap_or_else(|| free_eye(rng));
            // Looks up are short: a look's target is at most 15° above the eye (RIO10's pitch p90
            // is +5°; without the cap a long sequence's wall looks set the p90 alone).
            let up = (target - eye).truncate().length() * 15f64.to_radians().tan();
            let target = DVec3::new(target.x, target.y, target.z.min(eye.z + up));
            key = Some(Key { eye, target, closeup: false, fast: false, frames: 0.0 });
        }
        let mut key = key.expect("a keyframe was placed");
        key.fast = rng.chance(0.15);
        // The segment from the previous key to this one: walk and turn at the pace of the segment.
        if let Some(last) = keys.last_mut() {
            let dist = (key.eye - last.eye).length();
            let (a, b) = ((last.target - last.eye).normalize(), (key.target - key.eye).normalize());
            let angle = a.dot(b).clamp(-1.0, 1.0).acos();
            let speed = if last.fast { 2.2 } else { 1.0 } * pace * (0.35 * rng.normal()).exp();
            let secs = (dist / (walk * speed)).max(angle / (turn * speed)).max(0.8);
            last.frames = secs * FPS;
            total += last.frames;
        }
        keys.push(key);
    }
    keys
}

/// The camera path through `keys`: `n` frames at 30 Hz with hand-held shake.
fn path(rng: &mut Rng, scene: &Scene, keys: &[Key], n: usize) -> Vec<TrajectoryFrame> {
    let mut bounds = vec![0.0];
    for k in &keys[..keys.len() - 1] {
        bounds.push(bounds.last().unwrap() + k.frames);
    }
    // Hand-held shake: a few sines per axis, frequencies in Hz, amplitudes in metres (position)
    // and radians (orientation: pitch, yaw, roll about the camera axes).
    let tau = std::f64::consts::TAU;
    let sines = |rng: &mut Rng, amp: (f64, f64), hz: (f64, f64)| -> Vec<(f64, f64, f64)> {
        (0..3)
            .map(|_| (rng.range(amp.0, amp.1), rng.range(hz.0, hz.1) * tau / FPS, rng.range(0.0, tau)))
            .collect()
    };
    let (ra, pa) = (0.005, 0.0025);
    let pos: Vec<Vec<(f64, f64, f64)>> =
        (0..3).map(|_| sines(rng, (0.4 * pa, 1.6 * pa), (0.2, 1.5))).collect();
    let rot: Vec<Vec<(f64, f64, f64)>> =
        (0..3).map(|_| sines(rng, (0.4 * ra, 1.4 * ra), (0.4, 2.5))).collect();
    // Scanning sweeps: slow pans of the phone across the surfaces (yaw about world z, pitch about
    // the camera's x axis).
    let sw = 0.3;
    let sweep_yaw = sines(rng, (0.5 * sw, 1.5 * sw), (0.05, 0.3));
    let sweep_pitch = sines(rng, (0.25 * sw, 0.75 * sw), (0.05, 0.3));
    let roll_amp = rng.range(0.02, 0.06);
    let roll_f = rng.range(0.05, 0.2) * tau / FPS;
    let roll_ph = rng.range(0.0, tau);
    let wob = |s: &[(f64, f64, f64)], t: f64| s.iter().map(|&(a, w, p)| a * (w * t + p).sin()).sum::<f64>();
    let get = |i: isize| &keys[i.clamp(0, keys.len() as isize - 1) as usize];
    (0..n)
        .map(|f| {
            let ff = f as f64;
            let seg = bounds.partition_point(|&b| b <= ff).saturating_sub(1).min(keys.len() - 2);
            let t = ((ff - bounds[seg]) / (bounds[seg + 1] - bounds[seg])).clamp(0.0, 1.0);
            let t = t * t * (3.0 - 2.0 * t) * 0.6 + t * 0.4; // ease in/out: slow down at keyframes
            let s = seg as isize;
            let eye = catmull(get(s - 1).eye, get(s).eye, get(s + 1).eye, get(s + 2).eye, t);
            let target = catmull(get(s - 1).target, get(s).target, get(s + 1).target, get(s + 2).target, t);
            let eye = DVec3::new(
                (eye.x + wob(&pos[0], ff)).clamp(0.25, scene.size.x - 0.25),
                (eye.y + wob(&pos[1], ff)).clamp(0.25, scene.size.y - 0.25),
                (eye.z + wob(&pos[2], ff)).clamp(0.4, scene.size.z - 0.3),
            );
            let pose = Pose::look_at(eye, target, DVec3::Z)
                .or_else(|| Pose::look_at(eye, target + DVec3::X * 0.1, DVec3::Z))
                .expect("a horizontal offset makes the view direction non-vertical");
            let roll = roll_amp * (roll_f * ff + roll_ph).sin() + wob(&rot[2], ff);
            let yaw = DMat4::from_translation(eye)
                * DMat4::from_rotation_z(wob(&sweep_yaw, ff))
                * DMat4::from_translation(-eye);
            let pose = Pose::new(yaw * pose.world_from_camera);
            let shake = DMat4::from_rotation_x(wob(&rot[0], ff) + wob(&sweep_pitch, ff))
                * DMat4::from_rotation_y(wob(&rot[1], ff))
                * DMat4::from_rotation_z(roll);
            let pose = Pose::new(pose.world_from_camera * shake);
            let closeup = get(s).closeup && get(s + 1).closeup
                || (t < 0.5 && get(s).closeup)
                || (t >= 0.5 && get(s + 1).closeup);
            TrajectoryFrame { pose, fast: get(s).fast, closeup }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Per-frame motion statistics of a trajectory, as docs/synthetic.md states them: the step
    /// (metres) and rotation (degrees) between consecutive frames and each frame's pitch (degrees,
    /// z up, negative = looking down).
    fn motion(poses: &[Pose]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let mut step = Vec::new();
        let mut rot = Vec::new();
        for w in poses.windows(2) {
            step.push((w[1].center() - w[0].center()).length());
            let r =
                (w[0].world_from_camera.inverse() * w[1].world_from_camera).to_scale_rotation_translation().1;
            rot.push(r.angle_between(glam::DQuat::IDENTITY).to_degrees());
        }
        let pitch = poses
            .iter()
            .map(|p| {
                let fwd = p.world_from_camera.transform_vector3(DVec3::Z);
                fwd.z.clamp(-1.0, 1.0).asin().to_degrees()
            })
            .collect();
        (step, rot, pitch)
    }

    fn quantile(v: &mut [f64], q: f64) -> f64 {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * q).round() as usize]
    }

    /// Over a few rooms: the camera stays inside the room at hand-held height, fast segments move
    /// further per frame than the others, close-up frames are nearer an object than the rest, and
    /// the per-frame motion is a 30 Hz hand-held scan's (RIO10 val: step p50 9 mm, rotation p50
    /// 0.84°, pitch p50 −31°; bands ±50% here, the full-size figures are in REALISM.md).
    #[test]
    fn trajectories_are_hand_held_30_hz_scans() {
        let (mut fast_step, mut slow_step) = (Vec::new(), Vec::new());
        let (mut near_close, mut near_other) = (Vec::new(), Vec::new());
        let (mut steps, mut rots, mut pitches) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 0..4 {
            let mut rng = Rng::new(seed);
            let (scene, scan) = Scene::generate(&mut rng, 16, "seq01_01");
            let frames = trajectory(&mut rng, &scene, &scan, 3000, &[], &[]);
            assert_eq!(frames.len(), 3000);
            let centres = scene.object_centres(&scan);
            for (i, f) in frames.iter().enumerate() {
                let c = f.pose.center();
                // (The clamped eye goes through the yaw sweep's matrices: rounding, hence 1e-9.)
                let (lo, hi) =
                    (DVec3::new(0.25, 0.25, 0.4) - 1e-9, scene.size - DVec3::new(0.25, 0.25, 0.3) + 1e-9);
                assert!(c.cmpge(lo).all() && c.cmple(hi).all(), "seed {seed}: {c}");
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
            let poses: Vec<Pose> = frames.iter().map(|f| f.pose).collect();
            let (s, r, p) = motion(&poses);
            steps.extend(s);
            rots.extend(r);
            pitches.extend(p);
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        assert!(!fast_step.is_empty() && !near_close.is_empty(), "fast and close-up segments exist");
        assert!(mean(&fast_step) > mean(&slow_step), "{} vs {}", mean(&fast_step), mean(&slow_step));
        assert!(mean(&near_close) < mean(&near_other), "{} vs {}", mean(&near_close), mean(&near_other));
        let step = quantile(&mut steps, 0.5) * 1000.0;
        let rot = quantile(&mut rots, 0.5);
        let pitch = quantile(&mut pitches, 0.5);
        // Rooms of 16 objects walk further between keyframes than the full preset (10 mm, REALISM.md).
        assert!((4.5..=20.0).contains(&step), "step p50 {step} mm");
        assert!((0.42..=1.26).contains(&rot), "rotation p50 {rot}°");
        assert!((-46.0..=-16.0).contains(&pitch), "pitch p50 {pitch}°");
    }
}
