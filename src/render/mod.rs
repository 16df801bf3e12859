//! The renderers `R_C`, `R_D`, `R_S` of docs/rendering.md#renderers (§2).
//!
//! Upload a [`Model`] once ([`Renderer::upload`] → [`GpuModel`]), then render it from many poses.
//! One pass writes colour (RGBA8), linear z-depth (`R32Float`, metres, 0 = no surface) and the
//! instance id (`R32Uint`, 0 = none); [`Targets`] picks a subset. Rendered [`Frame`]s stay on the GPU
//! (for the measures) until [`Renderer::read`] copies them back through the one readback module.
//!
//! Each frame draws only the runs of the model's triangles that its view frustum can see
//! (`cull`: runs of 1024 triangles in their order, each with a bounding box); the images are the
//! same as drawing everything.
//!
//! Render targets and readback staging buffers are reused: a dropped [`Frame`] gives its textures
//! back to the renderer's pool, and [`Renderer::read_batch`] takes its staging buffers from a
//! belt and gives them back once copied out, so a stream of batches allocates once. Each keeps at
//! most [`RenderOptions::pool_bytes`] of free resources (default 256 MiB; 0 turns reuse off).
//!
//! ```no_run
//! use relocbench::{Gpu, GpuOptions, Intrinsics, Model, Pose, Renderer, Targets};
//! # fn main() -> relocbench::Result<()> {
//! let gpu = Gpu::new(&GpuOptions::default())?;
//! let renderer = Renderer::new(&gpu, Default::default());
//! let model = Model::load("scan/mesh.obj")?;
//! let scene = renderer.upload(&model)?;
//! let images = renderer.render_images(&scene, &Pose::IDENTITY, &Intrinsics::RIO10, Targets::ALL)?;
//! images.depth.unwrap().save_png_mm("depth.png")?;
//! # Ok(()) }
//! ```

mod cpu;
mod cull;
mod pipeline;
mod pool;
mod views;

pub use self::{cpu::render as render_reference, views::render_views};

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use glam::DMat4;

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::gpu::types::GpuVertex;
use crate::gpu::Gpu;
use crate::image::{ColorImage, DepthImage, IdImage, Image};
use crate::model::Model;
use pipeline::{frame_textures, image_sink, READ_RUN};
use pool::{ReadbackBelt, TargetPool};

/// Format of the colour target.
pub(crate) const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Format of the linear depth target (metres).
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// Format of the instance-id target.
pub(crate) const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const ZBUFFER_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Which images one render pass writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Targets {
    /// `R_C`: RGBA8 colour.
    pub color: bool,
    /// `R_D`: linear z-depth in metres.
    pub depth: bool,
    /// `R_S`: instance ids.
    pub ids: bool,
}

impl Targets {
    /// Colour, depth and ids.
    pub const ALL: Targets = Targets { color: true, depth: true, ids: true };
    /// Depth only (the cheap case: no texture sampling).
    pub const DEPTH: Targets = Targets { color: false, depth: true, ids: false };
    /// Depth and ids.
    #[cfg_attr(not(feature = "plot"), allow(dead_code))]
    pub(crate) const DEPTH_IDS: Targets = Targets { color: false, depth: true, ids: true };
    /// Colour only.
    #[cfg_attr(not(feature = "plot"), allow(dead_code))]
    pub(crate) const COLOR: Targets = Targets { color: true, depth: false, ids: false };

    fn key(self) -> u8 {
        self.color as u8 | (self.depth as u8) << 1 | (self.ids as u8) << 2
    }

    fn is_empty(self) -> bool {
        self.key() == 0
    }
}

