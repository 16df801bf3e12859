//! Camera effects on the rendered colour (depth and instance renders stay exact): motion blur from
//! the true per-pixel motion, auto-exposure changes, vignetting and sensor noise.

use crate::camera::{Intrinsics, Pose};
use crate::image::{ColorImage, DepthImage, Image};
use crate::synth::rng::Rng;

/// Per-frame exposure gains of a sequence: a slow random walk around a per-sequence level with
/// occasional auto-exposure jumps that decay over ~10 frames.
pub fn exposures(rng: &mut Rng, n: usize) -> Vec<f32> {
    let base = rng.range(0.85, 1.15);
    let mut walk = 0.0f64;
    let mut jump = 0.0f64;
    (0..n)
        .map(|_| {
            walk = (walk + rng.normal() * 0.015).clamp(-0.2, 0.2);
            jump *= 0.8;
            if rng.chance(0.03) {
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
    let (x0, y0) = (x.floor() as i32, y.floor() as i32);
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

/// Motion blur: each pixel averages the image along its own motion during the exposure
/// (30% of the interval, centred on the frame), `s = 0.15 (u_next − u_prev)`, at most 30 px, where `u_prev`, `u_next` are the pixel's surface point (from the exact
/// depth) projected into the neighbouring frames. Pixels moving less than a pixel are unchanged.
/// Returns the blurred image and the mean blur length in pixels.
pub fn motion_blur(
    color: &ColorImage,
    depth: &DepthImage,
    k: &Intrinsics,
    pose: &Pose,
    prev: &Pose,
    next: &Pose,
) -> (Vec<[f32; 3]>, f64) {
    let (w, h) = (color.width, color.height);
    let to_prev = prev.camera_from_world() * pose.world_from_camera;
    let to_next = next.camera_from_world() * pose.world_from_camera;
    let mut valid: Vec<f32> = depth.data.iter().copied().filter(|z| *z > 0.0).collect();
    let fallback = if valid.is_empty() {
        2.0
    } else {
        let mid = valid.len() / 2;
        *valid.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
    };
    let mut out = vec![[0.0f32; 3]; color.len()];
    let mut total = 0.0f64;
    for r in 0..h {
        for c in 0..w {
            let i = (r * w + c) as usize;
            let z = if depth.data[i] > 0.0 { depth.data[i] } else { fallback } as f64;
            let x = k.back_project(c as f64, r as f64, z);
            let a = to_prev.transform_point3(x);
            let b = to_next.transform_point3(x);
            let (s_x, s_y) = if a.z > 0.05 && b.z > 0.05 {
                let (ua, va) = k.project(a);
                let (ub, vb) = k.project(b);
                (0.15 * (ub - ua), 0.15 * (vb - va))
            } else {
                (0.0, 0.0)
            };
            let len = s_x.hypot(s_y).min(30.0);
            total += len;
            if len < 1.0 {
                let p = color.data[i];
                out[i] = [p[0] as f32, p[1] as f32, p[2] as f32];
                continue;
            }
            let n = len.ceil() as usize + 1;
            let scale = len / s_x.hypot(s_y);
            let (dx, dy) = ((s_x * scale) as f32, (s_y * scale) as f32);
            let mut acc = [0.0f32; 3];
            for j in 0..n {
                let t = j as f32 / (n - 1) as f32 - 0.5;
                let p = sample(color, c as f32 + dx * t, r as f32 + dy * t);
                for k in 0..3 {
                    acc[k] += p[k];
                }
            }
            out[i] = acc.map(|v| v / n as f32);
        }
    }
    (out, total / color.len().max(1) as f64)
}

/// 4096 standard-normal quantiles, `Φ⁻¹((i + 0.5) / 4096)`, for fast per-pixel noise.
fn normal_table() -> &'static [f32; 4096] {
    static T: std::sync::OnceLock<Box<[f32; 4096]>> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        // Invert the CDF by bisection on erf-free Φ via the error function series (f64).
        fn phi(x: f64) -> f64 {
            // Abramowitz–Stegun 7.1.26-quality is not enough at the tails; use a continued
            // integration of the density instead (Simpson, 2000 steps from 0).
            let n = 2000;
            let h = x / n as f64;
            let f = |t: f64| (-0.5 * t * t).exp();
            let mut s = f(0.0) + f(x);
            for i in 1..n {
                s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
            }
            0.5 + s * h / 3.0 / (2.0 * std::f64::consts::PI).sqrt()
        }
        let mut t = Box::new([0.0f32; 4096]);
        for (i, v) in t.iter_mut().enumerate() {
            let p = (i as f64 + 0.5) / 4096.0;
            let (mut lo, mut hi) = (-6.0, 6.0);
            for _ in 0..50 {
                let mid = 0.5 * (lo + hi);
                if phi(mid) < p {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            *v = (0.5 * (lo + hi)) as f32;
        }
        t
    })
}

/// Exposure gain, vignetting (`1 − 0.25·r²`, r = distance from the centre over the half
/// diagonal) and sensor noise (Gaussian read noise σ = 1.5 levels plus shot noise
/// σ = 0.35·√value; normals from a 4096-quantile table, 4 per random `u64`), quantised to RGBA8.
pub fn expose(linear: &[[f32; 3]], w: u32, h: u32, gain: f32, rng: &mut Rng) -> ColorImage {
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
                let sigma = 1.5 + 0.35 * v.max(0.0).sqrt();
                let z = table[((bits >> (16 * k)) & 0xFFF) as usize];
                out[k] = (v + sigma * z).round().clamp(0.0, 255.0) as u8;
            }
            out
        })
        .collect();
    Image::from_vec(w, h, data)
}

#[cfg(test)]
mod tests {
    use super::*;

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
