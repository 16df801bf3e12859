//! Per-pixel DCRE maps (docs/report.md, docs/measures.md#dcre (§4)): where in the image a predicted
//! pose is wrong.
//!
//! For each pixel `u = (c, r)` with `D(u) ≠ 0`, the map holds the summand of DCRE,
//! `e(u) = min(‖û − u‖ / √(w²+h²), 1)` (NaN and ±inf → 1; strict: `X̂z ≤ 0` → 1) where `û`
//! projects `P̂⁻¹·P·X(u)`; pixels with `D(u) = 0` are invalid and hold NaN. The mean of the map
//! over its valid pixels is the scalar DCRE of [`crate::measures::DcreScorer`] on the same
//! backend (to ~1e-7; `tests/suite/measures_dcre_map.rs` checks 1e-6).
//!
//! [`DcreMapper`] is the front door, on the same [`DcreBackend`]s as the scorer: the f64
//! reference (its own formula below, not shared with the kernels it checks), the f32 CPU kernel
//! (`e(u)` of [`crate::measures::fast`], the public evaluation's arithmetic) or the WGSL shader
//! `shaders/dcre_map.wgsl` (one invocation per pixel). [`DcreMap::colorize`] exports it with the
//! Turbo colour map, a legend bar and invalid pixels hatched.

use glam::{DMat4, DVec3};
use rayon::prelude::*;

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::gpu::readback;
use crate::gpu::shaders;
use crate::gpu::types::{DcreItemGpu, DCRE_MAP_WORKGROUP};
use crate::gpu::Gpu;
use crate::image::{ColorImage, DepthImage, Image};
use crate::measures::dcre::DcreOptions;
use crate::measures::fast::{dcre_rows, pixel_error_f32, row_base};
use crate::measures::kernels;
use crate::measures::DcreBackend;

/// A per-pixel DCRE map: `e(u) ∈ [0, 1]` per pixel, NaN where the depth is 0.
#[derive(Clone, Debug, PartialEq)]
pub struct DcreMap {
    /// The per-pixel errors, row-major, NaN = invalid (no depth).
    pub image: Image<f32>,
}

impl DcreMap {
    /// The mean over the valid pixels, summed in f64: the frame's DCRE. `None` without one.
    pub fn mean(&self) -> Option<f64> {
        let (s, n) = self
            .image
            .data
            .iter()
            .filter(|v| !v.is_nan())
            .fold((0.0f64, 0usize), |(s, n), &v| (s + v as f64, n + 1));
        (n > 0).then(|| s / n as f64)
    }

    /// The map reduced by an integer `factor` per axis (mean of the valid pixels of each block,
    /// NaN where a block has none), for display. `factor` 0 or 1 returns a copy.
    #[cfg_attr(not(feature = "plot"), allow(dead_code))]
    pub(crate) fn downscaled(&self, factor: u32) -> DcreMap {
        let f = factor.max(1);
        let (w, h) = (self.image.width.div_ceil(f), self.image.height.div_ceil(f));
        let mut data = Vec::with_capacity((w * h) as usize);
        for br in 0..h {
            for bc in 0..w {
                let (mut s, mut n) = (0.0f64, 0u32);
                for r in br * f..((br + 1) * f).min(self.image.height) {
                    for c in bc * f..((bc + 1) * f).min(self.image.width) {
                        let v = *self.image.get(c, r);
                        if !v.is_nan() {
                            s += v as f64;
                            n += 1;
                        }
                    }
                }
                data.push(if n > 0 { (s / n as f64) as f32 } else { f32::NAN });
            }
        }
        DcreMap { image: Image::from_vec(w, h, data) }
    }

    /// The map in the Turbo colour map (`0` dark blue … `max` dark red, values at or above `max`
    /// saturate), invalid pixels hatched grey, with a legend bar below the image: the colour ramp,
    /// ticks at `0`, `max/2` and `max` labelled with their values, and the invalid swatch.
    /// The legend needs the image at least 96 pixels wide; narrower maps get the bar without
    /// labels. `max` must be positive (a programmer error otherwise: panics).
    pub fn colorize(&self, max: f64) -> ColorImage {
        assert!(max > 0.0, "colour map maximum must be positive");
        let (w, h) = (self.image.width, self.image.height);
        let legend_h = LEGEND_HEIGHT;
        let mut out: ColorImage = Image::filled(w, h + legend_h, [255, 255, 255, 255]);
        for r in 0..h {
            for c in 0..w {
                let v = *self.image.get(c, r);
                *out.get_mut(c, r) = if v.is_nan() { hatch(c, r) } else { turbo(v as f64 / max) };
            }
        }
        draw_legend(&mut out, h, max);
        out
    }
}

