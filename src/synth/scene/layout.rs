//! Placing objects in a room: the reference scan's furniture (free footprints, objects against
//! walls, pictures on walls, a blanket on each bed, boxes on tables) and the changes of each rescan
//! (rigid motions, removals, additions, lighting, baked highlights).

use glam::{DMat4, DVec2, DVec3};

use super::catalogue::{materials, Kind, Object, SLOT_HIGHLIGHT};
use super::recon::Reconstruction;
use super::{Placed, ScanState, Scene, FIRST_OBJECT_ID};
use crate::synth::textures::Lighting;
use relocbench_rng::Rng;

fn yaw_pose(x: f64, y: f64, z: f64, yaw: f64) -> DMat4 {
    DMat4::from_translation(DVec3::new(x, y, z)) * DMat4::from_rotation_z(yaw)
}

/// 2D oriented-rectangle overlap by separating axes (footprints with `margin` added).
fn footprints_overlap(a: (&DMat4, DVec2), b: (&DMat4, DVec2), margin: f64) -> bool {
    let corners = |m: &DMat4, h: DVec2| -> [DVec2; 4] {
        let h = h + DVec2::splat(margin * 0.5);
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .map(|(sx, sy)| m.transform_point3(DVec3::new(sx * h.x, sy * h.y, 0.0)).truncate())
    };
    let ca = corners(a.0, a.1);
    let cb = corners(b.0, b.1);
    let axes = [
        (ca[1] - ca[0]).normalize(),
        (ca[3] - ca[0]).normalize(),
        (cb[1] - cb[0]).normalize(),
        (cb[3] - cb[0]).normalize(),
    ];
    for ax in axes {
        let pa = ca.iter().map(|p| p.dot(ax));
        let pb = cb.iter().map(|p| p.dot(ax));
        let (amin, amax) = pa.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
        let (bmin, bmax) = pb.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
        if amax < bmin || bmax < amin {
            return false;
        }
    }
    true
}

impl Scene {
    /// A random free placement of object `o` (not colliding with `others`), or `None`.
    /// `pictures`: the pictures already hanging (pose, half width, half height), which a new
    /// picture must not overlap (two pictures in one wall plane would z-fight).
    fn find_place(
        &self,
        rng: &mut Rng,
        o: &Object,
        others: &[(DMat4, DVec2)],
        pictures: &[(DMat4, DVec2)],
        tries: usize,
    ) -> Option<DMat4> {
        let (w, d, h) = (self.size.x, self.size.y, self.size.z);
        for _ in 0..tries {
            let pose = if o.kind == Kind::Picture {
                let wall = rng.below(4);
                let z = rng.range(1.2, 1.75).min(h - 0.5);
                let (len, _) = if wall.is_multiple_of(2) { (w, d) } else { (d, w) };
                let s = rng.range(o.half.x + 0.2, len - o.half.x - 0.2);
                match wall {
                    0 => yaw_pose(s, 0.0, z, 0.0),
                    1 => yaw_pose(w, s, z, std::f64::consts::FRAC_PI_2),
                    2 => yaw_pose(w - s, d, z, std::f64::consts::PI),
                    _ => yaw_pose(0.0, d - s, z, -std::f64::consts::FRAC_PI_2),
                }
            } else if o.against_wall {
                let wall = rng.below(4);
                let len = if wall.is_multiple_of(2) { w } else { d };
                if len < 2.0 * o.half.x + 0.1 {
                    continue;
                }
                let s = rng.range(o.half.x + 0.02, len - o.half.x - 0.02);
                let off = o.half.y + 0.02;
                match wall {
                    0 => yaw_pose(s, off, 0.0, 0.0),
                    1 => yaw_pose(w - off, s, 0.0, std::f64::consts::FRAC_PI_2),
                    2 => yaw_pose(w - s, d - off, 0.0, std::f64::consts::PI),
                    _ => yaw_pose(off, d - s, 0.0, -std::f64::consts::FRAC_PI_2),
                }
            } else {
                let yaw = rng.below(4) as f64 * std::f64::consts::FRAC_PI_2 + rng.range(-0.3, 0.3);
                let r = o.half.length() + 0.05;
                if w < 2.0 * r || d < 2.0 * r {
                    continue;
                }
                yaw_pose(rng.range(r, w - r), rng.range(r, d - r), 0.0, yaw)
            };
            if o.kind == Kind::Picture {
                let half = picture_half(o);
                let clear = pictures.iter().all(|(m, h)| {
                    let local = m.inverse().transform_point3(pose.w_axis.truncate());
                    local.y.abs() > 0.05
                        || local.x.abs() > h.x + half.x + 0.05
                        || local.z.abs() > h.y + half.y + 0.05
                });
                if clear {
                    return Some(pose);
                }
                continue;
            }
            let margin = if o.against_wall { 0.05 } else { 0.25 };
            if others.iter().all(|(m, hh)| !footprints_overlap((&pose, o.half), (m, *hh), margin)) {
                return Some(pose);
            }
        }
        None
    }

