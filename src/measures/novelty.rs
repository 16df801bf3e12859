//! η ("PoseNovelity", docs/measures.md#frame-difficulty (§7)): `min_j DCRE_px(P, P'_j)` over the training poses — the smallest
//! DCRE (non-strict, in pixels: DCRE · √(w²+h²)) of the query's depth at its ground-truth pose `P`
//! with a training pose in place of the prediction. Exact on any [`DcreBackend`]: on
//! [`DcreBackend::Fast`] and [`DcreBackend::Gpu`] by lower-bound pruning ([`PoseNovelty::search`],
//! bit-identical to that backend's brute force: `cpu::pose_novelty_f32`, the
//! shader over every pose), on [`DcreBackend::Reference`] by brute force through [`DcreScorer`]. The approximate CPU mode is [`crate::measures::pose_novelty_approx`],
//! the exact f64 reference `cpu::pose_novelty`.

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
    /// `cpu::pose_novelty_f32`, about 7–17× fewer pixel evaluations on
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
