//! Random ferns (Glocker et al., "Real-time RGB-D camera relocalization via randomized ferns",
//! TVCG 2015): the frame encoding and the keyframe database with block-Hamming retrieval.

use relocbench::{ColorImage, DepthImage, Pose};

use crate::rng::SplitMix64;

/// One fern: a pixel of the code image and a threshold per channel (R, G, B in 0–255, D in
/// metres); its code is 4 bits, bit `c` set when channel `c` is at least its threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fern {
    /// Column in the code image.
    pub x: u32,
    /// Row in the code image.
    pub y: u32,
    /// Thresholds on R, G, B (0–255) and D (metres).
    pub thresholds: [f32; 4],
}

/// A frame's code: one 4-bit value per fern.
pub type FernCode = Vec<u8>;

/// Encodes frames: downsample to the code size, Gaussian blur, evaluate the ferns.
#[derive(Clone, Debug, PartialEq)]
pub struct FernEncoder {
    /// Code image width.
    pub width: u32,
    /// Code image height.
    pub height: u32,
    /// Gaussian blur σ at the code size (pixels).
    pub sigma: f64,
    /// The ferns.
    pub ferns: Vec<Fern>,
}

impl FernEncoder {
    /// `n` ferns at uniform random pixels of a `width × height` code image, thresholds uniform in
    /// 0–255 (R, G, B) and in `depth_range` metres (D), drawn from `seed` (same seed, same ferns).
    pub fn new(
        n: usize,
        width: u32,
        height: u32,
        sigma: f64,
        depth_range: (f64, f64),
        seed: u64,
    ) -> FernEncoder {
        let mut rng = SplitMix64::new(seed);
        let ferns = (0..n)
            .map(|_| {
                let x = rng.below(width as u64) as u32;
                let y = rng.below(height as u64) as u32;
                let mut thresholds = [0.0f32; 4];
                for t in &mut thresholds[..3] {
                    *t = (rng.f64() * 255.0) as f32;
                }
                thresholds[3] = (depth_range.0 + rng.f64() * (depth_range.1 - depth_range.0)) as f32;
                Fern { x, y, thresholds }
            })
            .collect();
        FernEncoder { width, height, sigma, ferns }
    }

    /// The code image of a frame: colour (R, G, B) and depth (metres, 0 = none) box-averaged to the
    /// code size (each code pixel the mean of the source pixels it covers; depth over its valid
    /// pixels only), then blurred by a Gaussian of σ [`FernEncoder::sigma`] (depth by normalized
    /// convolution over valid pixels, so holes do not pull it to 0). Four planes, row-major.
    pub fn code_image(&self, color: &ColorImage, depth: &DepthImage) -> [Vec<f32>; 4] {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut planes: [Vec<f32>; 4] = std::array::from_fn(|_| vec![0.0; w * h]);
        let mut weight = vec![0.0f32; w * h];
        let span = |i: usize, n: usize, src: u32| {
            let a = (i as u64 * src as u64 / n as u64) as u32;
            let b = (((i + 1) as u64 * src as u64).div_ceil(n as u64) as u32).max(a + 1);
            a..b.min(src)
        };
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let mut rgb = [0.0f64; 3];
                let mut n = 0.0f64;
                for r in span(y, h, color.height) {
                    for c in span(x, w, color.width) {
                        let p = color.get(c, r);
                        for k in 0..3 {
                            rgb[k] += p[k] as f64;
                        }
                        n += 1.0;
                    }
                }
                for k in 0..3 {
                    planes[k][i] = (rgb[k] / n.max(1.0)) as f32;
                }
                let (mut z, mut nz) = (0.0f64, 0.0f64);
                for r in span(y, h, depth.height) {
                    for c in span(x, w, depth.width) {
                        let d = *depth.get(c, r);
                        if d.is_finite() && d > 0.0 {
                            z += d as f64;
                            nz += 1.0;
                        }
                    }
                }
                if nz > 0.0 {
                    planes[3][i] = (z / nz) as f32;
                    weight[i] = 1.0;
                }
            }
        }
        let kernel = gaussian(self.sigma);
        for plane in planes.iter_mut().take(3) {
            *plane = blur(plane, None, w, h, &kernel);
        }
        planes[3] = blur(&planes[3], Some(&weight), w, h, &kernel);
        planes
    }

    /// The code of a frame ([`FernEncoder::code_image`], then each fern's 4 tests).
    pub fn encode(&self, color: &ColorImage, depth: &DepthImage) -> FernCode {
        let planes = self.code_image(color, depth);
        self.ferns
            .iter()
            .map(|f| {
                let i = (f.y * self.width + f.x) as usize;
                (0..4).fold(0u8, |code, c| code | ((planes[c][i] >= f.thresholds[c]) as u8) << c)
            })
            .collect()
    }
}

