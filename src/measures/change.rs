//! Scene change measures (docs/measures.md#scene-change (§6)) between a rescan render and a reference render from one pose,
//! on the GPU (`shaders/change.wgsl`); the f64 reference is [`crate::measures::change`].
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
//! `ζ_s` match the CPU to rounding of the final f64 formula; `ζ_g` is an f32 sum (per row, then over
//! the rows; written compensated, but lavapipe folds the compensation away). On a CPU adapter
//! `stats` computes the same bits from read-back images ([`change_of_images`]).

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::gpu::readback;
use crate::gpu::shaders;
use crate::gpu::types::{
    u64_of, ChangeOut, ReduceParams, CHANGE_FIELDS, CHANGE_FINISH_WORKGROUP, CHANGE_ROW_WORKGROUP,
};
use crate::gpu::Gpu;
use crate::measures::kernels;
use crate::render::{Frame, FrameImages, GpuModel, Renderer, Targets};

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
        Ok(self.measure_pairs(&[(rescan, reference)])?.pop().expect("one pair"))
    }

    /// [`Change::from_frames`] of many pairs with one submission and one readback of all their
    /// sums (`stats` on a real GPU: one round trip per chunk instead of one per frame). The same
    /// bits as one pair at a time (each pair has its own dispatches and buffers).
    pub(crate) fn measure_pairs(&self, pairs: &[(&Frame, &Frame)]) -> Result<Vec<ChangeMeasures>> {
        let get = |f: &Frame, what: &str| -> Result<[wgpu::Texture; 3]> {
            match (f.color_texture(), f.depth_texture(), f.id_texture()) {
                (Some(c), Some(d), Some(l)) => Ok([c.clone(), d.clone(), l.clone()]),
                _ => Err(Error::invalid(what, "change measures need a frame rendered with Targets::ALL")),
            }
        };
        let textures = pairs
            .iter()
            .map(|(a, b)| Ok((get(a, "rescan frame")?, get(b, "reference frame")?)))
            .collect::<Result<Vec<_>>>()?;
        self.of_texture_pairs(&textures)
    }

    /// [`Change::measure_pairs`] of the textures (colour, depth, ids) of each frame.
    fn of_texture_pairs(
        &self,
        pairs: &[([wgpu::Texture; 3], [wgpu::Texture; 3])],
    ) -> Result<Vec<ChangeMeasures>> {
        if pairs.is_empty() {
            return Ok(Vec::new());
        }
        let gpu = &self.gpu;
        let out_size = std::mem::size_of::<ChangeOut>() as u64;
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("relocbench::change") });
        let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("relocbench::change::staging"),
            size: out_size * pairs.len() as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut pixels = Vec::with_capacity(pairs.len());
        for (i, (a, b)) in pairs.iter().enumerate() {
            let (results, n) = self.encode_pair(&mut encoder, a, b)?;
            encoder.copy_buffer_to_buffer(&results, 0, &staging, i as u64 * out_size, out_size);
            pixels.push(n);
        }
        gpu.queue.submit([encoder.finish()]);
        readback::map_all(gpu, &[&staging])?;
        let bytes = staging.slice(..).get_mapped_range().map_err(readback::map_range_err)?.to_vec();
        staging.unmap();
        Ok(bytes
            .chunks_exact(out_size as usize)
            .zip(pixels)
            .map(|(bytes, pixels)| {
                let o: ChangeOut = bytemuck::pod_read_unaligned(bytes);
                let sums = ChangeSums {
                    pixels,
                    sum_a: o.sum_a.map(u64_of),
                    sum_b: o.sum_b.map(u64_of),
                    sq_a: u64_of(o.sq_a),
                    sq_b: u64_of(o.sq_b),
                    cross: u64_of(o.cross),
                    sqdiff: u64_of(o.sqdiff),
                };
                let totals = Totals {
                    sums,
                    both_ids: u64_of(o.both_ids),
                    diff_ids: u64_of(o.diff_ids),
                    both_depth: u64_of(o.both_depth),
                    depth_sum: o.depth_sum,
                };
                totals.measures()
            })
            .collect())
    }

    /// [`Change::from_frames`] of the textures of one pair, one submission.
    #[cfg(test)]
    fn of_textures(
        &self,
        rescan: &[wgpu::Texture; 3],
        reference: &[wgpu::Texture; 3],
    ) -> Result<ChangeMeasures> {
        Ok(self.of_texture_pairs(&[(rescan.clone(), reference.clone())])?.pop().expect("one pair"))
    }

    /// Encodes the two passes of one pair into `encoder`; returns the pair's results buffer
    /// (a [`ChangeOut`], `COPY_SRC`) and its pixel count.
    fn encode_pair(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        rescan: &[wgpu::Texture; 3],
        reference: &[wgpu::Texture; 3],
    ) -> Result<(wgpu::Buffer, u64)> {
        let (w, h) = (rescan[0].width(), rescan[0].height());
        let sizes: Vec<(u32, u32)> =
            rescan.iter().chain(reference).map(|t| (t.width(), t.height())).collect();
        if sizes.iter().any(|&s| s != (w, h)) {
            return Err(Error::invalid(
                "change measures",
                format!("frames differ in size: {:?} vs {:?}", sizes[0], sizes[3]),
            ));
        }
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let [ca, da, la] = rescan.each_ref().map(view);
        let [cb, db, lb] = reference.each_ref().map(view);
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
        kernels::dispatch(
            encoder,
            &bind_group,
            &[
                (&self.rows, [h.div_ceil(CHANGE_ROW_WORKGROUP), 1, 1]),
                (&self.finish, [CHANGE_FIELDS.div_ceil(CHANGE_FINISH_WORKGROUP), 1, 1]),
            ],
        );
        Ok((results, w as u64 * h as u64))
    }
}

