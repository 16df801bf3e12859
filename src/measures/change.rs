//! Scene change measures (docs/measures.md#scene-change (§6)) between a rescan render and a reference render from one pose,
//! on the GPU (`shaders/change.wgsl`); the f64 reference is [`crate::measures::cpu::change`].
//!
//! With `I, I'` the colour images (R, G, B as integers 0–255, alpha ignored), `N` pixels, `μ_c`
//! per-channel means, sums over all pixels and the three channels:
//!
//! * `ρ_v = Σ (I−μ)(I'−μ') / √(Σ (I−μ)² · Σ (I'−μ')²)` — OpenCV `TM_CCOEFF_NORMED`, with OpenCV's
//!   guard (`|num| ≥ den` → ±1 when within 12.5%, else 0) and 0 when either image has zero
//!   variance (docs/measures.md#scene-change (§6); OpenCV itself returns 1 for a constant template);
//! * `ζ_v = Σ (I−I')² / √(Σ I² · Σ I'²)` — `TM_SQDIFF_NORMED`, clipped to 1; 1 when either image
//!   is all black;
//! * `ζ_s` = fraction of pixels with both ids ≠ 0 whose ids differ (`None` if no such pixel);
//! * `ζ_g` = mean `|D − D'|` over pixels with both depths > 0, in millimetres (`None` if none).
//!
//! The colour and id sums are exact integers on the GPU (64-bit, as two u32 words), so `ρ_v`, `ζ_v`,
//! `ζ_s` match the CPU to rounding of the final f64 formula; `ζ_g` is an f32 sum (compensated).

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::gpu::readback;
use crate::gpu::shaders;
use crate::gpu::types::{
    u64_of, ChangeOut, ReduceParams, CHANGE_FIELDS, CHANGE_FINISH_WORKGROUP, CHANGE_ROW_WORKGROUP,
};
use crate::gpu::Gpu;
use crate::measures::kernels;
use crate::render::{Frame, GpuModel, Renderer, Targets};

/// The four change measures of one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChangeMeasures {
    /// `ρ_v` ("NCCOEFF"), in `[−1, 1]`; 1 = identical up to brightness/contrast.
    pub rho_v: f64,
    /// `ζ_v` ("NSSD"), in `[0, 1]`; 0 = identical.
    pub zeta_v: f64,
    /// `ζ_s` ("SemanticChange"), fraction in `[0, 1]`; `None` when no pixel has both ids.
    pub zeta_s: Option<f64>,
    /// `ζ_g` ("GeometricChange"), millimetres; `None` when no pixel has both depths.
    pub zeta_g_mm: Option<f64>,
}

/// OpenCV's normalisation of `TM_CCOEFF_NORMED`: `num / √(var_a · var_b)` with its guard; 0 when
/// either variance is 0 (docs/measures.md#scene-change (§6)).
pub(crate) fn cc_normed(num: f64, var_a: f64, var_b: f64) -> f64 {
    let t = var_a.max(0.0).sqrt() * var_b.max(0.0).sqrt();
    if t.is_nan() || t <= 0.0 {
        0.0
    } else if num.abs() < t {
        num / t
    } else if num.abs() < t * 1.125 {
        num.signum()
    } else {
        0.0
    }
}

/// OpenCV's normalisation of `TM_SQDIFF_NORMED`: `num / √(sq_a · sq_b)`, 1 when that reaches 1
/// or the denominator is 0.
pub(crate) fn sqdiff_normed(num: f64, sq_a: f64, sq_b: f64) -> f64 {
    let t = sq_a.sqrt() * sq_b.sqrt();
    if num < t {
        num / t
    } else {
        1.0
    }
}

/// Exact integer colour sums of two images (channels R, G, B).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct ChangeSums {
    pub pixels: u64,
    pub sum_a: [u64; 3],
    pub sum_b: [u64; 3],
    pub sq_a: u64,
    pub sq_b: u64,
    pub cross: u64,
    pub sqdiff: u64,
}

