//! Sequence-based re-localization, RGB-D variant (docs/measures.md#sequence (§10), supplementary material).
//!
//! For frame `i` of one sequence and a window of `N` frames, every valid prediction `P̂_k`,
//! `k ∈ [max(0, i−N+1), i]`, is moved to frame `i` with the sequence's relative motion (here the
//! ground truth, an upper bound): `P̂_k→i = P̂_k · P_k⁻¹ · P_i`. The moved poses are clustered
//! greedily in frame order — a pose joins the **first** cluster that has **any** member within
//! [`CLUSTER_ROTATION_DEG`] (rotation angle of `R₂R₁ᵀ`) **and** [`CLUSTER_TRANSLATION_M`]
//! (distance of the camera centres), both inclusive, else it starts a new cluster — and the output
//! is the equal-weight dual-quaternion blend (`DualQuat::blend`, Kavan et al. 2006) of the largest
//! cluster (ties: the cluster started earlier). Quaternion signs are aligned to the cluster's first
//! member before blending.

use glam::{DQuat, DVec3};

use crate::camera::Pose;
use crate::dataset::Dataset;
use crate::dataset::Predictions;
use crate::error::{Error, Result};

/// Rotation threshold of the greedy clustering, degrees.
pub(crate) const CLUSTER_ROTATION_DEG: f64 = 5.0;
/// Translation threshold of the greedy clustering, metres.
pub(crate) const CLUSTER_TRANSLATION_M: f64 = 0.05;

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
pub(crate) struct DualQuat {
    /// Real part: the rotation.
    pub(crate) real: DQuat,
    /// Dual part: `½·t·real`.
    pub(crate) dual: DQuat,
}

impl DualQuat {
    /// From a unit rotation quaternion and a translation (metres). `rotation` is normalised.
    pub(crate) fn from_rotation_translation(rotation: DQuat, translation: DVec3) -> Self {
        let real = rotation.normalize();
        let t = DQuat::from_xyzw(translation.x, translation.y, translation.z, 0.0);
        DualQuat { real, dual: qscale(qmul(t, real), 0.5) }
    }

    /// From a rigid camera-to-world pose (rotation from [`Pose::quat`], translation = centre).
    pub(crate) fn from_pose(pose: &Pose) -> Self {
        Self::from_rotation_translation(pose.quat(), pose.center())
    }

    /// The rotation (unit quaternion) and translation `t = 2·q_d·q_r*` after normalising by `‖q_r‖`.
    pub(crate) fn rotation_translation(&self) -> (DQuat, DVec3) {
        let n = self.real.length();
        let real = qscale(self.real, 1.0 / n);
        let dual = qscale(self.dual, 1.0 / n);
        let t = qscale(qmul(dual, real.conjugate()), 2.0);
        (real, DVec3::new(t.x, t.y, t.z))
    }

    /// The rigid pose this dual quaternion represents.
    pub(crate) fn to_pose(self) -> Pose {
        let (q, t) = self.rotation_translation();
        Pose::from_quat_translation(q, t)
    }

    /// Dual-quaternion linear blending (DLB, Kavan et al. 2006) with equal weights: each member is
    /// sign-aligned to the first (negated when `q_r·q_r,first < 0`, the same transform), the members
    /// are averaged, and the sum is normalised by the norm of its real part. `None` for an empty
    /// slice or when the real parts cancel (`‖Σ q_r‖ < 1e-12`, impossible after sign alignment for
    /// unit inputs).
    pub(crate) fn blend(members: &[DualQuat]) -> Option<DualQuat> {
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

/// Equal-weight dual-quaternion blend of rigid poses (Kavan's DLB, quaternion signs aligned to the
/// first member); `None` when empty.
pub fn blend_poses(poses: &[Pose]) -> Option<Pose> {
    let dq: Vec<DualQuat> = poses.iter().map(DualQuat::from_pose).collect();
    DualQuat::blend(&dq).map(|d| d.to_pose())
}

/// Rotation angle of `R₂R₁ᵀ` in degrees, from the trace (clamped to the valid range). The
/// reference for the quaternion test in [`Candidate::close`].
#[cfg(test)]
fn rotation_angle_deg(a: &Pose, b: &Pose) -> f64 {
    let r = b.rotation() * a.rotation().transpose();
    let c = ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0);
    c.acos().to_degrees()
}

/// A moved prediction with its rotation quaternion and centre, extracted once.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    q: DQuat,
    c: DVec3,
}

