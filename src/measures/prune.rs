//! Exact pose novelty η by lower-bound pruning (docs/measures.md#frame-difficulty (§7),
//! docs/scale.md): the same value, bit for bit, as the brute force
//! [`crate::measures::cpu::pose_novelty_f32`], with far fewer pixel evaluations.
//!
//! Every pixel error `e(u)` is in `[0, 1]`, so the sum of `e` over any subset of a candidate's
//! pixels is a lower bound on the candidate's full sum, hence (divided by the valid count, which
//! does not depend on the pose in non-strict DCRE) on its DCRE. The search:
//!
//! 1. lays the valid pixels out in a **stride-interleaved order**: [`PASSES`] passes, each the
//!    pixels of one offset `(dy, dx)` of a `STRIDE × STRIDE` grid, offsets in bit-reversed order,
//!    so every pass is an even sparse sample of the image;
//! 2. ranks all candidates by pass 0 alone (the cheap sparse ranking, 1/256 of the pixels);
//! 3. seeds the best sum with the full brute-force sum of the [`SEEDS`] best-ranked candidates
//!    and of the caller's hint (the previous frame's winner: consecutive frames are millimetres
//!    apart);
//! 4. visits every other candidate pass by pass and drops it as soon as its partial sum, shrunk by
//!    the f32 rounding margin of both summations ([`Bound`]), exceeds the best sum; a candidate
//!    that survives all passes gets its full sum from the brute force's own kernel
//!    ([`fast::sum_metres`]) and may become the best.
//!
//! The winner's value is therefore computed exactly as the brute force computes it, and no
//! candidate whose brute-force sum could be below the best is ever dropped: the minimum is the
//! brute force's, bit for bit (`tests/measures_novelty.rs`, with negative controls here).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use rayon::prelude::*;

use crate::camera::{Intrinsics, Pose};
use crate::image::DepthImage;
use crate::measures::fast::{self, pixel_error_f32, row_base, Rows, Simd};

/// The grid of the interleaved order: pass `p` holds the pixels with `r ≡ dy`, `c ≡ dx (mod 16)`.
const STRIDE: usize = 16;
/// Passes of the interleaved order (`STRIDE²`).
pub(crate) const PASSES: usize = STRIDE * STRIDE;
/// Candidates seeded with their full value after the sparse ranking (besides the hint).
pub(crate) const SEEDS: usize = 4;
/// f32 lanes of a pass sum (so that the loop vectorizes), as in `fast.rs`.
const LANES: usize = 16;
/// Unit roundoff of f32 and f64.
const U32: f64 = f32::EPSILON as f64 / 2.0;
const U64: f64 = f64::EPSILON / 2.0;

/// The result of [`crate::measures::PoseNovelty::search`]: η, its winner and its cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoveltySearch {
    /// η in pixels: `min_j DCRE(D, P, P'_j) · √(w²+h²)`, bit-identical to
    /// [`crate::measures::cpu::pose_novelty_f32`]. `f64::INFINITY` when there are no training
    /// poses or the depth has no valid pixel.
    pub eta: f64,
    /// Index in the training poses of a pose attaining the minimum (the lowest such index among
    /// those fully evaluated); pass it as the next frame's hint.
    pub best: Option<usize>,
    /// Pixels the search evaluated `e(u)` at (a full evaluation counts `w·h`, as the brute
    /// force's kernel visits every pixel).
    pub pixel_evaluations: u64,
    /// Pixels the brute force evaluates: `w·h` per training pose.
    pub brute_force_evaluations: u64,
}

/// The valid pixels (`z ≠ 0`, as the kernel counts them) in the stride-interleaved order,
/// structure of arrays, with the end of each pass.
struct Interleaved {
    col: Vec<f32>,
    row: Vec<f32>,
    z: Vec<f32>,
    ends: [usize; PASSES],
}

fn bit_reverse4(x: usize) -> usize {
    ((x & 1) << 3) | ((x & 2) << 1) | ((x & 4) >> 1) | ((x & 8) >> 3)
}

