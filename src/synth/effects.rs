//! Camera effects on the rendered colour (depth and instance renders stay exact): motion blur from
//! the true motion (per 8×8 tile), auto-exposure changes, vignetting and sensor noise.

use crate::camera::{Intrinsics, Pose};
use crate::image::{ColorImage, DepthImage, Image};
use crate::synth::rng::Rng;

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

/// Motion blur: the image is averaged along the motion during the exposure ([`EXPOSURE`] of the
/// frame interval, centred on the frame; `prev`, `next` are the 30 Hz neighbours),
/// `s = EXPOSURE / 2 · (u_next − u_prev)`, at most 16 px, where `u_prev`,
/// `u_next` are a surface point (from the exact depth; pixels without depth use the frame's median
/// depth) projected into the neighbouring frames. The motion is taken per [`BLUR_TILE`]² tile (the
/// mean of `s` over every second pixel of the tile): camera motion makes it smooth, so the tile's
/// `n` bilinear samples (one every ≤ 2 px) share their weights and run as vector loops over the
/// tile's rows. Tiles moving less than a pixel are unchanged. Returns the blurred image and the
/// mean blur length in pixels.
///
/// Measured on the 2-core VM, 540×960, one thread: ≈ 8 ms at a mean blur of 2.5 px; the per-pixel
/// version this replaced took 110 ms (scalar bilinear samples, ≈ 25 ns each).
pub(crate) fn motion_blur(
    color: &ColorImage,
    depth: &DepthImage,
    k: &Intrinsics,
    pose: &Pose,
    prev: &Pose,
    next: &Pose,
) -> (Vec<[f32; 3]>, f64) {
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
    let mut src = vec![0.0f32; 3 * color.data.len()];
    for (d, p) in src.chunks_exact_mut(3).zip(&color.data) {
        d.copy_from_slice(&[p[0] as f32, p[1] as f32, p[2] as f32]);
    }
    let mut out: Vec<[f32; 3]> = color.data.iter().map(|p| [p[0] as f32, p[1] as f32, p[2] as f32]).collect();
    let mut total = 0.0f64;
    let mut acc = [0.0f32; 3 * BLUR_TILE];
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
            if len < 1.0 {
                continue;
            }
            let n = (len * 0.5).ceil() as usize + 2; // a bilinear sample every ≤ 2 px
            let (dx, dy) = (sx * len / raw, sy * len / raw);
            let offsets: Vec<(f32, f32)> = (0..n)
                .map(|j| {
                    let t = j as f32 / (n - 1) as f32 - 0.5;
                    (dx * t, dy * t)
                })
                .collect();
            // Per sample: the integer offset and the four bilinear weights.
            let taps: Vec<(isize, isize, [f32; 4])> = offsets
                .iter()
                .map(|&(ox, oy)| {
                    let (fx0, fy0) = (ox.floor(), oy.floor());
                    let (fx, fy) = (ox - fx0, oy - fy0);
                    let wts = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
                    (fx0 as isize, fy0 as isize, wts)
                })
                .collect();
            // Interior: every sample of the tile (and its bilinear neighbour) inside the image.
            let inside = offsets.iter().all(|&(ox, oy)| {
                let (x0, y0) = (tx as f32 + ox.floor(), ty as f32 + oy.floor());
                x0 >= 0.0
                    && y0 >= 0.0
                    && x0 + tw as f32 + 1.0 <= (w - 1) as f32
                    && y0 + th as f32 + 1.0 <= (h - 1) as f32
            });
            for r in ty..ty + th {
                if inside {
                    let acc = &mut acc[..3 * tw];
                    acc.fill(0.0);
                    let m = 3 * tw;
                    for &(ox, oy, [w00, w01, w10, w11]) in &taps {
                        let x0 = (tx as isize + ox) as usize;
                        let y0 = (r as isize + oy) as usize;
                        let top = 3 * (y0 * w + x0);
                        let bot = top + 3 * w;
                        let (t0, t1) = (&src[top..top + m], &src[top + 3..top + 3 + m]);
                        let (b0, b1) = (&src[bot..bot + m], &src[bot + 3..bot + 3 + m]);
                        for ((((a, &p), &q), &u), &v) in acc.iter_mut().zip(t0).zip(t1).zip(b0).zip(b1) {
                            *a += w00 * p + w01 * q + w10 * u + w11 * v;
                        }
                    }
                    for (c, px) in out[r * w + tx..r * w + tx + tw].iter_mut().enumerate() {
                        *px = [acc[3 * c] / n as f32, acc[3 * c + 1] / n as f32, acc[3 * c + 2] / n as f32];
                    }
                } else {
                    for c in tx..tx + tw {
                        let mut a = [0.0f32; 3];
                        for &(ox, oy) in &offsets {
                            let p = sample(color, c as f32 + ox, r as f32 + oy);
                            for k in 0..3 {
                                a[k] += p[k];
                            }
                        }
                        out[r * w + c] = a.map(|v| v / n as f32);
                    }
                }
            }
        }
    }
    (out, total / color.len().max(1) as f64)
}

