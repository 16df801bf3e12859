//! The fast f32 DCRE kernel (docs/measures.md#dcre (§4) with the public evaluation's `f32` arithmetic): the
//! [`crate::measures::DcreBackend::Fast`] backend of [`crate::measures::DcreScorer`], also run by
//! the evaluation's PNG path.
//!
//! One generic row kernel, instantiated for two depth encodings — `f32` metres (a
//! [`crate::image::DepthImage`]) and big-endian 16-bit millimetres straight out of the PNG decoder
//! (no conversion pass, no second buffer) — and compiled twice: for the build's baseline target and,
//! on x86-64, with AVX2 enabled, chosen at run time. Rust never contracts `a·b + c` into an FMA, so
//! both builds compute the same bits (`tests` checks it).
//! Its timings are in BENCHMARKS.md.

use crate::camera::{Intrinsics, Pose};
use crate::image::DepthImage;
use rayon::prelude::*;

/// The rows of `[A | b]` of the kernel (see [`crate::camera::PixelTransfer`]).
pub(crate) use crate::camera::PixelTransfer as Rows;

/// The per-frame constants of the f32 DCRE kernel, shared with `shaders/dcre.wgsl`: the
/// [`crate::camera::pixel_transfer`] rows from the ground-truth camera to the predicted one, for
/// depth stored in units of `scale` metres (`p.z = X̂z`).
pub(crate) fn dcre_rows_scaled(k: &Intrinsics, gt: &Pose, pred: &Pose, scale: f64) -> Rows {
    crate::camera::pixel_transfer(k, gt, pred, scale)
}

/// [`dcre_rows_scaled`] for depth in metres.
pub(crate) fn dcre_rows(k: &Intrinsics, gt: &Pose, pred: &Pose) -> Rows {
    dcre_rows_scaled(k, gt, pred, 1.0)
}

use crate::camera::transfer_pixel as project;
pub(crate) use crate::camera::transfer_row_base as row_base;

/// `e(u)` of one pixel in f32 (the arithmetic of `dcre.wgsl`'s `pixel_error`), for column `cf`
/// with the row's hoisted `base = A·(0, r, 1)`.
#[inline(always)]
pub(crate) fn pixel_error_f32(
    m: &Rows,
    base: &[f32; 3],
    cf: f32,
    rf: f32,
    z: f32,
    inv_diag: f32,
    strict: bool,
) -> f32 {
    let [px, py, pz] = project(m, base, cf, z);
    let du = px / pz - cf;
    let dv = py / pz - rf;
    let e = (du * du + dv * dv).sqrt() * inv_diag;
    // `e < 1` is false for NaN and +inf: those count as 1, as does X̂z ≤ 0 in strict mode.
    if e < 1.0 && !(strict && pz <= 0.0) {
        e
    } else {
        1.0
    }
}

const LANES: usize = 16;

/// Sum of `e(u)` (f32 in 16 interleaved lanes, so that the loop vectorizes) and count of valid
/// pixels (`depth ≠ 0`) of one row.
#[inline(always)]
fn row_sum<T: Copy>(
    row: &[T],
    depth: impl Fn(T) -> f32,
    rf: f32,
    m: &Rows,
    inv_diag: f32,
    strict: bool,
) -> (f32, u32) {
    let base = row_base(m, rf);
    let mut sum = [0.0f32; LANES];
    let mut n = [0u32; LANES];
    let mut cf = [0.0f32; LANES];
    for (l, c) in cf.iter_mut().enumerate() {
        *c = l as f32;
    }
    let chunks = row.chunks_exact(LANES);
    let tail = chunks.remainder();
    for chunk in chunks {
        for l in 0..LANES {
            let z = depth(chunk[l]);
            let e = pixel_error_f32(m, &base, cf[l], rf, z, inv_diag, strict);
            let valid = z != 0.0;
            sum[l] += if valid { e } else { 0.0 };
            n[l] += valid as u32;
            cf[l] += LANES as f32;
        }
    }
    let start = row.len() - tail.len();
    for (i, &t) in tail.iter().enumerate() {
        let z = depth(t);
        if z != 0.0 {
            sum[i] += pixel_error_f32(m, &base, (start + i) as f32, rf, z, inv_diag, strict);
            n[i] += 1;
        }
    }
    (sum.iter().sum(), n.iter().sum())
}

