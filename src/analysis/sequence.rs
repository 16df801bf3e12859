//! Sequence-based re-localization, RGB-D variant (SPEC §10, supplementary material).
//!
//! For frame `i` of one sequence and a window of `N` frames, every valid prediction `P̂_k`,
//! `k ∈ [max(0, i−N+1), i]`, is moved to frame `i` with the sequence's relative motion (here the
//! ground truth, an upper bound): `P̂_k→i = P̂_k · P_k⁻¹ · P_i`. The moved poses are clustered
//! greedily in frame order — a pose joins the **first** cluster that has **any** member within
//! [`CLUSTER_ROTATION_DEG`] (rotation angle of `R₂R₁ᵀ`) **and** [`CLUSTER_TRANSLATION_M`]
//! (distance of the camera centres), both inclusive, else it starts a new cluster — and the output
//! is the equal-weight dual-quaternion blend ([`DualQuat::blend`], Kavan et al. 2006) of the largest
//! cluster (ties: the cluster started earlier). Quaternion signs are aligned to the cluster's first
//! member before blending.

use glam::{DQuat, DVec3};

use crate::camera::Pose;

/// Rotation threshold of the greedy clustering, degrees.
pub const CLUSTER_ROTATION_DEG: f64 = 5.0;
/// Translation threshold of the greedy clustering, metres.
pub const CLUSTER_TRANSLATION_M: f64 = 0.05;

/// Hamilton product `a·b` of two (not necessarily unit) quaternions, f64.
fn qmul(a: DQuat, b: DQuat) -> DQuat {
    DQuat::from_xyzw(
        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
    )
}

fn qscale(q: DQuat, s: f64) -> DQuat {
    DQuat::from_xyzw(q.x * s, q.y * s, q.z * s, q.w * s)
}

fn qadd(a: DQuat, b: DQuat) -> DQuat {
    DQuat::from_xyzw(a.x + b.x, a.y + b.y, a.z + b.z, a.w + b.w)
}

/// A unit dual quaternion `q_r + ε·q_d` representing a rigid transform (rotation `q_r`,
/// translation `t`, with `q_d = ½·(0, t)·q_r`), f64.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DualQuat {
    /// Real part: the rotation.
    pub real: DQuat,
    /// Dual part: `½·t·real`.
    pub dual: DQuat,
}

impl DualQuat {
    /// From a unit rotation quaternion and a translation (metres). `rotation` is normalised.
    pub fn from_rotation_translation(rotation: DQuat, translation: DVec3) -> Self {
        let real = rotation.normalize();
        let t = DQuat::from_xyzw(translation.x, translation.y, translation.z, 0.0);
        DualQuat { real, dual: qscale(qmul(t, real), 0.5) }
    }

    /// From a rigid camera-to-world pose (rotation from [`Pose::quat`], translation = centre).
    pub fn from_pose(pose: &Pose) -> Self {
        Self::from_rotation_translation(pose.quat(), pose.center())
    }

    /// The rotation (unit quaternion) and translation `t = 2·q_d·q_r*` after normalising by `‖q_r‖`.
    pub fn rotation_translation(&self) -> (DQuat, DVec3) {
        let n = self.real.length();
        let real = qscale(self.real, 1.0 / n);
        let dual = qscale(self.dual, 1.0 / n);
        let t = qscale(qmul(dual, real.conjugate()), 2.0);
        (real, DVec3::new(t.x, t.y, t.z))
    }

    /// The rigid pose this dual quaternion represents.
    pub fn to_pose(&self) -> Pose {
        let (q, t) = self.rotation_translation();
        Pose::from_quat_translation(q, t)
    }

    /// Dual-quaternion linear blending (DLB, Kavan et al. 2006) with equal weights: each member is
    /// sign-aligned to the first (negated when `q_r·q_r,first < 0`, the same transform), the members
    /// are averaged, and the sum is normalised by the norm of its real part. `None` for an empty
    /// slice or when the real parts cancel (`‖Σ q_r‖ < 1e-12`, impossible after sign alignment for
    /// unit inputs).
    pub fn blend(members: &[DualQuat]) -> Option<DualQuat> {
        let first = members.first()?;
        let mut sum = DualQuat {
            real: DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0),
            dual: DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0),
        };
        for m in members {
            let s = if m.real.dot(first.real) < 0.0 { -1.0 } else { 1.0 };
            sum.real = qadd(sum.real, qscale(m.real, s));
            sum.dual = qadd(sum.dual, qscale(m.dual, s));
        }
        let n = sum.real.length();
        if n.is_nan() || n < 1e-12 {
            return None;
        }
        Some(DualQuat { real: qscale(sum.real, 1.0 / n), dual: qscale(sum.dual, 1.0 / n) })
    }
}

