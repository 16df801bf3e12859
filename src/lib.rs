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
#![warn(missing_docs)]
#![warn(unreachable_pub)]

pub mod analysis;
pub mod camera;
pub mod dataset;
mod error;
pub mod eval;
pub mod gpu;
pub mod image;
pub mod measures;
pub mod model;
mod output;
pub mod render;
pub mod stats;
pub mod synth;

pub use camera::{Intrinsics, Pose};
pub use error::{Error, Result};
pub use gpu::{Gpu, GpuOptions};
pub use image::{ColorImage, DepthImage, IdImage, Image};
pub use model::Model;
pub use render::{Frame, FrameImages, GpuModel, RenderOptions, Renderer, Targets};
pub use stats::{Statistics, StatsOptions, StatsRow};

pub use glam;
pub use wgpu;

/// Checks, before long work starts, that `path` can be written as an output file: it is not a
/// folder, and its folder exists (or is created) and accepts a new file. Writes and removes a
/// probe file beside it; never touches `path` itself. For programs that write where a user says
/// (the CLI checks every `--out` with this or [`check_output_dir`] first).
///
/// Errors: [`Error::Output`] naming the path and why.
pub fn check_output_file(path: impl AsRef<std::path::Path>) -> Result<()> {
    output::check_writable(path.as_ref())
}

/// Checks, before long work starts, that `dir` is (or is created as) a folder that accepts new
/// files, with a probe file written and removed.
///
/// Errors: [`Error::Output`] naming the folder and why.
pub fn check_output_dir(dir: impl AsRef<std::path::Path>) -> Result<()> {
    output::check_writable_dir(dir.as_ref())
}
