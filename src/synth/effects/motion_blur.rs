//! Motion blur from the true camera motion, one motion vector per 8×8 tile, with an AVX2 twin.

use super::{Buffers, BLUR_TILE, EXPOSURE};
use crate::camera::{Intrinsics, Pose};
use crate::image::{ColorImage, DepthImage};

/// Motion blur: the image is averaged along the motion during the exposure ([`EXPOSURE`] of the
/// frame interval, centred on the frame; `prev`, `next` are the 30 Hz neighbours),
/// `s = EXPOSURE / 2 · (u_next − u_prev)`, at most 16 px, where `u_prev`,
/// `u_next` are a surface point (from the exact depth; pixels without depth use the frame's median
/// depth) projected into the neighbouring frames. The motion is taken per [`BLUR_TILE`]² tile (the
/// mean of `s` over every second pixel of the tile): camera motion makes it smooth, so the tile's
/// `n = ⌈|s|/2⌉ + 2` bilinear samples (one every ≤ 2 px, at `s·(j/(n−1) − ½)`) share their
/// weights. Their `4n` bilinear taps are merged into one small kernel over integer offsets (taps
/// that land on the same offset add up; zero weights drop out), which runs as AVX2 loops over
/// the tile's rows (two rows of 24 floats at a time) where the CPU has AVX2. The taps read a copy
/// of the frame with a 16-pixel border that repeats the edge pixels, so tiles at the image border
/// get what clamping each tap's coordinates gives, as the per-pixel bilinear sample does, from
/// the same loop. Tiles moving less than a pixel are unchanged. Writes the blurred image
/// into `buf.linear` and returns the mean blur length in pixels.
///
/// Timings: BENCHMARKS.md ("The generator"); a per-pixel bilinear version took 110 ms per
/// 540×960 frame on the 2-core VM.
pub(crate) fn motion_blur(
    color: &ColorImage,
    depth: &DepthImage,
    k: &Intrinsics,
    pose: &Pose,
    prev: &Pose,
    next: &Pose,
    buf: &mut Buffers,
) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { motion_blur_avx2(color, depth, k, pose, prev, next, buf) };
    }
    motion_blur_impl::<false>(color, depth, k, pose, prev, next, buf)
}

/// [`motion_blur`] compiled for AVX2, its tiles in AVX2 registers: the same element-wise f32
/// operations (separate multiply and add), so the same bits as the baseline build.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) fn motion_blur_avx2(
    color: &ColorImage,
    depth: &DepthImage,
    k: &Intrinsics,
    pose: &Pose,
    prev: &Pose,
    next: &Pose,
    buf: &mut Buffers,
) -> f64 {
    motion_blur_impl::<true>(color, depth, k, pose, prev, next, buf)
}