/// A normalized Gaussian kernel of σ (radius ⌈3σ⌉); `[1]` for σ ≤ 0.
fn gaussian(sigma: f64) -> Vec<f32> {
    if sigma <= 0.0 {
        return vec![1.0];
    }
    let r = (3.0 * sigma).ceil() as i64;
    let k: Vec<f64> = (-r..=r).map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    let s: f64 = k.iter().sum();
    k.iter().map(|v| (v / s) as f32).collect()
}

/// Separable blur with clamped borders; with `weight`, normalized convolution (`blur(v·w) /
/// blur(w)`, 0 where no weight reaches).
fn blur(v: &[f32], weight: Option<&[f32]>, w: usize, h: usize, kernel: &[f32]) -> Vec<f32> {
    let r = kernel.len() as i64 / 2;
    let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
        let mut out = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0f32;
                for (j, &k) in kernel.iter().enumerate() {
                    let o = j as i64 - r;
                    let (xx, yy) = if horizontal {
                        ((x as i64 + o).clamp(0, w as i64 - 1) as usize, y)
                    } else {
                        (x, (y as i64 + o).clamp(0, h as i64 - 1) as usize)
                    };
                    acc += k * src[yy * w + xx];
                }
                out[y * w + x] = acc;
            }
        }
        out
    };
    match weight {
        None => pass(&pass(v, true), false),
        Some(wt) => {
            let vw: Vec<f32> = v.iter().zip(wt).map(|(a, b)| a * b).collect();
            let num = pass(&pass(&vw, true), false);
            let den = pass(&pass(wt, true), false);
            num.iter().zip(&den).map(|(n, d)| if *d > 1e-6 { n / d } else { 0.0 }).collect()
        }
    }
}

/// The block-Hamming dissimilarity of two codes: the fraction of ferns whose 4-bit codes differ.
pub fn block_hamming(a: &[u8], b: &[u8]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    if a.is_empty() {
        return 0.0;
    }
    a.iter().zip(b).filter(|(x, y)| x != y).count() as f64 / a.len() as f64
}

/// One keyframe: its code, pose and frame id.
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframe {
    /// The frame id (`seqXX_01/frame-NNNNNN`).
    pub id: String,
    /// Its camera-to-world pose.
    pub pose: Pose,
    /// Its fern code.
    pub code: FernCode,
}

/// The keyframe database: every training frame added is a keyframe.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KeyframeDb {
    /// The keyframes in the order added.
    pub keyframes: Vec<Keyframe>,
}

impl KeyframeDb {
    /// Adds a keyframe.
    pub fn add(&mut self, id: String, pose: Pose, code: FernCode) {
        self.keyframes.push(Keyframe { id, pose, code });
    }

    /// The `k` keyframes of least block-Hamming dissimilarity to `code`, `(index, dissimilarity)`,
    /// nearest first; ties go to the keyframe added first.
    pub fn nearest(&self, code: &[u8], k: usize) -> Vec<(usize, f64)> {
        let mut d: Vec<(usize, f64)> =
            self.keyframes.iter().enumerate().map(|(i, kf)| (i, block_hamming(code, &kf.code))).collect();
        d.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        d.truncate(k);
        d
    }
}
