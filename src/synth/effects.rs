//! Camera effects on the rendered colour (depth and instance renders stay exact): motion blur from
//! the true motion (per 8×8 tile), auto-exposure changes, vignetting and sensor noise.

use crate::camera::{Intrinsics, Pose};
use crate::image::{ColorImage, DepthImage};
use relocbench_rng::Rng;

/// Per-frame exposure gains of a 30 Hz sequence: a slow random walk around a per-sequence level
/// with occasional auto-exposure jumps (about one every 10 s) that decay over ~1 s.
pub(crate) fn exposures(rng: &mut Rng, n: usize) -> Vec<f32> {
    let base = rng.range(0.85, 1.15);
    let mut walk = 0.0f64;
    let mut jump = 0.0f64;
    (0..n)
        .map(|_| {
            walk = (walk + rng.normal() * 0.004).clamp(-0.2, 0.2);
            jump *= 0.93;
            if rng.chance(0.003) {
                jump += rng.range(-0.35, 0.35);
            }
            (base * (1.0 + walk + jump)).clamp(0.45, 1.6) as f32
        })
        .collect()
}

#[cfg(test)]
fn sample(img: &ColorImage, x: f32, y: f32) -> [f32; 3] {
    let w = img.width as i32;
    let h = img.height as i32;
    let x = x.clamp(0.0, (w - 1) as f32);
    let y = y.clamp(0.0, (h - 1) as f32);
    // x, y ≥ 0 here, so truncation is floor (and no libm call on baseline x86-64).
    let (x0, y0) = (x as i32, y as i32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let p = |c: i32, r: i32| img.data[(r * w + c) as usize];
    let (a, b, c, d) = (p(x0, y0), p(x1, y0), p(x0, y1), p(x1, y1));
    let mut out = [0.0; 3];
    for k in 0..3 {
        let top = a[k] as f32 + (b[k] as f32 - a[k] as f32) * fx;
        let bot = c[k] as f32 + (d[k] as f32 - c[k] as f32) * fx;
        out[k] = top + (bot - top) * fy;
    }
    out
}

/// Side of the square tiles [`motion_blur`] blurs with one motion vector.
pub(crate) const BLUR_TILE: usize = 8;

/// Fraction of the 30 Hz frame interval the shutter is open (indoor light: long exposures).
pub(crate) const EXPOSURE: f32 = 0.5;

/// Reused buffers of the camera effects, one set per worker thread: a frame's worth each, so a
/// sequence allocates (and the kernel zeroes) them once rather than per frame.
#[derive(Default)]
pub(crate) struct Buffers {
    /// The sharp frame as interleaved RGB floats.
    src: Vec<f32>,
    /// The linear image: [`motion_blur`]'s output, blurred in place by [`optics`].
    pub(crate) linear: Vec<[f32; 3]>,
    /// [`optics`]' horizontal pass.
    tmp: Vec<f32>,
    /// [`expose`]'s per-pixel gains, per-channel gains, noise samples and tone-table indices of
    /// one row.
    gains: Vec<f32>,
    spread: Vec<f32>,
    noise: Vec<f32>,
    index: Vec<u32>,
    /// [`expose`]'s `(c − cx)²` of every column.
    columns: Vec<f32>,
}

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
fn motion_blur_avx2(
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
fn motion_blur_impl<const AVX2: bool>(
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
const PAD: usize = 16;

/// One tile of [`motion_blur`]: each of its `th` rows of `tw` pixels the weighted sum of the
/// padded source `src` at the tile's first pixel `at0` plus each cell's offset (in cell order,
/// `acc + w·v` per float: the bits of [`blur_tile_avx2`]), into `dst` (rows `row_len` apart).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn blur_tile(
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
unsafe fn blur_tile_avx2(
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

/// Median blur of [`optics`] at 540 px width, pixels, and the log-normal spread of its per-frame
/// value (RIO10's variance of the Laplacian spans 7 to 241 between p10 and p90).
pub(crate) const OPTICS_SIGMA: f32 = 0.55;
pub(crate) const OPTICS_SPREAD: f64 = 0.8;

/// The camera's optics and image processing: a separable Gaussian blur of standard deviation
/// `sigma` pixels (lens, demosaicing and the phone's denoising soften real frames; without it
/// the procedural textures would be far sharper than RIO10's, whose median variance of the
/// Laplacian is 20), of `buf.linear` (`w × h`) in place, clamped at the borders.
///
/// Both passes run over whole rows of interleaved RGB floats (the horizontal one as `2r + 1`
/// shifted multiply-adds over the row's interior, the vertical one as multiply-adds of whole
/// rows), which the compiler vectorises (an AVX2 build where the CPU has it: the same bits);
/// `optics_matches_the_per_pixel_blur` keeps it equal to the per-pixel convolution.
pub(crate) fn optics(buf: &mut Buffers, w: usize, h: usize, sigma: f32) {
    if sigma <= 0.0 || w == 0 || h == 0 {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { optics_avx2(buf, w, h, sigma) };
    }
    optics_impl(buf, w, h, sigma)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn optics_avx2(buf: &mut Buffers, w: usize, h: usize, sigma: f32) {
    optics_impl(buf, w, h, sigma)
}

#[inline(always)]
fn optics_impl(buf: &mut Buffers, w: usize, h: usize, sigma: f32) {
    let k = gaussian(sigma);
    let r = k.len() / 2;
    let flat: &mut [f32] = buf.linear.as_flattened_mut();
    let row_len = 3 * w;
    let tmp = &mut buf.tmp;
    tmp.resize(flat.len(), 0.0);
    // Horizontal: interior columns by shifted row slices, the r columns at each end clamped.
    let mut rows: Vec<&[f32]> = Vec::with_capacity(k.len());
    for (src, dst) in flat.chunks_exact(row_len).zip(tmp.chunks_exact_mut(row_len)) {
        if w > 2 * r {
            let n = 3 * (w - 2 * r);
            rows.clear();
            rows.extend((0..k.len()).map(|j| &src[3 * j..3 * j + n]));
            weighted_rows(&mut dst[3 * r..3 * r + n], &k, &rows);
        }
        let edge = |x: usize, dst: &mut [f32]| {
            let mut a = [0.0f32; 3];
            for (j, &kv) in k.iter().enumerate() {
                let xx = (x as isize + j as isize - r as isize).clamp(0, w as isize - 1) as usize;
                for c in 0..3 {
                    a[c] += kv * src[3 * xx + c];
                }
            }
            dst[3 * x..3 * x + 3].copy_from_slice(&a);
        };
        if w > 2 * r {
            (0..r).chain(w - r..w).for_each(|x| edge(x, dst));
        } else {
            (0..w).for_each(|x| edge(x, dst));
        }
    }
    // Vertical: each output row a weighted sum of whole rows (clamped at the top and bottom).
    let mut rows: Vec<&[f32]> = Vec::with_capacity(k.len());
    for (y, out) in flat.chunks_exact_mut(row_len).enumerate() {
        rows.clear();
        rows.extend((0..k.len()).map(|j| {
            let yy = (y as isize + j as isize - r as isize).clamp(0, h as isize - 1) as usize;
            &tmp[yy * row_len..(yy + 1) * row_len]
        }));
        weighted_rows(out, &k, &rows);
    }
}

/// `out[i] = Σ_j k[j]·rows[j][i]`, summed in tap order from the first product (the bits of
/// zeroing `out` and adding tap by tap, without the passes over `out`), 16 floats at a time.
#[inline(always)]
fn weighted_rows(out: &mut [f32], k: &[f32], rows: &[&[f32]]) {
    const L: usize = 16;
    let n = out.len();
    let full = n / L * L;
    for c in (0..full).step_by(L) {
        let r0: &[f32; L] = rows[0][c..c + L].try_into().unwrap();
        let mut acc = r0.map(|v| k[0] * v);
        for (row, &kv) in rows[1..].iter().zip(&k[1..]) {
            let r: &[f32; L] = row[c..c + L].try_into().unwrap();
            for (a, &v) in acc.iter_mut().zip(r) {
                *a += kv * v;
            }
        }
        out[c..c + L].copy_from_slice(&acc);
    }
    for (i, o) in out.iter_mut().enumerate().skip(full) {
        let mut a = k[0] * rows[0][i];
        for (row, &kv) in rows[1..].iter().zip(&k[1..]) {
            a += kv * row[i];
        }
        *o = a;
    }
}

/// The normalised Gaussian kernel of [`optics`], radius `ceil(2.5·sigma)`.
fn gaussian(sigma: f32) -> Vec<f32> {
    let r = (2.5 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    k
}

/// 4096 standard-normal quantiles, `Φ⁻¹((i + 0.5) / 4096)`, for fast per-pixel noise.
fn normal_table() -> &'static [f32; 4096] {
    static T: std::sync::OnceLock<Box<[f32; 4096]>> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        // Integrate the density once (trapezoid, step 1e-4 on [-7, 7]) and read the quantiles off
        // the running CDF.
        let mut t = Box::new([0.0f32; 4096]);
        let f = |x: f64| (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
        let h = 1e-4;
        let (mut x, mut cdf, mut i) = (-7.0f64, 0.0f64, 0usize);
        while i < 4096 && x < 7.0 {
            let next = cdf + 0.5 * h * (f(x) + f(x + h));
            while i < 4096 && next >= (i as f64 + 0.5) / 4096.0 {
                let target = (i as f64 + 0.5) / 4096.0;
                t[i] = (x + h * (target - cdf) / (next - cdf)) as f32;
                i += 1;
            }
            cdf = next;
            x += h;
        }
        t
    })
}

/// Where the highlight shoulder of [`knee`] starts: 80 % of full scale.
pub(crate) const KNEE: f32 = 0.8 * 255.0;

/// The camera's tone curve: the identity up to [`KNEE`] (`k` = 204), above it a soft shoulder
/// `k + (255 − k)·(1 − exp(−(x − k)/(255 − k)))` that leaves the knee with slope 1 (C¹),
/// rises monotonically and approaches 255 only asymptotically, so bright surfaces keep their
/// shading instead of clipping to white (a linear 255 becomes 236, 400 becomes 253).
pub(crate) fn knee(x: f32) -> f32 {
    if x <= KNEE {
        x
    } else {
        let s = 255.0 - KNEE;
        KNEE + s * (1.0 - (-(x - KNEE) / s).exp())
    }
}

/// Steps per level of [`tone_table`]'s input grid.
const TONE_STEPS: f32 = 16.0;
/// Entries of [`tone_table`]: inputs up to 1024 levels (above, the output is 255).
const TONE_LEN: usize = 1024 * TONE_STEPS as usize;

/// `round(knee(x))` as a byte for `x` on a grid of 1/16 level: entry `i` holds the value for
/// `x = (i + ½)/16`, and a last entry 255 stands for every input from 1024 up. Below the knee this is exactly `round(clamp(x, 0, 255))` for every `x` of
/// the cell (the rounding boundaries `j + ½` are multiples of 1/16); above it the cell's middle
/// stands for the cell (at most 1/32 level of input off, where the curve's slope is below 1).
fn tone_table() -> &'static [u8; TONE_LEN + 1] {
    static T: std::sync::OnceLock<Box<[u8; TONE_LEN + 1]>> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        let mut t = Box::new([255u8; TONE_LEN + 1]);
        for (i, v) in t.iter_mut().enumerate().take(TONE_LEN) {
            let x = (i as f32 + 0.5) / TONE_STEPS;
            *v = (knee(x) + 0.5) as u8;
        }
        t
    })
}

/// The frame's mean grey level (before vignetting) under which [`expose`] raises the sensor gain.
pub(crate) const ISO_LEVEL: f32 = 88.0;
/// How steeply the sensor gain rises as the frame gets darker (see [`iso_gain`]).
pub(crate) const ISO_POWER: f32 = 5.0;
/// The largest sensor gain factor.
pub(crate) const ISO_MAX: f32 = 4.0;

/// The sensor gain (ISO) factor of a frame, by which [`expose`] scales its noise:
/// `clamp((ISO_LEVEL / m)^ISO_POWER, 1, ISO_MAX)`, where `m` is the frame's mean grey level
/// (`0.299 R + 0.587 G + 0.114 B` of the linear image times the exposure gain, before vignetting).
/// A phone keeps its base gain in normal light and, once the exposure time is at its limit,
/// raises the gain in dim light; after its denoising the noise left in the frame grows steeply as
/// the light falls (the power 5 is fitted to RIO10's VoL quantiles, REALISM.md, not derived).
fn iso_gain(linear: &[[f32; 3]], gain: f32) -> f32 {
    let sum: f64 = linear.iter().map(|p| (0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]) as f64).sum();
    let m = gain as f64 * sum / linear.len().max(1) as f64;
    (ISO_LEVEL as f64 / m.max(1.0)).powf(ISO_POWER as f64).clamp(1.0, ISO_MAX as f64) as f32
}

