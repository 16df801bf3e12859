//! The point-to-plane normal equations (docs/icp.md#normal-equations) and their f64 reference.

use glam::{DMat3, DMat4, DQuat, DVec3};

use super::maps::PointMap;

/// The gates of projective data association.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcpGates {
    /// A pair is kept when `|p − q|` is at most this (metres).
    pub max_distance: f64,
    /// … and the angle between the source normal (rotated into the target) and the target normal
    /// is at most this (degrees).
    pub max_angle_deg: f64,
}

/// The sums of one ICP step: `JᵀJ` (upper triangle, row by row), `Jᵀr`, `Σ r²` and the pair count,
/// with `J = (p × m, m)` and `r = m·(p − q)` for each associated pair (docs/icp.md).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IcpSums {
    /// `Σ JᵀJ`, the 21 entries of its upper triangle row by row.
    pub jtj: [f64; 21],
    /// `Σ Jᵀ r`.
    pub jtr: [f64; 6],
    /// `Σ r²` (m²).
    pub residual_sq: f64,
    /// Associated pairs (inliers of the gates).
    pub pairs: u64,
}

impl IcpSums {
    /// Adds one pair's terms.
    fn add_pair(&mut self, p: DVec3, m: DVec3, r: f64) {
        let c = p.cross(m);
        let j = [c.x, c.y, c.z, m.x, m.y, m.z];
        let mut k = 0;
        for a in 0..6 {
            for b in a..6 {
                self.jtj[k] += j[a] * j[b];
                k += 1;
            }
            self.jtr[a] += j[a] * r;
        }
        self.residual_sq += r * r;
        self.pairs += 1;
    }

    /// Root mean square point-to-plane residual of the pairs (metres; 0 without pairs).
    pub fn rms(&self) -> f64 {
        if self.pairs == 0 {
            0.0
        } else {
            (self.residual_sq / self.pairs as f64).sqrt()
        }
    }

    /// The full 6×6 `JᵀJ`.
    #[allow(clippy::needless_range_loop)] // index loops read as the matrix formulas
    pub fn jtj_matrix(&self) -> [[f64; 6]; 6] {
        let mut a = [[0.0; 6]; 6];
        let mut k = 0;
        for i in 0..6 {
            for j in i..6 {
                a[i][j] = self.jtj[k];
                a[j][i] = self.jtj[k];
                k += 1;
            }
        }
        a
    }

    /// The Gauss–Newton step `ξ = (ω, t)` solving `JᵀJ ξ = −Jᵀr` by Cholesky; `None` with fewer
    /// than 6 pairs or when `JᵀJ` is not positive definite (the pairs do not constrain all six
    /// degrees of freedom).
    #[allow(clippy::needless_range_loop)] // index loops read as the matrix formulas
    pub fn solve(&self) -> Option<[f64; 6]> {
        if self.pairs < 6 {
            return None;
        }
        let a = self.jtj_matrix();
        let mut l = [[0.0f64; 6]; 6];
        let scale = (0..6).map(|i| a[i][i]).fold(0.0, f64::max);
        for i in 0..6 {
            for j in 0..=i {
                let s = a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
                if i == j {
                    if s <= 1e-12 * scale || !s.is_finite() {
                        return None;
                    }
                    l[i][i] = s.sqrt();
                } else {
                    l[i][j] = s / l[j][j];
                }
            }
        }
        let mut y = [0.0; 6];
        for i in 0..6 {
            y[i] = (-self.jtr[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
        }
        let mut x = [0.0; 6];
        for i in (0..6).rev() {
            x[i] = (y[i] - (i + 1..6).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
        }
        Some(x)
    }
}

/// The rigid motion of a step `ξ = (ω, t)`: rotation `exp(ω)` (axis-angle), then translation `t`;
/// applied on the left of the current `target_from_source`.
pub fn step_transform(xi: &[f64; 6]) -> DMat4 {
    let rot = DQuat::from_scaled_axis(DVec3::new(xi[0], xi[1], xi[2]));
    DMat4::from_rotation_translation(rot, DVec3::new(xi[3], xi[4], xi[5]))
}

/// The sums of one ICP step in f64, from their definition (docs/icp.md#normal-equations): each
/// usable source pixel's point `p = T·p_s` and normal `n = R·n_s` in the target camera
/// (`T = target_from_source`), projected with the target's intrinsics to pixel
/// `(⌊u + ½⌋, ⌊v + ½⌋)`; the pair is kept when that pixel is inside and usable, `|p − q| ≤`
/// `max_distance` and `n·m ≥ cos(max_angle)`.
pub fn icp_sums_reference(
    source: &PointMap,
    target: &PointMap,
    target_from_source: DMat4,
    gates: &IcpGates,
) -> IcpSums {
    let rot = DMat3::from_mat4(target_from_source);
    let k = &target.intrinsics;
    let cos_max = gates.max_angle_deg.to_radians().cos();
    let mut sums = IcpSums::default();
    for (ps, ns) in source.points.iter().zip(&source.normals) {
        if ps[3] == 0.0 {
            continue;
        }
        let p = target_from_source.transform_point3(DVec3::new(ps[0] as f64, ps[1] as f64, ps[2] as f64));
        if p.z <= 0.0 {
            continue;
        }
        let (u, v) = k.project(p);
        let (u, v) = ((u + 0.5).floor(), (v + 0.5).floor());
        if u < 0.0 || v < 0.0 || u >= k.width as f64 || v >= k.height as f64 {
            continue;
        }
        let Some((q, m)) = target.get(u as u32, v as u32) else {
            continue;
        };
        let n = rot * DVec3::new(ns[0] as f64, ns[1] as f64, ns[2] as f64);
        let d = p - q;
        if d.length() > gates.max_distance || n.dot(m) < cos_max {
            continue;
        }
        sums.add_pair(p, m, m.dot(d));
    }
    sums
}
