//! Camera effects on the rendered colour (depth and instance renders stay exact): motion blur from
//! the true motion (per 8×8 tile), auto-exposure changes, vignetting and sensor noise.

#[cfg(test)]
use crate::camera::{Intrinsics, Pose};
#[cfg(test)]
use crate::image::ColorImage;
#[cfg(test)]
use crate::image::DepthImage;
use relocbench_rng::Rng;

mod exposure;
mod motion_blur;
mod optics;

pub(crate) use exposure::*;
pub(crate) use motion_blur::*;
pub(crate) use optics::*;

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

#[cfg(test)]
mod tests {
    use super::exposure::*;
    use super::motion_blur::*;
    use super::optics::*;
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
