//! # relocbench
//!
//! The RIO10 benchmark (Wald et al., ECCV 2020) for camera re-localization in changing indoor
//! scenes, on headless `wgpu`: render colour, depth and instance-id images (`R_C`, `R_D`, `R_S`) of
//! textured, instance-labelled 3D scans from any camera pose, and reduce them with WGSL compute
//! shaders to the benchmark's numbers.
//!
//! Conventions (docs/conventions.md (§1)): poses are camera-to-world ([`Pose::world_from_camera`]), OpenCV camera
//! frame (x right, y down, z forward), pixel `(c, r)` has its centre at `(c, r)`, depth is z-depth
//! in metres with 0 = no surface, instance id 0 = none.
//!
//! # Stages and their front doors
//!
//! One module per stage; each exposes its front door and the types it returns, and the root
//! re-exports what nearly every program touches. Every example in `examples/` runs with no
//! external files and is run by `cargo test`.
//!
//! | stage | front door | returns | example |
//! |---|---|---|---|
//! | [`gpu`] | [`Gpu::new`] with [`GpuOptions`] (adapter preference; the library never reads the environment, the CLI maps `RELOCBENCH_ADAPTER` onto it), [`Gpu::from_existing`] | a device every pipeline borrows | |
//! | [`model`] | [`Model::load`] (OBJ + MTL + texture, labels PLY, PLY, glTF), [`Model::load_with_report`] | a CPU mesh with UVs, colours, instance ids | |
//! | [`render`] | [`Renderer::upload`] → [`GpuModel`], [`Renderer::render_batch`] / [`Renderer::render_images`] with [`Targets`] | [`Frame`]s on the GPU, [`FrameImages`] on the CPU | `render_views` |
//! | [`measures`] | [`measures::DcreScorer`] on a [`measures::DcreBackend`] (f64 reference, f32 CPU kernel, GPU shader; [`measures::DcreBackend::auto`] picks by adapter), [`measures::pose_error()`], [`measures::Change`], [`measures::VarianceOfLaplacian`], [`measures::context_volume`], [`measures::PoseNovelty`], [`measures::DcreMapper`]; the f64 reference of every GPU measure (DCRE's and η's as the `Reference` backend, [`measures::change()`], [`measures::variance_of_laplacian`]) | scalars and small structs | `quickstart`, `change_measures` |
//! | [`icp`] | [`icp::PointMap::from_depth`], [`icp::depth_pyramid`], [`icp::IcpReducer`] (GPU normal equations; f64 reference [`icp::icp_sums_reference`]), [`icp::Icp::align`] | point maps, `JᵀJ`/`Jᵀr` sums, refined relative poses | |
//! | [`dataset`] | [`dataset::Dataset::open`] (RIO10 layout, each archive where a person would unpack it), [`dataset::Predictions`] (the pose-line format, read and write) | lazily read sequences, frames, ground truth, object motions, typed problems | |
//! | [`formats`] | [`formats::PoseFile::read`] / [`formats::write_pose_file`] in a [`formats::PoseFormat`] (hloc, pgt, ACE/DSAC*, kapture, map-free, RIO10), [`formats::convention_warning`] | entries with camera-to-world poses, whatever the file's convention | |
//! | [`protocols`] | [`protocols::pair_scene`], [`protocols::score`] with [`protocols::Protocol`]s (pgt, ace, hloc, mapfree, ltvl), [`protocols::write_tables`] | each benchmark's own numbers, printed as its public tool prints them | |
//! | [`eval`] | [`eval::Evaluation::new`] / [`eval::Evaluation::from_frames`], [`eval::Evaluation::run`] | [`eval::Report`]: per-frame errors, Table 3, typed problem counts; [`eval::Report::write_to`] writes `relocbench eval`'s files | `evaluate` |
//! | [`stats`] | [`Statistics::new`], [`Statistics::rows`] (a stream of [`StatsRow`]s) or [`Statistics::write`]; [`stats::read_stats`], [`stats::write_stats`], [`stats::merge_stats`] | `stats.txt` rows | `statistics` |
//! | [`analysis`] | [`analysis::filter_table`] (Table 7), [`analysis::change_correlation`] (Fig. 7), [`analysis::plot_cumulative`] (Fig. 6), [`analysis::dataset_sequence_predictions`] | tables, plot files, blended poses | |
//! | [`synth`] | [`synth::generate`] / [`synth::generate_on`] with [`synth::SynthConfig`], [`synth::room_model`], [`synth::simulate`] | a RIO10-layout dataset, a model, simulated predictions | |
//!
//! Errors are one [`Error`] type whose variants keep bad input ([`Error::is_input`]) apart from
//! failed outputs. Threads: the measures run on the caller's rayon pool; [`eval::EvalOptions`]
//! takes a thread count and [`StatsOptions`] a device, so nothing process-wide is set by the
//! library. The formulas, conventions and file formats are in the repository's `docs/` folder.

pub mod analysis;
mod atomic_write;
pub mod camera;
pub mod dataset;
mod error;
pub mod eval;
pub mod formats;
pub mod gpu;
pub mod icp;
pub mod image;
pub mod layouts;
pub mod measures;
pub mod model;
pub mod progress;
pub mod protocols;
pub mod render;
pub mod stats;
#[cfg(feature = "synth")]
pub mod synth;

pub use self::{
    camera::{Intrinsics, Pose},
    error::{escaped, Error, Result, QUOTE_CHARS},
    gpu::{Gpu, GpuOptions},
    image::{ColorImage, DepthImage, IdImage, Image},
    model::Model,
    render::{Frame, FrameImages, GpuModel, RenderOptions, Renderer, Targets},
    stats::{Statistics, StatsOptions, StatsRow},
};
// The two crates whose types the API takes and returns, at the versions it was built with.
pub use {glam, wgpu};