    /// Generates a scene with about `n_objects` objects and its reference state.
    pub(crate) fn generate(rng: &mut Rng, n_objects: usize, name: &str) -> (Scene, ScanState) {
        let room = 0.85;
        let size = DVec3::new(rng.range(4.5, 7.0) * room, rng.range(4.0, 6.0) * room, rng.range(2.5, 2.9));
        let atlas = materials(rng);
        let mut scene = Scene { size, objects: Vec::new(), atlas };
        let mut placed: Vec<Placed> = Vec::new();
        let large = [Kind::Bed, Kind::Sofa, Kind::Wardrobe];
        let mut plan: Vec<Kind> = Vec::new();
        let n_large = 2 + rng.below(2);
        for i in 0..n_large {
            plan.push(if i < 3 { large[(i + rng.below(3)) % 3] } else { *rng.pick(&large) });
        }
        let others = [
            Kind::Table,
            Kind::Chair,
            Kind::Chair,
            Kind::Shelf,
            Kind::Box,
            Kind::Box,
            Kind::Stack,
            Kind::Cabinet,
            Kind::Lamp,
            Kind::Picture,
            Kind::Picture,
        ];
        while plan.len() < n_objects {
            plan.push(*rng.pick(&others));
        }
        let mut next_id = FIRST_OBJECT_ID;
        for kind in plan {
            scene.add_object(rng, kind, &mut next_id, &mut placed, true);
        }
        // The reference capture's exposure: log-normal, σ = 0.25 (a rescan's is relative to it).
        let log_gain = 0.25 * rng.normal();
        let lighting = capture_lighting(rng, log_gain);
        let recon = Reconstruction::draw(rng, false, size * 0.5);
        let reference = ScanState {
            name: name.to_string(),
            placed,
            moved: Vec::new(),
            removed: Vec::new(),
            nonrigid: Vec::new(),
            lighting,
            deform_seed: rng.next_u64(),
            highlights: Vec::new(),
            recon,
        };
        (scene, reference)
    }

    /// The pictures of `placed` (but index `except`): pose, half width and half height.
    fn pictures(&self, placed: &[Placed], except: Option<usize>) -> Vec<(DMat4, DVec2)> {
        placed
            .iter()
            .enumerate()
            .filter(|(i, p)| Some(*i) != except && self.objects[p.object].kind == Kind::Picture)
            .map(|(_, p)| (p.pose, picture_half(&self.objects[p.object])))
            .collect()
    }

    fn footprints(&self, placed: &[Placed]) -> Vec<(DMat4, DVec2)> {
        placed
            .iter()
            .filter(|p| {
                let o = &self.objects[p.object];
                o.kind != Kind::Picture && o.kind != Kind::Blanket && o.support.is_none()
            })
            .map(|p| (p.pose, self.objects[p.object].half))
            .collect()
    }

