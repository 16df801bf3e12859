//! Procedural rooms: structure, furniture-like objects, and their state in each scan.
//!
//! World frame: z up (like 3RScan), metres, the room spans `[0, w] × [0, d] × [0, h]`. Instance
//! ids: floor [`FLOOR_ID`], ceiling [`CEILING_ID`], walls `WALL_ID..WALL_ID+4`, objects from
//! [`FIRST_OBJECT_ID`] on (ids are kept across the scans of a scene, like 3RScan's `objectId`).

use glam::{DMat4, DVec2, DVec3, Vec2, Vec3};

use crate::model::Model;
use crate::synth::rng::Rng;
use crate::synth::textures::{Atlas, Lighting, Pattern};

/// Instance id of the floor.
pub const FLOOR_ID: u32 = 1;
/// Instance id of the ceiling.
pub const CEILING_ID: u32 = 2;
/// Instance id of the first wall (the four walls are `3..=6`: y=0, x=w, y=d, x=0).
pub const WALL_ID: u32 = 3;
/// The first object instance id.
pub const FIRST_OBJECT_ID: u32 = 10;

const SLOT_FLOOR: u32 = 0;
const SLOT_CEILING: u32 = 1;
const SLOT_WALL: u32 = 2; // 2..6
const SLOT_OBJ: u32 = 6; // 6..32 object materials
const N_OBJ_MATERIALS: u32 = 26;
const SLOT_PICTURE: u32 = 32; // 32..48
const N_PICTURES: u32 = 16;
const SLOT_HIGHLIGHT: u32 = 48; // 48..64

/// What an object looks like.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A box or crate.
    Box,
    /// Two or three stacked boxes (one instance).
    Stack,
    /// A table with four legs.
    Table,
    /// A chair.
    Chair,
    /// An open shelf.
    Shelf,
    /// A bed (frame, mattress, headboard). Large.
    Bed,
    /// A sofa. Large.
    Sofa,
    /// A wardrobe. Large.
    Wardrobe,
    /// A low cabinet.
    Cabinet,
    /// A floor lamp.
    Lamp,
    /// A picture on a wall.
    Picture,
    /// A blanket lying on a bed, deformed non-rigidly in every rescan.
    Blanket,
}

impl Kind {
    /// Large objects, which can dominate a view.
    pub fn is_large(self) -> bool {
        matches!(self, Kind::Bed | Kind::Sofa | Kind::Wardrobe)
    }
}

/// An axis-aligned box part of an object, in the object's frame.
#[derive(Clone, Copy, Debug)]
struct Part {
    lo: Vec3,
    hi: Vec3,
    slot: u32,
}

/// An object definition (shape in its own frame: origin on the floor at the footprint centre,
/// z up, front towards +y).
#[derive(Clone, Debug)]
pub struct Object {
    /// Instance id.
    pub id: u32,
    /// Kind.
    pub kind: Kind,
    parts: Vec<Part>,
    /// Footprint half-extents (x, y) in the object frame.
    pub half: DVec2,
    /// Height, metres.
    pub height: f64,
    /// Stands against a wall (its back at local y = −half.y).
    pub against_wall: bool,
    /// Index (in the scene's object list) of the object it stands on.
    pub support: Option<usize>,
}

/// An object's placement in one scan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed {
    /// Index into [`Scene::objects`].
    pub object: usize,
    /// `world_from_object`.
    pub pose: DMat4,
}

/// The state of the scene in one scan.
#[derive(Clone, Debug)]
pub struct ScanState {
    /// Sequence name, e.g. `seq01_02`.
    pub name: String,
    /// Present objects.
    pub placed: Vec<Placed>,
    /// Rigid motions `(instance, T_o)` relative to the reference scan.
    pub moved: Vec<(u32, DMat4)>,
    /// Instances of the reference that are absent here.
    pub removed: Vec<u32>,
    /// Instances deformed non-rigidly.
    pub nonrigid: Vec<u32>,
    /// Illumination.
    pub lighting: Lighting,
    /// Seed of the non-rigid deformation.
    pub deform_seed: u64,
    /// Wall cells `(wall, column, row)` carrying a baked highlight, with the highlight's slot.
    pub highlights: Vec<(u32, u32, u32, u32)>,
}