/// Build-time options of a [`Renderer`].
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Near clip plane, metres (default 0.05).
    pub near: f32,
    /// Far clip plane, metres (default 100).
    pub far: f32,
    /// Largest buffer the renderer creates for one model chunk; `None` = the device's
    /// `max_buffer_size`. Models larger than this are split into several draw calls.
    pub max_buffer_bytes: Option<u64>,
    /// At most this many bytes of free render targets, and as many of free readback staging
    /// buffers, are kept for reuse (default 256 MiB: one 32-frame batch of all targets at
    /// 540×960); 0 turns reuse off. A caller's option, not an environment variable: the library
    /// reads no process-wide settings.
    pub pool_bytes: u64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions { near: 0.05, far: 100.0, max_buffer_bytes: None, pool_bytes: pool::TARGET_POOL_BYTES }
    }
}

/// A model uploaded to the GPU, ready to render from any pose.
#[derive(Debug)]
pub struct GpuModel {
    chunks: Vec<Chunk>,
    texture_bind_group: wgpu::BindGroup,
    flags: [u32; 4],
    triangles: usize,
}

#[derive(Debug)]
struct Chunk {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    /// The chunk's triangles in runs with bounding boxes, for frustum culling.
    runs: Vec<cull::Run>,
}

impl GpuModel {
    /// The shader's `COLOR_SOURCE` for this model: 1 texture, 2 vertex colours, 3 grey.
    fn color_source(&self) -> u8 {
        if self.flags[0] != 0 {
            1
        } else if self.flags[1] != 0 {
            2
        } else {
            3
        }
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// Number of buffer chunks the model was split into (1 unless it exceeded the buffer limit).
    pub fn chunk_count(&self) -> usize {
        self.chunks.len()
    }
}

/// A rendered frame whose images are still on the GPU.
///
/// Dropping it gives its textures back to the [`Renderer`]'s pool, where a later render reuses
/// them: a clone of a texture (`wgpu::Texture` is a handle) must not outlive the frame.
#[derive(Debug)]
pub struct Frame {
    /// The intrinsics it was rendered with.
    pub intrinsics: Intrinsics,
    /// The pose it was rendered from.
    pub pose: Pose,
    color: Option<wgpu::Texture>,
    depth: Option<wgpu::Texture>,
    ids: Option<wgpu::Texture>,
    pool: Arc<TargetPool>,
}

impl Drop for Frame {
    fn drop(&mut self) {
        for t in [self.color.take(), self.depth.take(), self.ids.take()].into_iter().flatten() {
            self.pool.give(t);
        }
    }
}

impl Frame {
    /// The RGBA8 colour texture, when rendered.
    pub fn color_texture(&self) -> Option<&wgpu::Texture> {
        self.color.as_ref()
    }
    /// The `R32Float` linear depth texture (metres, 0 = none), when rendered.
    pub fn depth_texture(&self) -> Option<&wgpu::Texture> {
        self.depth.as_ref()
    }
    /// The `R32Uint` instance-id texture, when rendered.
    pub(crate) fn id_texture(&self) -> Option<&wgpu::Texture> {
        self.ids.as_ref()
    }
}

/// The images of a frame, copied back to the CPU.
#[derive(Clone, Debug, Default)]
pub struct FrameImages {
    /// `R_C`.
    pub color: Option<ColorImage>,
    /// `R_D`.
    pub depth: Option<DepthImage>,
    /// `R_S`.
    pub ids: Option<IdImage>,
}

/// Renders uploaded models from camera poses. Build once, reuse.
#[derive(Debug)]
pub struct Renderer {
    gpu: Gpu,
    options: RenderOptions,
    layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
    uniform_layout: wgpu::BindGroupLayout,
    texture_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    pipelines: Mutex<HashMap<u8, wgpu::RenderPipeline>>,
    uniform_stride: u64,
    pool: Arc<TargetPool>,
    belt: ReadbackBelt,
    cull: Cull,
}

/// Which frustum a frame's triangle runs are culled against (`cull`).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Cull {
    /// The frame's own: the same images, fewer triangles drawn.
    View,
    /// None: every triangle drawn (the tests' reference).
    #[cfg(test)]
    Off,
    /// The central quarter of the image (the tests' negative control: border content is lost).
    #[cfg(test)]
    #[cfg_attr(not(feature = "synth"), allow(dead_code))]
    Narrow,
}