    /// Adds an object of `kind` (plus a blanket on a bed, and sometimes a box on a table) where it
    /// fits. Returns whether it was placed.
    fn add_object(
        &mut self,
        rng: &mut Rng,
        kind: Kind,
        next_id: &mut u32,
        placed: &mut Vec<Placed>,
        extras: bool,
    ) -> bool {
        let o = Object::generate(rng, kind, *next_id);
        let fp = self.footprints(placed);
        let pics = self.pictures(placed, None);
        let Some(pose) = self.find_place(rng, &o, &fp, &pics, 60) else { return false };
        *next_id += 1;
        let idx = self.objects.len();
        let top = o.height;
        let half = o.half;
        self.objects.push(o);
        placed.push(Placed { object: idx, pose });
        if extras && kind == Kind::Bed {
            let b = Object {
                id: *next_id,
                kind: Kind::Blanket,
                parts: Vec::new(),
                half: DVec2::new(half.x, half.y * 0.6),
                height: 0.5,
                against_wall: false,
                support: Some(idx),
            };
            *next_id += 1;
            self.objects.push(b);
            placed.push(Placed { object: self.objects.len() - 1, pose });
        }
        if extras && kind == Kind::Table && rng.chance(0.7) {
            let k = if rng.chance(0.5) { Kind::Box } else { Kind::Stack };
            let mut b = Object::generate(rng, k, *next_id);
            if b.half.x < half.x && b.half.y < half.y {
                b.support = Some(idx);
                *next_id += 1;
                let dx = rng.range(-(half.x - b.half.x), half.x - b.half.x);
                let dy = rng.range(-(half.y - b.half.y), half.y - b.half.y);
                let local = yaw_pose(dx, dy, top, rng.range(-0.5, 0.5));
                self.objects.push(b);
                placed.push(Placed { object: self.objects.len() - 1, pose: pose * local });
            }
        }
        true
    }

