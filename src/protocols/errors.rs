//! The per-frame errors every protocol is built from (translation, the angle definitions, VCRE)
//! and the shared median and per-scene error helpers.

use glam::{DMat3, DMat4, DVec3};

use super::SceneFrames;
use crate::camera::{Intrinsics, Pose};

/// Distance between the camera centres, metres (every protocol's translation error).
pub fn centre_distance_m(ground_truth: &Pose, estimate: &Pose) -> f64 {
    (estimate.center() - ground_truth.center()).length()
}

fn rot(p: &Pose) -> DMat3 {
    DMat3::from_mat4(p.world_from_camera)
}

/// `trace(R_est · R_gtᵀ)`, the same for camera-to-world and world-to-camera rotations.
fn relative_trace(ground_truth: &Pose, estimate: &Pose) -> f64 {
    let (a, b) = (rot(ground_truth), rot(estimate));
    a.x_axis.dot(b.x_axis) + a.y_axis.dot(b.y_axis) + a.z_axis.dot(b.z_axis)
}

/// The rotation error of the pgt study and of ACE / DSAC*: the norm of OpenCV's `cv2.Rodrigues`
/// of `R_est · R_gtᵀ` (camera-to-world), degrees. Rodrigues' rule: `c = clip((trace − 1) / 2,
/// −1, 1)`, `s = ‖(R₂₁ − R₁₂, R₀₂ − R₂₀, R₁₀ − R₀₁)‖ / 2`; the angle is `acos(c)`, except 0 when
/// `s < 1e-5` and `c > 0` (OpenCV's small-angle branch). OpenCV first re-orthonormalises the
/// matrix with an SVD, which changes nothing measurable for rigid f64 poses.
pub fn rodrigues_angle_deg(ground_truth: &Pose, estimate: &Pose) -> f64 {
    let m = rot(estimate) * rot(ground_truth).transpose();
    let r = DVec3::new(m.y_axis.z - m.z_axis.y, m.z_axis.x - m.x_axis.z, m.x_axis.y - m.y_axis.x);
    let s = (r.length_squared() * 0.25).sqrt();
    let c = ((m.x_axis.x + m.y_axis.y + m.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0);
    if s < 1e-5 && c > 0.0 {
        return 0.0;
    }
    c.acos() * 180.0 / std::f64::consts::PI
}

/// hloc's rotation error: `rad2deg(|arccos(clip((trace(R_gtᵀ·R) − 1) / 2, −1, 1))|)` with the
/// world-to-camera rotations (equal to the same trace of the camera-to-world ones), degrees.
pub fn trace_angle_deg(ground_truth: &Pose, estimate: &Pose) -> f64 {
    let c = ((relative_trace(ground_truth, estimate) - 1.0) / 2.0).clamp(-1.0, 1.0);
    c.acos().abs().to_degrees()
}

/// map-free's rotation error (`quat_angle_error`, variant `sin`): `arcsin(‖vec(q₁·q₂⁻¹)‖) ·
/// 114.59155902616465` with the unit camera-to-world quaternions, degrees. As in numpy, a vector
/// norm above 1 (rounding at 180°) gives NaN.
pub fn quat_sin_angle_deg(ground_truth: &Pose, estimate: &Pose) -> f64 {
    let (q1, q2) = (estimate.quat(), ground_truth.quat());
    let v = (q1 * q2.conjugate()).xyz().length();
    v.asin() * 114.59155902616465
}

/// The virtual 3D points of map-free's VCRE (`get_grid_multipleheight`), camera coordinates:
/// x in 7 steps of 0.3 m centred on 0, y in 4 steps centred on 0, z from 1.8 m in 7 steps of
/// 0.3 m (196 points).
pub fn vcre_grid() -> Vec<DVec3> {
    let mut out = Vec::with_capacity(196);
    for y in 0..4 {
        for x in 0..7 {
            for z in 0..7 {
                out.push(DVec3::new((x as f64 - 3.0) * 0.3, (y as f64 - 1.5) * 0.3, z as f64 * 0.3 + 1.8));
            }
        }
    }
    out
}

/// map-free's virtual correspondence reprojection error, pixels: the grid points of
/// [`vcre_grid`] in front of the ground-truth camera, projected by the ground-truth camera and by
/// the estimate (`inv(P_est) · P_gt`), each projection clipped to `[0, W] × [0, H]`; the mean of
/// the distances. The intrinsics are rounded to f32 first, as `load_K` stores them.
pub fn vcre_px(ground_truth: &Pose, estimate: &Pose, k: &Intrinsics) -> f64 {
    let f = |v: f64| v as f32 as f64;
    let (fx, fy, cx, cy) = (f(k.fx), f(k.fy), f(k.cx), f(k.cy));
    let (w, h) = (k.width as f64, k.height as f64);
    let project = |p: DVec3| {
        let (u, v) = ((fx * p.x + cx * p.z) / p.z, (fy * p.y + cy * p.z) / p.z);
        (u.clamp(0.0, w), v.clamp(0.0, h))
    };
    let residual: DMat4 = estimate.world_from_camera.inverse() * ground_truth.world_from_camera;
    let grid = vcre_grid();
    let mut sum = 0.0;
    for p in &grid {
        let (u0, v0) = project(*p);
        let (u1, v1) = project(residual.transform_point3(*p));
        sum += ((u0 - u1).powi(2) + (v0 - v1).powi(2)).sqrt();
    }
    sum / grid.len() as f64
}

/// numpy's `np.median`: the middle value, the mean of the two middle values for an even count
/// (∞ + finite = ∞). NaN when `v` is empty. Reorders `v`.
pub(crate) fn np_median(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    let (_, hi, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    let hi = *hi;
    if n % 2 == 1 {
        return hi;
    }
    let lo = v[..n / 2].iter().copied().max_by(f64::total_cmp).expect("n ≥ 2");
    (lo + hi) / 2.0
}

/// ACE's and DSAC*'s median: `sorted(v)[len(v) // 2]` (the upper middle for an even count).
pub(crate) fn upper_median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let n = v.len();
    *v.select_nth_unstable_by(n / 2, f64::total_cmp).1
}

/// Fraction of `pred` over `n` (NaN for `n = 0`).
pub(super) fn fraction(count: usize, n: usize) -> f64 {
    count as f64 / n as f64
}

/// Per-frame errors of one protocol: `(translation m, rotation °)`, `None` when missing.
pub(super) fn errors(scene: &SceneFrames, angle: fn(&Pose, &Pose) -> f64) -> Vec<Option<(f64, f64)>> {
    scene
        .frames
        .iter()
        .map(|f| {
            f.estimate.as_ref().map(|e| (centre_distance_m(&f.ground_truth, e), angle(&f.ground_truth, e)))
        })
        .collect()
}

/// The medians over all ground-truth frames, a missing estimate counted as infinite (numpy's
/// median).
pub(super) fn median_all(errs: &[Option<(f64, f64)>]) -> (f64, f64) {
    let mut t: Vec<f64> = errs.iter().map(|e| e.map_or(f64::INFINITY, |e| e.0)).collect();
    let mut r: Vec<f64> = errs.iter().map(|e| e.map_or(f64::INFINITY, |e| e.1)).collect();
    (np_median(&mut t), np_median(&mut r))
}
