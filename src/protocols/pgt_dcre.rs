//! The pseudo-ground-truth study's DCRE (`compute_error_dcre` in
//! tsattler/visloc_pseudo_gt_limitations `evaluation_util.py`): the ground-truth depth
//! back-projected, moved by the pose error and projected again, in pixels of the RGB image.

use std::path::Path;

use crate::camera::Pose;
use crate::error::{Error, Result};

/// Depth kept: `0.3 < d < 10` metres (`depth_mask`).
pub const PGT_DEPTH_RANGE_M: (f64, f64) = (0.3, 10.0);

/// Max and mean DCRE of the study, pixels at the RGB resolution.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PgtDcre {
    /// The largest reprojection error.
    pub max_px: f64,
    /// The mean reprojection error.
    pub mean_px: f64,
    /// Pixels with depth in range.
    pub pixels: usize,
}

/// The study's DCRE of `estimate` against `ground_truth` (both camera-to-world) on a depth image
/// of `width × height` 16-bit millimetre values (row-major): for every pixel `(c, r)` with depth
/// `d = mm / 1000` in `(0.3, 10)` m, the eye point `((c − w/2)·d/f_d, (r − h/2)·d/f_d, d)` with
/// `f_d = f_rgb · w / rgb_width` (principal point at the image centre, the focal length from the
/// ground-truth file scaled to the depth resolution), taken to the world by the ground truth and
/// into the estimate's camera (`inv(P_est)`), projected with `f_d` and the image centre; the error
/// is the pixel distance to `(c, r)`, its max and mean divided by `w / rgb_width` (back to RGB
/// pixels). Not clipped, not normalised. `None` when no pixel has depth in range.
pub fn pgt_dcre(
    depth_mm: &[u16],
    width: u32,
    height: u32,
    ground_truth: &Pose,
    estimate: &Pose,
    rgb_focal: f64,
    rgb_width: f64,
) -> Option<PgtDcre> {
    use rayon::prelude::*;
    let (w, h) = (width as f64, height as f64);
    let scale = w / rgb_width;
    let f = rgb_focal * scale;
    let m = estimate.world_from_camera.inverse() * ground_truth.world_from_camera;
    let a = m.to_cols_array();
    // The eye point is d·((c − w/2)/f, (r − h/2)/f, 1), so M·eye = d·(k(c, r)) + M's translation
    // with k linear in the column: one multiply-add per coordinate and pixel. (The study's code
    // multiplies by d/f first; the two differ by rounding only, about 1e-16 relative.)
    let xs: Vec<f64> = (0..width).map(|c| (c as f64 - w / 2.0) / f).collect();
    // `mm / 1000 > 0.3` and `mm / 1000 < 10` in f64 hold exactly for 300 < mm < 10000.
    let (lo, hi) = ((PGT_DEPTH_RANGE_M.0 * 1000.0) as u16, (PGT_DEPTH_RANGE_M.1 * 1000.0) as u16);
    let row_constants = |r: usize| {
        let y = (r as f64 - h / 2.0) / f;
        Row {
            b: [a[4] * y + a[8], a[5] * y + a[9], a[6] * y + a[10]],
            a: [a[0], a[1], a[2]],
            t: [a[12], a[13], a[14]],
            f,
            half: [w / 2.0, h / 2.0],
            r: r as f64,
            range: (lo, hi),
        }
    };
    let rows = depth_mm
        .par_chunks_exact(width as usize)
        .enumerate()
        .map(|(r, row)| row_sums(row, &xs, &row_constants(r)));
    let (max, sum, n) = rows.reduce(|| (0.0, 0.0, 0), |p, q| (p.0.max(q.0), p.1 + q.1, p.2 + q.2));
    (n > 0).then(|| PgtDcre { max_px: max / scale, mean_px: sum / n as f64 / scale, pixels: n })
}

/// What a row of [`pgt_dcre`] needs: `M·eye = d·(a·x + b) + t` for the column's `x`.
struct Row {
    a: [f64; 3],
    b: [f64; 3],
    t: [f64; 3],
    f: f64,
    half: [f64; 2],
    r: f64,
    range: (u16, u16),
}

/// Lanes of the row kernel's partial sums: the loop runs on `[f64; LANES]` blocks, so that it
/// vectorises (an f64 sum in one accumulator is a serial dependency the compiler may not reorder).
const LANES: usize = 8;