    /// Derives rescan `name` from the reference state: some objects moved rigidly (always at least
    /// one large one when possible), some removed, a few added, the blanket deformed, the lighting
    /// changed and highlights baked into wall cells. `log_exposure`: the natural log of the ratio
    /// of the rescan's exposure to the reference's ([`exposure_log_ratio`]). `same_light`: the
    /// rescan was captured in nearly the reference's light ([`same_light_as`]: its white balance,
    /// offset and shading, no highlights of its own; the exposure ratio still applies).
    pub(crate) fn rescan(
        &mut self,
        rng: &mut Rng,
        reference: &ScanState,
        name: &str,
        next_id: &mut u32,
        log_exposure: f64,
        same_light: bool,
    ) -> ScanState {
        let mut placed = reference.placed.clone();
        let mut moved: Vec<(u32, DMat4)> = Vec::new();
        let mut removed: Vec<u32> = Vec::new();
        let roots: Vec<usize> =
            (0..placed.len()).filter(|&i| self.objects[placed[i].object].support.is_none()).collect();
        let large: Vec<usize> =
            roots.iter().copied().filter(|&i| self.objects[placed[i].object].kind.is_large()).collect();
        let forced = if large.is_empty() { None } else { Some(large[rng.below(large.len())]) };
        let forced = |i: usize| forced == Some(i);
        let mut remove_idx = Vec::new();
        for &i in &roots {
            let o = &self.objects[placed[i].object];
            let roll = rng.f64();
            if !forced(i) && roll < REMOVE && !o.kind.is_large() {
                remove_idx.push(i);
                continue;
            }
            if forced(i) || roll < REMOVE + MOVE {
                let others: Vec<(DMat4, DVec2)> = placed
                    .iter()
                    .enumerate()
                    .filter(|(j, p)| {
                        let q = &self.objects[p.object];
                        *j != i && q.kind != Kind::Picture && q.kind != Kind::Blanket && q.support.is_none()
                    })
                    .map(|(_, p)| (p.pose, self.objects[p.object].half))
                    .collect();
                let o = o.clone();
                let new_pose = if o.against_wall || o.kind == Kind::Picture {
                    // Somewhere else along a wall, at least 0.6 m away.
                    let old = placed[i].pose.w_axis.truncate();
                    let pics = self.pictures(&placed, Some(i));
                    (0..20)
                        .filter_map(|_| self.find_place(rng, &o, &others, &pics, 20))
                        .find(|p| (p.w_axis.truncate() - old).length() > 0.6)
                } else {
                    // A local shift and turn, like someone pushing furniture around.
                    let mut found = None;
                    for _ in 0..80 {
                        let (dx, dy) = (rng.range(-1.2, 1.2), rng.range(-1.2, 1.2));
                        if dx.hypot(dy) < 0.4 {
                            continue;
                        }
                        let old = placed[i].pose;
                        let c = old.w_axis.truncate();
                        let pose = DMat4::from_translation(DVec3::new(c.x + dx, c.y + dy, 0.0))
                            * DMat4::from_rotation_z(rng.range(-1.2, 1.2))
                            * DMat4::from_translation(-c)
                            * old;
                        let cc = pose.w_axis.truncate();
                        let r = o.half.length();
                        let inside = cc.x > r && cc.y > r && cc.x < self.size.x - r && cc.y < self.size.y - r;
                        if inside
                            && others
                                .iter()
                                .all(|(m, hh)| !footprints_overlap((&pose, o.half), (m, *hh), 0.2))
                        {
                            found = Some(pose);
                            break;
                        }
                    }
                    found
                };
                if let Some(new_pose) = new_pose {
                    let t = new_pose * placed[i].pose.inverse();
                    moved.push((o.id, t));
                    let old = placed[i].pose;
                    placed[i].pose = new_pose;
                    // Children move with their support.
                    for p in placed.iter_mut() {
                        if self.objects[p.object].support == Some(placed_obj(&reference.placed, i)) {
                            p.pose = t * p.pose;
                            let id = self.objects[p.object].id;
                            if self.objects[p.object].kind != Kind::Blanket {
                                moved.push((id, t));
                            }
                        }
                    }
                    let _ = old;
                }
            }
        }
        // Remove (with children).
        let removed_objects: Vec<usize> = remove_idx.iter().map(|&i| placed[i].object).collect();
        placed.retain(|p| {
            let o = &self.objects[p.object];
            let gone = removed_objects.contains(&p.object)
                || o.support.is_some_and(|s| removed_objects.contains(&s));
            if gone {
                removed.push(o.id);
            }
            !gone
        });
        // Add a few new objects (clutter comes and goes between real scans).
        for _ in 0..2 + rng.below(3) {
            let kind = *rng.pick(&[Kind::Box, Kind::Stack, Kind::Chair, Kind::Picture, Kind::Cabinet]);
            self.add_object(rng, kind, next_id, &mut placed, false);
        }
        let nonrigid: Vec<u32> = placed
            .iter()
            .map(|p| &self.objects[p.object])
            .filter(|o| o.kind == Kind::Blanket)
            .map(|o| o.id)
            .collect();
        let lighting = capture_lighting(rng, (reference.lighting.gain as f64).ln() + log_exposure);
        let mut highlights = Vec::new();
        for k in 0..1 + rng.below(3) as u32 {
            let wall = rng.below(4) as u32;
            let len = if wall.is_multiple_of(2) { self.size.x } else { self.size.y };
            let col = rng.below(len.ceil() as usize) as u32;
            let row = rng.below(self.size.z.ceil() as usize) as u32;
            highlights.push((wall, col, row, SLOT_HIGHLIGHT + k));
        }
        // (Drawn in every rescan, so that the random stream, and with it what follows, does not
        // depend on the light.)
        let (lighting, highlights) = if same_light {
            (same_light_as(&reference.lighting, &lighting), Vec::new())
        } else {
            (lighting, highlights)
        };
        moved.sort_by_key(|m| m.0);
        removed.sort();
        let recon = Reconstruction::draw(rng, true, self.size * 0.5);
        ScanState {
            name: name.to_string(),
            placed,
            moved,
            removed,
            nonrigid,
            lighting,
            deform_seed: rng.next_u64(),
            highlights,
            recon,
        }
    }
}

/// The probability that a rescan removes a small root object (with what stands on it).
const REMOVE: f64 = 0.2;
/// The probability that a rescan moves a root object rigidly (besides the forced large ones).
const MOVE: f64 = 0.3;