impl ChangeSums {
    /// `(ρ_v, ζ_v)` from the sums, in f64.
    pub(crate) fn colour_measures(&self) -> (f64, f64) {
        let n = self.pixels as f64;
        let (mut num, mut var_a, mut var_b) = (self.cross as f64, self.sq_a as f64, self.sq_b as f64);
        for c in 0..3 {
            let (a, b) = (self.sum_a[c] as f64, self.sum_b[c] as f64);
            num -= a * b / n;
            var_a -= a * a / n;
            var_b -= b * b / n;
        }
        (cc_normed(num, var_a, var_b), sqdiff_normed(self.sqdiff as f64, self.sq_a as f64, self.sq_b as f64))
    }
}

/// The GPU change-measure pipelines. Build once with [`Change::new`].
#[derive(Debug)]
pub struct Change {
    gpu: Gpu,
    layout: wgpu::BindGroupLayout,
    rows: wgpu::ComputePipeline,
    finish: wgpu::ComputePipeline,
}

impl Change {
    /// Builds the pipelines of `shaders/change.wgsl`.
    pub fn new(gpu: &Gpu) -> Change {
        let module = shaders::CHANGE.module(&gpu.device);
        let entries = [
            kernels::texture(0, kernels::FLOAT),
            kernels::texture(1, kernels::FLOAT),
            kernels::texture(2, kernels::FLOAT),
            kernels::texture(3, kernels::FLOAT),
            kernels::texture(4, kernels::UINT),
            kernels::texture(5, kernels::UINT),
            kernels::storage(6, false),
            kernels::storage(7, false),
            kernels::uniform(8),
        ];
        let (layout, mut pipes) =
            kernels::pipelines(gpu, "change", &module, &entries, &["row_main", "finish_main"]);
        let finish = pipes.pop().expect("two pipelines");
        let rows = pipes.pop().expect("two pipelines");
        Change { gpu: gpu.clone(), layout, rows, finish }
    }

    /// Renders `rescan` (`M`) and `reference` (`M'`) from `pose` with all targets and reduces the
    /// two frames on the GPU ([`Change::from_frames`]). Only the sums come back.
    pub fn measure(
        &self,
        renderer: &Renderer,
        rescan: &GpuModel,
        reference: &GpuModel,
        pose: &Pose,
        k: &Intrinsics,
    ) -> Result<ChangeMeasures> {
        let a = renderer.render(rescan, pose, k, Targets::ALL)?;
        let b = renderer.render(reference, pose, k, Targets::ALL)?;
        self.from_frames(&a, &b)
    }

