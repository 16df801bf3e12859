//! Point-to-plane ICP for RGB-D re-localizers (docs/icp.md): what refining a pose against a
//! rendered model needs.
//!
//! - [`PointMap::from_depth`]: vertex and normal maps from a depth image (the query's depth or a
//!   depth rendered by [`crate::Renderer`] at a candidate pose), normals by central differences;
//! - [`downsample_depth`] and [`depth_pyramid`]: the coarse-to-fine pyramid;
//! - [`IcpReducer`]: the 6×6 normal equations of projective point-to-plane ICP reduced on the GPU
//!   (`shaders/icp.wgsl`), with its f64 reference [`icp_sums_reference`];
//! - [`Icp::align`]: the coarse-to-fine Gauss–Newton loop over many pairs at once.

mod align;
mod gpu;
mod maps;
mod sums;

pub use self::{
    align::{Alignment, Icp, IcpLevel, IcpOptions, IcpPair},
    gpu::{GpuPointMap, IcpJob, IcpReducer},
    maps::{depth_pyramid, downsample_depth, PointMap},
    sums::{icp_sums_reference, step_transform, IcpGates, IcpSums},
};