/// The log exposure ratio of a rescan to its reference for quantile `u` in `[0, 1]` and a sign:
/// `m(u)` piecewise linear through (0, 0), (0.1, 0.1), (0.3, 0.35), (0.5, 0.51), (0.7, 0.69),
/// (0.85, 0.95), (1, 1.3); a darker rescan gets `−m`, a brighter one `+1.35·m`. A pure gain ratio
/// `g` gives `NSSD = (1 − g)² / g = 2 (cosh ln g − 1)`, which the darker pairs follow on top of the
/// ≈ 0.06 NSSD of everything else that differs between two captures; a brighter capture clips
/// its light surfaces, which leaves about 0.55 of that (measured on the full preset, REALISM.md),
/// hence the factor. So the frames' NSSD lands near RIO10's quantiles: 0.07 at `u = 0.1`, 0.32 at
/// 0.5, and 1 (saturated, as on more than 10% of RIO10's val frames) from `u ≈ 0.85` on. The plan
/// spreads `u` over the frames of a split (docs/synthetic.md).
pub(crate) fn exposure_log_ratio(u: f64, brighter: bool) -> f64 {
    const KNOTS: [(f64, f64); 7] =
        [(0.0, 0.0), (0.1, 0.1), (0.3, 0.35), (0.5, 0.51), (0.7, 0.69), (0.85, 0.95), (1.0, 1.3)];
    let u = u.clamp(0.0, 1.0);
    let i = KNOTS.iter().position(|k| k.0 >= u).unwrap_or(KNOTS.len() - 1).max(1);
    let ((u0, a), (u1, b)) = (KNOTS[i - 1], KNOTS[i]);
    let m = a + (b - a) * (u - u0) / (u1 - u0);
    if brighter {
        1.35 * m
    } else {
        -m
    }
}

/// The share of a split's rescan frames captured in nearly their reference's light: the rescans
/// whose exposure quantile `u` ([`exposure_log_ratio`]) is below it (so their exposure ratio is
/// within ÷ 1.42 or × 1.6 too). Real rescans are sometimes taken in the same light as the
/// reference; these are the frames of NCCOEFF's top decile (RIO10's p90 is 0.83).
pub(crate) const SAME_LIGHT: f64 = 0.3;

/// A rescan's lighting in nearly its reference's light: `drawn`'s exposure, the reference's
/// white balance and offset with a quarter of `drawn`'s deviations from neutral, and the
/// reference's local shading.
fn same_light_as(reference: &Lighting, drawn: &Lighting) -> Lighting {
    Lighting {
        gain: drawn.gain,
        rgb_gain: std::array::from_fn(|c| reference.rgb_gain[c] * drawn.rgb_gain[c].powf(0.25)),
        offset: std::array::from_fn(|c| reference.offset[c] + 0.25 * drawn.offset[c]),
        shading: reference.shading,
        shading_seed: reference.shading_seed,
    }
}

/// A capture's illumination, baked into its texture: global exposure `exp(log_gain)`, white
/// balance, a small offset and local shading (docs/synthetic.md).
fn capture_lighting(rng: &mut Rng, log_gain: f64) -> Lighting {
    let wb = 0.07;
    Lighting {
        gain: log_gain.exp() as f32,
        rgb_gain: [
            (wb * rng.normal()).exp() as f32,
            (0.5 * wb * rng.normal()).exp() as f32,
            (wb * rng.normal()).exp() as f32,
        ],
        offset: [rng.range(-5.0, 5.0) as f32, rng.range(-5.0, 5.0) as f32, rng.range(-5.0, 5.0) as f32],
        shading: (0.17 * rng.range(0.6, 1.4)) as f32,
        shading_seed: rng.next_u64(),
    }
}

/// A picture's half width and half height (its frame).
fn picture_half(o: &Object) -> DVec2 {
    let top = o.parts.iter().map(|p| p.hi.z).fold(0.0f32, f32::max);
    DVec2::new(o.half.x, top as f64)
}

fn placed_obj(placed: &[Placed], i: usize) -> usize {
    placed[i].object
}