/// Pixels of the legend strip below a colourised map.
pub(crate) const LEGEND_HEIGHT: u32 = 40;

/// The hatch of invalid pixels: light and mid grey diagonal stripes.
pub(crate) fn hatch(c: u32, r: u32) -> [u8; 4] {
    if ((c + r) / 3).is_multiple_of(2) {
        [200, 200, 200, 255]
    } else {
        [140, 140, 140, 255]
    }
}

/// Google's Turbo colour map (its published polynomial fit), `t` clamped to `[0, 1]`.
pub(crate) fn turbo(t: f64) -> [u8; 4] {
    let t = if t.is_nan() { 1.0 } else { t.clamp(0.0, 1.0) };
    let r = 0.13572138
        + t * (4.6153926 + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
    let g = 0.09140261
        + t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
    let b = 0.1066733
        + t * (12.64194608 + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
    let q = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [q(r), q(g), q(b), 255]
}

/// A 3×5 bitmap font for the legend's labels (rows top to bottom, 3 bits each, MSB left).
fn glyph(ch: char) -> [u8; 5] {
    match ch {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 2, 2],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '+' => [0, 2, 7, 2, 0],
        'D' => [6, 5, 5, 5, 6],
        'C' => [7, 4, 4, 4, 7],
        'R' => [6, 5, 6, 5, 5],
        'E' => [7, 4, 6, 4, 7],
        'i' => [2, 0, 2, 2, 2],
        'n' => [0, 6, 5, 5, 5],
        'v' => [0, 5, 5, 5, 2],
        'a' => [0, 6, 1, 7, 7],
        'l' => [2, 2, 2, 2, 2],
        'd' => [1, 1, 3, 5, 3],
        _ => [0; 5],
    }
}

/// Glyph scale: 3×5 cells become 6×10 pixels, 8 pixels per character.
const GLYPH_SCALE: u32 = 2;
const ADVANCE: u32 = 4 * GLYPH_SCALE;

fn text_width(s: &str) -> u32 {
    s.chars().count() as u32 * ADVANCE
}

fn draw_text(img: &mut ColorImage, x: i64, y: u32, s: &str) {
    for (i, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3u32 {
                if bits >> (2 - col) & 1 == 0 {
                    continue;
                }
                for dy in 0..GLYPH_SCALE {
                    for dx in 0..GLYPH_SCALE {
                        let px = x + (i as u32 * ADVANCE + col * GLYPH_SCALE + dx) as i64;
                        let py = y + row as u32 * GLYPH_SCALE + dy;
                        if px >= 0 && (px as u32) < img.width && py < img.height {
                            *img.get_mut(px as u32, py) = [0, 0, 0, 255];
                        }
                    }
                }
            }
        }
    }
}

/// Shortest decimal of a tick value (`0`, `0.25`, `0.5`).
fn tick_label(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() {
        "0".into()
    } else {
        s.to_string()
    }
}

/// The legend strip at rows `top..top + LEGEND_HEIGHT`: ramp (rows +3..+13), tick marks, labels
/// (+17..+27), then the invalid swatch and "DCRE" (+29..+39).
fn draw_legend(img: &mut ColorImage, top: u32, max: f64) {
    let w = img.width;
    let (x0, x1) = (4u32.min(w / 8), w - 4u32.min(w / 8));
    let span = (x1 - x0).max(1);
    for c in x0..x1 {
        let color = turbo((c - x0) as f64 / (span - 1).max(1) as f64);
        for r in top + 3..top + 13 {
            *img.get_mut(c, r) = color;
        }
    }
    if w < 96 {
        return;
    }
    for (i, v) in [0.0, max / 2.0, max].into_iter().enumerate() {
        let x = x0 + ((span - 1) as f64 * i as f64 / 2.0).round() as u32;
        for r in top + 13..top + 16 {
            *img.get_mut(x.min(w - 1), r) = [0, 0, 0, 255];
        }
        let label = if i == 2 { format!("{}+", tick_label(v)) } else { tick_label(v) };
        let tw = text_width(&label) as i64;
        let lx = match i {
            0 => x as i64,
            1 => x as i64 - tw / 2,
            _ => x as i64 - tw + 2,
        };
        draw_text(img, lx, top + 17, &label);
    }
    draw_text(img, x0 as i64, top + 29, "DCRE");
    let label_w = text_width("invalid");
    let sx = (x1 as i64 - label_w as i64 - 14).max(0) as u32;
    for r in top + 29..top + 39 {
        for c in sx..sx + 10 {
            *img.get_mut(c, r) = hatch(c, r);
        }
    }
    draw_text(img, sx as i64 + 14, top + 29, "invalid");
}