/// Equal-weight dual-quaternion blend of rigid poses ([`DualQuat::blend`]); `None` when empty.
pub fn blend_poses(poses: &[Pose]) -> Option<Pose> {
    let dq: Vec<DualQuat> = poses.iter().map(DualQuat::from_pose).collect();
    DualQuat::blend(&dq).map(|d| d.to_pose())
}

/// Rotation angle of `R₂R₁ᵀ` in degrees, from the trace (clamped to the valid range).
fn rotation_angle_deg(a: &Pose, b: &Pose) -> f64 {
    let r = b.rotation() * a.rotation().transpose();
    let c = ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0);
    c.acos().to_degrees()
}

/// Whether two poses are within the clustering thresholds (both inclusive).
fn close(a: &Pose, b: &Pose) -> bool {
    (a.center() - b.center()).length() <= CLUSTER_TRANSLATION_M
        && rotation_angle_deg(a, b) <= CLUSTER_ROTATION_DEG
}

/// Greedy clustering in order; returns the members of the largest cluster (ties: earliest).
fn largest_cluster(poses: &[Pose]) -> Vec<Pose> {
    let mut clusters: Vec<Vec<Pose>> = Vec::new();
    for p in poses {
        match clusters.iter_mut().find(|c| c.iter().any(|m| close(m, p))) {
            Some(c) => c.push(*p),
            None => clusters.push(vec![*p]),
        }
    }
    let mut best: Option<Vec<Pose>> = None;
    for c in clusters {
        if best.as_ref().is_none_or(|b| c.len() > b.len()) {
            best = Some(c);
        }
    }
    best.unwrap_or_default()
}

/// Sequence-based predictions for ONE sequence, frames in order (SPEC §10, see the module docs).
///
/// `gt[k]` is frame k's ground-truth pose (the relative motion), `pred[k]` its single-frame
/// prediction (`None` = missing). A prediction counts as valid when [`Pose::is_valid`]; a frame whose
/// ground truth is not valid contributes nothing, and its own output is its own prediction. When the
/// window of frame i holds no valid prediction, the output is `pred[i]` unchanged (possibly `None`).
/// `window == 1` returns the valid predictions unchanged up to the rounding of a blend of one pose.
///
/// # Panics
/// If `gt.len() != pred.len()` or `window == 0`.
pub fn sequence_predictions(gt: &[Pose], pred: &[Option<Pose>], window: usize) -> Vec<Option<Pose>> {
    assert_eq!(gt.len(), pred.len(), "sequence_predictions: one ground-truth pose per prediction");
    assert!(window > 0, "sequence_predictions: window must be at least 1");
    let valid = |k: usize| -> Option<Pose> {
        let p = pred[k]?;
        (p.is_valid() && gt[k].is_valid()).then_some(p)
    };
    // P_k⁻¹ once per frame.
    let gt_inv: Vec<_> = gt.iter().map(|p| p.camera_from_world()).collect();
    (0..gt.len())
        .map(|i| {
            if !gt[i].is_valid() {
                return pred[i];
            }
            let moved: Vec<Pose> = (i.saturating_sub(window - 1)..=i)
                .filter_map(|k| {
                    valid(k).map(|p| Pose::new(p.world_from_camera * gt_inv[k] * gt[i].world_from_camera))
                })
                .collect();
            if moved.is_empty() {
                return pred[i];
            }
            blend_poses(&largest_cluster(&moved)).or(pred[i])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_quat_round_trip() {
        let q = DQuat::from_euler(glam::EulerRot::ZYX, 0.3, -1.1, 2.0);
        let t = DVec3::new(1.0, -2.0, 0.5);
        let (q2, t2) = DualQuat::from_rotation_translation(q, t).rotation_translation();
        assert!((q2.dot(q).abs() - 1.0).abs() < 1e-12);
        assert!((t2 - t).length() < 1e-12);
    }

    #[test]
    fn angle_of_known_rotation() {
        let a = Pose::from_quat_translation(DQuat::from_rotation_z(0.2), DVec3::ZERO);
        let b = Pose::from_quat_translation(
            DQuat::from_rotation_z(0.2) * DQuat::from_rotation_x(0.07),
            DVec3::ZERO,
        );
        assert!((rotation_angle_deg(&a, &b) - 0.07f64.to_degrees()).abs() < 1e-6);
    }
}