/// The offset `(dy, dx)` of pass `p`: `(a, a ⊕ b)` for `p = a + 16·b`, both bit-reversed, so that
/// passes 0, 1, 2 … fall at offsets (0,0), (8,8), (4,4), (12,12) … along the diagonal first and
/// every prefix of passes is spread over the grid.
fn pass_offset(p: usize) -> (usize, usize) {
    let (a, b) = (p % STRIDE, p / STRIDE);
    (bit_reverse4(a), bit_reverse4(a ^ b))
}

impl Interleaved {
    fn new(depth: &DepthImage) -> Interleaved {
        let (w, h) = (depth.width as usize, depth.height as usize);
        let n = depth.data.iter().filter(|&&z| z != 0.0).count();
        let (mut col, mut row, mut z) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        let mut ends = [0; PASSES];
        for (p, end) in ends.iter_mut().enumerate() {
            let (dy, dx) = pass_offset(p);
            for r in (dy..h).step_by(STRIDE) {
                let line = &depth.data[r * w..(r + 1) * w];
                for c in (dx..w).step_by(STRIDE) {
                    let v = line[c];
                    if v != 0.0 {
                        col.push(c as f32);
                        row.push(r as f32);
                        z.push(v);
                    }
                }
            }
            *end = z.len();
        }
        debug_assert_eq!(z.len(), n);
        Interleaved { col, row, z, ends }
    }

    fn pass(&self, p: usize) -> std::ops::Range<usize> {
        (if p == 0 { 0 } else { self.ends[p - 1] })..self.ends[p]
    }

    fn longest_pass(&self) -> usize {
        (0..PASSES).map(|p| self.pass(p).len()).max().unwrap_or(0)
    }
}

/// Sum of `e(u)` over `range` of the interleaved pixels: f32 in [`LANES`] lanes, lanes added in
/// f32, the same per-pixel arithmetic as the brute force's kernel (`pixel_error_f32` with the
/// row's `row_base`), so each `e(u)` has the same bits.
#[inline(always)]
fn range_sum_generic(px: &Interleaved, range: std::ops::Range<usize>, m: &Rows, inv_diag: f32) -> f32 {
    let (col, row, z) = (&px.col[range.clone()], &px.row[range.clone()], &px.z[range]);
    let mut sum = [0.0f32; LANES];
    let n = z.len() / LANES * LANES;
    for i in (0..n).step_by(LANES) {
        for l in 0..LANES {
            let (cf, rf) = (col[i + l], row[i + l]);
            sum[l] += pixel_error_f32(m, &row_base(m, rf), cf, rf, z[i + l], inv_diag, false);
        }
    }
    for i in n..z.len() {
        let (cf, rf) = (col[i], row[i]);
        sum[i - n] += pixel_error_f32(m, &row_base(m, rf), cf, rf, z[i], inv_diag, false);
    }
    sum.iter().sum()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn range_sum_avx2(px: &Interleaved, range: std::ops::Range<usize>, m: &Rows, inv_diag: f32) -> f32 {
    range_sum_generic(px, range, m, inv_diag)
}

fn range_sum(px: &Interleaved, range: std::ops::Range<usize>, m: &Rows, inv_diag: f32) -> f32 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { range_sum_avx2(px, range, m, inv_diag) };
    }
    range_sum_generic(px, range, m, inv_diag)
}

/// The factor that turns a computed partial sum into a certain lower bound on the brute force's
/// computed full sum.
///
/// With `E` the exact sum of all `e(u)` of a candidate, `P ≤ E` the exact sum over a subset, the
/// brute force computes `S ≥ E·(1 − γ_b)` (f32 lanes of at most `⌈w/16⌉ + 1` terms, 16 lanes added
/// in f32, rows added in f64) and this search computes `P̃ ≤ P·(1 + γ_s)` (f32 lanes of at most
/// `⌈pass/16⌉ + 1` terms, 16 lanes added in f32, passes added in f64). Hence
/// `S ≥ P̃·(1 − γ_b)/(1 + γ_s)`; the factor takes twice the margin, which also covers the rounding
/// of the product itself. `γ_m = m·u/(1 − m·u)` (Higham, Accuracy and Stability, §4.2).
#[derive(Clone, Copy, Debug)]
struct Bound {
    factor: f64,
}

