//! η ("PoseNovelity", docs/measures.md#frame-difficulty (§7)): `min_j DCRE_px(P, P'_j)` over the training poses — the smallest
//! DCRE (non-strict, in pixels: DCRE · √(w²+h²)) of the query's depth at its ground-truth pose `P`
//! with a training pose in place of the prediction. Exact on any [`DcreBackend`]: on
//! [`DcreBackend::Fast`] and [`DcreBackend::Gpu`] by lower-bound pruning ([`PoseNovelty::search`],
//! bit-identical to that backend's brute force: `novelty::pose_novelty_f32`, the
//! shader over every pose), on [`DcreBackend::Reference`] by brute force through [`DcreScorer`]. The approximate CPU mode is [`crate::measures::pose_novelty_approx`],
//! the exact f64 reference `cpu::pose_novelty`.

use rayon::prelude::*;

use crate::camera::{Intrinsics, Pose};
use crate::error::Result;
use crate::gpu::Gpu;
use crate::image::DepthImage;
use crate::measures::dcre::{DcreOptions, DepthSource, ReduceStrategy};
use crate::measures::prune::{self, NoveltySearch};
use crate::measures::scorer::{DcreBackend, DcreScorer};

/// Exact pose novelty: one depth against every training pose (thousands per dispatch on the GPU
/// backend, pruned candidates in parallel on the fast CPU backend).
#[derive(Debug)]
pub struct PoseNovelty {
    scorer: DcreScorer,
}

impl PoseNovelty {
    /// On `backend` (e.g. [`DcreBackend::auto`]), non-strict as the definition; `gpu` as
    /// [`DcreScorer::new`] needs it (an error without it on [`DcreBackend::Gpu`]).
    pub fn with_backend(gpu: Option<&Gpu>, backend: DcreBackend, strategy: ReduceStrategy) -> Result<Self> {
        Ok(PoseNovelty { scorer: DcreScorer::new(gpu, backend, DcreOptions { strict: false, strategy })? })
    }

    /// The backend it runs.
    pub(crate) fn backend(&self) -> DcreBackend {
        self.scorer.backend()
    }

    /// η in pixels: the exact minimum over `train` of `DCRE(depth, gt, P'_j) · diagonal`.
    /// `f64::INFINITY` when `train` is empty or the depth has no valid pixel. With a
    /// [`DepthSource::Image`] on [`DcreBackend::Fast`] or [`DcreBackend::Gpu`] it prunes
    /// ([`PoseNovelty::search`]); otherwise it is the brute force.
    pub fn exact(&self, depth: DepthSource, k: &Intrinsics, gt: &Pose, train: &[Pose]) -> Result<f64> {
        if let (DcreBackend::Fast | DcreBackend::Gpu, DepthSource::Image(d)) = (self.backend(), depth) {
            return Ok(self.search(d, k, gt, train, None)?.eta);
        }
        let all = self.scorer.score(depth, k, gt, train)?;
        Ok(all.into_iter().flatten().fold(f64::INFINITY, f64::min) * k.diagonal())
    }

    /// η with its winner and its cost, seeded with `hint` (a training pose likely to be close,
    /// e.g. the previous frame's [`NoveltySearch::best`]; ignored when out of range).
    ///
    /// On [`DcreBackend::Fast`]: lower-bound pruning over the candidates in a stride-interleaved
    /// pixel order (docs/scale.md), the same value bit for bit as the brute force
    /// `novelty::pose_novelty_f32`, about 7–17× fewer pixel evaluations on
    /// trajectory-shaped training sets of 5,000 poses. On [`DcreBackend::Gpu`]: the same pruning
    /// over batches of candidates and interleaved rows, one dispatch per pass, bit-identical to
    /// the shader's brute force. On [`DcreBackend::Reference`]: the brute force
    /// (`pixel_evaluations` = `brute_force_evaluations`). Errors when the depth's size differs
    /// from `k`.
    pub fn search(
        &self,
        depth: &DepthImage,
        k: &Intrinsics,
        gt: &Pose,
        train: &[Pose],
        hint: Option<usize>,
    ) -> Result<NoveltySearch> {
        DepthSource::Image(depth).check(k, "pose novelty depth")?;
        if self.backend() == DcreBackend::Fast {
            return Ok(prune::pose_novelty_pruned(depth, k, gt, train, hint));
        }
        if let Some(dcre) = self.scorer.shader() {
            return prune::pose_novelty_pruned_gpu(dcre, depth, k, gt, train, hint);
        }
        let all = self.scorer.score(DepthSource::Image(depth), k, gt, train)?;
        let best = all
            .iter()
            .enumerate()
            .filter_map(|(j, v)| v.map(|v| (v, j)))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let brute = depth.width as u64 * depth.height as u64 * train.len() as u64;
        Ok(NoveltySearch {
            eta: best.map_or(f64::INFINITY, |(v, _)| v * k.diagonal()),
            best: best.map(|(_, j)| j),
            pixel_evaluations: brute,
            brute_force_evaluations: brute,
        })
    }
}

