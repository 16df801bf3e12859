//! η ("PoseNovelity", SPEC §7): `min_j DCRE_px(P, P'_j)` over the training poses — the smallest
//! DCRE (non-strict, in pixels: DCRE · √(w²+h²)) of the query's depth at its ground-truth pose `P`
//! with a training pose in place of the prediction. Exact brute force on the GPU here; the
//! approximate CPU mode is [`crate::measures::cpu::pose_novelty_approx`], the exact f64 reference
//! [`crate::measures::cpu::pose_novelty`].

use crate::camera::{Intrinsics, Pose};
use crate::error::Result;
use crate::gpu::Gpu;
use crate::measures::dcre::{Dcre, DcreOptions, DepthSource, ReduceStrategy};

/// Exact pose novelty on the GPU: one depth against every training pose, thousands per dispatch.
#[derive(Debug)]
pub struct PoseNovelty {
    dcre: Dcre,
}

impl PoseNovelty {
    /// Builds the DCRE pipelines it uses (non-strict, as the definition).
    pub fn new(gpu: &Gpu, strategy: ReduceStrategy) -> Self {
        PoseNovelty { dcre: Dcre::new(gpu, DcreOptions { strict: false, strategy }) }
    }

    /// η in pixels: the exact minimum over `train` of `DCRE(depth, gt, P'_j) · diagonal`.
    /// `f64::INFINITY` when `train` is empty or the depth has no valid pixel.
    pub fn exact(&self, depth: DepthSource, k: &Intrinsics, gt: &Pose, train: &[Pose]) -> Result<f64> {
        let all = self.dcre.one_depth_many_poses(depth, k, gt, train)?;
        Ok(all.into_iter().flatten().fold(f64::INFINITY, f64::min) * k.diagonal())
    }
}