impl Candidate {
    fn new(pose: &Pose) -> Self {
        Candidate { q: pose.quat(), c: pose.center() }
    }

    /// Within both clustering thresholds (inclusive). The rotation angle of `R₂R₁ᵀ` is
    /// `2·acos(|q₁·q₂|)`, so `angle ≤ θ ⇔ |q₁·q₂| ≥ cos(θ/2)`; distances are compared squared.
    fn close(&self, other: &Candidate) -> bool {
        (self.c - other.c).length_squared() <= CLUSTER_TRANSLATION_M * CLUSTER_TRANSLATION_M
            && self.q.dot(other.q).abs() >= (CLUSTER_ROTATION_DEG.to_radians() * 0.5).cos()
    }
}

/// Greedy clustering in order; returns the members of the largest cluster (ties: earliest).
fn largest_cluster(poses: &[Candidate]) -> Vec<Candidate> {
    let mut clusters: Vec<Vec<Candidate>> = Vec::new();
    for p in poses {
        match clusters.iter_mut().find(|c| c.iter().any(|m| m.close(p))) {
            Some(c) => c.push(*p),
            None => clusters.push(vec![*p]),
        }
    }
    let mut best: Option<Vec<Candidate>> = None;
    for c in clusters {
        if best.as_ref().is_none_or(|b| c.len() > b.len()) {
            best = Some(c);
        }
    }
    best.unwrap_or_default()
}

/// Sequence-based predictions for ONE sequence, frames in order (docs/measures.md#sequence (§10), see the module docs).
///
/// `gt[k]` is frame k's ground-truth pose (the relative motion), `pred[k]` its single-frame
/// prediction (`None` = missing). A prediction counts as valid when [`Pose::is_valid`]; a frame whose
/// ground truth is not valid contributes nothing, and its own output is its own prediction. When the
/// window of frame i holds no valid prediction, the output is `pred[i]` unchanged (possibly `None`).
/// `window == 1` returns the valid predictions unchanged up to the rounding of a blend of one pose.
/// Frames are processed in parallel (rayon); the result does not depend on the thread count.
///
/// Cost: `O(n · N)` pose products plus, per frame, `O(N · m)` pose comparisons for `m` clusters
/// (`O(N²)` when every prediction disagrees).
///
/// # Panics
/// If `gt.len() != pred.len()` or `window == 0`.
pub fn sequence_predictions(gt: &[Pose], pred: &[Option<Pose>], window: usize) -> Vec<Option<Pose>> {
    use rayon::prelude::*;
    assert_eq!(gt.len(), pred.len(), "sequence_predictions: one ground-truth pose per prediction");
    assert!(window > 0, "sequence_predictions: window must be at least 1");
    // W_k = P̂_k · P_k⁻¹ for every valid k, so that P̂_k→i = W_k · P_i.
    let correction: Vec<Option<glam::DMat4>> = gt
        .iter()
        .zip(pred)
        .map(|(g, p)| {
            let p = (*p)?;
            (p.is_valid() && g.is_valid()).then(|| p.world_from_camera * g.camera_from_world())
        })
        .collect();
    (0..gt.len())
        .into_par_iter()
        .map(|i| {
            if !gt[i].is_valid() {
                return pred[i];
            }
            let moved: Vec<Candidate> = correction[i.saturating_sub(window - 1)..=i]
                .iter()
                .flatten()
                .map(|w| Candidate::new(&Pose::new(*w * gt[i].world_from_camera)))
                .collect();
            if moved.is_empty() {
                return pred[i];
            }
            let members: Vec<DualQuat> = largest_cluster(&moved)
                .iter()
                .map(|m| DualQuat::from_rotation_translation(m.q, m.c))
                .collect();
            DualQuat::blend(&members).map(|d| d.to_pose()).or(pred[i])
        })
        .collect()
}