    /// The change measures of two frames rendered with [`Targets::ALL`] at one size.
    pub fn from_frames(&self, rescan: &Frame, reference: &Frame) -> Result<ChangeMeasures> {
        let get = |f: &Frame, what: &str| -> Result<[wgpu::TextureView; 3]> {
            let missing = || Error::invalid(what, "change measures need a frame rendered with Targets::ALL");
            let view =
                |t: Option<&wgpu::Texture>| t.map(|t| t.create_view(&Default::default())).ok_or_else(missing);
            Ok([view(f.color_texture())?, view(f.depth_texture())?, view(f.id_texture())?])
        };
        let (w, h) = (rescan.intrinsics.width, rescan.intrinsics.height);
        let sizes =
            [rescan.color_texture(), reference.color_texture()].map(|t| t.map(|t| (t.width(), t.height())));
        if sizes[0] != sizes[1] {
            return Err(Error::invalid(
                "change measures",
                format!("frames differ in size: {:?} vs {:?}", sizes[0], sizes[1]),
            ));
        }
        let [ca, da, la] = get(rescan, "rescan frame")?;
        let [cb, db, lb] = get(reference, "reference frame")?;
        use wgpu::BufferUsages as U;
        let gpu = &self.gpu;
        let partials = kernels::buffer(
            gpu,
            "relocbench::change::partials",
            h as u64 * CHANGE_FIELDS as u64 * 4,
            U::STORAGE,
        );
        let out_size = std::mem::size_of::<ChangeOut>() as u64;
        let results = kernels::buffer(gpu, "relocbench::change::results", out_size, U::STORAGE | U::COPY_SRC);
        let params = ReduceParams { counts: [w, h, 0, 0] };
        let params_buf =
            kernels::buffer_init(gpu, "relocbench::change::params", bytemuck::bytes_of(&params), U::UNIFORM);
        fn tex(binding: u32, v: &wgpu::TextureView) -> wgpu::BindGroupEntry<'_> {
            wgpu::BindGroupEntry { binding, resource: wgpu::BindingResource::TextureView(v) }
        }
        let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("relocbench::change"),
            layout: &self.layout,
            entries: &[
                tex(0, &ca),
                tex(1, &cb),
                tex(2, &da),
                tex(3, &db),
                tex(4, &la),
                tex(5, &lb),
                wgpu::BindGroupEntry { binding: 6, resource: partials.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 7, resource: results.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 8, resource: params_buf.as_entire_binding() },
            ],
        });
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("relocbench::change") });
        kernels::dispatch(
            &mut encoder,
            &bind_group,
            &[
                (&self.rows, [h.div_ceil(CHANGE_ROW_WORKGROUP), 1, 1]),
                (&self.finish, [CHANGE_FIELDS.div_ceil(CHANGE_FINISH_WORKGROUP), 1, 1]),
            ],
        );
        gpu.queue.submit([encoder.finish()]);
        let bytes = readback::read_buffer(gpu, &results, out_size)?;
        let o: ChangeOut = bytemuck::pod_read_unaligned(&bytes);
        let sums = ChangeSums {
            pixels: w as u64 * h as u64,
            sum_a: o.sum_a.map(u64_of),
            sum_b: o.sum_b.map(u64_of),
            sq_a: u64_of(o.sq_a),
            sq_b: u64_of(o.sq_b),
            cross: u64_of(o.cross),
            sqdiff: u64_of(o.sqdiff),
        };
        let (rho_v, zeta_v) = sums.colour_measures();
        let (both_ids, diff_ids, both_depth) = (u64_of(o.both_ids), u64_of(o.diff_ids), u64_of(o.both_depth));
        let dsum = o.depth_sum[0] as f64 + o.depth_sum[1] as f64;
        Ok(ChangeMeasures {
            rho_v,
            zeta_v,
            zeta_s: (both_ids > 0).then(|| diff_ids as f64 / both_ids as f64),
            zeta_g_mm: (both_depth > 0).then(|| dsum / both_depth as f64 * 1000.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Image;
    use crate::measures::cpu;
    use crate::render::FrameImages;

    fn frame(rng: &mut crate::synth::Rng, w: u32, h: u32, constant: bool) -> FrameImages {
        let mut next = || (rng.next_u64() >> 33) as u32;
        let color = (0..w * h)
            .map(|_| if constant { [7, 7, 7, 255] } else { [next() as u8, next() as u8, next() as u8, 255] })
            .collect();
        let depth = (0..w * h).map(|_| (next() % 4) as f32 * 0.7).collect();
        let ids = (0..w * h).map(|_| next() % 3).collect();
        FrameImages {
            color: Some(Image::from_vec(w, h, color)),
            depth: Some(Image::from_vec(w, h, depth)),
            ids: Some(Image::from_vec(w, h, ids)),
        }
    }

    /// The GPU's integer-sum formulation of ρ_v and ζ_v equals the two-pass f64 reference.
    #[test]
    fn integer_sums_match_the_two_pass_reference() {
        let mut rng = crate::synth::Rng::new(3);
        for (w, h, constant) in [(1, 1, false), (13, 7, false), (64, 48, false), (9, 9, true)] {
            let a = frame(&mut rng, w, h, false);
            let b = frame(&mut rng, w, h, constant);
            let (rho, zeta) = cpu::change_sums(&a, &b).colour_measures();
            let reference = cpu::change(&a, &b);
            assert!((rho - reference.rho_v).abs() < 1e-12, "{rho} vs {}", reference.rho_v);
            assert!((zeta - reference.zeta_v).abs() < 1e-12, "{zeta} vs {}", reference.zeta_v);
            if constant {
                assert_eq!(rho, 0.0);
            }
        }
    }

    #[test]
    fn opencv_guards() {
        assert_eq!(cc_normed(1.0, 0.0, 4.0), 0.0);
        assert_eq!(cc_normed(2.1, 2.0, 2.0), 1.0); // within 12.5% above the denominator: ±1
        assert_eq!(cc_normed(-2.1, 2.0, 2.0), -1.0);
        assert_eq!(cc_normed(3.0, 2.0, 2.0), 0.0);
        assert_eq!(sqdiff_normed(5.0, 0.0, 3.0), 1.0);
        assert_eq!(sqdiff_normed(5.0, 2.0, 2.0), 1.0);
        assert_eq!(sqdiff_normed(2.0, 4.0, 4.0), 0.5);
    }
}
