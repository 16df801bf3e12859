//! η ("PoseNovelity", docs/measures.md#frame-difficulty (§7)): `min_j DCRE_px(P, P'_j)` over the training poses — the smallest
//! DCRE (non-strict, in pixels: DCRE · √(w²+h²)) of the query's depth at its ground-truth pose `P`
//! with a training pose in place of the prediction. Exact brute force through [`DcreScorer`] on
//! any [`DcreBackend`]; the approximate CPU mode is [`crate::measures::cpu::pose_novelty_approx`],
//! the exact f64 reference [`crate::measures::cpu::pose_novelty`].

use crate::camera::{Intrinsics, Pose};
use crate::error::Result;
use crate::gpu::Gpu;
use crate::measures::dcre::{DcreOptions, DepthSource, ReduceStrategy};
use crate::measures::scorer::{DcreBackend, DcreScorer};

/// Exact pose novelty: one depth against every training pose (thousands per dispatch on the GPU
/// backend, poses in parallel on the CPU backends).
#[derive(Debug)]
pub struct PoseNovelty {
    scorer: DcreScorer,
}

impl PoseNovelty {
    /// On the GPU backend ([`DcreBackend::Gpu`]), non-strict as the definition.
    pub fn new(gpu: &Gpu, strategy: ReduceStrategy) -> Self {
        PoseNovelty {
            scorer: DcreScorer::new(Some(gpu), DcreBackend::Gpu, DcreOptions { strict: false, strategy })
                .expect("the gpu backend with a Gpu"),
        }
    }

    /// On `backend` (e.g. [`DcreBackend::auto`]); `gpu` as [`DcreScorer::new`] needs it.
    pub fn with_backend(gpu: Option<&Gpu>, backend: DcreBackend, strategy: ReduceStrategy) -> Result<Self> {
        Ok(PoseNovelty { scorer: DcreScorer::new(gpu, backend, DcreOptions { strict: false, strategy })? })
    }

    /// The backend it runs.
    pub fn backend(&self) -> DcreBackend {
        self.scorer.backend()
    }

    /// η in pixels: the exact minimum over `train` of `DCRE(depth, gt, P'_j) · diagonal`.
    /// `f64::INFINITY` when `train` is empty or the depth has no valid pixel.
    pub fn exact(&self, depth: DepthSource, k: &Intrinsics, gt: &Pose, train: &[Pose]) -> Result<f64> {
        let all = self.scorer.score(depth, k, gt, train)?;
        Ok(all.into_iter().flatten().fold(f64::INFINITY, f64::min) * k.diagonal())
    }
}