/// Sequence-based predictions (docs/measures.md#sequence (§10)) of every sequence of `data` that `predictions`
/// mentions: per sequence, its ground-truth frames in frame order (ids sort by index:
/// `frame-NNNNNN` is zero-padded) with the relative motion taken from the ground truth and each
/// frame's single-frame prediction (`None` where `predictions` has none), blended by
/// [`sequence_predictions`] over `window` frames. Output: `(frame id, pose)` in sequence-name and
/// frame order, ready for [`crate::dataset::write_predictions`].
///
/// Errors: `window == 0` or a sequence that is not in `data` ([`Error::Invalid`]), an unreadable
/// ground truth.
pub fn dataset_sequence_predictions(
    data: &Dataset,
    predictions: &Predictions,
    window: usize,
) -> Result<Vec<(String, Option<Pose>)>> {
    if window == 0 {
        return Err(Error::invalid("sequence window", "must be at least 1"));
    }
    let mut seqs: Vec<&str> =
        predictions.poses.keys().filter_map(|id| id.split_once('/').map(|(s, _)| s)).collect();
    seqs.dedup();
    let mut out = Vec::new();
    for name in seqs {
        let Some(seq) = data.sequence(name) else {
            return Err(Error::invalid(
                predictions.path.display().to_string(),
                format!("sequence {name} is not in the dataset"),
            ));
        };
        let gt = data.ground_truth(&[seq])?;
        let frames: Vec<(&String, &Pose)> = gt.poses.iter().collect();
        let gt_poses: Vec<Pose> = frames.iter().map(|(_, p)| **p).collect();
        let pred: Vec<Option<Pose>> =
            frames.iter().map(|(id, _)| predictions.poses.get(*id).copied().flatten()).collect();
        let blended = sequence_predictions(&gt_poses, &pred, window);
        out.extend(frames.iter().map(|(id, _)| (*id).clone()).zip(blended));
    }
    Ok(out)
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
    fn quaternion_threshold_matches_trace_angle() {
        // Pairs straddling both thresholds: the quaternion test agrees with the trace angle and
        // the centre distance wherever they are not within 1e-9 of a threshold.
        let mut seed = relocbench_rng::Rng::new(12345);
        let mut rnd = || seed.f64();
        let mut both = [0usize; 2];
        for _ in 0..2000 {
            let axis = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
            let base = DQuat::from_axis_angle(axis, 6.0 * rnd());
            let a = Pose::from_quat_translation(base, DVec3::new(rnd(), rnd(), rnd()));
            let turn = DQuat::from_axis_angle(
                DVec3::new(rnd(), rnd() - 0.5, 1.0).normalize(),
                (10.0 * rnd()).to_radians(),
            );
            let shift = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize() * 0.1 * rnd();
            let b = Pose::from_quat_translation(turn * base, a.center() + shift);
            let angle = rotation_angle_deg(&a, &b);
            let dist = (a.center() - b.center()).length();
            if (angle - CLUSTER_ROTATION_DEG).abs() < 1e-9 || (dist - CLUSTER_TRANSLATION_M).abs() < 1e-9 {
                continue;
            }
            let expected = angle <= CLUSTER_ROTATION_DEG && dist <= CLUSTER_TRANSLATION_M;
            assert_eq!(Candidate::new(&a).close(&Candidate::new(&b)), expected, "{angle}° {dist} m");
            both[expected as usize] += 1;
        }
        assert!(both[0] > 100 && both[1] > 100, "{both:?}");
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
