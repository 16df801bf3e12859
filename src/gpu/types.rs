//! `#[repr(C)]` structs shared with WGSL and the workgroup size of every compute entry point. Plain
//! arrays only, explicit padding, size assertions. `src/gpu/shader_tests.rs` reads each shader
//! with naga and checks every size and workgroup size listed in `src/gpu/shaders.rs` against
//! these, so a drift on either side fails a CPU-only test.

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

/// One DCRE item (depth, intrinsics, pose pair). Keep in sync with `shaders/dcre.wgsl` and
/// `shaders/dcre_map.wgsl` (`Item`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct DcreItemGpu {
    /// Rows of `[A | b]` (see `crate::camera::pixel_transfer`).
    pub m: [[f32; 4]; 3],
    /// Depth offset and row pitch (f32 elements), width, height.
    pub dims: [u32; 4],
    /// `1 / diagonal`, strict (1.0 / 0.0), unused, unused.
    pub extra: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<DcreItemGpu>() == 80);

/// Per-dispatch counts of the reduction shaders. Keep in sync with `shaders/dcre.wgsl`,
/// `shaders/change.wgsl`, `shaders/laplacian.wgsl` (`Params`): dcre `[items, partial rows per
/// item, 0, 0]`, change and laplacian `[width, height, 0, 0]`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct ReduceParams {
    pub counts: [u32; 4],
}
const _: () = assert!(std::mem::size_of::<ReduceParams>() == 16);

/// One DCRE result per item. Keep in sync with `shaders/dcre.wgsl` (`Out`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct DcreOut {
    /// Compensated f32 sum of `e(u)`: `sum + comp` (added in f64 on the host).
    pub sum: f32,
    /// The compensation term.
    pub comp: f32,
    /// Valid pixels (`D(u) ≠ 0`).
    pub count: u32,
    pub pad: u32,
}
const _: () = assert!(std::mem::size_of::<DcreOut>() == 16);

/// The sums of the scene change measures (docs/measures.md#scene-change (§6)) of two renders. Keep in sync with
/// `shaders/change.wgsl` (`ChangeOut`). Integer sums are u64 stored as `[lo, hi]` u32 words.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct ChangeOut {
    /// `Σ a_c` per channel R, G, B.
    pub sum_a: [[u32; 2]; 3],
    /// `Σ b_c` per channel.
    pub sum_b: [[u32; 2]; 3],
    /// `Σ a²` over the three channels.
    pub sq_a: [u32; 2],
    /// `Σ b²`.
    pub sq_b: [u32; 2],
    /// `Σ a·b`.
    pub cross: [u32; 2],
    /// `Σ (a − b)²`.
    pub sqdiff: [u32; 2],
    /// Pixels with both ids ≠ 0.
    pub both_ids: [u32; 2],
    /// Those with different ids.
    pub diff_ids: [u32; 2],
    /// Pixels with both depths > 0.
    pub both_depth: [u32; 2],
    /// `Σ |D_a − D_b|` over those, metres, as the f32 pair `hi + lo` of a sum written compensated
    /// (lavapipe's compiler folds the compensation away: `lo` is then 0).
    pub depth_sum: [f32; 2],
}
const _: () = assert!(std::mem::size_of::<ChangeOut>() == 112);

/// The sums of the variance of the Laplacian (docs/measures.md#frame-difficulty (§7)). Keep in sync with `shaders/laplacian.wgsl`
/// (`LaplacianOut`). u64 stored as `[lo, hi]` u32 words.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct LaplacianOut {
    /// `Σ (L + 1020)` over all pixels.
    pub sum: [u32; 2],
    /// `Σ L²`.
    pub sq: [u32; 2],
}
const _: () = assert!(std::mem::size_of::<LaplacianOut>() == 16);

/// `u64` of `[lo, hi]` u32 words.
pub(crate) fn u64_of(words: [u32; 2]) -> u64 {
    words[0] as u64 | (words[1] as u64) << 32
}

// Workgroup sizes, one constant per compute entry point. Each WGSL `@workgroup_size` uses the same
// literal (checked by `src/gpu/shader_tests.rs`); the host's dispatch grids divide by these.

/// `shaders/dcre.wgsl` `row_main`: rows per workgroup (one invocation per row).
pub(crate) const DCRE_ROW_WORKGROUP: u32 = 64;
/// `shaders/dcre.wgsl` `tree_main`: invocations per row (also its `TREE` constant).
pub(crate) const DCRE_TREE_WORKGROUP: u32 = 256;
/// `shaders/dcre.wgsl` `finish_main`: items per workgroup.
pub(crate) const DCRE_FINISH_WORKGROUP: u32 = 64;
/// `shaders/dcre_map.wgsl` `map_main`: columns per workgroup (one invocation per pixel, one
/// workgroup row per image row).
pub(crate) const DCRE_MAP_WORKGROUP: u32 = 64;
/// `shaders/change.wgsl` `row_main`: rows per workgroup.
pub(crate) const CHANGE_ROW_WORKGROUP: u32 = 64;
/// `shaders/change.wgsl` `finish_main`: fields per workgroup (one invocation per field).
pub(crate) const CHANGE_FINISH_WORKGROUP: u32 = 16;
/// Fields per row of `shaders/change.wgsl`'s partials (its `FIELDS` constant).
pub(crate) const CHANGE_FIELDS: u32 = 14;
/// `shaders/laplacian.wgsl` `row_main`: rows per workgroup.
pub(crate) const LAPLACIAN_ROW_WORKGROUP: u32 = 64;
/// `shaders/laplacian.wgsl` `finish_main`: one invocation per sum.
pub(crate) const LAPLACIAN_FINISH_WORKGROUP: u32 = 2;

/// One ICP job's parameters. Keep in sync with `shaders/icp.wgsl` (`IcpParams`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct IcpParamsGpu {
    /// Rows of `target_from_source` `[R | t]`.
    pub rows: [[f32; 4]; 3],
    /// Target `fx, fy, cx, cy`.
    pub intrinsics: [f32; 4],
    /// Max distance², cos(max angle), unused, unused.
    pub gates: [f32; 4],
    /// Source pixel count, target width, target height, offset of the job's partials (f32s).
    pub dims: [u32; 4],
}
const _: () = assert!(std::mem::size_of::<IcpParamsGpu>() == 96);

/// `shaders/icp.wgsl` `sums_main`: invocations per workgroup.
pub(crate) const ICP_WORKGROUP: u32 = 64;
/// Invocations of one ICP job (its `INVOCATIONS` constant), each writing [`ICP_FIELDS`] partials.
pub(crate) const ICP_INVOCATIONS: u32 = 256;
/// Partial sums per invocation of `shaders/icp.wgsl` (its `FIELDS` constant; 29 used).
pub(crate) const ICP_FIELDS: u32 = 32;