/// Exposure gain, vignetting (`1 − 0.25·r²`, r = distance from the centre over the half
/// diagonal), sensor noise after the camera's denoising (Gaussian, σ = 0.6 levels plus
/// 0.12·√value, times the frame's [`iso_gain`]; normals from a 4096-quantile table, 3 per random
/// `u64`) and the tone curve
/// [`knee`], quantised to RGBA8 (into `out`, `w × h` pixels).
///
/// The noise level sets the floor of the variance of the Laplacian (docs/measures.md#frame-difficulty (§7)): white noise of σ
/// per channel gives ≈ 20·(0.67σ)² on the grey image. σ ≈ 1.3 at mid-grey keeps that floor near 15,
/// so plain walls and blurred frames fall under the texture-less threshold (33) as in RIO10;
/// the previous σ ≈ 5.5 put every frame above 90. The dimmest frames' raised gain (up to ×4)
/// puts them above it, as RIO10's noisy dim frames are (its VoL p90 is 241).
pub(crate) fn expose(buf: &mut Buffers, w: u32, h: u32, gain: f32, rng: &mut Rng, out: &mut Vec<[u8; 4]>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { expose_avx2(buf, w, h, gain, rng, out) };
    }
    expose_impl::<false>(buf, w, h, gain, rng, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn expose_avx2(buf: &mut Buffers, w: u32, h: u32, gain: f32, rng: &mut Rng, out: &mut Vec<[u8; 4]>) {
    expose_impl::<true>(buf, w, h, gain, rng, out)
}

/// [`expose`] per row: the per-pixel gains (vector loop over the frame's column terms), the
/// noise samples (table lookups), then the arithmetic and the tone-table lookups (8 pixels at a
/// time in AVX2 registers where `AVX2`, else through an index row; the same bits).
#[inline(always)]
fn expose_impl<const AVX2: bool>(
    buf: &mut Buffers,
    w: u32,
    h: u32,
    gain: f32,
    rng: &mut Rng,
    out: &mut Vec<[u8; 4]>,
) {
    let table = normal_table();
    let tone = tone_table();
    let (cx, cy) = (w as f32 * 0.5, h as f32 * 0.5);
    let r2max = cx * cx + cy * cy;
    let w = w.max(1) as usize;
    debug_assert_eq!(buf.linear.len(), w * h as usize, "expose: the linear image must be w × h");
    out.resize(buf.linear.len(), [0, 0, 0, 255]);
    let iso = iso_gain(&buf.linear, gain);
    let Buffers { linear, gains, spread, noise, index, columns, .. } = buf;
    gains.resize(w, 0.0);
    spread.resize(3 * w, 0.0);
    noise.resize(3 * w, 0.0);
    index.resize(3 * w, 0);
    columns.clear();
    columns.extend((0..w).map(|c| (c as f32 - cx).powi(2)));
    for (r, (row, src)) in out.chunks_mut(w).zip(linear.chunks(w)).enumerate() {
        let (m, n) = (row.len(), 3 * row.len());
        let dy2 = (r as f32 - cy).powi(2);
        for (g, &c2) in gains[..m].iter_mut().zip(&columns[..m]) {
            let r2 = (c2 + dy2) / r2max;
            *g = gain * (1.0 - 0.25 * r2);
        }
        for z in noise[..n].chunks_exact_mut(3) {
            let bits = rng.next_u64();
            for (k, z) in z.iter_mut().enumerate() {
                *z = table[((bits >> (16 * k)) & 0xFFF) as usize];
            }
        }
        let mut done = 0;
        if AVX2 {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 is only set by `expose_avx2`, which runs where the CPU has it.
            unsafe {
                done = expose_row_avx2(src.as_flattened(), &gains[..m], &noise[..n], iso, tone, row);
            }
        }
        // The rest of the row (all of it without AVX2): per channel through the index row.
        let k = n - 3 * done;
        for (e, &g) in spread[..k].chunks_exact_mut(3).zip(&gains[done..m]) {
            e.fill(g);
        }
        for (((i, &p), &g), &z) in index[..k]
            .iter_mut()
            .zip(&src.as_flattened()[3 * done..])
            .zip(&spread[..k])
            .zip(&noise[3 * done..n])
        {
            let v = p * g;
            *i = tone_index(v, iso * (0.6 + 0.12 * v.max(0.0).sqrt()), z);
        }
        for (o, i) in row[done..].iter_mut().zip(index[..k].chunks_exact(3)) {
            *o = [tone[i[0] as usize], tone[i[1] as usize], tone[i[2] as usize], 255];
        }
    }
}

/// The tone-table index of a value `v` with noise `sigma·z`: negative values and NaN give 0
/// (`as` saturates); above the table, its last entry (white).
#[inline(always)]
fn tone_index(v: f32, sigma: f32, z: f32) -> u32 {
    (((v + sigma * z) * TONE_STEPS) as i32).clamp(0, TONE_LEN as i32) as u32
}

/// The arithmetic and tone lookups of [`expose_impl`] for the leading multiple of 8 pixels of a
/// row (`src`, `noise`: 3 floats per pixel; `gains`: one per pixel), in AVX2 registers with the
/// scalar loop's operations in its order (separate multiply and add, IEEE `sqrt`; the index
/// clamped to the table before the conversion, which `as` would saturate to the same value).
/// Returns the pixels done.
///
/// # Safety
/// The CPU must support AVX2; `src` and `noise` hold `3·gains.len()` floats, `out` at least
/// `gains.len()` pixels.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn expose_row_avx2(
    src: &[f32],
    gains: &[f32],
    noise: &[f32],
    iso: f32,
    tone: &[u8; TONE_LEN + 1],
    out: &mut [[u8; 4]],
) -> usize {
    use std::arch::x86_64::*;
    let m = gains.len() / 8 * 8;
    assert!(src.len() >= 3 * m && noise.len() >= 3 * m && out.len() >= m);
    // Each pixel's gain spread over its three channels: lanes of pixels 0-2, 2-5, 5-7.
    let spread = [
        _mm256_setr_epi32(0, 0, 0, 1, 1, 1, 2, 2),
        _mm256_setr_epi32(2, 3, 3, 3, 4, 4, 4, 5),
        _mm256_setr_epi32(5, 5, 6, 6, 6, 7, 7, 7),
    ];
    let (isov, c06, c012) = (_mm256_set1_ps(iso), _mm256_set1_ps(0.6), _mm256_set1_ps(0.12));
    let (steps, top, zero) =
        (_mm256_set1_ps(TONE_STEPS), _mm256_set1_ps(TONE_LEN as f32), _mm256_setzero_ps());
    let mut idx = [0i32; 24];
    for c in (0..m).step_by(8) {
        // SAFETY: pixels c..c + 8 < m are inside every slice (asserted above).
        unsafe {
            let g = _mm256_loadu_ps(gains.as_ptr().add(c));
            for (k, s) in spread.iter().enumerate() {
                let at = 3 * c + 8 * k;
                let v = _mm256_mul_ps(_mm256_loadu_ps(src.as_ptr().add(at)), _mm256_permutevar8x32_ps(g, *s));
                let sd = _mm256_sqrt_ps(_mm256_max_ps(v, zero));
                let sigma = _mm256_mul_ps(isov, _mm256_add_ps(c06, _mm256_mul_ps(c012, sd)));
                let x = _mm256_mul_ps(
                    _mm256_add_ps(v, _mm256_mul_ps(sigma, _mm256_loadu_ps(noise.as_ptr().add(at)))),
                    steps,
                );
                // min(top, x) is x where x is NaN (then 0 below, as `as` gives).
                let i = _mm256_max_epi32(_mm256_cvttps_epi32(_mm256_min_ps(top, x)), _mm256_setzero_si256());
                _mm256_storeu_si256(idx.as_mut_ptr().add(8 * k) as *mut __m256i, i);
            }
        }
        for (o, i) in out[c..c + 8].iter_mut().zip(idx.chunks_exact(3)) {
            *o = [tone[i[0] as usize], tone[i[1] as usize], tone[i[2] as usize], 255];
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Image;

    /// [`motion_blur`] into fresh buffers: the blurred image and the mean blur length.
    fn blur(color: &ColorImage, depth: &DepthImage, k: &Intrinsics, p: [&Pose; 3]) -> (Vec<[f32; 3]>, f64) {
        let mut buf = Buffers::default();
        let len = motion_blur(color, depth, k, p[0], p[1], p[2], &mut buf);
        // The baseline build gives the same bits as the dispatched (AVX2) one, also into reused
        // buffers that held another frame.
        let mut again = Buffers { linear: vec![[7.0; 3]; 5], src: vec![1.0; 9], ..Default::default() };
        let len2 = motion_blur_impl::<false>(color, depth, k, p[0], p[1], p[2], &mut again);
        assert_eq!(len.to_bits(), len2.to_bits());
        assert!(buf
            .linear
            .iter()
            .zip(&again.linear)
            .all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits)));
        (buf.linear, len)
    }

    /// The merged-kernel tile loop samples as the per-pixel bilinear `sample` would (interior and
    /// border tiles, short and long, axis-aligned and oblique motions), and a still camera leaves
    /// the image unchanged.
    #[test]
    fn tiled_blur_matches_per_pixel_sampling() {
        use glam::DMat4;
        // A size of whole tiles and one with a narrower last tile column and row.
        for (w, h) in [(64u32, 48u32), (61, 45)] {
            let k = Intrinsics::new(50.0, 50.0, (w - 1) as f64 * 0.5, (h - 1) as f64 * 0.5, w, h);
            let mut rng = Rng::new(7);
            let color = Image::from_vec(
                w,
                h,
                (0..w * h)
                    .map(|_| {
                        let x = rng.next_u64();
                        [(x >> 56) as u8, (x >> 48) as u8, (x >> 40) as u8, 255]
                    })
                    .collect(),
            );
            let depth = Image::filled(w, h, 2.0f32);
            let pose = Pose::IDENTITY;
            let (still, len0) = blur(&color, &depth, &k, [&pose, &pose, &pose]);
            assert_eq!(len0, 0.0);
            assert!(still.iter().zip(&color.data).all(|(a, b)| (0..3).all(|i| a[i] == b[i] as f32)));
            // A pure sideways translation: the same motion at every pixel (plane at constant depth),
            // s = e·f·Δx/z.
            let e = 0.5 * EXPOSURE as f64;
            let moved = |sx: f64, sy: f64| {
                let (bx, by) = (-sx / (e * 50.0 / 2.0), -sy / (e * 50.0 / 2.0));
                let prev = pose.transformed(DMat4::from_translation(glam::DVec3::new(-bx / 2.0, 0.0, 0.0)));
                let next = pose.transformed(DMat4::from_translation(glam::DVec3::new(bx / 2.0, by, 0.0)));
                blur(&color, &depth, &k, [&pose, &prev, &next])
            };
            // 0.8 px in x, 0.1 px in y: < 1 px, unchanged.
            let (blurred, len) = moved(-0.8, -0.1);
            assert!((len - 0.8f64.hypot(0.1)).abs() < 1e-3, "{len}");
            assert!(blurred.iter().zip(&color.data).all(|(a, b)| a[0] == b[0] as f32));
            for (sx, sy) in
                [(-4.0f32, -1.0f32), (3.0, 0.0), (1.3, -0.7), (-11.0, 5.3), (0.0, 7.5), (14.0, 14.0)]
            {
                let (blurred2, len2) = moved(sx as f64, sy as f64);
                let (sx, sy, len) = if sx.hypot(sy) > 16.0 {
                    let f = 16.0 / sx.hypot(sy);
                    (sx * f, sy * f, 16.0)
                } else {
                    (sx, sy, sx.hypot(sy))
                };
                assert!((len2 - len as f64).abs() < 1e-3, "{len2}");
                let n = ((len * 0.5).ceil() as usize) + 2;
                let mut worst = 0.0f32;
                for r in 0..h as usize {
                    for c in 0..w as usize {
                        let mut a = [0.0f32; 3];
                        for j in 0..n {
                            let t = j as f32 / (n - 1) as f32 - 0.5;
                            let p = sample(&color, c as f32 + sx * t, r as f32 + sy * t);
                            for i in 0..3 {
                                a[i] += p[i] / n as f32;
                            }
                        }
                        for i in 0..3 {
                            worst = worst.max((a[i] - blurred2[r * w as usize + c][i]).abs());
                        }
                    }
                }
                assert!(
                    worst < 1e-3,
                    "s = ({sx}, {sy}): tiled blur differs from per-pixel sampling by {worst}"
                );
                // Negative control: the blurred image is not the sharp one.
                let diff: f32 =
                    blurred2.iter().zip(&color.data).map(|(a, b)| (a[0] - b[0] as f32).abs()).sum::<f32>()
                        / (w * h) as f32;
                assert!(diff > 10.0, "{diff}");
            }
        }
    }

    /// The row-sliced blur equals the per-pixel clamped convolution (f64 reference), on images
    /// narrower and wider than the kernel, in reused buffers; the AVX2 and baseline builds agree
    /// bit for bit; the blur is not the identity (negative control).
    #[test]
    fn optics_matches_the_per_pixel_blur() {
        let mut rng = Rng::new(11);
        let mut buf = Buffers::default();
        for (w, h, sigma) in
            [(37usize, 23usize, 0.55f32), (64, 48, 1.3), (3, 5, 1.0), (9, 1, 2.0), (40, 30, 0.3)]
        {
            let img: Vec<[f32; 3]> = (0..w * h)
                .map(|_| {
                    [rng.range(0.0, 255.0) as f32, rng.range(0.0, 255.0) as f32, rng.range(0.0, 255.0) as f32]
                })
                .collect();
            let k = gaussian(sigma);
            let r = (k.len() / 2) as isize;
            let at = |x: isize, y: isize| {
                img[y.clamp(0, h as isize - 1) as usize * w + x.clamp(0, w as isize - 1) as usize]
            };
            buf.linear = img.clone();
            optics(&mut buf, w, h, sigma);
            let got = buf.linear.clone();
            buf.linear = img.clone();
            optics_impl(&mut buf, w, h, sigma);
            assert!(got.iter().zip(&buf.linear).all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits)));
            let mut worst = 0.0f64;
            let mut moved = 0.0f64;
            for y in 0..h as isize {
                for x in 0..w as isize {
                    for c in 0..3 {
                        let mut want = 0.0f64;
                        for (i, &ki) in k.iter().enumerate() {
                            for (j, &kj) in k.iter().enumerate() {
                                want += ki as f64
                                    * kj as f64
                                    * at(x + j as isize - r, y + i as isize - r)[c] as f64;
                            }
                        }
                        let g = got[y as usize * w + x as usize][c] as f64;
                        worst = worst.max((g - want).abs());
                        moved += (g - img[y as usize * w + x as usize][c] as f64).abs();
                    }
                }
            }
            assert!(worst < 1e-3, "{w}×{h}, σ {sigma}: differs by {worst}");
            assert!(moved / (w * h * 3) as f64 > 1.0, "{w}×{h}: blur changed nothing");
        }
    }

    /// The highlight knee: the identity up to 204, C¹ there, strictly increasing, below both 255
    /// and its input above the knee, and approaching 255 (f64 reference of the formula).
    #[test]
    fn knee_is_a_soft_monotone_shoulder() {
        assert_eq!(KNEE, 204.0);
        for i in 0..=2040 {
            let x = i as f32 / 10.0;
            assert_eq!(knee(x), x, "identity below the knee at {x}");
        }
        // C¹ at the knee: one-sided slopes both 1 (and the value continuous).
        let d = 1e-2f32;
        let right = (knee(KNEE + d) - knee(KNEE)) / d;
        let left = (knee(KNEE) - knee(KNEE - d)) / d;
        assert!((right - 1.0).abs() < 1e-3 && (left - 1.0).abs() < 1e-3, "{left} {right}");
        let mut last = knee(KNEE);
        // Up to 600 levels above the knee (beyond, 255 − 51·e^(−u/51) is 255 in f32, for an
        // input of 950 and more).
        for i in 1..=12000 {
            let x = KNEE + i as f32 * 0.05;
            let y = knee(x);
            let want = 204.0 + 51.0 * (1.0 - (-(x as f64 - 204.0) / 51.0).exp());
            assert!((y as f64 - want).abs() < 1e-3, "{x}: {y} vs {want}");
            // Strictly increasing while the step is several f32 ulps, never decreasing.
            assert!(y > last || (x > 450.0 && y == last), "not increasing at {x}");
            assert!(y < 255.0 && y <= x, "{x} → {y}");
            last = y;
        }
        assert!((knee(255.0) - 236.24).abs() < 0.01, "{}", knee(255.0));
        assert!(knee(600.0) > 254.9);
        // Negative control: a hard clip would fail the slope test.
        let clip = |x: f32| x.min(255.0);
        assert!(clip(260.0) == 255.0 && knee(260.0) < 255.0);
    }

    /// The byte tone table is `round(knee(x))`: exact below the knee on a fine grid of inputs,
    /// within one level above it; the exposure of a bright flat field keeps it below white.
    #[test]
    fn tone_table_rounds_the_knee() {
        let t = tone_table();
        let lookup = |x: f32| t[((x * TONE_STEPS) as i32).clamp(0, TONE_LEN as i32) as usize];
        for i in -100..40000 {
            let x = i as f32 * 0.00731;
            let want = (knee(x).clamp(0.0, 255.0) + 0.5) as u8;
            let got = lookup(x);
            if x < KNEE {
                assert_eq!(got, want, "{x}");
            } else {
                assert!(got.abs_diff(want) <= 1, "{x}: {got} vs {want}");
            }
        }
        assert_eq!(lookup(f32::NAN), 0);
        assert_eq!(lookup(1e9), 255);
        // A light wall exposed ×1.5 (linear 300): shaded at ≈ 247, not clipped.
        let mut buf = Buffers { linear: vec![[200.0; 3]; 64 * 48], ..Default::default() };
        let mut out = Vec::new();
        expose(&mut buf, 64, 48, 1.5, &mut Rng::new(1), &mut out);
        let centre = out[24 * 64 + 32][0];
        assert!((240..=250).contains(&centre), "{centre}");
        assert!(out.iter().all(|p| p[0] < 255 && p[3] == 255));
        // The baseline build gives the same bytes as the dispatched one, on a varied image (NaN
        // and infinities included), of whole 8-pixel groups and not.
        let mut rng = Rng::new(5);
        for (w, h) in [(64u32, 48u32), (61, 45)] {
            buf.linear = (0..w * h).map(|_| [0, 1, 2].map(|_| rng.range(-20.0, 700.0) as f32)).collect();
            buf.linear[7] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
            buf.linear[8] = [3e9, -3e9, 1e20];
            let (mut a, mut b) = (Vec::new(), Vec::new());
            expose(&mut buf, w, h, 1.2, &mut Rng::new(2), &mut a);
            expose_impl::<false>(&mut buf, w, h, 1.2, &mut Rng::new(2), &mut b);
            assert!(a == b && a.iter().any(|p| p[0] == 255) && a.iter().any(|p| p[1] == 0));
            // NaN and −∞ give black, values beyond `as i32` saturate as `as` does.
            assert_eq!((a[7][0], a[7][2], a[8]), (0, 0, [255, 0, 255, 255]));
        }
    }

    /// The noise of [`expose`] follows its law: on a flat frame the residuals (output − the
    /// vignetted level) have the variance `σ(v)² + 1/12` (the rounding to a level), with
    /// `σ(v) = iso·(0.6 + 0.12·√v)`, `iso = 1` on a bright frame and [`ISO_MAX`] on a dim one
    /// (a negative control: the dim frame's residuals are far above the base law's).
    #[test]
    fn sensor_noise_follows_the_iso_law() {
        let (w, h) = (96u32, 64u32);
        let (cx, cy) = (w as f64 * 0.5, h as f64 * 0.5);
        for (level, gain, iso) in [(150.0f32, 1.0f32, 1.0f64), (40.0, 1.0, ISO_MAX as f64), (80.0, 1.05, 0.0)]
        {
            let mean = level as f64 * gain as f64;
            let iso = if iso > 0.0 { iso } else { (ISO_LEVEL as f64 / mean).powf(ISO_POWER as f64) };
            let mut buf = Buffers { linear: vec![[level; 3]; (w * h) as usize], ..Default::default() };
            let mut out = Vec::new();
            expose(&mut buf, w, h, gain, &mut Rng::new(11), &mut out);
            let (mut ratio, mut base) = (0.0, 0.0);
            for (i, p) in out.iter().enumerate() {
                let (x, y) = ((i % w as usize) as f64, (i / w as usize) as f64);
                let r2 = ((x - cx).powi(2) + (y - cy).powi(2)) / (cx * cx + cy * cy);
                let v = mean * (1.0 - 0.25 * r2);
                let s = 0.6 + 0.12 * v.sqrt();
                for &c in &p[..3] {
                    let d = (c as f64 - knee(v as f32) as f64).powi(2);
                    ratio += d / ((iso * s).powi(2) + 1.0 / 12.0);
                    base += d / (s * s + 1.0 / 12.0);
                }
            }
            let n = 3.0 * out.len() as f64;
            let (ratio, base) = (ratio / n, base / n);
            assert!((ratio - 1.0).abs() < 0.05, "level {level}: residual variance {ratio} of the law's");
            if iso > 2.0 {
                assert!(base > 4.0, "level {level}: a dim frame is noisier than the base law ({base})");
            }
        }
    }

    #[test]
    fn normal_table_is_standard_normal() {
        let t = normal_table();
        let mean = t.iter().map(|&v| v as f64).sum::<f64>() / 4096.0;
        let var = t.iter().map(|&v| (v as f64).powi(2)).sum::<f64>() / 4096.0;
        assert!(mean.abs() < 1e-6, "{mean}");
        assert!((var - 1.0).abs() < 0.01, "{var}");
        assert!(
            (t[2048] - 0.000306).abs() < 1e-4 && (t[4095] - 3.668).abs() < 0.01,
            "{} {}",
            t[2048],
            t[4095]
        );
    }
}