/// Sums over the rows of `data` (row-major, width `w`, first row index `r0`): `e(u)` in f64 (rows
/// added in f64) and the count of valid pixels.
#[inline(always)]
fn rows_sum<T: Copy>(
    data: &[T],
    w: usize,
    r0: usize,
    depth: impl Fn(T) -> f32 + Copy,
    m: &Rows,
    inv_diag: f32,
    strict: bool,
) -> (f64, u64) {
    let (mut s, mut n) = (0.0f64, 0u64);
    for (i, row) in data.chunks_exact(w).enumerate() {
        let (a, b) = row_sum(row, depth, (r0 + i) as f32, m, inv_diag, strict);
        s += a as f64;
        n += b as u64;
    }
    (s, n)
}

fn metres(z: f32) -> f32 {
    z
}

fn mm_be(b: [u8; 2]) -> f32 {
    u16::from_be_bytes(b) as f32
}

/// Defines a kernel entry point: a baseline build and, on x86-64, an AVX2 build chosen at run time.
macro_rules! dispatched {
    ($(#[$doc:meta])* $name:ident, $avx2:ident, $t:ty, $depth:expr) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $avx2(data: &[$t], w: usize, r0: usize, m: &Rows, inv_diag: f32, strict: bool) -> (f64, u64) {
            rows_sum(data, w, r0, $depth, m, inv_diag, strict)
        }

        $(#[$doc])*
        pub(crate) fn $name(
            data: &[$t],
            w: usize,
            r0: usize,
            m: &Rows,
            inv_diag: f32,
            strict: bool,
            simd: Simd,
        ) -> (f64, u64) {
            #[cfg(target_arch = "x86_64")]
            if simd == Simd::Auto && std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                return unsafe { $avx2(data, w, r0, m, inv_diag, strict) };
            }
            let _ = simd;
            rows_sum(data, w, r0, $depth, m, inv_diag, strict)
        }
    };
}

/// Which build of the kernel to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Simd {
    /// The fastest build this CPU supports.
    Auto,
    /// The baseline build (tests compare it against `Auto`).
    #[cfg_attr(not(test), allow(dead_code))]
    Baseline,
}

dispatched!(
    /// Sum of `e(u)` and valid count over rows of f32 depth in metres (`m` from [`dcre_rows`]).
    sum_metres,
    sum_metres_avx2,
    f32,
    metres
);

/// DCRE of one f32-metre depth image in one thread (callers parallelize over frames or poses);
/// `None` when no pixel has depth. The size must match `k`.
pub(crate) fn dcre_metres_serial(
    depth: &crate::image::DepthImage,
    k: &Intrinsics,
    gt: &Pose,
    pred: &Pose,
    strict: bool,
) -> Option<f64> {
    let m = dcre_rows(k, gt, pred);
    let inv_diag = (1.0 / k.diagonal()) as f32;
    let (s, n) = sum_metres(&depth.data, depth.width.max(1) as usize, 0, &m, inv_diag, strict, Simd::Auto);
    (n > 0).then(|| s / n as f64)
}

dispatched!(
    /// Sum of `e(u)` and valid count over rows of big-endian 16-bit millimetre depth, as a 16-bit
    /// grayscale PNG decodes (`m` from [`dcre_rows_scaled`] with `scale = 1e-3`).
    sum_mm_be,
    sum_mm_be_avx2,
    [u8; 2],
    mm_be
);

/// DCRE (docs/measures.md#dcre (§4)) with the official evaluation's `f32` arithmetic, parallel over bands of rows
/// with rayon (per-row `f32` sums in 16 lanes, rows combined in `f64`), no allocation, vectorized
/// inner loop (AVX2 when the CPU has it). Same semantics and arguments as the f64 reference `reference::dcre`; agrees with it
/// to ~1e-6. Callers outside the crate use [`crate::measures::DcreScorer`].
pub(crate) fn dcre_f32(
    depth: &DepthImage,
    k: &Intrinsics,
    gt: &Pose,
    pred: &Pose,
    strict: bool,
) -> Option<f64> {
    super::reference::check_size(depth.width, depth.height, k);
    let m = dcre_rows(k, gt, pred);
    let inv_diag = (1.0 / k.diagonal()) as f32;
    let w = depth.width as usize;
    if w == 0 {
        return None;
    }
    const BAND: usize = 64;
    let (sum, n) = depth
        .data
        .par_chunks(w * BAND)
        .enumerate()
        .map(|(b, rows)| sum_metres(rows, w, b * BAND, &m, inv_diag, strict, Simd::Auto))
        .reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    (n > 0).then(|| sum / n as f64)
}