#[inline(always)]
pub(super) fn motion_blur_impl<const AVX2: bool>(
    color: &ColorImage,
    depth: &DepthImage,
    k: &Intrinsics,
    pose: &Pose,
    prev: &Pose,
    next: &Pose,
    buf: &mut Buffers,
) -> f64 {
    let (w, h) = (color.width as usize, color.height as usize);
    let to_prev = crate::camera::pixel_transfer(k, pose, prev, 1.0);
    let to_next = crate::camera::pixel_transfer(k, pose, next, 1.0);
    // Median depth from every 7th pixel (a fallback for pixels without depth).
    let mut valid: Vec<f32> = depth.data.iter().step_by(7).copied().filter(|z| *z > 0.0).collect();
    let fallback = if valid.is_empty() {
        2.0
    } else {
        let mid = valid.len() / 2;
        *valid.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
    };
    let project = |m: &[[f32; 4]; 3], cf: f32, rf: f32, z: f32| {
        let [px, py, pz] = crate::camera::transfer_pixel(m, &crate::camera::transfer_row_base(m, rf), cf, z);
        (px / pz, py / pz, pz)
    };
    // The motion `s` of one pixel (zero when it leaves the view frustum of a neighbour).
    let motion = |c: usize, r: usize| -> Option<(f32, f32)> {
        let d = depth.data[r * w + c];
        let z = if d > 0.0 { d } else { fallback };
        let (cf, rf) = (c as f32, r as f32);
        let (ua, va, za) = project(&to_prev, cf, rf, z);
        let (ub, vb, zb) = project(&to_next, cf, rf, z);
        let e = 0.5 * EXPOSURE;
        let s = (e * (ub - ua), e * (vb - va));
        (za > 0.05 && zb > 0.05 && s.0.is_finite() && s.1.is_finite()).then_some(s)
    };
    if w == 0 || h == 0 {
        buf.linear.clear();
        return 0.0;
    }
    // The sharp frame as floats with a border of PAD pixels that repeats the edge pixels: a tap
    // there reads what the clamped coordinate would (|offset| ≤ 9 < PAD), so every tile runs the
    // same vector loop, border tiles included, with the bits of a per-tap clamp.
    let stride = 3 * (w + 2 * PAD);
    let src = &mut buf.src;
    src.resize(stride * (h + 2 * PAD), 0.0);
    for (py, row) in src.chunks_exact_mut(stride).enumerate() {
        let sy = py.saturating_sub(PAD).min(h - 1);
        let line = &color.data[sy * w..(sy + 1) * w];
        let (left, rest) = row.split_at_mut(3 * PAD);
        let (mid, right) = rest.split_at_mut(3 * w);
        for (d, p) in mid.chunks_exact_mut(3).zip(line) {
            d[0] = p[0] as f32;
            d[1] = p[1] as f32;
            d[2] = p[2] as f32;
        }
        let (first, last) = (line[0], line[w - 1]);
        for d in left.chunks_exact_mut(3) {
            d.copy_from_slice(&[first[0] as f32, first[1] as f32, first[2] as f32]);
        }
        for d in right.chunks_exact_mut(3) {
            d.copy_from_slice(&[last[0] as f32, last[1] as f32, last[2] as f32]);
        }
    }
    let src = &src[..];
    buf.linear.resize(color.data.len(), [0.0; 3]);
    let out: &mut [f32] = buf.linear.as_flattened_mut();
    let row_len = 3 * w;
    let mut total = 0.0f64;
    // The merged kernel of one tile: (offset in the padded source, in floats; weight / n),
    // gathered on a dense grid of offsets (|offset| ≤ 9: half of the longest blur plus the
    // bilinear neighbour).
    let mut cells: Vec<(isize, f32)> = Vec::with_capacity(64);
    const G: isize = 10;
    let mut grid = [0.0f32; (2 * G * 2 * G) as usize];
    for ty in (0..h).step_by(BLUR_TILE) {
        let th = BLUR_TILE.min(h - ty);
        for tx in (0..w).step_by(BLUR_TILE) {
            let tw = BLUR_TILE.min(w - tx);
            let (mut sx, mut sy, mut m) = (0.0f32, 0.0f32, 0u32);
            for r in (ty..ty + th).step_by(2) {
                for c in (tx..tx + tw).step_by(2) {
                    if let Some((a, b)) = motion(c, r) {
                        sx += a;
                        sy += b;
                    }
                    m += 1;
                }
            }
            let (sx, sy) = (sx / m as f32, sy / m as f32);
            let raw = (sx * sx + sy * sy).sqrt();
            let len = raw.min(16.0);
            total += (len * (tw * th) as f32) as f64;
            // The tile's first pixel in the padded source.
            let at0 = (ty + PAD) * stride + 3 * (tx + PAD);
            if len < 1.0 {
                for r in 0..th {
                    let i = (ty + r) * row_len + 3 * tx;
                    let s = at0 + r * stride;
                    out[i..i + 3 * tw].copy_from_slice(&src[s..s + 3 * tw]);
                }
                continue;
            }
            let n = (len * 0.5).ceil() as usize + 2; // a bilinear sample every ≤ 2 px
            let (dx, dy) = (sx * len / raw, sy * len / raw);
            let inv_n = 1.0 / n as f32;
            let (mut lo, mut hi) = ((G, G), (-G, -G));
            for j in 0..n {
                let t = j as f32 / (n - 1) as f32 - 0.5;
                let (ox, oy) = (dx * t, dy * t);
                let (fx0, fy0) = (ox.floor(), oy.floor());
                let (fx, fy) = (ox - fx0, oy - fy0);
                let (x0, y0) = (fx0 as isize, fy0 as isize);
                lo = (lo.0.min(x0), lo.1.min(y0));
                hi = (hi.0.max(x0 + 1), hi.1.max(y0 + 1));
                let at = ((y0 + G) * 2 * G + x0 + G) as usize;
                grid[at] += (1.0 - fx) * (1.0 - fy) * inv_n;
                grid[at + 1] += fx * (1.0 - fy) * inv_n;
                grid[at + 2 * G as usize] += (1.0 - fx) * fy * inv_n;
                grid[at + 2 * G as usize + 1] += fx * fy * inv_n;
            }
            cells.clear();
            for cy in lo.1..=hi.1 {
                for cx in lo.0..=hi.0 {
                    let g = &mut grid[((cy + G) * 2 * G + cx + G) as usize];
                    if *g != 0.0 {
                        cells.push((cy * stride as isize + 3 * cx, *g));
                    }
                    *g = 0.0;
                }
            }
            let dst = &mut out[ty * row_len + 3 * tx..];
            if AVX2 {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: AVX2 is only set by `motion_blur_avx2`, which runs where the CPU has
                // it; every read is inside the padded source (|offset| ≤ 9 < PAD, 8 columns from
                // a tile column < w) and every write inside the tile's rows of `out`.
                unsafe {
                    blur_tile_avx2(src, at0, stride, &cells, dst, row_len, tw, th)
                };
            } else {
                blur_tile(src, at0, stride, &cells, dst, row_len, tw, th);
            }
        }
    }
    total / color.data.len().max(1) as f64
}