/// `(max, sum, count)` of the errors of one row's pixels with depth in range. The AVX2 build of
/// the same code where the CPU has it (the same operations in the same order: identical results).
fn row_sums(row: &[u16], xs: &[f64], k: &Row) -> (f64, f64, usize) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked above).
        return unsafe { row_sums_avx2(row, xs, k) };
    }
    row_sums_portable(row, xs, k)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn row_sums_avx2(row: &[u16], xs: &[f64], k: &Row) -> (f64, f64, usize) {
    row_sums_portable(row, xs, k)
}

#[inline(always)]
fn row_sums_portable(row: &[u16], xs: &[f64], k: &Row) -> (f64, f64, usize) {
    #[inline(always)]
    fn pixel(mm: u16, x: f64, c: f64, k: &Row) -> (f64, bool) {
        let d = mm as f64 / 1000.0;
        let valid = mm > k.range.0 && mm < k.range.1;
        let px = d * (k.a[0] * x + k.b[0]) + k.t[0];
        let py = d * (k.a[1] * x + k.b[1]) + k.t[1];
        let pz = d * (k.a[2] * x + k.b[2]) + k.t[2];
        let g = k.f / pz;
        let du = px * g + k.half[0] - c;
        let dv = py * g + k.half[1] - k.r;
        ((du * du + dv * dv).sqrt(), valid)
    }
    let (mut max, mut sum, mut n) = ([0.0f64; LANES], [0.0f64; LANES], [0u32; LANES]);
    let blocks = row.len() / LANES;
    for b in 0..blocks {
        let (mm, x) = (&row[b * LANES..][..LANES], &xs[b * LANES..][..LANES]);
        for l in 0..LANES {
            let (e, valid) = pixel(mm[l], x[l], (b * LANES + l) as f64, k);
            // Selects, not branches; `e > max` rather than `f64::max`, which has NaN rules.
            let e = if valid { e } else { 0.0 };
            max[l] = if e > max[l] { e } else { max[l] };
            sum[l] += e;
            n[l] += valid as u32;
        }
    }
    let mut out = (
        max.iter().fold(0.0f64, |m, &v| m.max(v)),
        sum.iter().sum::<f64>(),
        n.iter().map(|&v| v as usize).sum(),
    );
    for c in blocks * LANES..row.len() {
        let (e, valid) = pixel(row[c], xs[c], c as f64, k);
        if valid {
            out.0 = out.0.max(e);
            out.1 += e;
            out.2 += 1;
        }
    }
    out
}

/// Reads a 16-bit millimetre depth PNG as `(values, width, height)`.
pub fn read_depth_mm(path: impl AsRef<Path>) -> Result<(Vec<u16>, u32, u32)> {
    let path = path.as_ref();
    let mut buf = Vec::new();
    let (w, h) = crate::image::png16::decode_png16_into(path, &mut buf)?;
    if buf.len() != 2 * w as usize * h as usize {
        return Err(Error::parse(path, None, "decoded size does not match the header"));
    }
    Ok((buf.chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]])).collect(), w, h))
}

