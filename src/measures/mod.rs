//! The benchmark's measures (docs/README.md §4–§7, §9): DCRE, pose errors, scene change, frame difficulty,
//! object re-localization. Each GPU measure has an f64 CPU reference computed from its own formulas
//! (`measures/reference.rs`): DCRE's and η's are the [`DcreBackend::Reference`] of [`DcreScorer`] and
//! [`PoseNovelty`]; those without a front-door backend are public here: [`change()`] (ρ, ζ of two
//! frames), [`variance_of_laplacian`] (σ) and the approximate η [`pose_novelty_approx`].
//!
//! DCRE has one front door, [`DcreScorer`], with a [`DcreBackend`] (f64 reference, f32 CPU kernel,
//! GPU shader); [`DcreBackend::auto`] picks the shader on a real GPU and the CPU kernel on a CPU
//! adapter; [`DcreScorer::frames`] scores many items (each its own depth and poses) at once,
//! [`DcreScorer::score`] one depth against many poses. [`PoseNovelty`] is the exact η on any
//! backend. [`DcreMapper`] gives the per-pixel map ([`DcreMap`]) on the same backends.

mod change;
mod dcre;
mod dcre_map;
mod difficulty;
pub(crate) mod fast;
mod hull;
pub(crate) mod kernels;
mod novelty;
mod object_reloc;
mod pose_error;
mod prune;
pub(crate) mod reference;
mod scorer;

pub(crate) use change::change_of_images;
pub(crate) use difficulty::variance_of_laplacian_cpu;

pub use self::{
    change::{Change, ChangeMeasures},
    dcre::{DcreItem, DcreOptions, DepthSource, ReduceStrategy},
    dcre_map::{DcreMap, DcreMapper},
    difficulty::VarianceOfLaplacian,
    hull::context_volume,
    novelty::PoseNovelty,
    novelty::{pose_novelty_approx, ApproxOptions},
    object_reloc::object_relocalization,
    pose_error::{pose_error, PoseError},
    prune::NoveltySearch,
    reference::{change, variance_of_laplacian},
    scorer::{DcreBackend, DcreScorer},
};