/// Why the renderer cannot render at `pose`, or `None` when it can: an entry that is not finite,
/// a matrix that is not invertible (or whose determinant overflows f64), or an entry of the pose
/// or of its inverse beyond the f32 range the GPU computes in (a translation of 1e39 m).
pub fn unrenderable(pose: &Pose) -> Option<String> {
    let m = pose.world_from_camera;
    let t = pose.center();
    if !m.is_finite() {
        return Some("the pose has a non-finite entry".into());
    }
    if !m.as_mat4().is_finite() {
        return Some(format!(
            "the pose (translation ({:e}, {:e}, {:e}) m) has an entry beyond the f32 range the GPU renders in",
            t.x, t.y, t.z
        ));
    }
    if !pose.is_valid() {
        return Some(format!(
            "the pose (translation ({:e}, {:e}, {:e}) m) is not invertible (determinant {:e})",
            t.x,
            t.y,
            t.z,
            m.determinant()
        ));
    }
    if !pose.camera_from_world().as_mat4().is_finite() {
        return Some("the inverse of the pose has an entry beyond the f32 range the GPU renders in".into());
    }
    None
}

/// `clip_from_camera` for OpenCV intrinsics: pixel centre `(c, r)` lands on framebuffer coordinate
/// `(c + 0.5, r + 0.5)`, y flips, depth maps `[near, far]` to `[0, 1]`.
pub(crate) fn clip_from_camera(k: &Intrinsics, near: f64, far: f64) -> DMat4 {
    let (w, h) = (k.width as f64, k.height as f64);
    let a = 2.0 * k.fx / w;
    let b = 2.0 * (k.cx + 0.5) / w - 1.0;
    let c = -2.0 * k.fy / h;
    let d = 1.0 - 2.0 * (k.cy + 0.5) / h;
    let e = far / (far - near);
    let f = -far * near / (far - near);
    DMat4::from_cols_array(&[a, 0.0, 0.0, 0.0, 0.0, c, 0.0, 0.0, b, d, e, 1.0, 0.0, 0.0, f, 0.0])
}

/// Splits a model into chunks whose vertex and index buffers each fit `max_bytes`.
/// Returns `(vertices, indices)` per chunk, indices local to the chunk.
fn chunk_model(model: &Model, max_bytes: u64) -> Result<Vec<(Vec<GpuVertex>, Vec<u32>)>> {
    let vsize = std::mem::size_of::<GpuVertex>() as u64;
    let to_vertex = |i: usize| GpuVertex {
        position: model.positions[i].to_array(),
        uv: model.uvs.as_ref().map_or([0.0; 2], |u| u[i].to_array()),
        color: model.colors.as_ref().map_or([128, 128, 128, 255], |c| c[i]),
        id: model.instance_ids.as_ref().map_or(0, |ids| ids[i]),
    };
    let n = model.positions.len() as u64;
    if n * vsize <= max_bytes && model.triangles.len() as u64 * 12 <= max_bytes {
        let vertices = (0..model.positions.len()).map(to_vertex).collect();
        let indices = model.triangles.iter().flatten().copied().collect();
        return Ok(vec![(vertices, indices)]);
    }
    // At worst every triangle brings three new vertices.
    let tris_per_chunk = (max_bytes / (3 * vsize)).min(max_bytes / 12);
    if tris_per_chunk == 0 {
        return Err(Error::TooLarge { what: "one triangle".into(), size: 3 * vsize, limit: max_bytes });
    }
    let mut chunks = Vec::new();
    let mut remap: HashMap<u32, u32> = HashMap::new();
    for group in model.triangles.chunks(tris_per_chunk as usize) {
        remap.clear();
        let mut vertices = Vec::new();
        let mut indices = Vec::with_capacity(group.len() * 3);
        for &i in group.iter().flatten() {
            let local = *remap.entry(i).or_insert_with(|| {
                vertices.push(to_vertex(i as usize));
                vertices.len() as u32 - 1
            });
            indices.push(local);
        }
        chunks.push((vertices, indices));
    }
    Ok(chunks)
}

