//! Meshing a scan: the room's floor, ceiling and walls as 1 m texture cells, every object's parts
//! as gridded boxes (0.5 m texture cells), the blanket as a folded cloth grid, into one textured,
//! instance-labelled [`Model`] with the scan's lighting baked into its atlas. Texture cells are
//! tessellated into quads of at most [`STRUCTURE_QUAD`] (room) and [`OBJECT_QUAD`] (objects)
//! metres, as dense as a 3RScan reconstruction (tens of thousands of triangles per room), and the
//! scan's [`Reconstruction`] differences are applied to the vertices.

use glam::{Vec2, Vec3};

use super::catalogue::{Object, SLOT_CEILING, SLOT_FLOOR, SLOT_OBJ, SLOT_WALL};
use super::{Kind, ScanState, Scene, CEILING_ID, FLOOR_ID, WALL_ID};
use crate::model::Model;
use crate::synth::textures::Atlas;
use relocbench_rng::Rng;

/// Largest quad edge of the room's floor, ceiling and walls, metres.
pub(crate) const STRUCTURE_QUAD: f32 = 0.1;
/// Largest quad edge of the objects' boxes, metres.
pub(crate) const OBJECT_QUAD: f32 = 0.05;

impl Scene {
    /// The textured, instance-labelled mesh of the scene in `scan` (one atlas texture).
    pub(crate) fn build_model(&self, scan: &ScanState) -> Model {
        let mut b = MeshBuilder { quad: STRUCTURE_QUAD, rounding: 0.0, ..Default::default() };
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
        b.quad = OBJECT_QUAD;
        b.rounding = scan.recon.rounding;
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
        // The capture's reconstruction: displaced, misaligned vertices and holes.
        let recon = &scan.recon;
        let ideal = std::mem::take(&mut b.positions);
        b.triangles.retain(|t| {
            !recon.in_hole((ideal[t[0] as usize] + ideal[t[1] as usize] + ideal[t[2] as usize]) / 3.0)
        });
        b.positions = ideal.iter().map(|&p| recon.displace(p)).collect();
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

/// Accumulates triangles with atlas UVs and instance ids.
#[derive(Default)]
struct MeshBuilder {
    positions: Vec<Vec3>,
    uvs: Vec<Vec2>,
    ids: Vec<u32>,
    triangles: Vec<[u32; 3]>,
    /// Largest quad edge, metres.
    quad: f32,
    /// Radius of the rounded edges of [`MeshBuilder::cuboid`]s, metres.
    rounding: f32,
}

impl MeshBuilder {
    /// A rectangle `origin + s·a + t·b` (s, t ∈ [0, 1]) split into cells of at most `cell` metres,
    /// each cell mapping onto the whole tile `slot(col, row)` and tessellated into quads of at
    /// most [`MeshBuilder::quad`] metres (sharing vertices within the cell).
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
                let q = if self.quad > 0.0 { self.quad } else { cell };
                let ma = (((s1 - s0) * la / q).ceil() as u32).max(1);
                let mb = (((t1 - t0) * lb / q).ceil() as u32).max(1);
                let base = self.positions.len() as u32;
                for jj in 0..=mb {
                    for ii in 0..=ma {
                        let (ws, wt) = (ii as f32 / ma as f32, jj as f32 / mb as f32);
                        let (s, t) = (s0 + (s1 - s0) * ws, t0 + (t1 - t0) * wt);
                        self.positions.push(origin + a * s + b * t);
                        // Image convention: v grows downwards, so "up" (t) maps to decreasing v.
                        let (du, dv) = (fu * ws, fv * wt);
                        self.uvs.push(Vec2::new(uv0.x + (uv1.x - uv0.x) * du, uv1.y - (uv1.y - uv0.y) * dv));
                        self.ids.push(id);
                    }
                }
                for jj in 0..mb {
                    for ii in 0..ma {
                        let v = base + jj * (ma + 1) + ii;
                        let w = v + ma + 1;
                        self.triangles.push([v, v + 1, w + 1]);
                        self.triangles.push([v, w + 1, w]);
                    }
                }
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
        // Rounded edges (a box of radius r swept around the inner box), where the box is thick
        // enough.
        let r = self.rounding.min(0.3 * s.min_element());
        let (ilo, ihi) = (lo + Vec3::splat(r), hi - Vec3::splat(r));
        for (o, a, b) in faces {
            let start = self.positions.len();
            self.grid_rect(o, a, b, cell, id, &|_, _| slot);
            for p in &mut self.positions[start..] {
                if r > 1e-4 {
                    let c = p.clamp(ilo, ihi);
                    let d = *p - c;
                    if d.length() > 1e-6 {
                        *p = c + d.normalize() * r;
                    }
                }
                *p = m.transform_point3(*p);
            }
        }
    }

    fn finish(self, name: &str) -> Model {
        let _ = (self.quad, self.rounding);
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
