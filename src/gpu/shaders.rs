//! Every WGSL file of the crate, named once. Each pipeline's module is labelled with its file name.

/// One embedded WGSL source file.
#[derive(Clone, Copy, Debug)]
pub struct Shader {
    /// The file name under `shaders/`.
    pub name: &'static str,
    /// The WGSL source.
    pub source: &'static str,
}

impl Shader {
    /// Compiles the module on `device`, labelled `relocbench::<file name>`.
    pub(crate) fn module(&self, device: &wgpu::Device) -> wgpu::ShaderModule {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(self.name),
            source: wgpu::ShaderSource::Wgsl(self.source.into()),
        })
    }
}

macro_rules! shader {
    ($ident:ident, $file:literal) => {
        pub(crate) const $ident: Shader = Shader {
            name: $file,
            source: include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/", $file)),
        };
    };
}

shader!(RENDER, "render.wgsl");
shader!(DCRE, "dcre.wgsl");
shader!(CHANGE, "change.wgsl");
shader!(LAPLACIAN, "laplacian.wgsl");

/// All shaders, for validation (`tests/shader_validation.rs`).
pub const ALL_SHADERS: &[Shader] = &[RENDER, DCRE, CHANGE, LAPLACIAN];
