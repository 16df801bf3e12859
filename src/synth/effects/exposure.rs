//! Auto-exposure, the tone curve, ISO gain and sensor noise, with an AVX2 twin.

use relocbench_rng::Rng;

use super::Buffers;

/// 4096 standard-normal quantiles, `Φ⁻¹((i + 0.5) / 4096)`, for fast per-pixel noise.
pub(super) fn normal_table() -> &'static [f32; 4096] {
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
pub(super) const TONE_STEPS: f32 = 16.0;
/// Entries of [`tone_table`]: inputs up to 1024 levels (above, the output is 255).
pub(super) const TONE_LEN: usize = 1024 * TONE_STEPS as usize;

/// `round(knee(x))` as a byte for `x` on a grid of 1/16 level: entry `i` holds the value for
/// `x = (i + ½)/16`, and a last entry 255 stands for every input from 1024 up. Below the knee this is exactly `round(clamp(x, 0, 255))` for every `x` of
/// the cell (the rounding boundaries `j + ½` are multiples of 1/16); above it the cell's middle
/// stands for the cell (at most 1/32 level of input off, where the curve's slope is below 1).
pub(super) fn tone_table() -> &'static [u8; TONE_LEN + 1] {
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
pub(super) fn iso_gain(linear: &[[f32; 3]], gain: f32) -> f32 {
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
pub(super) fn expose_avx2(
    buf: &mut Buffers,
    w: u32,
    h: u32,
    gain: f32,
    rng: &mut Rng,
    out: &mut Vec<[u8; 4]>,
) {
    expose_impl::<true>(buf, w, h, gain, rng, out)
}

/// [`expose`] per row: the per-pixel gains (vector loop over the frame's column terms), the
/// noise samples (table lookups), then the arithmetic and the tone-table lookups (8 pixels at a
/// time in AVX2 registers where `AVX2`, else through an index row; the same bits).
#[inline(always)]
pub(super) fn expose_impl<const AVX2: bool>(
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
pub(super) fn tone_index(v: f32, sigma: f32, z: f32) -> u32 {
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
pub(super) unsafe fn expose_row_avx2(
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