/// Median blur of [`optics`] at 540 px width, pixels, and the log-normal spread of its per-frame
/// value (RIO10's variance of the Laplacian spans 7 to 241 between p10 and p90).
pub(crate) const OPTICS_SIGMA: f32 = 0.55;
pub(crate) const OPTICS_SPREAD: f64 = 0.8;

/// The camera's optics and image processing: a separable Gaussian blur of standard deviation
/// `sigma` pixels (lens, demosaicing and the phone's denoising soften real frames; without it
/// the procedural textures would be far sharper than RIO10's, whose median variance of the
/// Laplacian is 20). In place, clamped at the borders.
///
/// Both passes run over whole rows of interleaved RGB floats (the horizontal one as `2r + 1`
/// shifted multiply-adds over the row's interior, the vertical one as multiply-adds of whole
/// rows), which the compiler vectorises: ≈ 4 ms per 540×960 frame at σ = 0.55 px on the 2-core
/// VM, against ≈ 28 ms for the per-pixel loop it replaced (`optics_matches_the_per_pixel_blur`
/// keeps the two equal).
pub(crate) fn optics(img: &mut [[f32; 3]], w: usize, h: usize, sigma: f32) {
    if sigma <= 0.0 || w == 0 || h == 0 {
        return;
    }
    let k = gaussian(sigma);
    let r = k.len() / 2;
    let flat: &mut [f32] = img.as_flattened_mut();
    let row_len = 3 * w;
    let mut tmp = vec![0.0f32; flat.len()];
    // Horizontal: interior columns by shifted row slices, the r columns at each end clamped.
    for (src, dst) in flat.chunks_exact(row_len).zip(tmp.chunks_exact_mut(row_len)) {
        if w > 2 * r {
            let n = 3 * (w - 2 * r);
            let out = &mut dst[3 * r..3 * r + n];
            for (j, &kv) in k.iter().enumerate() {
                for (o, &v) in out.iter_mut().zip(&src[3 * j..3 * j + n]) {
                    *o += kv * v;
                }
            }
        }
        let edge: Vec<usize> = if w > 2 * r { (0..r).chain(w - r..w).collect() } else { (0..w).collect() };
        for x in edge {
            let mut a = [0.0f32; 3];
            for (j, &kv) in k.iter().enumerate() {
                let xx = (x as isize + j as isize - r as isize).clamp(0, w as isize - 1) as usize;
                for c in 0..3 {
                    a[c] += kv * src[3 * xx + c];
                }
            }
            dst[3 * x..3 * x + 3].copy_from_slice(&a);
        }
    }
    // Vertical: each output row a weighted sum of whole rows (clamped at the top and bottom).
    for (y, out) in flat.chunks_exact_mut(row_len).enumerate() {
        out.fill(0.0);
        for (j, &kv) in k.iter().enumerate() {
            let yy = (y as isize + j as isize - r as isize).clamp(0, h as isize - 1) as usize;
            for (o, &v) in out.iter_mut().zip(&tmp[yy * row_len..(yy + 1) * row_len]) {
                *o += kv * v;
            }
        }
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

/// Exposure gain, vignetting (`1 − 0.25·r²`, r = distance from the centre over the half
/// diagonal) and sensor noise after the camera's denoising (Gaussian, σ = 0.4 levels plus
/// 0.08·√value; normals from a 4096-quantile table, 4 per random `u64`), quantised to RGBA8.
///
/// The noise level sets the floor of the variance of the Laplacian (docs/measures.md#frame-difficulty (§7)): white noise of σ
/// per channel gives ≈ 20·(0.67σ)² on the grey image. σ ≈ 1.3 at mid-grey keeps that floor near 15,
/// so plain walls and blurred frames fall under the texture-less threshold (33) as in RIO10;
/// the previous σ ≈ 5.5 put every frame above 90.
pub(crate) fn expose(linear: &[[f32; 3]], w: u32, h: u32, gain: f32, rng: &mut Rng) -> ColorImage {
    let table = normal_table();
    let (cx, cy) = (w as f32 * 0.5, h as f32 * 0.5);
    let r2max = cx * cx + cy * cy;
    let mut data = vec![[0u8, 0, 0, 255]; linear.len()];
    for (r, (row, src)) in
        data.chunks_mut(w.max(1) as usize).zip(linear.chunks(w.max(1) as usize)).enumerate()
    {
        let dy2 = (r as f32 - cy).powi(2);
        for (c, (out, p)) in row.iter_mut().zip(src).enumerate() {
            let r2 = ((c as f32 - cx).powi(2) + dy2) / r2max;
            let g = gain * (1.0 - 0.25 * r2);
            let bits = rng.next_u64();
            for k in 0..3 {
                let v = p[k] * g;
                let sigma = 0.6 + 0.12 * v.max(0.0).sqrt();
                let z = table[((bits >> (16 * k)) & 0xFFF) as usize];
                // Clamped first, so `+ 0.5` and truncation round like `round()` (no libm call).
                out[k] = ((v + sigma * z).clamp(0.0, 255.0) + 0.5) as u8;
            }
        }
    }
    Image::from_vec(w, h, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tile's vector loop samples exactly as the per-pixel bilinear `sample` would, and a
    /// still camera leaves the image unchanged.
    #[test]
    fn tiled_blur_matches_per_pixel_sampling() {
        use glam::DMat4;
        let (w, h) = (64u32, 48u32);
        let k = Intrinsics::new(50.0, 50.0, 31.5, 23.5, w, h);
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
        let (still, len0) = motion_blur(&color, &depth, &k, &pose, &pose, &pose);
        assert_eq!(len0, 0.0);
        assert!(still.iter().zip(&color.data).all(|(a, b)| (0..3).all(|i| a[i] == b[i] as f32)));
        // A pure sideways translation: the same motion at every pixel (plane at constant depth).
        let e = 0.5 * EXPOSURE as f64;
        let (ax, ay) = (0.8 / (e * 50.0 / 2.0), 0.1 / (e * 50.0 / 2.0));
        let prev = pose.transformed(DMat4::from_translation(glam::DVec3::new(-ax / 2.0, 0.0, 0.0)));
        let next = pose.transformed(DMat4::from_translation(glam::DVec3::new(ax / 2.0, ay, 0.0)));
        let (blurred, len) = motion_blur(&color, &depth, &k, &pose, &prev, &next);
        // s = e·f·Δx/z = 0.8 px in x, 0.1 px in y: < 1 px, unchanged.
        assert!((len - 0.8f64.hypot(0.1)).abs() < 1e-3, "{len}");
        // s = (−4, −1) px.
        let (bx, by) = (4.0 / (e * 50.0 / 2.0), 1.0 / (e * 50.0 / 2.0));
        let prev = pose.transformed(DMat4::from_translation(glam::DVec3::new(-bx / 2.0, 0.0, 0.0)));
        let next = pose.transformed(DMat4::from_translation(glam::DVec3::new(bx / 2.0, by, 0.0)));
        let (blurred2, len2) = motion_blur(&color, &depth, &k, &pose, &prev, &next);
        let (sx, sy) = (-4.0f32, -1.0f32);
        assert!((len2 - (sx as f64).hypot(sy as f64)).abs() < 1e-3, "{len2}");
        let n = ((sx.hypot(sy) * 0.5).ceil() as usize) + 2;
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
        assert!(worst < 1e-3, "tiled blur differs from per-pixel sampling by {worst}");
        // Negative control: the blurred image is not the sharp one.
        let diff: f32 =
            blurred2.iter().zip(&color.data).map(|(a, b)| (a[0] - b[0] as f32).abs()).sum::<f32>()
                / (w * h) as f32;
        assert!(diff > 10.0, "{diff}");
        assert!(blurred.iter().zip(&color.data).all(|(a, b)| a[0] == b[0] as f32));
    }

    /// The row-sliced blur equals the per-pixel clamped convolution (f64 reference), on images
    /// narrower and wider than the kernel; the blur is not the identity (negative control).
    #[test]
    fn optics_matches_the_per_pixel_blur() {
        let mut rng = Rng::new(11);
        for (w, h, sigma) in [(37usize, 23usize, 0.55f32), (64, 48, 1.3), (3, 5, 1.0), (9, 1, 2.0)] {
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
            let mut got = img.clone();
            optics(&mut got, w, h, sigma);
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
