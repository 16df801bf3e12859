//! `#[repr(C)]` structs shared with WGSL. Plain arrays only, explicit padding, size assertions.

use bytemuck::{Pod, Zeroable};

/// Keep in sync with `shaders/render.wgsl` (`Uniforms`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct RenderUniforms {
    pub camera_from_world: [[f32; 4]; 4],
    pub clip_from_camera: [[f32; 4]; 4],
    pub flags: [u32; 4],
}
const _: () = assert!(std::mem::size_of::<RenderUniforms>() == 144);

/// One vertex as the render pipeline reads it. Keep in sync with `shaders/render.wgsl` (`VertexIn`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct GpuVertex {
    pub position: [f32; 3],
    pub uv: [f32; 2],
    pub color: [u8; 4],
    pub id: u32,
}
const _: () = assert!(std::mem::size_of::<GpuVertex>() == 28);

/// One DCRE item (depth, intrinsics, pose pair). Keep in sync with `shaders/dcre.wgsl` (`Item`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct DcreItemGpu {
    /// Rows of `[A | b]` (see `measures::cpu::dcre_rows`).
    pub m: [[f32; 4]; 3],
    /// Depth offset and row pitch (f32 elements), width, height.
    pub dims: [u32; 4],
    /// `1 / diagonal`, strict (1.0 / 0.0), unused, unused.
    pub extra: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<DcreItemGpu>() == 80);

/// Per-dispatch counts of the reduction shaders. Keep in sync with `shaders/dcre.wgsl`,
/// `shaders/change.wgsl`, `shaders/laplacian.wgsl` (`Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct ReduceParams {
    pub counts: [u32; 4],
}
const _: () = assert!(std::mem::size_of::<ReduceParams>() == 16);

/// One DCRE result. Keep in sync with `shaders/dcre.wgsl` (`Out`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct DcreOut {
    pub sum: f32,
    pub comp: f32,
    pub count: u32,
    pub pad: u32,
}
const _: () = assert!(std::mem::size_of::<DcreOut>() == 16);