/// [`dcre_f32`] on a subset of pixels (every `stride`-th row and column), single-threaded; used by
/// the approximate pose novelty.
pub(crate) fn dcre_f32_strided(
    depth: &DepthImage,
    k: &Intrinsics,
    gt: &Pose,
    pred: &Pose,
    stride: usize,
) -> Option<f64> {
    let m = dcre_rows(k, gt, pred);
    let inv_diag = (1.0 / k.diagonal()) as f32;
    let w = depth.width as usize;
    let (mut sum, mut n) = (0.0f64, 0u64);
    for r in (0..depth.height as usize).step_by(stride) {
        let row = &depth.data[r * w..(r + 1) * w];
        let rf = r as f32;
        let base = row_base(&m, rf);
        for c in (0..w).step_by(stride) {
            let z = row[c];
            if z != 0.0 {
                sum += pixel_error_f32(&m, &base, c as f32, rf, z, inv_diag, false) as f64;
                n += 1;
            }
        }
    }
    (n > 0).then(|| sum / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DMat4, DQuat, DVec3};

    fn pixels(n: usize, seed: u64) -> Vec<u16> {
        let mut rng = relocbench_rng::Rng::new(seed);
        (0..n)
            .map(|_| {
                let u = (rng.next_u64() >> 40) as u16;
                if u.is_multiple_of(10) {
                    0
                } else {
                    300 + u % 5000
                }
            })
            .collect()
    }

    #[test]
    fn builds_agree_bit_for_bit_and_encodings_agree() {
        let k = Intrinsics::new(500.0, 505.0, 270.3, 479.6, 540, 960);
        let gt = Pose::from_quat_translation(DQuat::from_rotation_y(0.3), DVec3::new(0.2, -0.1, 0.4));
        let inv = (1.0 / k.diagonal()) as f32;
        for (w, h) in [(540usize, 960usize), (17, 3), (1, 1), (33, 2)] {
            let mm = pixels(w * h, (w * 7 + h) as u64);
            let metres_v: Vec<f32> = mm.iter().map(|&v| v as f32 / 1000.0).collect();
            let be: Vec<[u8; 2]> = mm.iter().map(|v| v.to_be_bytes()).collect();
            for pred in [
                gt,
                gt.transformed(DMat4::from_translation(DVec3::new(0.03, 0.01, -0.02))),
                gt.transformed(DMat4::from_rotation_y(2.8)),
            ] {
                for strict in [false, true] {
                    let m = dcre_rows(&k, &gt, &pred);
                    let a = sum_metres(&metres_v, w, 0, &m, inv, strict, Simd::Auto);
                    let b = sum_metres(&metres_v, w, 0, &m, inv, strict, Simd::Baseline);
                    assert_eq!(a.0.to_bits(), b.0.to_bits());
                    assert_eq!(a.1, b.1);
                    let ms = dcre_rows_scaled(&k, &gt, &pred, 1e-3);
                    let c = sum_mm_be(&be, w, 0, &ms, inv, strict, Simd::Auto);
                    let d = sum_mm_be(&be, w, 0, &ms, inv, strict, Simd::Baseline);
                    assert_eq!(c.0.to_bits(), d.0.to_bits());
                    assert_eq!(c.1, a.1);
                    // The scale folded into `A` changes rounding only: per-pixel mean within 1e-6.
                    let n = a.1.max(1) as f64;
                    assert!((a.0 / n - c.0 / n).abs() < 1e-6, "{w}×{h}: {} vs {}", a.0 / n, c.0 / n);
                }
            }
        }
    }
}