impl Bound {
    fn new(width: usize, height: usize, longest_pass: usize) -> Bound {
        let gamma = |m: usize, u: f64| {
            let mu = m as f64 * u;
            mu / (1.0 - mu)
        };
        let brute = gamma(width.div_ceil(LANES) + 1 + LANES, U32) + gamma(height + 1, U64);
        let search = gamma(longest_pass.div_ceil(LANES) + 1 + LANES, U32) + gamma(PASSES + 1, U64);
        Bound { factor: 1.0 - 2.0 * (brute + search) }
    }

    /// A lower bound on the brute force's computed sum of a candidate whose partial sum is `partial`.
    fn lower(self, partial: f64) -> f64 {
        partial * self.factor
    }
}

/// The brute force's own full sum of `e(u)` for one candidate: [`fast::sum_metres`] as
/// [`fast::dcre_metres_serial`] calls it.
fn full_sum(depth: &DepthImage, m: &Rows, inv_diag: f32) -> f64 {
    fast::sum_metres(&depth.data, depth.width.max(1) as usize, 0, m, inv_diag, false, Simd::Auto).0
}

/// Exact η with lower-bound pruning (see the module text), on the current rayon pool. `hint`: a
/// training pose likely to be close (the previous frame's [`NoveltySearch::best`]); ignored when
/// out of range. The depth's size must match `k`.
pub(crate) fn pose_novelty_pruned(
    depth: &DepthImage,
    k: &Intrinsics,
    gt: &Pose,
    train: &[Pose],
    hint: Option<usize>,
) -> NoveltySearch {
    search(depth, k, gt, train, hint, SEEDS, None)
}