/// Per-pixel DCRE maps on a chosen backend. Build once, reuse for every frame.
///
/// ```no_run
/// # fn main() -> relocbench::Result<()> {
/// use relocbench::measures::{DcreBackend, DcreMapper, DcreOptions};
/// use relocbench::{DepthImage, Gpu, GpuOptions, Image, Intrinsics, Pose};
///
/// let gpu = Gpu::new(&GpuOptions::cpu())?;
/// let mapper = DcreMapper::new(Some(&gpu), DcreBackend::Gpu, DcreOptions::default())?;
/// let k = Intrinsics::new(50.0, 50.0, 15.5, 11.5, 32, 24);
/// let depth: DepthImage = Image::from_vec(32, 24, vec![2.0; 32 * 24]);
/// let map = mapper.map(&depth, &k, &Pose::IDENTITY, &Pose::IDENTITY)?;
/// assert_eq!(map.mean(), Some(0.0));
/// map.colorize(0.5).save_png("dcre.png")?;
/// # Ok(())
/// # }
/// ```
#[derive(Debug)]
pub struct DcreMapper {
    backend: DcreBackend,
    strict: bool,
    shader: Option<MapShader>,
}

#[derive(Debug)]
struct MapShader {
    gpu: Gpu,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

impl DcreMapper {
    /// A mapper on `backend` ([`DcreBackend::Gpu`] needs `gpu`: an error without it; the CPU
    /// backends ignore it). `options.strict` as for [`crate::measures::DcreScorer`]; the
    /// reduction strategy does not apply (no reduction).
    pub fn new(gpu: Option<&Gpu>, backend: DcreBackend, options: DcreOptions) -> Result<DcreMapper> {
        let shader = match (backend, gpu) {
            (DcreBackend::Gpu, Some(g)) => {
                let module = shaders::DCRE_MAP.module(&g.device);
                let entries = [kernels::uniform(0), kernels::storage(1, true), kernels::storage(2, false)];
                let (layout, mut pipes) = kernels::pipelines(g, "dcre_map", &module, &entries, &["map_main"]);
                Some(MapShader { gpu: g.clone(), layout, pipeline: pipes.pop().expect("one pipeline") })
            }
            (DcreBackend::Gpu, None) => {
                return Err(Error::invalid("DCRE map", "the gpu backend needs a Gpu"));
            }
            _ => None,
        };
        Ok(DcreMapper { backend, strict: options.strict, shader })
    }