/// What `shaders/change.wgsl` reduces two frames to: the exact integer sums and the depth sum as
/// its compensated f32 pair.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Totals {
    sums: ChangeSums,
    both_ids: u64,
    diff_ids: u64,
    both_depth: u64,
    /// `Σ |D_a − D_b|` in metres as the shader's compensated pair `(s, −c)` (`c = 0` on the CPU
    /// path, as on lavapipe).
    depth_sum: [f32; 2],
}

impl Totals {
    /// The four measures from the totals, in f64 (the same code for both paths).
    fn measures(&self) -> ChangeMeasures {
        let (rho_v, zeta_v) = self.sums.colour_measures();
        let dsum = self.depth_sum[0] as f64 + self.depth_sum[1] as f64;
        ChangeMeasures {
            rho_v,
            zeta_v,
            zeta_s: (self.both_ids > 0).then(|| self.diff_ids as f64 / self.both_ids as f64),
            zeta_g_mm: (self.both_depth > 0).then(|| dsum / self.both_depth as f64 * 1000.0),
        }
    }
}

/// The change measures of two frames' read-back images ([`Targets::ALL`], one size), computed on
/// the CPU in the arithmetic lavapipe gives `shaders/change.wgsl`: the colour and id sums are
/// exact integers (any order gives the same), and `Σ |D_a − D_b|` is an f32 sum along each row in
/// column order, then an f32 sum of the rows' sums in row order. The shader writes the second sum
/// compensated (Kahan), but lavapipe's compiler folds the compensation away, so on lavapipe the
/// result has the same bits as [`Change::from_frames`] (the unit tests compare them); on a device
/// that keeps the compensation, ζ_g differs by f32 rounding of the row totals (≈ 1e-7 relative,
/// within its 1e-3 mm tolerance). `stats` takes this path on CPU adapters only: there it is much
/// cheaper than the shader (lavapipe runs compute on the CPU, one invocation per row), given
/// images read back anyway ([`Renderer::render_read_batch`]).
pub(crate) fn change_of_images(rescan: &FrameImages, reference: &FrameImages) -> Result<ChangeMeasures> {
    Ok(totals_of_images(rescan, reference)?.measures())
}

/// [`change_of_images`]'s totals.
fn totals_of_images(rescan: &FrameImages, reference: &FrameImages) -> Result<Totals> {
    type Parts<'a> = (&'a [[u8; 4]], &'a [f32], &'a [u32], (u32, u32));
    fn get<'a>(f: &'a FrameImages, what: &str) -> Result<Parts<'a>> {
        match (&f.color, &f.depth, &f.ids) {
            (Some(c), Some(d), Some(l))
                if (c.width, c.height) == (d.width, d.height)
                    && (c.width, c.height) == (l.width, l.height) =>
            {
                Ok((&c.data, &d.data, &l.data, (c.width, c.height)))
            }
            _ => Err(Error::invalid(what, "change measures need colour, depth and ids of one size")),
        }
    }
    let (ca, da, la, size) = get(rescan, "rescan frame")?;
    let (cb, db, lb, size_b) = get(reference, "reference frame")?;
    if size != size_b {
        return Err(Error::invalid(
            "change measures",
            format!("frames differ in size: {size:?} vs {size_b:?}"),
        ));
    }
    let w = size.0 as usize;
    let mut t = Totals {
        sums: ChangeSums { pixels: ca.len() as u64, ..Default::default() },
        both_ids: 0,
        diff_ids: 0,
        both_depth: 0,
        depth_sum: [0.0; 2],
    };
    if w > 0 {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { sums_avx2(ca, cb, la, lb, da, db, w, &mut t) };
            return Ok(t);
        }
        sums(ca, cb, la, lb, da, db, w, &mut t);
    }
    Ok(t)
}

/// [`sums`] built with AVX2 (integer sums and element-wise f32 additions in the same order: the
/// same bits as the baseline build).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn sums_avx2(
    ca: &[[u8; 4]],
    cb: &[[u8; 4]],
    la: &[u32],
    lb: &[u32],
    da: &[f32],
    db: &[f32],
    w: usize,
    t: &mut Totals,
) {
    sums(ca, cb, la, lb, da, db, w, t)
}

