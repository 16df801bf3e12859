//! GPU plumbing: the context, the shader registry, host↔shader structs and readback.

mod context;
pub(crate) mod readback;
pub(crate) mod shaders;
pub(crate) mod types;

pub use context::{AdapterPreference, Gpu, GpuOptions};
#[doc(hidden)]
pub use shaders::{Shader, ALL_SHADERS};
