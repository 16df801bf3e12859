//! The f64 reference of every measure: straightforward loops, the ground truth the GPU pipelines
//! and the fast f32 kernels (`fast.rs`, `novelty.rs`) are tested against.
//!
//! Each reference is a plain loop written to be read against docs/README.md §4, §6, §7, with its own
//! formulas: nothing here is imported from the shaders' host code it checks (`change.rs`,
//! `difficulty.rs`, `dcre.rs`). The mirror of each shader is named after it: [`dcre`] for
//! `dcre.wgsl`, [`change`] for `change.wgsl`, [`variance_of_laplacian`] for `laplacian.wgsl`.

use glam::DMat4;

use crate::camera::{Intrinsics, Pose};
use crate::image::{ColorImage, DepthImage};
use crate::measures::change::ChangeMeasures;
#[cfg(test)]
use crate::measures::change::ChangeSums;
use crate::render::FrameImages;

/// Per-pixel re-projection error of docs/measures.md#dcre (§4) in f64, for a pixel `(c, r)` with z-depth `z` and
/// `pred_from_gt = P̂⁻¹·P`. Returns `e(u) ∈ [0, 1]` (NaN or ±inf → 1; strict: `X̂z ≤ 0` → 1).
fn pixel_error_f64(k: &Intrinsics, pred_from_gt: &DMat4, c: f64, r: f64, z: f64, strict: bool) -> f64 {
    let x = k.back_project(c, r, z);
    let xh = pred_from_gt.transform_point3(x);
    if strict && xh.z <= 0.0 {
        return 1.0;
    }
    let (uc, ur) = k.project(xh);
    let e = (uc - c).hypot(ur - r) / k.diagonal();
    if e < 1.0 {
        e
    } else {
        1.0 // also NaN and ±inf
    }
}

/// DCRE (docs/measures.md#dcre (§4)), the f64 reference: the mean over pixels with `D(u) ≠ 0` of
/// `min(‖û − u‖ / √(w²+h²), 1)` where `û` projects `P̂⁻¹·P·X(u)`. Dimensionless, in `[0, 1]`.
///
/// `strict`: points landing at or behind the predicted camera (`X̂z ≤ 0`) count as 1 (the official
/// evaluation does not special-case them; `false` reproduces it). `None` when no pixel has depth.
/// Panics when the depth image's size differs from `k`'s (a programmer error).
pub(crate) fn dcre(depth: &DepthImage, k: &Intrinsics, gt: &Pose, pred: &Pose, strict: bool) -> Option<f64> {
    dcre_masked(depth, k, gt, pred, strict, |_| true)
}