/// [`totals_of_images`]'s sums of images `w` pixels wide (`w > 0`), into `t`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sums(
    ca: &[[u8; 4]],
    cb: &[[u8; 4]],
    la: &[u32],
    lb: &[u32],
    da: &[f32],
    db: &[f32],
    w: usize,
    t: &mut Totals,
) {
    // Colour and ids: exact integer sums in u32 over blocks of at most COLOUR_BLOCK pixels
    // (3 · 255² · 16384 < 2³²), added up in u64; the order does not matter.
    for (pa, pb) in ca.chunks(COLOUR_BLOCK).zip(cb.chunks(COLOUR_BLOCK)) {
        colour_block(bytemuck::cast_slice(pa), bytemuck::cast_slice(pb), &mut t.sums);
    }
    for (la, lb) in la.chunks(COLOUR_BLOCK).zip(lb.chunks(COLOUR_BLOCK)) {
        let (mut both, mut diff) = (0u32, 0u32);
        for (&a, &b) in la.iter().zip(lb) {
            let both_here = (a != 0) & (b != 0);
            both += both_here as u32;
            diff += (both_here & (a != b)) as u32;
        }
        t.both_ids += both as u64;
        t.diff_ids += diff as u64;
    }
    // Depth: the shader's f32 sum along each row, in column order, then the rows' sums in row
    // order as a plain f32 sum: what lavapipe computes for the shader's compensated loop (its
    // compiler folds the compensation `(t − s) − y` to 0, as the float rules it applies to SPIR-V
    // without `NoContraction` allow; the unit tests compare the bits with the shader's). Adding
    // +0.0 for an invalid pixel leaves a (non-negative) sum's bits unchanged, so the branch-free
    // form is the same sum.
    let mut s = 0.0f32;
    let (ga, gb) = (da.chunks_exact(w * DEPTH_ROWS), db.chunks_exact(w * DEPTH_ROWS));
    let (rest_a, rest_b) = (ga.remainder(), gb.remainder());
    // DEPTH_ROWS rows side by side: independent sums, each in its row's column order.
    for (ga, gb) in ga.zip(gb) {
        let (mut rows, mut count) = ([0.0f32; DEPTH_ROWS], [0u32; DEPTH_ROWS]);
        for c in 0..w {
            for j in 0..DEPTH_ROWS {
                let (v, valid) = depth_term(ga[j * w + c], gb[j * w + c]);
                rows[j] += v;
                count[j] += valid;
            }
        }
        for j in 0..DEPTH_ROWS {
            s += rows[j];
            t.both_depth += count[j] as u64;
        }
    }
    for (ra, rb) in rest_a.chunks_exact(w).zip(rest_b.chunks_exact(w)) {
        let (mut row, mut count) = (0.0f32, 0u32);
        for (&a, &b) in ra.iter().zip(rb) {
            let (v, valid) = depth_term(a, b);
            row += v;
            count += valid;
        }
        s += row;
        t.both_depth += count as u64;
    }
    t.depth_sum = [s, 0.0];
}

/// Rows of depth [`sums`] adds side by side.
const DEPTH_ROWS: usize = 8;

/// A pixel's term of `Σ |D_a − D_b|` and whether both depths are valid: `(|a − b|, 1)`, or
/// `(+0.0, 0)`, without a branch.
#[inline(always)]
fn depth_term(a: f32, b: f32) -> (f32, u32) {
    let valid = ((a > 0.0) & (b > 0.0)) as u32;
    (f32::from_bits((a - b).abs().to_bits() & 0u32.wrapping_sub(valid)), valid)
}

/// Pixels per block of [`totals_of_images`]'s u32 colour sums: `3 · 255² · COLOUR_BLOCK < 2³²`.
const COLOUR_BLOCK: usize = 16384;

/// Adds the exact colour sums of one block of pixels (R, G, B; RGBA8 words, little-endian) to `s`.
#[inline(always)]
fn colour_block(pa: &[u32], pb: &[u32], s: &mut ChangeSums) {
    let (mut sa, mut sb) = ([0u32; 3], [0u32; 3]);
    let (mut sqa, mut sqb, mut cross, mut sqd) = (0u32, 0u32, 0u32, 0u32);
    for (&x, &y) in pa.iter().zip(pb) {
        let a = [x & 255, (x >> 8) & 255, (x >> 16) & 255];
        let b = [y & 255, (y >> 8) & 255, (y >> 16) & 255];
        for c in 0..3 {
            sa[c] += a[c];
            sb[c] += b[c];
            let d = a[c] as i32 - b[c] as i32;
            sqa += a[c] * a[c];
            sqb += b[c] * b[c];
            cross += a[c] * b[c];
            sqd += (d * d) as u32;
        }
    }
    for c in 0..3 {
        s.sum_a[c] += sa[c] as u64;
        s.sum_b[c] += sb[c] as u64;
    }
    s.sq_a += sqa as u64;
    s.sq_b += sqb as u64;
    s.cross += cross as u64;
    s.sqdiff += sqd as u64;
}

#[cfg(test)]
mod tests;
