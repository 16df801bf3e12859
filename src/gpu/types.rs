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
