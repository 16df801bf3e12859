//! Exact pose novelty η by lower-bound pruning (docs/measures.md#frame-difficulty (§7),
//! docs/scale.md): the same value, bit for bit, as the brute force
//! `novelty::pose_novelty_f32`, with far fewer pixel evaluations. One algorithm with its
//! tests, hence the length.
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
//! brute force's, bit for bit (`tests/suite/measures_novelty.rs`, with negative controls here).
//!
//! [`pose_novelty_pruned_gpu`] is the same search on the shader (`shaders/dcre.wgsl`): passes of
//! interleaved rows, one dispatch of the brute force's own row pass per pass over the candidates
//! still alive ([`gpu_bound_factor`] for its summation).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use rayon::prelude::*;

use crate::camera::{Intrinsics, Pose};
use crate::error::Result;
use crate::image::DepthImage;
use crate::measures::dcre::{Dcre, DepthSource};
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
    /// `novelty::pose_novelty_f32`. `f64::INFINITY` when there are no training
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

/// Sum of `e(u)` over `range` of the interleaved pixels: f32 in [`LANES`] lanes (pixel `i` of the
/// range in lane `i mod LANES`), lanes added in f32, the same per-pixel arithmetic as the brute
/// force's kernel (`pixel_error_f32` with the row's `row_base`), so each `e(u)` has the same bits.
/// Written over fixed-size chunks so that it compiles to one vector loop with no bound checks.
#[inline(always)]
fn range_sum_generic(px: &Interleaved, range: std::ops::Range<usize>, m: &Rows, inv_diag: f32) -> f32 {
    let (col, row, z) = (&px.col[range.clone()], &px.row[range.clone()], &px.z[range]);
    let mut sum = [0.0f32; LANES];
    let (cs, rs, zs) = (col.chunks_exact(LANES), row.chunks_exact(LANES), z.chunks_exact(LANES));
    let (ct, rt, zt) = (cs.remainder(), rs.remainder(), zs.remainder());
    for ((c, r), z) in cs.zip(rs).zip(zs) {
        let (c, r, z): (&[f32; LANES], &[f32; LANES], &[f32; LANES]) =
            (c.try_into().unwrap(), r.try_into().unwrap(), z.try_into().unwrap());
        for l in 0..LANES {
            sum[l] += pixel_error_f32(m, &row_base(m, r[l]), c[l], r[l], z[l], inv_diag, false);
        }
    }
    for (l, ((&c, &r), &z)) in ct.iter().zip(rt).zip(zt).enumerate() {
        sum[l] += pixel_error_f32(m, &row_base(m, r), c, r, z, inv_diag, false);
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

/// Rows of the GPU search's interleaved order: pass `p` holds the rows `r ≡ offset(p) (mod 32)`.
const GPU_STRIDE: u32 = 32;

/// The row offset of GPU pass `p`: `p` bit-reversed in 5 bits (0, 16, 8, 24, 4 …).
fn gpu_pass_offset(p: u32) -> u32 {
    (0..5).fold(0, |acc, b| acc | (((p >> b) & 1) << (4 - b)))
}

/// [`Bound`]'s counterpart for the shader (`shaders/dcre.wgsl`): the factor that turns a sum of
/// row partials into a certain lower bound on the brute force's sum, in DCRE units once divided
/// by the valid count.
///
/// Each row partial `R̃_r` is an f32 sum of at most `w` terms of `e(u) ∈ [0, 1]`, so
/// `|R̃_r − R_r| ≤ γ_w·R_r` (OpFAdd is correctly rounded in Vulkan), with the same per-pixel
/// `e(u)` in every dispatch of the one pipeline. The brute force adds the `h` partials with
/// Kahan in f32 (error ≤ (2u + O(h·u²))·Σ R̃_r ≤ γ_h·Σ R̃_r), then `hi + lo` and `/ n` in f64:
/// `D̃ ≥ E·(1 − γ_w)(1 − γ_h)(1 − u₆₄)²/n`. The search adds the partials of the visited rows in
/// f64: `P̃ ≤ P·(1 + γ_w)(1 + γ₆₄_h)`. The factor takes twice the margin, which also covers the
/// rounding of `P̃·factor/n` itself.
fn gpu_bound_factor(width: u32, height: u32) -> f64 {
    let gamma = |m: u32, u: f64| {
        let mu = m as f64 * u;
        mu / (1.0 - mu)
    };
    let margin = 2.0 * gamma(width + 1, U32) + gamma(height + 2, U32) + gamma(height + 4, U64);
    1.0 - 2.0 * margin
}

/// Exact η on the GPU backend by lower-bound pruning over candidate batches: the same value, bit
/// for bit, as the shader's brute force ([`Dcre::one_depth_many_poses`] over all of `train`).
///
/// Rows in [`GPU_STRIDE`] interleaved passes of the same pipeline ([`Dcre::row_partials`]): pass
/// 0 for every candidate is the sparse ranking; the [`SEEDS`] best-ranked and the hint get the
/// brute force's full value; then pass after pass, only the candidates whose bound
/// ([`gpu_bound_factor`]) is still at most the best value are dispatched; those left after the
/// last pass get the brute force's full value. One dispatch and one readback per pass.
pub(crate) fn pose_novelty_pruned_gpu(
    dcre: &Dcre,
    depth: &DepthImage,
    k: &Intrinsics,
    gt: &Pose,
    train: &[Pose],
    hint: Option<usize>,
) -> Result<NoveltySearch> {
    search_gpu(dcre, depth, k, gt, train, hint, (SEEDS, None))
}

/// [`pose_novelty_pruned_gpu`] with `seeds` seeds besides the hint (at least one in all) and, for
/// negative controls only, the bound's factor replaced by `factor`.
fn search_gpu(
    dcre: &Dcre,
    depth: &DepthImage,
    k: &Intrinsics,
    gt: &Pose,
    train: &[Pose],
    hint: Option<usize>,
    (seeds, factor): (usize, Option<f64>),
) -> Result<NoveltySearch> {
    let src = DepthSource::Image(depth);
    src.check(k, "pose novelty depth")?;
    let (w, h) = (depth.width, depth.height);
    let frame = w as u64 * h as u64;
    let brute_force_evaluations = frame * train.len() as u64;
    let valid = depth.data.iter().filter(|&&z| z != 0.0).count();
    if valid == 0 || train.is_empty() {
        return Ok(NoveltySearch {
            eta: f64::INFINITY,
            best: None,
            pixel_evaluations: 0,
            brute_force_evaluations,
        });
    }
    let factor = factor.unwrap_or_else(|| gpu_bound_factor(w, h));
    let stride = GPU_STRIDE.min(h);
    let offsets: Vec<u32> = (0..GPU_STRIDE).map(gpu_pass_offset).filter(|&o| o < stride).collect();
    let rows_in = |o: u32| (h - o).div_ceil(stride) as usize;
    let mut evaluations = 0u64;

    // The sparse ranking: pass 0 of every candidate.
    let r0 = rows_in(offsets[0]);
    let p0 = dcre.row_partials(src, k, gt, train, stride, offsets[0])?;
    let mut partial: Vec<f64> = p0.chunks_exact(r0).map(|c| c.iter().map(|&v| v as f64).sum()).collect();
    evaluations += (r0 as u64 * w as u64) * train.len() as u64;
    let mut ranked: Vec<usize> = (0..train.len()).collect();
    ranked.sort_unstable_by(|&a, &b| partial[a].total_cmp(&partial[b]).then(a.cmp(&b)));

    // The seeds' full values, from the brute force's own dispatch.
    let hint = hint.filter(|&h| h < train.len());
    let take = if hint.is_none() { seeds.max(1) } else { seeds };
    let mut seeds: Vec<usize> = ranked.iter().copied().take(take).collect();
    if let Some(h) = hint.filter(|h| !seeds.contains(h)) {
        seeds.push(h);
    }
    let seed_poses: Vec<Pose> = seeds.iter().map(|&j| train[j]).collect();
    let seed_values = dcre.one_depth_many_poses(src, k, gt, &seed_poses)?;
    evaluations += frame * seeds.len() as u64;
    let full = |v: Option<f64>| v.unwrap_or(f64::INFINITY);
    let mut best = seeds
        .iter()
        .zip(&seed_values)
        .map(|(&j, &v)| (full(v), j))
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .expect("at least one seed");

    // Everyone else, batch by batch.
    let lower = |s: f64| s * factor / valid as f64;
    let mut alive: Vec<usize> = ranked.into_iter().filter(|j| !seeds.contains(j)).collect();
    alive.retain(|&j| lower(partial[j]) <= best.0);
    for &o in &offsets[1..] {
        if alive.is_empty() {
            break;
        }
        let rows = rows_in(o);
        let poses: Vec<Pose> = alive.iter().map(|&j| train[j]).collect();
        let sums = dcre.row_partials(src, k, gt, &poses, stride, o)?;
        evaluations += (rows as u64 * w as u64) * alive.len() as u64;
        for (&j, c) in alive.iter().zip(sums.chunks_exact(rows)) {
            partial[j] += c.iter().map(|&v| v as f64).sum::<f64>();
        }
        alive.retain(|&j| lower(partial[j]) <= best.0);
    }
    if !alive.is_empty() {
        let poses: Vec<Pose> = alive.iter().map(|&j| train[j]).collect();
        let values = dcre.one_depth_many_poses(src, k, gt, &poses)?;
        evaluations += frame * alive.len() as u64;
        for (&j, &v) in alive.iter().zip(&values) {
            if (full(v), j) < best {
                best = (full(v), j);
            }
        }
    }
    Ok(NoveltySearch {
        eta: best.0 * k.diagonal(),
        best: best.0.is_finite().then_some(best.1),
        pixel_evaluations: evaluations,
        brute_force_evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measures::novelty;
    use glam::{DQuat, DVec3};

    use relocbench_rng::Rng;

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
            let brute = novelty::pose_novelty_f32(&d, &k, &gt, &train);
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
        let brute = novelty::pose_novelty_f32(&d, &k, &gt, &train);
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

    /// The GPU search over row batches: equal to the shader's brute force when seeded only with
    /// the worst candidate (the bound does all the work), with both reductions; negative
    /// control: an inflated bound loses the minimum.
    #[test]
    fn the_gpu_search_equals_the_shader_brute_force_and_a_wrong_bound_is_caught() {
        use crate::gpu::{Gpu, GpuOptions};
        use crate::measures::dcre::{DcreOptions, ReduceStrategy};
        let gpu = Gpu::new(&GpuOptions::cpu()).unwrap();
        let k = Intrinsics::new(60.0, 61.0, 33.3, 29.6, 67, 61);
        let gt = Pose::IDENTITY;
        let d = depth(67, 61, 3);
        let train = around(&gt, 120, 0.05, 11);
        for strategy in [ReduceStrategy::RowLoop, ReduceStrategy::Tree] {
            let dcre = Dcre::new(&gpu, DcreOptions { strict: false, strategy });
            let all = dcre.one_depth_many_poses(DepthSource::Image(&d), &k, &gt, &train).unwrap();
            let values: Vec<f64> = all.iter().map(|v| v.unwrap()).collect();
            let brute = values.iter().copied().fold(f64::INFINITY, f64::min) * k.diagonal();
            let worst = (0..train.len()).max_by(|&a, &b| values[a].total_cmp(&values[b])).unwrap();
            for (hint, seeds) in [(Some(worst), 0), (None, SEEDS), (Some(7), SEEDS)] {
                let s = search_gpu(&dcre, &d, &k, &gt, &train, hint, (seeds, None)).unwrap();
                assert_eq!(s.eta.to_bits(), brute.to_bits(), "{strategy:?}: {} vs {brute}", s.eta);
                assert_eq!((values[s.best.unwrap()] * k.diagonal()).to_bits(), brute.to_bits());
            }
            let wrong = search_gpu(&dcre, &d, &k, &gt, &train, Some(worst), (0, Some(50.0))).unwrap();
            assert!(wrong.eta > brute, "{strategy:?}: an inflated bound should lose the minimum");
        }
    }

    #[test]
    fn gpu_pass_offsets_cover_the_rows_once() {
        let mut seen = [false; GPU_STRIDE as usize];
        for p in 0..GPU_STRIDE {
            let o = gpu_pass_offset(p) as usize;
            assert!(!seen[o], "pass {p} repeats row offset {o}");
            seen[o] = true;
        }
        assert_eq!((gpu_pass_offset(0), gpu_pass_offset(1), gpu_pass_offset(2)), (0, 16, 8));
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
