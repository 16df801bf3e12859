//! Every WGSL file of the crate, named once, with what the host assumes of it: the workgroup size
//! of each compute entry point and the size of each struct shared with Rust (`src/gpu/types.rs`).
//! Each module is labelled `relocbench::<file name>`.

use std::mem::size_of;

use crate::gpu::types::*;

/// One embedded WGSL source file and the host's view of it; `src/gpu/shader_tests.rs` checks the
/// view against the WGSL with naga.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(not(test), allow(dead_code))] // the host's view is read by the reflection test
pub(crate) struct Shader {
    /// The file name under `shaders/`.
    pub(crate) name: &'static str,
    /// The WGSL source.
    pub(crate) source: &'static str,
    /// Every compute entry point and the workgroup size the host dispatches it with.
    pub(crate) workgroup_sizes: &'static [(&'static str, [u32; 3])],
    /// WGSL struct name → size in bytes of its `#[repr(C)]` Rust twin.
    pub(crate) struct_sizes: &'static [(&'static str, usize)],
    /// WGSL `u32` constant name → the value the host assumes.
    pub(crate) u32_constants: &'static [(&'static str, u32)],
}

impl Shader {
    /// Compiles the module on `device`, labelled `relocbench::<file name>`.
    pub(crate) fn module(&self, device: &wgpu::Device) -> wgpu::ShaderModule {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(&format!("relocbench::{}", self.name)),
            source: wgpu::ShaderSource::Wgsl(self.source.into()),
        })
    }
}

/// The WGSL source of `shaders/<file>…`, the files concatenated in order (a shared snippet first).
macro_rules! source {
    ($($file:literal),+) => {
        concat!($(include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/", $file))),+)
    };
}

pub(crate) const RENDER: Shader = Shader {
    name: "render.wgsl",
    source: source!("render.wgsl"),
    workgroup_sizes: &[],
    struct_sizes: &[("Uniforms", size_of::<RenderUniforms>())],
    u32_constants: &[],
};

pub(crate) const DCRE: Shader = Shader {
    name: "dcre.wgsl",
    source: source!("dcre_pixel.wgsl", "dcre.wgsl"),
    workgroup_sizes: &[
        ("row_main", [DCRE_ROW_WORKGROUP, 1, 1]),
        ("tree_main", [DCRE_TREE_WORKGROUP, 1, 1]),
        ("finish_main", [DCRE_FINISH_WORKGROUP, 1, 1]),
    ],
    struct_sizes: &[
        ("Item", size_of::<DcreItemGpu>()),
        ("Params", size_of::<ReduceParams>()),
        ("Out", size_of::<DcreOut>()),
    ],
    u32_constants: &[("TREE", DCRE_TREE_WORKGROUP)],
};

pub(crate) const CHANGE: Shader = Shader {
    name: "change.wgsl",
    source: source!("change.wgsl"),
    workgroup_sizes: &[
        ("row_main", [CHANGE_ROW_WORKGROUP, 1, 1]),
        ("finish_main", [CHANGE_FINISH_WORKGROUP, 1, 1]),
    ],
    struct_sizes: &[("Params", size_of::<ReduceParams>()), ("ChangeOut", size_of::<ChangeOut>())],
    u32_constants: &[("FIELDS", CHANGE_FIELDS)],
};

pub(crate) const LAPLACIAN: Shader = Shader {
    name: "laplacian.wgsl",
    source: source!("laplacian.wgsl"),
    workgroup_sizes: &[
        ("row_main", [LAPLACIAN_ROW_WORKGROUP, 1, 1]),
        ("finish_main", [LAPLACIAN_FINISH_WORKGROUP, 1, 1]),
    ],
    struct_sizes: &[("Params", size_of::<ReduceParams>()), ("LaplacianOut", size_of::<LaplacianOut>())],
    u32_constants: &[],
};

pub(crate) const DCRE_MAP: Shader = Shader {
    name: "dcre_map.wgsl",
    source: source!("dcre_pixel.wgsl", "dcre_map.wgsl"),
    workgroup_sizes: &[("map_main", [DCRE_MAP_WORKGROUP, 1, 1])],
    struct_sizes: &[("Item", size_of::<DcreItemGpu>())],
    u32_constants: &[],
};

pub(crate) const ICP: Shader = Shader {
    name: "icp.wgsl",
    source: source!("icp.wgsl"),
    workgroup_sizes: &[("sums_main", [ICP_WORKGROUP, 1, 1])],
    struct_sizes: &[("IcpParams", size_of::<IcpParamsGpu>())],
    u32_constants: &[("INVOCATIONS", ICP_INVOCATIONS), ("FIELDS", ICP_FIELDS)],
};

/// All shaders, for validation (`src/gpu/shader_tests.rs`).
#[cfg(test)]
pub(crate) const ALL_SHADERS: &[Shader] = &[RENDER, DCRE, CHANGE, LAPLACIAN, DCRE_MAP, ICP];
