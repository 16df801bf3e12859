//! # relocbench
//!
//! The RIO10 benchmark (Wald et al., ECCV 2020) for camera re-localization in changing indoor
//! scenes, on headless `wgpu`: render colour, depth and instance-id images (`R_C`, `R_D`, `R_S`) of
//! textured, instance-labelled 3D scans from any camera pose, and reduce them with WGSL compute
//! shaders to the benchmark's numbers.
//!
//! Conventions (SPEC §1): poses are camera-to-world ([`Pose::world_from_camera`]), OpenCV camera
//! frame (x right, y down, z forward), pixel `(c, r)` has its centre at `(c, r)`, depth is z-depth
//! in metres with 0 = no surface, instance id 0 = none.
#![warn(missing_docs)]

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