/// η exact with the production f32 kernel: the brute force of the definition, `min_j DCRE(D, P,
/// P'_j) · √(w²+h²)` over **every** training pose, in the arithmetic of
/// [`crate::measures::DcreBackend::Fast`] and the GPU [`crate::measures::PoseNovelty::exact`]
/// (agrees with the f64 `reference::pose_novelty` to ~1e-6 relative). Parallel over training poses, one
/// vectorized pass over the depth per pose: on a CPU adapter much faster than the GPU pipeline on
/// lavapipe (BENCHMARKS.md). The same value as [`crate::measures::PoseNovelty`] on
/// [`crate::measures::DcreBackend::Fast`]. `f64::INFINITY` when `train` is empty or the depth has
/// no valid pixel.
#[cfg(test)]
pub(crate) fn pose_novelty_f32(depth: &DepthImage, k: &Intrinsics, gt: &Pose, train: &[Pose]) -> f64 {
    super::reference::check_size(depth.width, depth.height, k);
    train
        .par_iter()
        .filter_map(|p| super::fast::dcre_metres_serial(depth, k, gt, p, false))
        .min_by(|a, b| a.total_cmp(b))
        .map_or(f64::INFINITY, |e| e * k.diagonal())
}

/// Options of [`pose_novelty_approx`].
#[derive(Clone, Debug, PartialEq)]
pub struct ApproxOptions {
    /// Evaluate DCRE on every `pixel_stride`-th row and column only while ranking candidates
    /// (1 = all pixels). Default 4 (1/16 of the pixels).
    pub pixel_stride: usize,
    /// Keep only this many training poses, the lowest by DCRE on a sparse pixel grid (every
    /// `PRUNE_STRIDE`-th row and column, ≈ 2,000 pixels of a 540×960 frame). Default 64.
    pub max_candidates: usize,
    /// Recompute the best candidate's DCRE on all pixels (default true). The result is then a true
    /// DCRE of one training pose, hence never below the exact minimum.
    pub refine: bool,
}

/// The pixel stride of [`pose_novelty_approx`]'s pruning pass.
pub(crate) const PRUNE_STRIDE: usize = 16;

impl Default for ApproxOptions {
    fn default() -> Self {
        ApproxOptions { pixel_stride: 4, max_candidates: 64, refine: true }
    }
}

/// η approximated on the CPU (docs/measures.md#frame-difficulty (§7) allows it when labelled as such): prune the training poses to
/// the `max_candidates` lowest by DCRE on a sparse grid (`PRUNE_STRIDE`), rank those by DCRE on
/// a `pixel_stride` subsample, and (with `refine`) recompute the winner on all pixels. Pixels.
///
/// Pruning by the measure itself, rather than by camera distance and viewing angle, is
/// what keeps roll and off-axis rotations from hiding the true minimum: on 512 randomly perturbed
/// training poses the distance-and-angle score gave 27.8 px against an exact 16.1 px.
///
/// Error against the exact value is measured in `tests/suite/measures_difficulty.rs`
/// (`approximate_pose_novelty_error`) and `benches/measures.rs`. With `refine` the result is `≥`
/// the exact η (the f64 reference `pose_novelty`); it is larger when pruning dropped the true minimum.
/// `f64::INFINITY` when `train` is empty or the depth has no valid pixel.
pub fn pose_novelty_approx(
    depth: &DepthImage,
    k: &Intrinsics,
    gt: &Pose,
    train: &[Pose],
    options: &ApproxOptions,
) -> f64 {
    super::reference::check_size(depth.width, depth.height, k);
    let stride = options.pixel_stride.max(1);
    let mut scored: Vec<(f64, usize)> = train
        .par_iter()
        .enumerate()
        .map(|(j, p)| {
            (super::fast::dcre_f32_strided(depth, k, gt, p, PRUNE_STRIDE).unwrap_or(f64::INFINITY), j)
        })
        .collect();
    let keep = options.max_candidates.max(1).min(scored.len());
    if keep < scored.len() {
        scored.select_nth_unstable_by(keep - 1, |a, b| a.0.total_cmp(&b.0));
        scored.truncate(keep);
    }
    let best = scored
        .par_iter()
        .filter_map(|&(_, j)| super::fast::dcre_f32_strided(depth, k, gt, &train[j], stride).map(|e| (e, j)))
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let Some((e, j)) = best else { return f64::INFINITY };
    let e = if options.refine && stride > 1 {
        super::fast::dcre_f32(depth, k, gt, &train[j], false).unwrap_or(e)
    } else {
        e
    };
    e * k.diagonal()
}
