//! How one capture's reconstruction differs from the ideal geometry, as two 3RScan scans of the
//! same room do even where nothing moved: a smooth random displacement of every surface (noise at
//! the millimetre-to-centimetre scale, the same at coincident vertices so the mesh stays
//! watertight), rounded box edges (the smoothing of a volumetric fusion), small holes (triangles
//! missing: a hole in a wall renders as depth 0) and, for a rescan, a residual misalignment of a
//! few millimetres and a fraction of a degree against the reference. All of it is drawn from the
//! scan's seed and baked into the scan's own mesh, the one its depth is rendered from, so the
//! ground truth stays exact; `3RScan.json` does not state the misalignment (neither does the
//! real one).

use glam::{DMat4, DVec3, Vec3};

use relocbench_rng::{self as rng, Rng};

/// One capture's reconstruction differences.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Reconstruction {
    /// Seed of the displacement field and the holes.
    pub(crate) seed: u64,
    /// Displacement amplitude per axis, metres (the field's standard deviation is about 0.5×).
    pub(crate) noise: f32,
    /// Radius of the rounded box edges, metres.
    pub(crate) rounding: f32,
    /// Probability that a [`HOLE_CELL`] cell holds a hole.
    pub(crate) holes: f64,
    /// `world_from_capture`: the residual misalignment (identity for the reference scan).
    pub(crate) misalignment: DMat4,
}

/// Side of the cells holes are drawn in, metres.
pub(crate) const HOLE_CELL: f32 = 0.5;
/// Wavelengths of the displacement field's two octaves, metres.
const WAVELENGTHS: [f32; 2] = [0.6, 0.17];

impl Reconstruction {
    /// An ideal reconstruction (no differences).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) const EXACT: Reconstruction =
        Reconstruction { seed: 0, noise: 0.0, rounding: 0.0, holes: 0.0, misalignment: DMat4::IDENTITY };

    /// Draws a capture's differences; `rescan` adds the residual misalignment about `centre`.
    pub(crate) fn draw(rng: &mut Rng, rescan: bool, centre: DVec3) -> Reconstruction {
        let seed = rng.next_u64();
        let noise = (0.04 * rng.range(0.6, 1.4)) as f32;
        let rounding = (0.025 * rng.range(0.5, 1.5)) as f32;
        let holes = 0.03 * rng.range(0.5, 1.5);
        let misalignment = if rescan {
            let t = DVec3::new(rng.normal(), rng.normal(), rng.normal() * 0.5) * 0.015;
            let axis = DVec3::new(rng.normal() * 0.3, rng.normal() * 0.3, 1.0).normalize();
            let angle = rng.normal() * 0.5f64.to_radians();
            DMat4::from_translation(centre + t)
                * DMat4::from_axis_angle(axis, angle)
                * DMat4::from_translation(-centre)
        } else {
            DMat4::IDENTITY
        };
        Reconstruction { seed, noise, rounding, holes, misalignment }
    }

    /// The displaced, misaligned position of ideal world point `p`.
    pub(crate) fn displace(&self, p: Vec3) -> Vec3 {
        if self.noise == 0.0 && self.misalignment == DMat4::IDENTITY {
            return p;
        }
        let mut d = Vec3::ZERO;
        for (o, &l) in WAVELENGTHS.iter().enumerate() {
            let q = p / l;
            let amp = if o == 0 { 1.0 } else { 0.45 };
            for (k, dk) in [&mut d.x, &mut d.y, &mut d.z].into_iter().enumerate() {
                *dk += amp * value_noise(self.seed ^ ((o as u64) << 8 | k as u64), q);
            }
        }
        let p = p + d * self.noise;
        self.misalignment.transform_point3(p.as_dvec3()).as_vec3()
    }

