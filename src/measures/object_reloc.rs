//! Object re-localization (docs/measures.md#object-relocalization (§9), the "Obj." column), on the CPU.

use glam::DMat4;

use crate::camera::{Intrinsics, Pose};
use crate::image::{DepthImage, IdImage};
use crate::measures::reference::dcre_masked;

/// Smallest share of the frame's valid pixels a moved object must cover.
pub(crate) const MIN_OBJECT_COVERAGE: f64 = 0.10;
/// DCRE below which a prediction counts as localized against the object.
pub(crate) const OBJECT_DCRE_THRESHOLD: f64 = 0.05;

/// For a failed prediction `pred` of a frame with ground truth `gt`, depth `D = R_D(M_s, P)` and ids
/// `L = R_S(M_s, P)`: the instance id of a rigidly moved object the prediction localized against,
/// or `None`.
///
/// `motions` holds `(instance id, T_o)` with `T_o` the object's reference→rescan world transform.
/// An object qualifies when its pixels (`L = id` and `D ≠ 0`) are at least 10% of the valid pixels;
/// it counts when the DCRE (docs/measures.md#dcre (§4), f64, non-strict) restricted to its pixels, with
/// `P_o = T_o⁻¹·P` as ground truth and `pred` as prediction, is `< 0.05`. When several count, the
/// one with the smallest DCRE is returned. Whether the frame failed (`DCRE ≥ 0.15`) is the caller's
/// test. Panics when the images' sizes differ from `k` (a programmer error).
pub fn object_relocalization(
    depth: &DepthImage,
    ids: &IdImage,
    k: &Intrinsics,
    gt: &Pose,
    pred: &Pose,
    motions: &[(u32, DMat4)],
) -> Option<u32> {
    assert!(ids.width == depth.width && ids.height == depth.height, "depth and ids differ in size");
    let valid = depth.data.iter().filter(|&&z| z != 0.0).count();
    if valid == 0 {
        return None;
    }
    let mut best: Option<(f64, u32)> = None;
    for &(id, t_o) in motions {
        if id == 0 {
            continue;
        }
        let covered = depth.data.iter().zip(&ids.data).filter(|(&z, &l)| z != 0.0 && l == id).count();
        if (covered as f64) < MIN_OBJECT_COVERAGE * valid as f64 {
            continue;
        }
        let p_o = Pose::new(t_o.inverse() * gt.world_from_camera);
        let Some(e) = dcre_masked(depth, k, &p_o, pred, false, |i| ids.data[i] == id) else { continue };
        if e < OBJECT_DCRE_THRESHOLD && best.is_none_or(|(b, _)| e < b) {
            best = Some((e, id));
        }
    }
    best.map(|(_, id)| id)
}
