//! GPU plumbing: the context, the shader registry, host↔shader structs and readback.

mod context;
pub(crate) mod readback;
#[cfg(test)]
mod shader_tests;
pub(crate) mod shaders;
pub(crate) mod types;

pub use context::{AdapterPreference, Gpu, GpuOptions};