/// Border of the padded source of [`motion_blur`], pixels (more than the largest tap offset, 9,
/// plus the 8-pixel reads of a narrower last tile column).
pub(super) const PAD: usize = 16;

/// One tile of [`motion_blur`]: each of its `th` rows of `tw` pixels the weighted sum of the
/// padded source `src` at the tile's first pixel `at0` plus each cell's offset (in cell order,
/// `acc + w·v` per float: the bits of [`blur_tile_avx2`]), into `dst` (rows `row_len` apart).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn blur_tile(
    src: &[f32],
    at0: usize,
    stride: usize,
    cells: &[(isize, f32)],
    dst: &mut [f32],
    row_len: usize,
    tw: usize,
    th: usize,
) {
    for r in 0..th {
        let mut acc = [0.0f32; 3 * BLUR_TILE];
        let base = at0 + r * stride;
        for &(off, wt) in cells {
            let at = (base as isize + off) as usize;
            let s: &[f32; 3 * BLUR_TILE] = src[at..at + 3 * BLUR_TILE].try_into().unwrap();
            for (a, &v) in acc.iter_mut().zip(s) {
                *a += wt * v;
            }
        }
        dst[r * row_len..r * row_len + 3 * tw].copy_from_slice(&acc[..3 * tw]);
    }
}

/// [`blur_tile`] in AVX2 registers: two rows at a time, each row's 24 floats in three vectors
/// (separate multiply and add, as the portable loop: the same bits).
///
/// # Safety
/// The CPU must support AVX2; `src` must hold `at0 + r·stride + off .. + 24` for every row
/// `r < th` and cell offset `off`, and `dst` the `th` rows of `3·tw` floats `row_len` apart.
#[cfg(target_arch = "x86_64")]
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) unsafe fn blur_tile_avx2(
    src: &[f32],
    at0: usize,
    stride: usize,
    cells: &[(isize, f32)],
    dst: &mut [f32],
    row_len: usize,
    tw: usize,
    th: usize,
) {
    use std::arch::x86_64::*;
    let store = |dst: &mut [f32], r: usize, v: [__m256; 3]| {
        let mut row = [0.0f32; 3 * BLUR_TILE];
        // SAFETY: `row` holds 24 floats.
        unsafe {
            _mm256_storeu_ps(row.as_mut_ptr(), v[0]);
            _mm256_storeu_ps(row.as_mut_ptr().add(8), v[1]);
            _mm256_storeu_ps(row.as_mut_ptr().add(16), v[2]);
        }
        dst[r * row_len..r * row_len + 3 * tw].copy_from_slice(&row[..3 * tw]);
    };
    let p = src.as_ptr();
    let mut r = 0;
    while r < th {
        let two = r + 1 < th;
        let base = (at0 + r * stride) as isize;
        let (mut a0, mut a1, mut a2) = (_mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps());
        let (mut b0, mut b1, mut b2) = (_mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps());
        for &(off, wt) in cells {
            let wv = _mm256_set1_ps(wt);
            let q = p.offset(base + off);
            a0 = _mm256_add_ps(a0, _mm256_mul_ps(wv, _mm256_loadu_ps(q)));
            a1 = _mm256_add_ps(a1, _mm256_mul_ps(wv, _mm256_loadu_ps(q.add(8))));
            a2 = _mm256_add_ps(a2, _mm256_mul_ps(wv, _mm256_loadu_ps(q.add(16))));
            if two {
                let q = q.add(stride);
                b0 = _mm256_add_ps(b0, _mm256_mul_ps(wv, _mm256_loadu_ps(q)));
                b1 = _mm256_add_ps(b1, _mm256_mul_ps(wv, _mm256_loadu_ps(q.add(8))));
                b2 = _mm256_add_ps(b2, _mm256_mul_ps(wv, _mm256_loadu_ps(q.add(16))));
            }
        }
        store(dst, r, [a0, a1, a2]);
        if two {
            store(dst, r + 1, [b0, b1, b2]);
        }
        r += 2;
    }
}