/// The depth file of an image name as the study infers it: both extensions replaced by
/// `.depth.png` (`seq-01/frame-000000.color.png` → `seq-01/frame-000000.depth.png`).
pub fn depth_file_of(image: &str) -> String {
    let strip = |s: &str| -> String {
        match s.rsplit_once('.') {
            Some((stem, ext)) if !ext.contains('/') => stem.to_string(),
            _ => s.to_string(),
        }
    };
    format!("{}.depth.png", strip(&strip(image)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, DVec3};

    /// A fronto-parallel wall at `z` metres, 640 × 480, with an invalid band (0 and 65535).
    fn wall(z_mm: u16) -> Vec<u16> {
        let mut d = vec![z_mm; 640 * 480];
        for v in &mut d[..640 * 10] {
            *v = 0;
        }
        for v in &mut d[640 * 10..640 * 20] {
            *v = 65535;
        }
        d
    }

    #[test]
    fn identity_is_zero_and_a_sideways_shift_is_f_t_over_z() {
        let gt = Pose::from_quat_translation(DQuat::from_rotation_y(0.3), DVec3::new(1.0, 0.5, -2.0));
        let d = wall(2000);
        let e = pgt_dcre(&d, 640, 480, &gt, &gt, 525.0, 640.0).unwrap();
        assert!(e.max_px < 1e-9 && e.mean_px < 1e-9);
        assert_eq!(e.pixels, 640 * 460, "0 and 65535 (65.5 m) are out of range");
        // The estimate 4 cm to the camera's right: every point moves by f·0.04/2 = 10.5 px.
        let x = gt.world_from_camera.x_axis.truncate();
        let est = Pose::from_quat_translation(gt.quat(), gt.center() + x * 0.04);
        let e = pgt_dcre(&d, 640, 480, &gt, &est, 525.0, 640.0).unwrap();
        assert!((e.max_px - 10.5).abs() < 1e-9 && (e.mean_px - 10.5).abs() < 1e-9, "{e:?}");
        // Depth at half the RGB resolution: f_d halves, the error (in depth pixels) halves and is
        // scaled back, so the RGB-pixel error is the same.
        let half = vec![2000u16; 320 * 240];
        let e = pgt_dcre(&half, 320, 240, &gt, &est, 525.0, 640.0).unwrap();
        assert!((e.max_px - 10.5).abs() < 1e-9, "{e:?}");
        // Negative control: another shift gives another error.
        let est2 = Pose::from_quat_translation(gt.quat(), gt.center() + x * 0.05);
        assert!((pgt_dcre(&d, 640, 480, &gt, &est2, 525.0, 640.0).unwrap().max_px - 10.5).abs() > 1.0);
        assert_eq!(pgt_dcre(&[0u16; 4], 2, 2, &gt, &est, 525.0, 640.0), None);
        // 300 mm is 0.3 m exactly: not > 0.3, excluded.
        assert_eq!(pgt_dcre(&[300u16; 4], 2, 2, &gt, &est, 525.0, 640.0), None);
    }

    #[test]
    fn reference_on_random_depth_and_rotations() {
        // A plain per-pixel reference: two matrix products as the study's code does them.
        let mut seed = 1u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        // A width that is not a multiple of the kernel's lanes runs its remainder loop too.
        for (w, h, _) in
            [(64u32, 48u32, 0), (61, 45, 1)].into_iter().flat_map(|(w, h, _)| (0..10).map(move |i| (w, h, i)))
        {
            let d: Vec<u16> = (0..w * h).map(|_| (200.0 + next() * 9000.0) as u16).collect();
            let gt = Pose::from_quat_translation(
                DQuat::from_euler(glam::EulerRot::XYZ, next(), next(), next()),
                DVec3::new(next(), next(), next()),
            );
            let est = Pose::from_quat_translation(
                gt.quat() * DQuat::from_rotation_x(0.05 * next()),
                gt.center() + DVec3::new(0.1 * next(), 0.0, 0.05),
            );
            let f = 80.0 + 40.0 * next();
            let got = pgt_dcre(&d, w, h, &gt, &est, f * 2.0, 2.0 * w as f64).unwrap();
            let inv = est.world_from_camera.inverse();
            let (mut mx, mut sum, mut n) = (0.0f64, 0.0, 0);
            for r in 0..h {
                for c in 0..w {
                    let z = d[(r * w + c) as usize] as f64 / 1000.0;
                    if z <= 0.3 || z >= 10.0 {
                        continue;
                    }
                    let eye = DVec3::new(
                        (c as f64 - w as f64 / 2.0) * z / f,
                        (r as f64 - h as f64 / 2.0) * z / f,
                        z,
                    );
                    let q = inv.transform_point3(gt.world_from_camera.transform_point3(eye));
                    let (u, v) = (q.x * f / q.z + w as f64 / 2.0, q.y * f / q.z + h as f64 / 2.0);
                    let e = ((u - c as f64).powi(2) + (v - r as f64).powi(2)).sqrt();
                    mx = mx.max(e);
                    sum += e;
                    n += 1;
                }
            }
            assert_eq!(got.pixels, n);
            assert!((got.max_px - mx * 2.0).abs() <= 1e-9 * mx.max(1.0), "{} vs {}", got.max_px, mx * 2.0);
            assert!((got.mean_px - sum / n as f64 * 2.0).abs() <= 1e-9 * mx.max(1.0));
        }
    }

    #[test]
    fn depth_names() {
        assert_eq!(depth_file_of("seq-01/frame-000000.color.png"), "seq-01/frame-000000.depth.png");
        assert_eq!(depth_file_of("frame-000010.color.jpg"), "frame-000010.depth.png");
    }
}
