//! Frame difficulty (docs/measures.md#frame-difficulty (§7)): σ, the variance of the Laplacian, on the GPU
//! (`shaders/laplacian.wgsl`; f64 reference [`crate::measures::cpu::variance_of_laplacian`]).
//! The context volume ν is [`crate::measures::context_volume`], the pose novelty η
//! [`crate::measures::PoseNovelty`].

use crate::error::{Error, Result};
use crate::gpu::readback;
use crate::gpu::shaders;
use crate::gpu::types::{
    u64_of, LaplacianOut, ReduceParams, LAPLACIAN_FINISH_WORKGROUP, LAPLACIAN_ROW_WORKGROUP,
};
use crate::gpu::Gpu;
use crate::image::ColorImage;
use crate::measures::kernels;

/// Widest image whose per-row sums of `L²` fit the shader's u32 partials (`w · 1020² < 2³²`).
pub(crate) const MAX_LAPLACIAN_WIDTH: u32 = 4128;

/// σ ("VoL") on the GPU: `Var(L)` (population, ÷N) of the 3×3 Laplacian `[0 1 0; 1 −4 1; 0 1 0]`
/// of the grayscale image `gray = round(0.299 R + 0.587 G + 0.114 B)` (exact integer rounding, ties
/// up), borders `BORDER_REFLECT_101`. Gray levels². The integer sums are exact on the GPU, the
/// variance is formed in f64, so it equals the CPU reference to f64 rounding.
#[derive(Debug)]
pub struct VarianceOfLaplacian {
    gpu: Gpu,
    layout: wgpu::BindGroupLayout,
    rows: wgpu::ComputePipeline,
    finish: wgpu::ComputePipeline,
}

impl VarianceOfLaplacian {
    /// Builds the pipelines.
    pub fn new(gpu: &Gpu) -> Self {
        let module = shaders::LAPLACIAN.module(&gpu.device);
        let entries = [
            kernels::texture(0, kernels::FLOAT),
            kernels::storage(1, false),
            kernels::storage(2, false),
            kernels::uniform(3),
        ];
        let (layout, mut pipes) =
            kernels::pipelines(gpu, "laplacian", &module, &entries, &["row_main", "finish_main"]);
        let finish = pipes.pop().expect("two pipelines");
        let rows = pipes.pop().expect("two pipelines");
        VarianceOfLaplacian { gpu: gpu.clone(), layout, rows, finish }
    }

    /// σ of an RGBA8 texture with `TEXTURE_BINDING` usage (e.g. [`crate::Frame::color_texture`]).
    pub fn of_texture(&self, texture: &wgpu::Texture) -> Result<f64> {
        let (w, h) = (texture.width(), texture.height());
        if texture.format() != wgpu::TextureFormat::Rgba8Unorm {
            return Err(Error::invalid(
                "variance of Laplacian",
                format!("colour texture is {:?}, not Rgba8Unorm", texture.format()),
            ));
        }
        if w > MAX_LAPLACIAN_WIDTH {
            return Err(Error::TooLarge {
                what: format!("a {w}×{h} image for the Laplacian"),
                size: w as u64,
                limit: MAX_LAPLACIAN_WIDTH as u64,
            });
        }
        use wgpu::BufferUsages as U;
        let gpu = &self.gpu;
        let view = texture.create_view(&Default::default());
        let partials = kernels::buffer(gpu, "relocbench::laplacian::partials", h as u64 * 8, U::STORAGE);
        let out_size = std::mem::size_of::<LaplacianOut>() as u64;
        let results =
            kernels::buffer(gpu, "relocbench::laplacian::results", out_size, U::STORAGE | U::COPY_SRC);
        let params = ReduceParams { counts: [w, h, 0, 0] };
        let params_buf = kernels::buffer_init(
            gpu,
            "relocbench::laplacian::params",
            bytemuck::bytes_of(&params),
            U::UNIFORM,
        );
        let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("relocbench::laplacian"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) },
                wgpu::BindGroupEntry { binding: 1, resource: partials.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: results.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: params_buf.as_entire_binding() },
            ],
        });
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("relocbench::laplacian") });
        kernels::dispatch(
            &mut encoder,
            &bind_group,
            &[
                (&self.rows, [h.div_ceil(LAPLACIAN_ROW_WORKGROUP), 1, 1]),
                (&self.finish, [2u32.div_ceil(LAPLACIAN_FINISH_WORKGROUP), 1, 1]),
            ],
        );
        gpu.queue.submit([encoder.finish()]);
        let o: LaplacianOut = bytemuck::pod_read_unaligned(&readback::read_buffer(gpu, &results, out_size)?);
        let n = w as f64 * h as f64;
        let sum = u64_of(o.sum) as f64 - 1020.0 * n;
        let sq = u64_of(o.sq) as f64;
        let mean = sum / n;
        Ok((sq / n - mean * mean).max(0.0))
    }

    /// σ of an image on the CPU, uploaded to a texture first.
    pub fn of_image(&self, image: &ColorImage) -> Result<f64> {
        if image.width == 0 || image.height == 0 {
            return Err(Error::invalid("variance of Laplacian", "empty image"));
        }
        let texture = self.gpu.upload_rgba8(image, "relocbench::laplacian::image");
        self.of_texture(&texture)
    }
}
