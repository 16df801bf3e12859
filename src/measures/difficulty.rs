//! Frame difficulty (docs/measures.md#frame-difficulty (§7)): σ, the variance of the Laplacian, on the GPU
//! (`shaders/laplacian.wgsl`; f64 reference [`crate::measures::variance_of_laplacian`]).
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

/// σ on the CPU with the same bits as the f64 reference
/// [`crate::measures::variance_of_laplacian`], several times faster: the Laplacian of the
/// integer gray image is an integer (|L| ≤ 2040), so the reference's f64 values and its first
/// pass (`Σ L`, exact in f64 for any image under 2^42 pixels) are computed here in integers, with
/// the reflected borders handled once per row instead of per tap; the second pass is the
/// reference's own sequential f64 sum `Σ (L − mean)²` in row-major order, so the rounding is the
/// same. `stats` computes σ of the colour files with it on CPU adapters.
pub(crate) fn variance_of_laplacian_cpu(image: &ColorImage) -> f64 {
    let (w, h) = (image.width as usize, image.height as usize);
    if w == 0 || h == 0 {
        return 0.0;
    }
    let g: Vec<i32> = image.data.iter().map(|&p| crate::measures::reference::gray(p)).collect();
    let reflect = |i: isize, n: usize| crate::measures::reference::reflect101(i as i64, n as i64);
    let mut lap: Vec<i32> = vec![0; w * h];
    let mut total: i64 = 0;
    for r in 0..h {
        let up = &g[reflect(r as isize - 1, h) * w..][..w];
        let down = &g[reflect(r as isize + 1, h) * w..][..w];
        let row = &g[r * w..][..w];
        let out = &mut lap[r * w..][..w];
        // Vertical taps and the centre, every column at once.
        for c in 0..w {
            out[c] = up[c] + down[c] - 4 * row[c];
        }
        // Horizontal taps: interior columns, then the two reflected borders.
        if w == 1 {
            out[0] += 2 * row[0];
        } else {
            for c in 1..w - 1 {
                out[c] += row[c - 1] + row[c + 1];
            }
            out[0] += 2 * row[1];
            out[w - 1] += 2 * row[w - 2];
        }
        total += out.iter().map(|&l| l as i64).sum::<i64>();
    }
    let n = lap.len() as f64;
    let mean = total as f64 / n;
    let mut sq = 0.0f64;
    for &l in &lap {
        let d = l as f64 - mean;
        sq += d * d;
    }
    sq / n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Image;
    use crate::measures::reference as cpu;

    fn random(w: u32, h: u32, seed: u64, levels: u32) -> ColorImage {
        let mut rng = relocbench_rng::Rng::new(seed);
        let data = (0..w * h)
            .map(|_| {
                let mut v = || ((rng.next_u64() >> 33) as u32 % levels) as u8;
                [v(), v(), v(), 255]
            })
            .collect();
        Image::from_vec(w, h, data)
    }

    /// The fast σ has the reference's bits on random images of awkward sizes (length-1 and
    /// length-2 axes, odd sizes, a full 540×960 frame), on low-contrast and constant images, and
    /// on a smooth gradient; negative control: one changed pixel changes the value.
    #[test]
    fn fast_vol_has_the_reference_bits() {
        let sizes = [(1, 1), (1, 7), (7, 1), (2, 2), (2, 5), (3, 3), (17, 5), (64, 48), (540, 960)];
        for (i, &(w, h)) in sizes.iter().enumerate() {
            for levels in [256, 3] {
                let img = random(w, h, i as u64 * 7 + levels as u64, levels);
                let (a, b) = (variance_of_laplacian_cpu(&img), cpu::variance_of_laplacian(&img));
                assert_eq!(a.to_bits(), b.to_bits(), "{w}×{h}, {levels} levels: {a} vs {b}");
            }
        }
        let flat = Image::filled(9, 4, [40u8, 90, 200, 255]);
        assert_eq!(variance_of_laplacian_cpu(&flat), 0.0);
        let ramp = Image::from_vec(
            31,
            9,
            (0..31 * 9).map(|i| [(i % 31 * 8) as u8, (i / 31 * 20) as u8, 7, 255]).collect(),
        );
        assert_eq!(variance_of_laplacian_cpu(&ramp).to_bits(), cpu::variance_of_laplacian(&ramp).to_bits());
        // Negative control: the comparison sees a one-pixel change.
        let img = random(64, 48, 5, 256);
        let mut moved = img.clone();
        moved.data[64 * 20 + 30][1] ^= 0x40;
        assert_ne!(variance_of_laplacian_cpu(&moved).to_bits(), cpu::variance_of_laplacian(&img).to_bits());
    }
}
