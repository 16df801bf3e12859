//! Absolute pose errors (docs/measures.md#pose-errors (§5)): `Δt = ‖t̂ − t‖` in metres and `Δθ = 2·acos(|q·q̂|)` in degrees.

use crate::camera::Pose;

/// Translation and rotation error of a prediction against the ground truth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseError {
    /// Distance between the camera centres, metres.
    pub translation_m: f64,
    /// Rotation angle between the two orientations, degrees, in `[0, 180]`.
    pub rotation_deg: f64,
}

/// `Δt`, `Δθ` of `predicted` against `ground_truth`, in f64. The quaternion dot product is clamped
/// to `[0, 1]` after taking its absolute value (quaternion signs are not canonical).
pub fn pose_error(ground_truth: &Pose, predicted: &Pose) -> PoseError {
    let translation_m = (predicted.center() - ground_truth.center()).length();
    let dot = ground_truth.quat().dot(predicted.quat()).abs().clamp(0.0, 1.0);
    PoseError { translation_m, rotation_deg: (2.0 * dot.acos()).to_degrees() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, DVec3};

    #[test]
    fn known_errors() {
        let gt = Pose::from_quat_translation(DQuat::from_rotation_y(0.3), DVec3::new(1.0, 2.0, 3.0));
        let pred = Pose::from_quat_translation(
            DQuat::from_rotation_y(0.3) * DQuat::from_rotation_x(10f64.to_radians()),
            DVec3::new(1.0, 2.3, 3.4),
        );
        let e = pose_error(&gt, &pred);
        assert!((e.translation_m - 0.5).abs() < 1e-12);
        assert!((e.rotation_deg - 10.0).abs() < 1e-9);
        // Sign of the quaternion does not matter.
        let flipped = Pose::from_quat_translation(-DQuat::from_rotation_y(0.3), DVec3::new(1.0, 2.0, 3.0));
        assert!(pose_error(&gt, &flipped).rotation_deg < 1e-6);
        assert_eq!(pose_error(&gt, &gt).translation_m, 0.0);
    }
}