    /// Whether the triangle with ideal centroid `c` falls into a hole.
    pub(crate) fn in_hole(&self, c: Vec3) -> bool {
        if self.holes <= 0.0 {
            return false;
        }
        let cell = (c / HOLE_CELL).floor();
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let g = cell + Vec3::new(dx as f32, dy as f32, dz as f32);
                    let h = hash3(self.seed ^ 0x484f_4c45, g);
                    if (h >> 11) as f64 / (1u64 << 53) as f64 >= self.holes {
                        continue;
                    }
                    let mut r = Rng::new(h);
                    let centre = (g + Vec3::new(r.f64() as f32, r.f64() as f32, r.f64() as f32)) * HOLE_CELL;
                    let radius = r.range(0.03, 0.11) as f32;
                    if (c - centre).length() < radius {
                        return true;
                    }
                }
            }
        }
        false
    }
}

fn hash3(seed: u64, g: Vec3) -> u64 {
    let (x, y, z) = (g.x as i64 as u64, g.y as i64 as u64, g.z as i64 as u64);
    rng::derive_index(rng::derive_index(rng::derive_index(seed, x), y), z)
}

/// Smooth value noise in `[-1, 1]` on the unit lattice (trilinear with smooth-step weights).
fn value_noise(seed: u64, q: Vec3) -> f32 {
    let f = q.floor();
    let t = q - f;
    let s = t * t * (Vec3::splat(3.0) - 2.0 * t);
    let v = |dx: f32, dy: f32, dz: f32| {
        let h = hash3(seed, f + Vec3::new(dx, dy, dz));
        (h >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    };
    let lerp = |a: f32, b: f32, w: f32| a + (b - a) * w;
    let x00 = lerp(v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), s.x);
    let x10 = lerp(v(0.0, 1.0, 0.0), v(1.0, 1.0, 0.0), s.x);
    let x01 = lerp(v(0.0, 0.0, 1.0), v(1.0, 0.0, 1.0), s.x);
    let x11 = lerp(v(0.0, 1.0, 1.0), v(1.0, 1.0, 1.0), s.x);
    lerp(lerp(x00, x10, s.y), lerp(x01, x11, s.y), s.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The displacement is continuous (coincident vertices move together, nearby ones nearly
    /// so), bounded by 1.45× the amplitude, not zero, and holes cover a small fraction.
    #[test]
    fn displacement_is_smooth_and_bounded_and_holes_are_rare() {
        let mut rng = Rng::new(3);
        let r = Reconstruction {
            misalignment: DMat4::IDENTITY,
            ..Reconstruction::draw(&mut rng, false, DVec3::ZERO)
        };
        let (mut worst, mut jump, mut sum, mut holes) = (0.0f32, 0.0f32, 0.0f32, 0);
        let n = 20_000;
        for i in 0..n {
            let p =
                Vec3::new(rng.range(0.0, 6.0) as f32, rng.range(0.0, 5.0) as f32, rng.range(0.0, 2.7) as f32);
            let d = r.displace(p) - p;
            assert_eq!(r.displace(p), r.displace(p), "deterministic");
            worst = worst.max(d.abs().max_element());
            sum += d.length();
            let q = p + Vec3::new(1e-3, -1e-3, 1e-3);
            jump = jump.max(((r.displace(q) - q) - d).length());
            holes += r.in_hole(p) as usize;
            let _ = i;
        }
        assert!(worst <= 1.45 * r.noise + 1e-6, "{worst} > 1.45 × {}", r.noise);
        assert!(sum / n as f32 > 0.1 * r.noise, "mean displacement {}", sum / n as f32);
        assert!(jump < 0.1 * r.noise, "1 mm apart, displacements differ by {jump}");
        let frac = holes as f64 / n as f64;
        assert!(frac > 0.0 && frac < 0.05, "holes cover {frac}");
        // Negative control: no noise, no holes, no change.
        let p = Vec3::new(1.0, 2.0, 0.5);
        assert_eq!(Reconstruction::EXACT.displace(p), p);
        assert!(!Reconstruction::EXACT.in_hole(p));
    }
}