/// [`pose_novelty_pruned`] with `seeds` seeds besides the hint (at least one seed in all) and,
/// for negative controls only, the bound's factor replaced by `factor`.
fn search(
    depth: &DepthImage,
    k: &Intrinsics,
    gt: &Pose,
    train: &[Pose],
    hint: Option<usize>,
    seeds: usize,
    factor: Option<f64>,
) -> NoveltySearch {
    assert!(
        depth.width == k.width && depth.height == k.height,
        "image is {}×{} but the intrinsics are {}×{}",
        depth.width,
        depth.height,
        k.width,
        k.height
    );
    let frame = depth.width as u64 * depth.height as u64;
    let brute_force_evaluations = frame * train.len() as u64;
    let px = Interleaved::new(depth);
    let valid = px.z.len();
    if valid == 0 || train.is_empty() {
        return NoveltySearch {
            eta: f64::INFINITY,
            best: None,
            pixel_evaluations: 0,
            brute_force_evaluations,
        };
    }
    let mut bound = Bound::new(depth.width as usize, depth.height as usize, px.longest_pass());
    if let Some(f) = factor {
        bound.factor = f;
    }
    let inv_diag = (1.0 / k.diagonal()) as f32;
    let rows: Vec<Rows> = train.iter().map(|p| fast::dcre_rows(k, gt, p)).collect();
    let evaluations = AtomicU64::new(0);

    // 2. The sparse ranking: pass 0 of every candidate.
    let pass0 = px.pass(0);
    let mut ranked: Vec<(f64, usize)> = rows
        .par_iter()
        .enumerate()
        .map(|(j, m)| (range_sum(&px, pass0.clone(), m, inv_diag) as f64, j))
        .collect();
    evaluations.fetch_add(pass0.len() as u64 * train.len() as u64, Ordering::Relaxed);
    let partial0: Vec<f64> = ranked.iter().map(|&(s, _)| s).collect();
    ranked.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));

    // 3. The seeds' full sums, with the brute force's kernel.
    let hint = hint.filter(|&h| h < train.len());
    let take = if hint.is_none() { seeds.max(1) } else { seeds };
    let mut seeds: Vec<usize> = ranked.iter().take(take).map(|&(_, j)| j).collect();
    if let Some(h) = hint.filter(|h| !seeds.contains(h)) {
        seeds.push(h);
    }
    let (best_sum, best_j) = seeds
        .par_iter()
        .map(|&j| (full_sum(depth, &rows[j], inv_diag), j))
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .expect("at least one seed");
    evaluations.fetch_add(frame * seeds.len() as u64, Ordering::Relaxed);
    // Sums are ≥ 0, so their bits order as the values do.
    let best_bits = AtomicU64::new(best_sum.to_bits());
    let winner = Mutex::new((best_sum, best_j));

    // 4. Everyone else, best-ranked first, pass by pass.
    ranked.par_iter().filter(|(_, j)| !seeds.contains(j)).for_each(|&(_, j)| {
        let m = &rows[j];
        let mut partial = partial0[j];
        let mut visited = 0u64;
        let mut pruned = bound.lower(partial) > f64::from_bits(best_bits.load(Ordering::Relaxed));
        let mut p = 1;
        while !pruned && p < PASSES {
            let range = px.pass(p);
            visited += range.len() as u64;
            partial += range_sum(&px, range, m, inv_diag) as f64;
            pruned = bound.lower(partial) > f64::from_bits(best_bits.load(Ordering::Relaxed));
            p += 1;
        }
        if !pruned {
            let s = full_sum(depth, m, inv_diag);
            visited += frame;
            best_bits.fetch_min(s.to_bits(), Ordering::Relaxed);
            let mut w = winner.lock().expect("no panic while held");
            if (s, j) < *w {
                *w = (s, j);
            }
        }
        evaluations.fetch_add(visited, Ordering::Relaxed);
    });
    let (s, j) = winner.into_inner().expect("no panic while held");
    NoveltySearch {
        eta: s / valid as f64 * k.diagonal(),
        best: Some(j),
        pixel_evaluations: evaluations.into_inner(),
        brute_force_evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measures::cpu;
    use glam::{DQuat, DVec3};

    use crate::synth::Rng;

    /// A wavy surface 1–4 m away with 10% holes.
    fn depth(w: u32, h: u32, seed: u64) -> DepthImage {
        let mut x = Rng::new(seed);
        let data = (0..w * h)
            .map(|i| {
                let (c, r) = ((i % w) as f64, (i / w) as f64);
                if x.f64() < 0.1 {
                    0.0
                } else {
                    (2.0 + (c * 0.05).sin() + 0.8 * (r * 0.03).cos()) as f32
                }
            })
            .collect();
        DepthImage::from_vec(w, h, data)
    }

    fn around(gt: &Pose, n: usize, spread: f64, seed: u64) -> Vec<Pose> {
        let mut x = Rng::new(seed);
        (0..n)
            .map(|_| {
                let mut v = || (x.f64() - 0.5) * 2.0 * spread;
                let q = DQuat::from_euler(glam::EulerRot::XYZ, v(), v(), v());
                let t = DVec3::new(v(), v(), v());
                gt.transformed(glam::DMat4::from_rotation_translation(q, t))
            })
            .collect()
    }

    #[test]
    fn pass_offsets_cover_the_grid_once() {
        let mut seen = [[false; STRIDE]; STRIDE];
        for p in 0..PASSES {
            let (dy, dx) = pass_offset(p);
            assert!(!seen[dy][dx], "pass {p} repeats ({dy}, {dx})");
            seen[dy][dx] = true;
        }
        assert_eq!(pass_offset(0), (0, 0));
        assert_eq!(pass_offset(1), (8, 8));
    }

    #[test]
    fn interleaved_holds_every_valid_pixel_once() {
        let d = depth(37, 23, 5);
        let px = Interleaved::new(&d);
        let mut seen = vec![false; d.data.len()];
        for i in 0..px.z.len() {
            let at = px.row[i] as usize * 37 + px.col[i] as usize;
            assert!(!seen[at]);
            seen[at] = true;
            assert_eq!(px.z[i].to_bits(), d.data[at].to_bits());
        }
        assert_eq!(seen.iter().filter(|&&s| s).count(), d.data.iter().filter(|&&z| z != 0.0).count());
    }

    #[test]
    fn equals_the_brute_force_bit_for_bit() {
        let k = Intrinsics::new(120.0, 121.0, 67.3, 59.6, 135, 120);
        let gt = Pose::from_quat_translation(DQuat::from_rotation_y(0.3), DVec3::new(0.2, -0.1, 0.4));
        let d = depth(135, 120, 9);
        for (n, spread, seed) in [(1usize, 0.1, 1u64), (7, 0.05, 2), (300, 0.2, 3), (300, 1.5, 4)] {
            let train = around(&gt, n, spread, seed);
            let brute = cpu::pose_novelty_f32(&d, &k, &gt, &train);
            for hint in [None, Some(0), Some(n - 1), Some(n + 5)] {
                let s = pose_novelty_pruned(&d, &k, &gt, &train, hint);
                assert_eq!(
                    s.eta.to_bits(),
                    brute.to_bits(),
                    "{n} poses spread {spread}: {} vs {brute}",
                    s.eta
                );
                let j = s.best.unwrap();
                let own = fast::dcre_metres_serial(&d, &k, &gt, &train[j], false).unwrap() * k.diagonal();
                assert_eq!(own.to_bits(), brute.to_bits(), "the winner's own value");
                assert!(s.pixel_evaluations <= s.brute_force_evaluations + 5 * 135 * 120);
            }
        }
    }

    /// Seeded only with the worst candidate, the search still finds the minimum through the bound;
    /// negative control: a bound that is not one (partial sums inflated 50×) prunes the true
    /// minimum, and the comparison sees a different value.
    #[test]
    fn a_wrong_bound_is_caught() {
        let k = Intrinsics::new(120.0, 121.0, 67.3, 59.6, 135, 120);
        let gt = Pose::IDENTITY;
        let d = depth(135, 120, 3);
        let train = around(&gt, 200, 0.05, 11);
        let brute = cpu::pose_novelty_f32(&d, &k, &gt, &train);
        let worst = (0..train.len())
            .max_by(|&a, &b| {
                let e = |j: usize| fast::dcre_metres_serial(&d, &k, &gt, &train[j], false).unwrap();
                e(a).total_cmp(&e(b))
            })
            .unwrap();
        let right = search(&d, &k, &gt, &train, Some(worst), 0, None);
        assert_eq!(right.eta.to_bits(), brute.to_bits());
        let wrong = search(&d, &k, &gt, &train, Some(worst), 0, Some(50.0));
        assert_ne!(wrong.eta.to_bits(), brute.to_bits(), "an inflated bound should lose the minimum");
        assert!(wrong.eta > brute);
    }

    #[test]
    fn empty_inputs() {
        let k = Intrinsics::new(10.0, 10.0, 2.0, 2.0, 4, 4);
        let d = DepthImage::filled(4, 4, 0.0);
        assert_eq!(pose_novelty_pruned(&d, &k, &Pose::IDENTITY, &[Pose::IDENTITY], None).eta, f64::INFINITY);
        let d = DepthImage::filled(4, 4, 1.0);
        let s = pose_novelty_pruned(&d, &k, &Pose::IDENTITY, &[], None);
        assert_eq!((s.eta, s.best), (f64::INFINITY, None));
        let s = pose_novelty_pruned(&d, &k, &Pose::IDENTITY, &[Pose::IDENTITY], None);
        assert_eq!((s.eta, s.best), (0.0, Some(0)));
    }
}