/// A generated scene: room, materials, every object that appears in any scan.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Room size `(w, d, h)`, metres.
    pub size: DVec3,
    /// Every object of any scan.
    pub objects: Vec<Object>,
    /// The material atlas (unlit).
    pub atlas: Atlas,
}

fn yaw_pose(x: f64, y: f64, z: f64, yaw: f64) -> DMat4 {
    DMat4::from_translation(DVec3::new(x, y, z)) * DMat4::from_rotation_z(yaw)
}

fn rand_color(rng: &mut Rng, lo: f64, hi: f64) -> [f32; 3] {
    [rng.range(lo, hi) as f32, rng.range(lo, hi) as f32, rng.range(lo, hi) as f32]
}

fn part(lo: [f32; 3], hi: [f32; 3], slot: u32) -> Part {
    Part { lo: Vec3::from(lo), hi: Vec3::from(hi), slot }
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
    /// Builds the object definition of `kind` with id `id`.
    fn make_object(rng: &mut Rng, kind: Kind, id: u32) -> Object {
        let mat = |rng: &mut Rng| SLOT_OBJ + rng.below(N_OBJ_MATERIALS as usize) as u32;
        let wood = |rng: &mut Rng| SLOT_OBJ + rng.below(5) as u32; // slots 6..11 are woods
        let fabric = |rng: &mut Rng| SLOT_OBJ + 5 + rng.below(5) as u32; // 11..16 fabrics
        let mut parts = Vec::new();
        let mut against_wall = false;
        let r = |rng: &mut Rng, a: f64, b: f64| rng.range(a, b) as f32;
        match kind {
            Kind::Box => {
                let (x, y, z) = (r(rng, 0.15, 0.4), r(rng, 0.15, 0.35), r(rng, 0.2, 0.6));
                parts.push(part([-x, -y, 0.0], [x, y, z], mat(rng)));
            }
            Kind::Stack => {
                let mut z = 0.0;
                for _ in 0..2 + rng.below(2) {
                    let (x, y, h) = (r(rng, 0.18, 0.35), r(rng, 0.15, 0.3), r(rng, 0.2, 0.4));
                    let (ox, oy) = (r(rng, -0.04, 0.04), r(rng, -0.04, 0.04));
                    parts.push(part([ox - x, oy - y, z], [ox + x, oy + y, z + h], mat(rng)));
                    z += h;
                }
            }
            Kind::Table => {
                let (x, y, h) = (r(rng, 0.4, 0.8), r(rng, 0.3, 0.5), r(rng, 0.7, 0.78));
                let s = wood(rng);
                parts.push(part([-x, -y, h - 0.04], [x, y, h], s));
                let l = 0.03;
                for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let (cx, cy) = (sx * (x - 0.06), sy * (y - 0.06));
                    parts.push(part([cx - l, cy - l, 0.0], [cx + l, cy + l, h - 0.04], s));
                }
            }
            Kind::Chair => {
                let w = r(rng, 0.2, 0.25);
                let (s, f) = (wood(rng), fabric(rng));
                parts.push(part([-w, -w, 0.42], [w, w, 0.47], f));
                for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let (cx, cy) = (sx * (w - 0.03), sy * (w - 0.03));
                    parts.push(part([cx - 0.02, cy - 0.02, 0.0], [cx + 0.02, cy + 0.02, 0.42], s));
                }
                parts.push(part([-w, -w, 0.47], [w, -w + 0.04, 0.9], f));
            }
            Kind::Shelf => {
                let (x, y, h) = (r(rng, 0.35, 0.6), r(rng, 0.15, 0.2), r(rng, 1.2, 1.9));
                let s = wood(rng);
                parts.push(part([-x, -y, 0.0], [-x + 0.03, y, h], s));
                parts.push(part([x - 0.03, -y, 0.0], [x, y, h], s));
                parts.push(part([-x, -y, 0.0], [x, -y + 0.015, h], s));
                let boards = 4 + rng.below(2);
                for i in 0..boards {
                    let z = i as f32 * (h - 0.03) / (boards - 1) as f32;
                    parts.push(part([-x, -y, z], [x, y, z + 0.03], s));
                }
                // Books: small boxes on the boards.
                for i in 0..boards - 1 {
                    let z = i as f32 * (h - 0.03) / (boards - 1) as f32 + 0.03;
                    let mut bx = -x + 0.05;
                    while bx < x - 0.1 && rng.chance(0.85) {
                        let bw = r(rng, 0.02, 0.06);
                        let bh = r(rng, 0.15, 0.28).min((h - 0.03) / (boards - 1) as f32 - 0.05);
                        parts.push(part([bx, -y + 0.03, z], [bx + bw, y - 0.02, z + bh], mat(rng)));
                        bx += bw + r(rng, 0.0, 0.05);
                    }
                }
                against_wall = true;
            }
            Kind::Bed => {
                let (x, y) = (r(rng, 0.5, 0.9), r(rng, 1.0, 1.1));
                let (s, f) = (wood(rng), fabric(rng));
                parts.push(part([-x, -y, 0.0], [x, y, 0.3], s));
                parts.push(part([-x + 0.03, -y + 0.03, 0.3], [x - 0.03, y - 0.03, 0.5], SLOT_OBJ + 15));
                parts.push(part([-x, -y, 0.0], [x, -y + 0.06, 1.0], s));
                parts.push(part([-x + 0.1, -y + 0.1, 0.5], [x - 0.1, -y + 0.45, 0.62], f));
                against_wall = true;
            }
            Kind::Sofa => {
                let (x, y) = (r(rng, 0.8, 1.1), r(rng, 0.4, 0.48));
                let f = fabric(rng);
                parts.push(part([-x, -y, 0.0], [x, y, 0.42], f));
                parts.push(part([-x, -y, 0.42], [x, -y + 0.2, 0.85], f));
                parts.push(part([-x, -y, 0.42], [-x + 0.18, y, 0.62], f));
                parts.push(part([x - 0.18, -y, 0.42], [x, y, 0.62], f));
                parts.push(part([-x + 0.25, -y + 0.2, 0.42], [-x + 0.7, -y + 0.35, 0.7], fabric(rng)));
                against_wall = true;
            }
            Kind::Wardrobe => {
                let (x, y, h) = (r(rng, 0.45, 0.8), r(rng, 0.28, 0.32), r(rng, 1.9, 2.2));
                let s = wood(rng);
                parts.push(part([-x, -y, 0.0], [x, y, h], s));
                parts.push(part([-0.012, y, 0.1], [0.012, y + 0.01, h - 0.1], SLOT_OBJ + 20));
                parts.push(part([-0.12, y, 1.0], [-0.06, y + 0.03, 1.15], SLOT_OBJ + 21));
                parts.push(part([0.06, y, 1.0], [0.12, y + 0.03, 1.15], SLOT_OBJ + 21));
                against_wall = true;
            }
            Kind::Cabinet => {
                let (x, y, h) = (r(rng, 0.3, 0.6), r(rng, 0.2, 0.3), r(rng, 0.5, 0.9));
                parts.push(part([-x, -y, 0.0], [x, y, h], mat(rng)));
                parts.push(part(
                    [-x + 0.05, y, h * 0.5],
                    [x - 0.05, y + 0.015, h * 0.5 + 0.03],
                    SLOT_OBJ + 21,
                ));
                against_wall = rng.chance(0.6);
            }
            Kind::Lamp => {
                let h = r(rng, 1.3, 1.7);
                parts.push(part([-0.15, -0.15, 0.0], [0.15, 0.15, 0.03], SLOT_OBJ + 21));
                parts.push(part([-0.015, -0.015, 0.03], [0.015, 0.015, h], SLOT_OBJ + 21));
                parts.push(part(
                    [-0.18, -0.18, h],
                    [0.18, 0.18, h + 0.3],
                    SLOT_OBJ + 16 + rng.below(4) as u32,
                ));
            }
            Kind::Picture => {
                let (x, hh) = (r(rng, 0.2, 0.55), r(rng, 0.15, 0.4));
                let slot = SLOT_PICTURE + rng.below(N_PICTURES as usize) as u32;
                parts.push(part([-x - 0.03, 0.0, -hh - 0.03], [x + 0.03, 0.02, hh + 0.03], SLOT_OBJ + 2));
                parts.push(part([-x, 0.02, -hh], [x, 0.026, hh], slot));
                against_wall = true;
            }
            Kind::Blanket => {}
        }
        let (lo, hi) = parts
            .iter()
            .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(l, h), p| (l.min(p.lo), h.max(p.hi)));
        let half = DVec2::new((hi.x.max(-lo.x)) as f64, (hi.y.max(-lo.y)) as f64);
        Object { id, kind, parts, half, height: hi.z as f64, against_wall, support: None }
    }

    /// A random free placement of object `o` (not colliding with `others`), or `None`.
    fn find_place(
        &self,
        rng: &mut Rng,
        o: &Object,
        others: &[(DMat4, DVec2)],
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
                return Some(pose);
            }
            let margin = if o.against_wall { 0.05 } else { 0.25 };
            if others.iter().all(|(m, hh)| !footprints_overlap((&pose, o.half), (m, *hh), margin)) {
                return Some(pose);
            }
        }
        None
    }

    /// Generates a scene with about `n_objects` objects and its reference state.
    pub fn generate(rng: &mut Rng, n_objects: usize, name: &str) -> (Scene, ScanState) {
        let size = DVec3::new(rng.range(4.5, 7.0), rng.range(4.0, 6.0), rng.range(2.5, 2.9));
        let mut atlas = Atlas::default();
        let floors = [
            Pattern::Wood { color: rand_color(rng, 120.0, 190.0) },
            Pattern::Tiles { color: rand_color(rng, 150.0, 230.0), grout: [90.0, 90.0, 90.0], cells: 4 },
            Pattern::Noise { color: rand_color(rng, 80.0, 160.0), amplitude: 40.0 },
            Pattern::Checker { a: [200.0, 200.0, 195.0], b: [60.0, 60.0, 70.0], cells: 4 },
        ];
        let fi = rng.below(floors.len());
        atlas.set(SLOT_FLOOR, &floors[fi], rng);
        atlas.set(SLOT_CEILING, &Pattern::Plain { color: [235.0, 235.0, 230.0], noise: 1.5 }, rng);
        // Walls: at least one plain (texture-less) and one patterned.
        let plain_wall = rng.below(4);
        let patterned_wall = (plain_wall + 1 + rng.below(3)) % 4;
        for wall in 0..4 {
            let c = rand_color(rng, 150.0, 240.0);
            let c2 = [c[0] * 0.7, c[1] * 0.7, c[2] * 0.75];
            let pattern = if wall == plain_wall {
                Pattern::Plain { color: c, noise: 1.5 }
            } else if wall == patterned_wall || rng.chance(0.5) {
                match rng.below(4) {
                    0 => Pattern::Stripes { a: c, b: c2, count: 4 << rng.below(2), vertical: true },
                    1 => Pattern::Checker { a: c, b: c2, cells: 2 << rng.below(2) },
                    2 => Pattern::Noise { color: c, amplitude: 35.0 },
                    _ => Pattern::Wood { color: c },
                }
            } else {
                Pattern::Plain { color: c, noise: 3.0 }
            };
            atlas.set(SLOT_WALL + wall as u32, &pattern, rng);
        }
        // Object materials: 5 woods, 5 fabrics, then mixed.
        for i in 0..N_OBJ_MATERIALS {
            let c = rand_color(rng, 40.0, 230.0);
            let p = match i {
                0..=4 => Pattern::Wood {
                    color: [
                        rng.range(110.0, 200.0) as f32,
                        rng.range(70.0, 130.0) as f32,
                        rng.range(30.0, 80.0) as f32,
                    ],
                },
                5..=9 => Pattern::Fabric { color: c },
                10 => Pattern::Stripes { a: c, b: rand_color(rng, 30.0, 230.0), count: 8, vertical: false },
                11 => Pattern::Checker { a: c, b: rand_color(rng, 30.0, 230.0), cells: 8 },
                12..=14 => Pattern::Plain { color: c, noise: 2.0 },
                15 => Pattern::Stripes { a: [230.0, 230.0, 225.0], b: c, count: 16, vertical: true },
                16..=19 => Pattern::Fabric {
                    color: [
                        rng.range(180.0, 250.0) as f32,
                        rng.range(160.0, 240.0) as f32,
                        rng.range(120.0, 200.0) as f32,
                    ],
                },
                20 => Pattern::Plain { color: [30.0, 30.0, 30.0], noise: 2.0 },
                21 => Pattern::Noise { color: [150.0, 150.0, 155.0], amplitude: 20.0 },
                22 => Pattern::Noise { color: [170.0, 130.0, 85.0], amplitude: 25.0 },
                _ => Pattern::Noise { color: c, amplitude: 30.0 },
            };
            atlas.set(SLOT_OBJ + i, &p, rng);
        }
        for i in 0..N_PICTURES {
            atlas.set(SLOT_PICTURE + i, &Pattern::Picture, rng);
        }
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
        let reference = ScanState {
            name: name.to_string(),
            placed,
            moved: Vec::new(),
            removed: Vec::new(),
            nonrigid: Vec::new(),
            lighting: Lighting::NEUTRAL,
            deform_seed: rng.next_u64(),
            highlights: Vec::new(),
        };
        (scene, reference)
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
        let o = Scene::make_object(rng, kind, *next_id);
        let fp = self.footprints(placed);
        let Some(pose) = self.find_place(rng, &o, &fp, 60) else { return false };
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
            let mut b = Scene::make_object(rng, k, *next_id);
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
    /// changed and highlights baked into wall cells.
    pub fn rescan(
        &mut self,
        rng: &mut Rng,
        reference: &ScanState,
        name: &str,
        next_id: &mut u32,
    ) -> ScanState {
        let mut placed = reference.placed.clone();
        let mut moved: Vec<(u32, DMat4)> = Vec::new();
        let mut removed: Vec<u32> = Vec::new();
        let roots: Vec<usize> =
            (0..placed.len()).filter(|&i| self.objects[placed[i].object].support.is_none()).collect();
        let large: Vec<usize> =
            roots.iter().copied().filter(|&i| self.objects[placed[i].object].kind.is_large()).collect();
        let forced = if large.is_empty() { None } else { Some(large[rng.below(large.len())]) };
        let mut remove_idx = Vec::new();
        for &i in &roots {
            let o = &self.objects[placed[i].object];
            let roll = rng.f64();
            if Some(i) != forced && roll < 0.08 && !o.kind.is_large() {
                remove_idx.push(i);
                continue;
            }
            if Some(i) == forced || roll < 0.3 {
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
                    (0..20)
                        .filter_map(|_| self.find_place(rng, &o, &others, 20))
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
        // Add a few new objects.
        for _ in 0..1 + rng.below(3) {
            let kind = *rng.pick(&[Kind::Box, Kind::Stack, Kind::Chair, Kind::Picture, Kind::Cabinet]);
            self.add_object(rng, kind, next_id, &mut placed, false);
        }
        let nonrigid: Vec<u32> = placed
            .iter()
            .map(|p| &self.objects[p.object])
            .filter(|o| o.kind == Kind::Blanket)
            .map(|o| o.id)
            .collect();
        let g = rng.range(0.7, 1.3) as f32;
        let lighting = Lighting {
            gain: g,
            rgb_gain: [
                rng.range(0.9, 1.1) as f32,
                rng.range(0.93, 1.07) as f32,
                rng.range(0.88, 1.12) as f32,
            ],
            offset: [rng.range(-8.0, 8.0) as f32, rng.range(-8.0, 8.0) as f32, rng.range(-8.0, 8.0) as f32],
        };
        let mut highlights = Vec::new();
        for k in 0..1 + rng.below(3) as u32 {
            let wall = rng.below(4) as u32;
            let len = if wall.is_multiple_of(2) { self.size.x } else { self.size.y };
            let col = rng.below(len.ceil() as usize) as u32;
            let row = rng.below(self.size.z.ceil() as usize) as u32;
            highlights.push((wall, col, row, SLOT_HIGHLIGHT + k));
        }
        moved.sort_by_key(|m| m.0);
        removed.sort();
        ScanState {
            name: name.to_string(),
            placed,
            moved,
            removed,
            nonrigid,
            lighting,
            deform_seed: rng.next_u64(),
            highlights,
        }
    }

    /// The footprints (pose, half-extents, height) of the floor objects of a scan, for keeping the
    /// camera out of furniture.
    pub fn obstacles(&self, scan: &ScanState) -> Vec<(DMat4, DVec2, f64)> {
        scan.placed
            .iter()
            .map(|p| (p.pose, &self.objects[p.object]))
            .filter(|(_, o)| o.kind != Kind::Picture && o.kind != Kind::Blanket && o.support.is_none())
            .map(|(m, o)| (m, o.half, o.height))
            .collect()
    }

    /// Object centres (world) with their id and whether they are large, for aiming the camera.
    pub fn object_centres(&self, scan: &ScanState) -> Vec<(u32, DVec3, f64, bool)> {
        scan.placed
            .iter()
            .map(|p| (p.pose, &self.objects[p.object]))
            .filter(|(_, o)| o.kind != Kind::Blanket)
            .map(|(m, o)| {
                let zc = if o.kind == Kind::Picture { 0.0 } else { o.height * 0.5 };
                (
                    o.id,
                    m.transform_point3(DVec3::new(0.0, 0.0, zc)),
                    o.half.length().max(o.height * 0.5),
                    o.kind.is_large(),
                )
            })
            .collect()
    }

    /// The textured, instance-labelled mesh of the scene in `scan` (one atlas texture).
    pub fn build_model(&self, scan: &ScanState) -> Model {
        let mut b = MeshBuilder::default();
        let (w, d, h) = (self.size.x as f32, self.size.y as f32, self.size.z as f32);
        // Floor and ceiling, 1 m cells.
        b.grid_rect(Vec3::ZERO, Vec3::new(w, 0.0, 0.0), Vec3::new(0.0, d, 0.0), 1.0, FLOOR_ID, &|_, _| {
            SLOT_FLOOR
        });
        b.grid_rect(
            Vec3::new(0.0, 0.0, h),
            Vec3::new(w, 0.0, 0.0),
            Vec3::new(0.0, d, 0.0),
            1.0,
            CEILING_ID,
            &|_, _| SLOT_CEILING,
        );
        // Walls: origin, along, up. Wall k cells (col, row) may carry a highlight tile.
        let walls = [
            (Vec3::ZERO, Vec3::new(w, 0.0, 0.0)),
            (Vec3::new(w, 0.0, 0.0), Vec3::new(0.0, d, 0.0)),
            (Vec3::new(w, d, 0.0), Vec3::new(-w, 0.0, 0.0)),
            (Vec3::new(0.0, d, 0.0), Vec3::new(0.0, -d, 0.0)),
        ];
        for (k, (o, along)) in walls.iter().enumerate() {
            let hl = &scan.highlights;
            let pick = move |c: u32, r: u32| {
                hl.iter()
                    .find(|&&(wall, col, row, _)| wall == k as u32 && col == c && row == r)
                    .map_or(SLOT_WALL + k as u32, |h| h.3)
            };
            b.grid_rect(*o, *along, Vec3::new(0.0, 0.0, h), 1.0, WALL_ID + k as u32, &pick);
        }
        for p in &scan.placed {
            let o = &self.objects[p.object];
            let m = p.pose.as_mat4();
            if o.kind == Kind::Blanket {
                self.blanket(&mut b, o, &m, scan.deform_seed);
                continue;
            }
            for part in &o.parts {
                b.cuboid(&m, part.lo, part.hi, 0.5, o.id, part.slot);
            }
        }
        let mut atlas = self.atlas.clone();
        let mut hrng = Rng::new(scan.deform_seed ^ 0x4849_4748);
        for &(wall, _, _, slot) in &scan.highlights {
            atlas.set_highlight(
                slot,
                SLOT_WALL + wall,
                hrng.range(0.3, 0.7) as f32,
                hrng.range(0.3, 0.7) as f32,
                hrng.range(0.12, 0.25) as f32,
                hrng.range(0.4, 0.9) as f32,
            );
        }
        let mut model = b.finish(&scan.name);
        model.texture = Some(atlas.image(&scan.lighting));
        model
    }

    /// A cloth grid over the bed's mattress with smooth random folds (seeded per scan) and drooping
    /// sides.
    fn blanket(&self, b: &mut MeshBuilder, o: &Object, m: &glam::Mat4, seed: u64) {
        let mut rng = Rng::new(seed ^ o.id as u64);
        let n = 20usize;
        let (hx, hy) = (o.half.x as f32 + 0.04, o.half.y as f32);
        let y0 = -hy * 0.25;
        let waves: Vec<(f32, f32, f32, f32)> = (0..5)
            .map(|_| {
                (
                    rng.range(0.02, 0.06) as f32,
                    rng.range(2.0, 9.0) as f32,
                    rng.range(2.0, 9.0) as f32,
                    rng.range(0.0, std::f64::consts::TAU) as f32,
                )
            })
            .collect();
        let slot = SLOT_OBJ + 16 + (seed % 4) as u32;
        let base = b.positions.len() as u32;
        let (uv0, uv1) = Atlas::uv_rect(slot);
        for j in 0..=n {
            for i in 0..=n {
                let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                let x = -hx + 2.0 * hx * u;
                let y = y0 + (2.0 * hy * 0.85) * v - hy * 0.6;
                let mut z = 0.53;
                for &(a, fx, fy, ph) in &waves {
                    z += a * (fx * u + ph).sin() * (fy * v + 0.5 * ph).cos();
                }
                // Droop over the long sides.
                let edge = (u - 0.5).abs() * 2.0;
                let mut xx = x;
                if edge > 0.9 {
                    z -= (edge - 0.9) * 3.5;
                    xx = x.signum() * (hx + 0.01);
                }
                b.positions.push(m.transform_point3(Vec3::new(xx, y, z)));
                b.uvs.push(uv0 + (uv1 - uv0) * Vec2::new(u, v));
                b.ids.push(o.id);
            }
        }
        for j in 0..n as u32 {
            for i in 0..n as u32 {
                let a = base + j * (n as u32 + 1) + i;
                let c = a + n as u32 + 1;
                b.triangles.push([a, a + 1, c + 1]);
                b.triangles.push([a, c + 1, c]);
            }
        }
    }
}

fn placed_obj(placed: &[Placed], i: usize) -> usize {
    placed[i].object
}

/// Accumulates triangles with atlas UVs and instance ids.
#[derive(Default)]
struct MeshBuilder {
    positions: Vec<Vec3>,
    uvs: Vec<Vec2>,
    ids: Vec<u32>,
    triangles: Vec<[u32; 3]>,
}

impl MeshBuilder {
    /// A rectangle `origin + s·a + t·b` (s, t ∈ [0, 1]) split into cells of at most `cell` metres,
    /// each cell mapping onto the whole tile `slot(col, row)`.
    fn grid_rect(
        &mut self,
        origin: Vec3,
        a: Vec3,
        b: Vec3,
        cell: f32,
        id: u32,
        slot: &dyn Fn(u32, u32) -> u32,
    ) {
        let na = (a.length() / cell).ceil().max(1.0) as u32;
        let nb = (b.length() / cell).ceil().max(1.0) as u32;
        let (la, lb) = (a.length(), b.length());
        for j in 0..nb {
            for i in 0..na {
                let s0 = (i as f32 * cell / la).min(1.0);
                let s1 = ((i + 1) as f32 * cell / la).min(1.0);
                let t0 = (j as f32 * cell / lb).min(1.0);
                let t1 = ((j + 1) as f32 * cell / lb).min(1.0);
                let (uv0, uv1) = Atlas::uv_rect(slot(i, j));
                // The last partial cell uses the matching part of the tile (no stretching).
                let fu = (s1 - s0) * la / cell;
                let fv = (t1 - t0) * lb / cell;
                let base = self.positions.len() as u32;
                for (s, t, du, dv) in
                    [(s0, t0, 0.0, 0.0), (s1, t0, fu, 0.0), (s1, t1, fu, fv), (s0, t1, 0.0, fv)]
                {
                    self.positions.push(origin + a * s + b * t);
                    // Image convention: v grows downwards, so "up" (t) maps to decreasing v.
                    self.uvs.push(Vec2::new(uv0.x + (uv1.x - uv0.x) * du, uv1.y - (uv1.y - uv0.y) * dv));
                    self.ids.push(id);
                }
                self.triangles.push([base, base + 1, base + 2]);
                self.triangles.push([base, base + 2, base + 3]);
            }
        }
    }

    /// An axis-aligned (in the object frame) box transformed by `m`, faces gridded at `cell`.
    fn cuboid(&mut self, m: &glam::Mat4, lo: Vec3, hi: Vec3, cell: f32, id: u32, slot: u32) {
        let s = hi - lo;
        let faces = [
            (lo, Vec3::new(s.x, 0.0, 0.0), Vec3::new(0.0, 0.0, s.z)), // y = lo
            (Vec3::new(hi.x, hi.y, lo.z), Vec3::new(-s.x, 0.0, 0.0), Vec3::new(0.0, 0.0, s.z)), // y = hi
            (Vec3::new(lo.x, hi.y, lo.z), Vec3::new(0.0, -s.y, 0.0), Vec3::new(0.0, 0.0, s.z)), // x = lo
            (Vec3::new(hi.x, lo.y, lo.z), Vec3::new(0.0, s.y, 0.0), Vec3::new(0.0, 0.0, s.z)), // x = hi
            (Vec3::new(lo.x, lo.y, hi.z), Vec3::new(s.x, 0.0, 0.0), Vec3::new(0.0, s.y, 0.0)), // top
            (lo, Vec3::new(0.0, s.y, 0.0), Vec3::new(s.x, 0.0, 0.0)), // bottom
        ];
        for (o, a, b) in faces {
            let start = self.positions.len();
            self.grid_rect(o, a, b, cell, id, &|_, _| slot);
            for p in &mut self.positions[start..] {
                *p = m.transform_point3(*p);
            }
        }
    }

    fn finish(self, name: &str) -> Model {
        Model {
            name: name.to_string(),
            positions: self.positions,
            triangles: self.triangles,
            uvs: Some(self.uvs),
            texture: None,
            colors: None,
            instance_ids: Some(self.ids),
            source_index: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_are_furnished_and_rescans_change() {
        let mut total_moved = 0;
        for seed in 0..4 {
            let mut rng = Rng::new(seed);
            let (mut scene, reference) = Scene::generate(&mut rng, 18, "seq01_01");
            let kinds: Vec<Kind> = reference.placed.iter().map(|p| scene.objects[p.object].kind).collect();
            assert!(
                reference.placed.len() >= 15,
                "seed {seed}: {} placed: {kinds:?}",
                reference.placed.len()
            );
            assert!(kinds.iter().any(|k| k.is_large()));
            let mut next = scene.objects.iter().map(|o| o.id).max().unwrap() + 1;
            let r = scene.rescan(&mut rng, &reference, "seq01_02", &mut next);
            assert!(!r.moved.is_empty());
            total_moved += r.moved.len();
            assert!(r.moved.iter().all(|(id, t)| {
                let o = scene.objects.iter().find(|o| o.id == *id).unwrap();
                let before =
                    reference.placed.iter().find(|p| scene.objects[p.object].id == *id).unwrap().pose;
                (*t * before - r.placed.iter().find(|p| scene.objects[p.object].id == o.id).unwrap().pose)
                    .abs()
                    .to_cols_array()
                    .iter()
                    .all(|v| *v < 1e-9)
            }));
        }
        assert!(total_moved >= 6, "{total_moved} rigid motions over 4 rescans");
    }
}