impl Renderer {
    /// Builds the renderer's shader, layouts and sampler on `gpu`.
    pub fn new(gpu: &Gpu, options: RenderOptions) -> Renderer {
        let bytes = options.pool_bytes;
        let belt = if bytes == pool::TARGET_POOL_BYTES { pool::READBACK_BELT_BYTES } else { bytes };
        Renderer::with_pool_bytes(gpu, options, bytes, belt)
    }

    /// Validates `model` and uploads it once. Models larger than one buffer are split into chunks;
    /// a texture larger than the device's 2D limit is refused with its size and the limit.
    pub fn upload(&self, model: &Model) -> Result<GpuModel> {
        model.validate()?;
        let device = &self.gpu.device;
        let limits = device.limits();
        let max_bytes =
            self.options.max_buffer_bytes.unwrap_or(limits.max_buffer_size).min(limits.max_buffer_size);
        let chunks = chunk_model(model, max_bytes)?
            .into_iter()
            .map(|(vertices, indices)| {
                use wgpu::util::DeviceExt;
                Chunk {
                    vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("relocbench::render::vertices"),
                        contents: bytemuck::cast_slice(&vertices),
                        usage: wgpu::BufferUsages::VERTEX,
                    }),
                    indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("relocbench::render::indices"),
                        contents: bytemuck::cast_slice(&indices),
                        usage: wgpu::BufferUsages::INDEX,
                    }),
                    runs: cull::runs(&vertices, &indices),
                }
            })
            .collect();
        let textured = model.texture.is_some() && model.uvs.is_some();
        let fallback = Image::filled(1, 1, [128u8, 128, 128, 255]);
        let tex_image = if textured { model.texture.as_ref().expect("checked") } else { &fallback };
        let max_dim = limits.max_texture_dimension_2d;
        if tex_image.width > max_dim || tex_image.height > max_dim {
            return Err(Error::TooLarge {
                what: format!("texture of {} ({}×{})", model.name, tex_image.width, tex_image.height),
                size: tex_image.width.max(tex_image.height) as u64,
                limit: max_dim as u64,
            });
        }
        let texture = self.gpu.upload_rgba8(tex_image, "relocbench::render::model_texture");
        let view = texture.create_view(&Default::default());
        let texture_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("relocbench::render::texture"),
            layout: &self.texture_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&self.sampler) },
            ],
        });
        let flags = [textured as u32, model.colors.is_some() as u32, 0, 0];
        Ok(GpuModel { chunks, texture_bind_group, flags, triangles: model.triangles.len() })
    }

    /// A render target from the pool (a new one when none of this key is free).
    fn target_texture(
        &self,
        k: &Intrinsics,
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> wgpu::Texture {
        self.pool.take(&self.gpu, k.width, k.height, format, usage)
    }

    fn check_size(&self, k: &Intrinsics) -> Result<()> {
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        if k.width == 0 || k.height == 0 {
            return Err(Error::invalid(
                "intrinsics",
                format!("image size {}×{} is empty", k.width, k.height),
            ));
        }
        if k.width > max || k.height > max {
            return Err(Error::TooLarge {
                what: format!("a {}×{} render target", k.width, k.height),
                size: k.width.max(k.height) as u64,
                limit: max as u64,
            });
        }
        Ok(())
    }

    /// Renders one pose; the frame stays on the GPU. Submits without waiting.
    pub fn render(&self, model: &GpuModel, pose: &Pose, k: &Intrinsics, targets: Targets) -> Result<Frame> {
        Ok(self.render_batch(model, std::slice::from_ref(pose), k, targets)?.pop().expect("one frame"))
    }

    /// Renders many poses with one command buffer and one submission (no wait per frame).
    pub fn render_batch(
        &self,
        model: &GpuModel,
        poses: &[Pose],
        k: &Intrinsics,
        targets: Targets,
    ) -> Result<Vec<Frame>> {
        Ok(self.submit_batch(model, poses, k, targets, false)?.0)
    }

    /// Renders many poses and reads them back: [`Renderer::render_batch`] +
    /// [`Renderer::read_batch`], with each frame's texture→buffer copies encoded right after its
    /// render pass in the same command buffer, and the poses submitted in runs of
    /// [`READ_RUN`] frames, one run ahead: the images of run `i` are copied out of their staging
    /// buffers while the device renders run `i + 1`. On lavapipe the copies then read a frame's
    /// targets while they are still in cache, instead of after the whole batch has been rendered
    /// (a 32-frame batch of all three targets at 540×960 is ≈ 200 MB). The same bytes as
    /// `read_batch(render_batch(…))` and as single renders (the pool's tests).
    pub(crate) fn render_read_batch(
        &self,
        model: &GpuModel,
        poses: &[Pose],
        k: &Intrinsics,
        targets: Targets,
    ) -> Result<Vec<FrameImages>> {
        self.render_read_runs(model, poses, k, targets, READ_RUN)
    }

    /// Copies a frame's images back to the CPU.
    pub fn read(&self, frame: &Frame) -> Result<FrameImages> {
        Ok(self.read_batch(std::slice::from_ref(frame))?.pop().expect("one frame"))
    }

    /// Copies many frames back with one submission and one wait, through reused staging buffers
    /// (each image copied once, from the mapped rows into its own vector).
    pub fn read_batch(&self, frames: &[Frame]) -> Result<Vec<FrameImages>> {
        let slots = frame_textures(frames);
        let textures: Vec<&wgpu::Texture> = slots.iter().map(|&(_, _, t)| t).collect();
        let mut out: Vec<FrameImages> = frames.iter().map(|_| FrameImages::default()).collect();
        self.belt.read_textures(&self.gpu, &textures, |n, mapped, padded| {
            image_sink(&slots, frames, &mut out, n, mapped, padded)
        })?;
        Ok(out)
    }

    /// Renders and reads back one pose. Images larger than the device's texture limit are rendered
    /// in tiles (cropped intrinsics) and stitched.
    pub fn render_images(
        &self,
        model: &GpuModel,
        pose: &Pose,
        k: &Intrinsics,
        targets: Targets,
    ) -> Result<FrameImages> {
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        if k.width <= max && k.height <= max {
            return Ok(self
                .render_read_batch(model, std::slice::from_ref(pose), k, targets)?
                .pop()
                .expect("one frame"));
        }
        let mut out = FrameImages {
            color: targets.color.then(|| Image::filled(k.width, k.height, [0u8; 4])),
            depth: targets.depth.then(|| Image::filled(k.width, k.height, 0.0f32)),
            ids: targets.ids.then(|| Image::filled(k.width, k.height, 0u32)),
        };
        for y0 in (0..k.height).step_by(max as usize) {
            for x0 in (0..k.width).step_by(max as usize) {
                let tile = k.crop(x0, y0, max.min(k.width - x0), max.min(k.height - y0));
                let part = self.read(&self.render(model, pose, &tile, targets)?)?;
                fn paste<T: Copy>(dst: &mut Option<Image<T>>, src: Option<Image<T>>, x0: u32, y0: u32) {
                    if let (Some(dst), Some(src)) = (dst.as_mut(), src) {
                        for r in 0..src.height {
                            for c in 0..src.width {
                                *dst.get_mut(x0 + c, y0 + r) = *src.get(c, r);
                            }
                        }
                    }
                }
                paste(&mut out.color, part.color, x0, y0);
                paste(&mut out.depth, part.depth, x0, y0);
                paste(&mut out.ids, part.ids, x0, y0);
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests;
