//! The catalogue: what a room is made of. The material slots of the texture atlas and the
//! patterns a scene draws for them, and the object kinds with their dimensions and parts.

use glam::{DVec2, Vec3};

use crate::synth::textures::{Atlas, Pattern};
use relocbench_rng::Rng;

pub(super) const SLOT_FLOOR: u32 = 0;
pub(super) const SLOT_CEILING: u32 = 1;
pub(super) const SLOT_WALL: u32 = 2; // 2..6
pub(super) const SLOT_OBJ: u32 = 6; // 6..32 object materials
pub(super) const N_OBJ_MATERIALS: u32 = 26;
pub(super) const SLOT_PICTURE: u32 = 32; // 32..48
pub(super) const N_PICTURES: u32 = 16;
pub(super) const SLOT_HIGHLIGHT: u32 = 48; // 48..64

/// What an object looks like.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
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
    pub(crate) fn is_large(self) -> bool {
        matches!(self, Kind::Bed | Kind::Sofa | Kind::Wardrobe)
    }
}

/// An axis-aligned box part of an object, in the object's frame.
#[derive(Clone, Copy, Debug)]
pub(super) struct Part {
    pub(super) lo: Vec3,
    pub(super) hi: Vec3,
    pub(super) slot: u32,
}

/// An object definition (shape in its own frame: origin on the floor at the footprint centre,
/// z up, front towards +y).
#[derive(Clone, Debug)]
pub(crate) struct Object {
    /// Instance id.
    pub(crate) id: u32,
    /// Kind.
    pub(crate) kind: Kind,
    pub(super) parts: Vec<Part>,
    /// Footprint half-extents (x, y) in the object frame.
    pub(crate) half: DVec2,
    /// Height, metres.
    pub(crate) height: f64,
    /// Stands against a wall (its back at local y = −half.y).
    pub(crate) against_wall: bool,
    /// Index (in the scene's object list) of the object it stands on.
    pub(crate) support: Option<usize>,
}

fn rand_color(rng: &mut Rng, lo: f64, hi: f64) -> [f32; 3] {
    [rng.range(lo, hi) as f32, rng.range(lo, hi) as f32, rng.range(lo, hi) as f32]
}

fn part(lo: [f32; 3], hi: [f32; 3], slot: u32) -> Part {
    Part { lo: Vec3::from(lo), hi: Vec3::from(hi), slot }
}

/// The scene's material atlas (unlit): floor, ceiling, four walls (at least one plain and one
/// patterned), the object materials (5 woods, 5 fabrics, then mixed) and the pictures.
pub(super) fn materials(rng: &mut Rng) -> Atlas {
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
            10 => Pattern::Stripes { a: c, b: rand_color(rng, 30.0, 230.0), count: 32, vertical: false },
            11 => Pattern::Checker { a: c, b: rand_color(rng, 30.0, 230.0), cells: 16 },
            12..=14 => Pattern::Plain { color: c, noise: 2.0 },
            15 => Pattern::Stripes { a: [230.0, 230.0, 225.0], b: c, count: 32, vertical: true },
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
    atlas
}

impl Object {
    /// Builds the object definition of `kind` with id `id` (its shape drawn from `rng`).
    pub(crate) fn generate(rng: &mut Rng, kind: Kind, id: u32) -> Object {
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
}