    /// The DCRE map of `depth` (rendered or read at `gt`, intrinsics `k`, metres) with `pred` as
    /// the prediction. Errors when the depth's size differs from `k`, or on a GPU failure.
    pub fn map(&self, depth: &DepthImage, k: &Intrinsics, gt: &Pose, pred: &Pose) -> Result<DcreMap> {
        if (depth.width, depth.height) != (k.width, k.height)
            || depth.data.len() != depth.width as usize * depth.height as usize
        {
            return Err(Error::invalid(
                "DCRE map depth",
                format!(
                    "depth is {}×{} but the intrinsics are {}×{}",
                    depth.width, depth.height, k.width, k.height
                ),
            ));
        }
        let data = match (self.backend, &self.shader) {
            (DcreBackend::Reference, _) => reference_map(depth, k, gt, pred, self.strict),
            (DcreBackend::Gpu, Some(s)) => s.run(depth, k, gt, pred, self.strict)?,
            _ => fast_map(depth, k, gt, pred, self.strict),
        };
        Ok(DcreMap { image: Image::from_vec(depth.width, depth.height, data) })
    }
}

/// The f64 reference of the map, from the formula of docs/measures.md#dcre (§4) written out here:
/// `X = z·((c − cx)/fx, (r − cy)/fy, 1)`, `X̂ = P̂⁻¹·P·X`, `û = (fx·X̂x/X̂z + cx, fy·X̂y/X̂z + cy)`.
fn reference_map(depth: &DepthImage, k: &Intrinsics, gt: &Pose, pred: &Pose, strict: bool) -> Vec<f32> {
    let pred_from_gt: DMat4 = pred.world_from_camera.inverse() * gt.world_from_camera;
    let diag = ((k.width as f64).powi(2) + (k.height as f64).powi(2)).sqrt();
    let w = depth.width as usize;
    depth
        .data
        .par_chunks(w.max(1))
        .enumerate()
        .flat_map_iter(|(r, row)| {
            row.iter().enumerate().map(move |(c, &z)| {
                if z == 0.0 {
                    return f32::NAN;
                }
                let (cf, rf, z) = (c as f64, r as f64, z as f64);
                let x = DVec3::new((cf - k.cx) * z / k.fx, (rf - k.cy) * z / k.fy, z);
                let xh = pred_from_gt.transform_point3(x);
                if strict && xh.z <= 0.0 {
                    return 1.0;
                }
                let u = k.fx * xh.x / xh.z + k.cx;
                let v = k.fy * xh.y / xh.z + k.cy;
                let e = (u - cf).hypot(v - rf) / diag;
                // NaN and ±inf fail `e < 1` and count as 1.
                (if e < 1.0 { e } else { 1.0 }) as f32
            })
        })
        .collect()
}

/// The map with the f32 kernel's `e(u)` (the arithmetic of `shaders/dcre.wgsl`).
fn fast_map(depth: &DepthImage, k: &Intrinsics, gt: &Pose, pred: &Pose, strict: bool) -> Vec<f32> {
    let m = dcre_rows(k, gt, pred);
    let inv_diag = (1.0 / k.diagonal()) as f32;
    let w = depth.width as usize;
    depth
        .data
        .par_chunks(w.max(1))
        .enumerate()
        .flat_map_iter(|(r, row)| {
            let rf = r as f32;
            let base = row_base(&m, rf);
            row.iter().enumerate().map(move |(c, &z)| {
                if z == 0.0 {
                    f32::NAN
                } else {
                    pixel_error_f32(&m, &base, c as f32, rf, z, inv_diag, strict)
                }
            })
        })
        .collect()
}

impl MapShader {
    fn run(
        &self,
        depth: &DepthImage,
        k: &Intrinsics,
        gt: &Pose,
        pred: &Pose,
        strict: bool,
    ) -> Result<Vec<f32>> {
        use wgpu::BufferUsages as U;
        let gpu = &self.gpu;
        let (w, h) = (depth.width, depth.height);
        let bytes = w as u64 * h as u64 * 4;
        let limit = gpu.device.limits().max_storage_buffer_binding_size;
        if bytes > limit {
            return Err(Error::TooLarge { what: format!("a {w}×{h} DCRE map"), size: bytes, limit });
        }
        let item = DcreItemGpu {
            m: dcre_rows(k, gt, pred),
            dims: [0, w, w, h],
            extra: [(1.0 / k.diagonal()) as f32, if strict { 1.0 } else { 0.0 }, 0.0, 0.0],
        };
        let item_buf =
            kernels::buffer_init(gpu, "relocbench::dcre_map::item", bytemuck::bytes_of(&item), U::UNIFORM);
        let depth_buf = kernels::buffer_init(
            gpu,
            "relocbench::dcre_map::depth",
            bytemuck::cast_slice(&depth.data),
            U::STORAGE,
        );
        let out = kernels::buffer(gpu, "relocbench::dcre_map::map", bytes, U::STORAGE | U::COPY_SRC);
        let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("relocbench::dcre_map"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: item_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: depth_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: out.as_entire_binding() },
            ],
        });
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("relocbench::dcre_map") });
        kernels::dispatch(
            &mut encoder,
            &bind_group,
            &[(&self.pipeline, [w.div_ceil(DCRE_MAP_WORKGROUP), h, 1])],
        );
        gpu.queue.submit([encoder.finish()]);
        let raw = readback::read_buffer(gpu, &out, bytes)?;
        let mut data: Vec<f32> = bytemuck::pod_collect_to_vec(&raw);
        // The shader marks invalid pixels -1 (e(u) is never negative).
        for v in &mut data {
            if *v < 0.0 {
                *v = f32::NAN;
            }
        }
        Ok(data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downscale_means_valid_pixels_only() {
        let m = DcreMap { image: Image::from_vec(3, 2, vec![0.1, 0.3, f32::NAN, f32::NAN, 0.5, f32::NAN]) };
        let d = m.downscaled(2);
        assert_eq!((d.image.width, d.image.height), (2, 1));
        assert!((d.image.data[0] - 0.3).abs() < 1e-7);
        assert!(d.image.data[1].is_nan());
        // Negative control: a different block average would fail.
        assert!((d.image.data[0] - 0.2).abs() > 1e-3);
    }

    #[test]
    fn colorize_marks_invalid_and_draws_the_legend() {
        let mut data = vec![0.0f32; 120 * 10];
        data[0] = f32::NAN;
        data[1] = 0.5;
        let m = DcreMap { image: Image::from_vec(120, 10, data) };
        let img = m.colorize(0.5);
        assert_eq!((img.width, img.height), (120, 10 + LEGEND_HEIGHT));
        assert_eq!(*img.get(0, 0), hatch(0, 0));
        assert_eq!(*img.get(1, 0), turbo(1.0));
        assert_eq!(*img.get(2, 0), turbo(0.0));
        // The legend has black label pixels and the ramp's ends.
        let legend = &img.data[(10 * 120) as usize..];
        assert!(legend.contains(&[0, 0, 0, 255]));
        assert_eq!(*img.get(60, 10 + 5), turbo(56.0 / 111.0));
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(0.5), "0.5");
    }
}