/// [`dcre`] over the pixels `i` (row-major index) with `keep(i)` only.
pub(crate) fn dcre_masked(
    depth: &DepthImage,
    k: &Intrinsics,
    gt: &Pose,
    pred: &Pose,
    strict: bool,
    keep: impl Fn(usize) -> bool,
) -> Option<f64> {
    check_size(depth.width, depth.height, k);
    let m = pred.camera_from_world() * gt.world_from_camera;
    let mut sum = 0.0;
    let mut n = 0usize;
    for r in 0..depth.height {
        for c in 0..depth.width {
            let i = r as usize * depth.width as usize + c as usize;
            let z = depth.data[i];
            if z == 0.0 || !keep(i) {
                continue;
            }
            sum += pixel_error_f64(k, &m, c as f64, r as f64, z as f64, strict);
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

pub(crate) fn check_size(width: u32, height: u32, k: &Intrinsics) {
    assert!(
        width == k.width && height == k.height,
        "image is {width}×{height} but the intrinsics are {}×{}",
        k.width,
        k.height
    );
}

/// Scene change measures (docs/measures.md#scene-change (§6)) of two renders from one pose, in f64 (the reference of
/// [`crate::measures::Change`]). All three images of both frames are required; panics when one is
/// missing or the sizes differ (a programmer error).
pub fn change(rescan: &FrameImages, reference: &FrameImages) -> ChangeMeasures {
    fn get(f: &FrameImages) -> (&ColorImage, &DepthImage, &crate::image::IdImage) {
        (
            f.color.as_ref().expect("change needs colour"),
            f.depth.as_ref().expect("change needs depth"),
            f.ids.as_ref().expect("change needs ids"),
        )
    }
    let (ca, da, la) = get(rescan);
    let (cb, db, lb) = get(reference);
    assert!(
        ca.width == cb.width
            && ca.height == cb.height
            && da.data.len() == ca.data.len()
            && db.data.len() == ca.data.len(),
        "change needs images of one size"
    );
    let n = ca.data.len() as f64;
    // Colour: means per channel, then the sums of OpenCV's TM_CCOEFF_NORMED and TM_SQDIFF_NORMED.
    let mut mean_a = [0.0f64; 3];
    let mut mean_b = [0.0f64; 3];
    for (pa, pb) in ca.data.iter().zip(&cb.data) {
        for ch in 0..3 {
            mean_a[ch] += pa[ch] as f64;
            mean_b[ch] += pb[ch] as f64;
        }
    }
    for ch in 0..3 {
        mean_a[ch] /= n;
        mean_b[ch] /= n;
    }
    let (mut cross, mut var_a, mut var_b) = (0.0, 0.0, 0.0);
    let (mut sq_a, mut sq_b, mut sqdiff) = (0.0, 0.0, 0.0);
    for (pa, pb) in ca.data.iter().zip(&cb.data) {
        for ch in 0..3 {
            let (a, b) = (pa[ch] as f64, pb[ch] as f64);
            cross += (a - mean_a[ch]) * (b - mean_b[ch]);
            var_a += (a - mean_a[ch]).powi(2);
            var_b += (b - mean_b[ch]).powi(2);
            sq_a += a * a;
            sq_b += b * b;
            sqdiff += (a - b).powi(2);
        }
    }
    // TM_CCOEFF_NORMED: zero variance leaves the correlation undefined; docs/measures.md#scene-change (§6) makes it 0.
    let rho_v = opencv_normalise(cross, var_a.sqrt() * var_b.sqrt(), 0.0);
    // TM_SQDIFF_NORMED: an all-black image gives 0 / 0, which OpenCV's guard turns into 1.
    let zeta_v = opencv_normalise(sqdiff, sq_a.sqrt() * sq_b.sqrt(), 1.0);
    let (mut both_ids, mut diff_ids) = (0u64, 0u64);
    for (&a, &b) in la.data.iter().zip(&lb.data) {
        if a != 0 && b != 0 {
            both_ids += 1;
            diff_ids += (a != b) as u64;
        }
    }
    let (mut both_depth, mut depth_sum) = (0u64, 0.0f64);
    for (&a, &b) in da.data.iter().zip(&db.data) {
        if a > 0.0 && b > 0.0 {
            both_depth += 1;
            depth_sum += (a as f64 - b as f64).abs();
        }
    }
    ChangeMeasures {
        rho_v,
        zeta_v,
        zeta_s: (both_ids > 0).then(|| diff_ids as f64 / both_ids as f64),
        zeta_g_mm: (both_depth > 0).then(|| depth_sum / both_depth as f64 * 1000.0),
    }
}

/// OpenCV's normalisation of a `*_NORMED` template match (`templmatch.cpp`): `num / t` when
/// `|num| < t`, `±1` when `|num|` exceeds `t` by less than 12.5% (rounding), else `beyond` (0 for
/// `TM_CCOEFF_NORMED`, 1 for `TM_SQDIFF_NORMED`, which it thereby clips to 1).
fn opencv_normalise(num: f64, t: f64, beyond: f64) -> f64 {
    if num.abs() < t {
        num / t
    } else if num.abs() < t * 1.125 {
        num.signum()
    } else {
        beyond
    }
}

/// Exact (integer) sums of docs/measures.md#scene-change (§6) on the CPU, in the GPU's layout; used by tests of the change
/// shader's integer path.
#[cfg(test)]
pub(crate) fn change_sums(rescan: &FrameImages, reference: &FrameImages) -> ChangeSums {
    let ca = rescan.color.as_ref().expect("colour");
    let cb = reference.color.as_ref().expect("colour");
    let mut s = ChangeSums { pixels: ca.data.len() as u64, ..Default::default() };
    for (pa, pb) in ca.data.iter().zip(&cb.data) {
        for ch in 0..3 {
            let (a, b) = (pa[ch] as u64, pb[ch] as u64);
            s.sum_a[ch] += a;
            s.sum_b[ch] += b;
            s.sq_a += a * a;
            s.sq_b += b * b;
            s.cross += a * b;
            s.sqdiff += a.abs_diff(b).pow(2);
        }
    }
    s
}

/// Grayscale value of docs/measures.md#frame-difficulty (§7): `round(0.299 R + 0.587 G + 0.114 B)` computed exactly in integers,
/// ties rounded up (`(299 R + 587 G + 114 B + 500) / 1000`). Shared with `shaders/laplacian.wgsl`.
#[inline]
pub(crate) fn gray(p: [u8; 4]) -> i32 {
    ((299 * p[0] as u32 + 587 * p[1] as u32 + 114 * p[2] as u32 + 500) / 1000) as i32
}

/// OpenCV `BORDER_REFLECT_101` index: `-1 → 1`, `n → n-2`; a length-1 axis always reads index 0.
#[inline]
pub(crate) fn reflect101(i: i64, n: i64) -> usize {
    if n == 1 {
        return 0;
    }
    let j = if i < 0 {
        -i
    } else if i >= n {
        2 * n - 2 - i
    } else {
        i
    };
    j as usize
}

/// σ ("VoL", docs/measures.md#frame-difficulty (§7)): population variance of the 3×3 Laplacian `[0 1 0; 1 −4 1; 0 1 0]` of the
/// grayscale image (`gray`: round(0.299R + 0.587G + 0.114B)), borders `BORDER_REFLECT_101`, in f64 (two-pass: mean, then mean
/// squared deviation). Units: gray levels². Equals OpenCV's `Laplacian(gray, CV_64F).var()` up to
/// OpenCV's fixed-point gray conversion. 0 for an empty image.
pub fn variance_of_laplacian(image: &ColorImage) -> f64 {
    let (w, h) = (image.width as i64, image.height as i64);
    if w == 0 || h == 0 {
        return 0.0;
    }
    let g: Vec<i32> = image.data.iter().map(|&p| gray(p)).collect();
    let at = |c: i64, r: i64| g[reflect101(r, h) * w as usize + reflect101(c, w)] as f64;
    let mut lap = Vec::with_capacity(g.len());
    for r in 0..h {
        for c in 0..w {
            lap.push(at(c - 1, r) + at(c + 1, r) + at(c, r - 1) + at(c, r + 1) - 4.0 * at(c, r));
        }
    }
    let n = lap.len() as f64;
    let mean = lap.iter().sum::<f64>() / n;
    lap.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / n
}

/// η ("PoseNovelity", docs/measures.md#frame-difficulty (§7)), the exact f64 reference: `min_j DCRE(D, P, P'_j) · √(w²+h²)` in
/// pixels over all training poses (non-strict DCRE). Slow (one full f64 DCRE per pose): meant for
/// tests on small images. `f64::INFINITY` when `train` is empty or the depth has no valid pixel.
#[cfg(all(test, feature = "synth"))]
pub(crate) fn pose_novelty(depth: &DepthImage, k: &Intrinsics, gt: &Pose, train: &[Pose]) -> f64 {
    train.iter().filter_map(|p| dcre(depth, k, gt, p, false)).fold(f64::INFINITY, f64::min) * k.diagonal()
}
