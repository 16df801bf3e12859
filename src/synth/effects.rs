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
    let src: Vec<f32> = color.data.iter().flat_map(|p| [p[0] as f32, p[1] as f32, p[2] as f32]).collect();
    let mut out: Vec<[f32; 3]> = src.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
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
                    for &(ox, oy) in &offsets {
                        let (fx, fy) = (ox - ox.floor(), oy - oy.floor());
                        let x0 = (tx as isize + ox.floor() as isize) as usize;
                        let y0 = (r as isize + oy.floor() as isize) as usize;
                        let top = &src[3 * (y0 * w + x0)..3 * (y0 * w + x0 + tw + 1)];
                        let bot = &src[3 * ((y0 + 1) * w + x0)..3 * ((y0 + 1) * w + x0 + tw + 1)];
                        for i in 0..3 * tw {
                            let t = top[i] + (top[i + 3] - top[i]) * fx;
                            let b = bot[i] + (bot[i + 3] - bot[i]) * fx;
                            acc[i] += t + (b - t) * fy;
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
pub(crate) const OPTICS_SPREAD: f64 = 0.45;

/// The camera's optics and image processing: a separable Gaussian blur of standard deviation
/// `sigma` pixels (lens, demosaicing and the phone's denoising soften real frames; without it
/// the procedural textures would be far sharper than RIO10's, whose median variance of the
/// Laplacian is 20). In place, clamped at the borders.
pub(crate) fn optics(img: &mut [[f32; 3]], w: usize, h: usize, sigma: f32) {
    if sigma <= 0.0 {
        return;
    }
    let r = (2.5 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    let mut tmp = vec![[0.0f32; 3]; img.len()];
    for y in 0..h {
        let row = &img[y * w..(y + 1) * w];
        for x in 0..w {
            let mut a = [0.0f32; 3];
            for (j, kv) in k.iter().enumerate() {
                let xx = (x as isize + j as isize - r).clamp(0, w as isize - 1) as usize;
                for c in 0..3 {
                    a[c] += kv * row[xx][c];
                }
            }
            tmp[y * w + x] = a;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let mut a = [0.0f32; 3];
            for (j, kv) in k.iter().enumerate() {
                let yy = (y as isize + j as isize - r).clamp(0, h as isize - 1) as usize;
                for c in 0..3 {
                    a[c] += kv * tmp[yy * w + x][c];
                }
            }
            img[y * w + x] = a;
        }
    }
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
    let data = linear
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (c, r) = ((i as u32 % w) as f32, (i as u32 / w) as f32);
            let r2 = ((c - cx).powi(2) + (r - cy).powi(2)) / r2max;
            let g = gain * (1.0 - 0.25 * r2);
            let bits = rng.next_u64();
            let mut out = [0u8, 0, 0, 255];
            for k in 0..3 {
                let v = p[k] * g;
                let sigma = 0.6 + 0.12 * v.max(0.0).sqrt();
                let z = table[((bits >> (16 * k)) & 0xFFF) as usize];
                // Clamped first, so `+ 0.5` and truncation round like `round()` (no libm call).
                out[k] = ((v + sigma * z).clamp(0.0, 255.0) + 0.5) as u8;
            }
            out
        })
        .collect();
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
        let mut x = 7u64;
        let color = Image::from_vec(
            w,
            h,
            (0..w * h)
                .map(|_| {
                    x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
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
