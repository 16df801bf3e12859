//! The camera's optics: a separable Gaussian blur of the linear image, with an AVX2 twin.

use super::Buffers;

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
pub(super) fn optics_avx2(buf: &mut Buffers, w: usize, h: usize, sigma: f32) {
    optics_impl(buf, w, h, sigma)
}

#[inline(always)]
pub(super) fn optics_impl(buf: &mut Buffers, w: usize, h: usize, sigma: f32) {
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
pub(super) fn weighted_rows(out: &mut [f32], k: &[f32], rows: &[&[f32]]) {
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
pub(super) fn gaussian(sigma: f32) -> Vec<f32> {
    let r = (2.5 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    k
}
