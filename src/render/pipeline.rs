//! The GPU side of [`Renderer`]: its shader, bind group layouts and render pipelines (one per
//! target set and colour source), the submission of a batch of poses (uniforms, culled draws, one
//! command buffer) and the staging copies that read a batch back, one run of frames ahead.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::pool::{self, ReadbackBelt, TargetPool};
use super::{
    clip_from_camera, cull, Cull, Frame, FrameImages, GpuModel, RenderOptions, Renderer, Targets,
    COLOR_FORMAT, DEPTH_FORMAT, ID_FORMAT, ZBUFFER_FORMAT,
};
use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::gpu::shaders;
use crate::gpu::types::{GpuVertex, RenderUniforms};
use crate::gpu::Gpu;
use crate::image::Image;

/// The batch's z-buffer, given back to the pool when dropped (after the submission, or on error).
struct ZBuffer<'p> {
    texture: Option<wgpu::Texture>,
    pool: &'p TargetPool,
}

impl Drop for ZBuffer<'_> {
    fn drop(&mut self) {
        if let Some(t) = self.texture.take() {
            self.pool.give(t);
        }
    }
}

impl Renderer {
    /// [`Renderer::new`] keeping at most `target_bytes` of free render targets and `belt_bytes` of
    /// free staging buffers (0: no reuse).
    pub(crate) fn with_pool_bytes(
        gpu: &Gpu,
        options: RenderOptions,
        target_bytes: u64,
        belt_bytes: u64,
    ) -> Renderer {
        let device = &gpu.device;
        let module = shaders::RENDER.module(device);
        let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("relocbench::render::uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<RenderUniforms>() as u64),
                },
                count: None,
            }],
        });
        let texture_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("relocbench::render::texture"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("relocbench::render"),
            bind_group_layouts: &[Some(&uniform_layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("relocbench::render::bilinear"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            address_mode_w: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let align = device.limits().min_uniform_buffer_offset_alignment as u64;
        let uniform_stride = (std::mem::size_of::<RenderUniforms>() as u64).div_ceil(align) * align;
        Renderer {
            gpu: gpu.clone(),
            options,
            layout,
            module,
            uniform_layout,
            texture_layout,
            sampler,
            pipelines: Mutex::new(HashMap::new()),
            uniform_stride,
            pool: Arc::new(TargetPool::new(target_bytes)),
            belt: ReadbackBelt::new(belt_bytes),
            cull: Cull::View,
        }
    }

    /// The pipeline of `targets` for models whose colour comes from `source` (the shader's
    /// `COLOR_SOURCE`: 1 texture, 2 vertex colours, 3 grey).
    fn pipeline(&self, targets: Targets, source: u8) -> wgpu::RenderPipeline {
        let mut cache = self.pipelines.lock().expect("pipeline cache poisoned");
        cache
            .entry(targets.key() | source << 3)
            .or_insert_with(|| {
                let attrs =
                    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x2, 2 => Unorm8x4, 3 => Uint32];
                let target = |on: bool, format| {
                    on.then_some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })
                };
                let constants =
                    [("WRITE_COLOR", if targets.color { 1.0 } else { 0.0 }), ("COLOR_SOURCE", source as f64)];
                self.gpu.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(&format!("relocbench::render::{:?}", targets)),
                    layout: Some(&self.layout),
                    vertex: wgpu::VertexState {
                        module: &self.module,
                        entry_point: Some("vs_main"),
                        compilation_options: Default::default(),
                        buffers: &[Some(wgpu::VertexBufferLayout {
                            array_stride: std::mem::size_of::<GpuVertex>() as u64,
                            step_mode: wgpu::VertexStepMode::Vertex,
                            attributes: &attrs,
                        })],
                    },
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        cull_mode: None,
                        ..Default::default()
                    },
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: ZBUFFER_FORMAT,
                        depth_write_enabled: Some(true),
                        depth_compare: Some(wgpu::CompareFunction::Less),
                        stencil: Default::default(),
                        bias: Default::default(),
                    }),
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &self.module,
                        entry_point: Some("fs_main"),
                        compilation_options: wgpu::PipelineCompilationOptions {
                            constants: &constants,
                            ..Default::default()
                        },
                        targets: &[
                            target(targets.color, COLOR_FORMAT),
                            target(targets.depth, DEPTH_FORMAT),
                            target(targets.ids, ID_FORMAT),
                        ],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            })
            .clone()
    }

    /// [`Renderer::render_read_batch`] in runs of `run` frames (at least 1).
    pub(super) fn render_read_runs(
        &self,
        model: &GpuModel,
        poses: &[Pose],
        k: &Intrinsics,
        targets: Targets,
        run: usize,
    ) -> Result<Vec<FrameImages>> {
        let mut out = Vec::with_capacity(poses.len());
        let mut ahead: Option<Submitted> = None;
        for chunk in poses.chunks(run.max(1)) {
            let next = self.submit_batch(model, chunk, k, targets, true)?;
            if let Some(done) = ahead.replace(next) {
                out.extend(self.finish_read(done)?);
            }
        }
        if let Some(done) = ahead {
            out.extend(self.finish_read(done)?);
        }
        if poses.is_empty() {
            // Validate the arguments as a render would.
            self.submit_batch(model, poses, k, targets, false)?;
        }
        Ok(out)
    }

    /// The images of a submitted batch whose copies were encoded ([`Renderer::submit_batch`]
    /// with `read`), once its submission is done.
    fn finish_read(&self, (frames, staging, submission): Submitted) -> Result<Vec<FrameImages>> {
        let slots = frame_textures(&frames);
        let mut out: Vec<FrameImages> = frames.iter().map(|_| FrameImages::default()).collect();
        self.belt.finish(&self.gpu, staging, submission, |n, mapped, padded| {
            image_sink(&slots, &frames, &mut out, n, mapped, padded)
        })?;
        Ok(out)
    }

    /// Encodes the render passes of `poses` into one command buffer and submits it; with `read`,
    /// each frame's targets are copied into staging buffers of the belt right after its pass (the
    /// buffers in [`frame_textures`] order, for [`ReadbackBelt::finish`]).
    pub(super) fn submit_batch(
        &self,
        model: &GpuModel,
        poses: &[Pose],
        k: &Intrinsics,
        targets: Targets,
        read: bool,
    ) -> Result<Submitted> {
        if targets.is_empty() {
            return Err(Error::invalid("targets", "no render target requested"));
        }
        self.check_size(k)?;
        if poses.is_empty() {
            return Ok((Vec::new(), Vec::new(), None));
        }
        let device = &self.gpu.device;
        let pipeline = self.pipeline(targets, model.color_source());
        let proj = clip_from_camera(k, self.options.near as f64, self.options.far as f64).as_mat4();
        let mut uniforms = vec![0u8; self.uniform_stride as usize * poses.len()];
        for (i, pose) in poses.iter().enumerate() {
            if let Some(why) = super::unrenderable(pose) {
                return Err(Error::invalid(
                    format!("render of pose {} of a batch of {}", i + 1, poses.len()),
                    format!("cannot render: {why}"),
                ));
            }
            let u = RenderUniforms {
                camera_from_world: pose.camera_from_world().as_mat4().to_cols_array_2d(),
                clip_from_camera: proj.to_cols_array_2d(),
                flags: model.flags,
            };
            let at = i * self.uniform_stride as usize;
            uniforms[at..at + std::mem::size_of::<RenderUniforms>()].copy_from_slice(bytemuck::bytes_of(&u));
        }
        let uniform_buffer = {
            use wgpu::util::DeviceExt;
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("relocbench::render::uniforms"),
                contents: &uniforms,
                usage: wgpu::BufferUsages::UNIFORM,
            })
        };
        let uniform_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("relocbench::render::uniforms"),
            layout: &self.uniform_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &uniform_buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<RenderUniforms>() as u64),
                }),
            }],
        });
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::TEXTURE_BINDING;
        let zbuffer = self.target_texture(k, ZBUFFER_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let zview = zbuffer.create_view(&Default::default());
        let zbuffer = ZBuffer { texture: Some(zbuffer), pool: &self.pool };
        let mut encoder = device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("relocbench::render") });
        let mut frames = Vec::with_capacity(poses.len());
        let mut staging = Vec::new();
        let mut ranges: Vec<Vec<std::ops::Range<u32>>> = vec![Vec::new(); model.chunks.len()];
        let cull_k = match self.cull {
            Cull::View => *k,
            #[cfg(test)]
            Cull::Off | Cull::Narrow => k.crop(k.width / 4, k.height / 4, k.width / 2, k.height / 2),
        };
        let cull_from_camera = clip_from_camera(&cull_k, self.options.near as f64, self.options.far as f64);
        for (i, pose) in poses.iter().enumerate() {
            let clip_from_world = cull_from_camera * pose.camera_from_world();
            for (chunk, r) in model.chunks.iter().zip(&mut ranges) {
                cull::visible_ranges(&chunk.runs, &clip_from_world, r);
                #[cfg(test)]
                if self.cull == Cull::Off {
                    r.clear();
                    r.push(0..chunk.runs.last().map_or(0, |l| l.indices.end));
                }
            }
            let frame = Frame {
                intrinsics: *k,
                pose: *pose,
                color: targets.color.then(|| self.target_texture(k, COLOR_FORMAT, usage)),
                depth: targets.depth.then(|| self.target_texture(k, DEPTH_FORMAT, usage)),
                ids: targets.ids.then(|| self.target_texture(k, ID_FORMAT, usage)),
                pool: self.pool.clone(),
            };
            let views: Vec<Option<wgpu::TextureView>> = [&frame.color, &frame.depth, &frame.ids]
                .iter()
                .map(|t| t.as_ref().map(|t| t.create_view(&Default::default())))
                .collect();
            let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = views
                .iter()
                .map(|v| {
                    v.as_ref().map(|view| wgpu::RenderPassColorAttachment {
                        view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    })
                })
                .collect();
            {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("relocbench::render::pass"),
                    color_attachments: &attachments,
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &zview,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(1.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &uniform_bind_group, &[(i as u64 * self.uniform_stride) as u32]);
                pass.set_bind_group(1, &model.texture_bind_group, &[]);
                // Only the runs in view, in their order (`cull`: the same images).
                for (chunk, r) in model.chunks.iter().zip(&ranges).filter(|(_, r)| !r.is_empty()) {
                    pass.set_vertex_buffer(0, chunk.vertices.slice(..));
                    pass.set_index_buffer(chunk.indices.slice(..), wgpu::IndexFormat::Uint32);
                    for range in r {
                        pass.draw_indexed(range.clone(), 0, 0..1);
                    }
                }
            }
            if read {
                let textures: Vec<&wgpu::Texture> =
                    [&frame.color, &frame.depth, &frame.ids].into_iter().flatten().collect();
                staging.extend(self.belt.encode(&self.gpu, &mut encoder, &textures));
            }
            frames.push(frame);
        }
        let submission = self.gpu.queue.submit([encoder.finish()]);
        drop(zbuffer); // back to the pool: the next submission that takes it runs after this one
        Ok((frames, staging, Some(submission)))
    }
}

/// Frames of [`Renderer::render_read_batch`] per submission: a run renders and copies while the
/// previous run's images are copied out of their staging buffers.
pub(super) const READ_RUN: usize = 8;

/// A submitted batch: its frames, the staging buffers of its copies (when read), the submission.
pub(super) type Submitted = (Vec<Frame>, Vec<(wgpu::Buffer, u32)>, Option<wgpu::SubmissionIndex>);

/// The textures of `frames` in readback order, frame after frame: `(frame, target, texture)`,
/// target 0 colour, 1 depth, 2 ids.
pub(super) fn frame_textures(frames: &[Frame]) -> Vec<(usize, usize, &wgpu::Texture)> {
    frames
        .iter()
        .enumerate()
        .flat_map(|(i, f)| {
            [&f.color, &f.depth, &f.ids]
                .into_iter()
                .enumerate()
                .filter_map(move |(t, tex)| tex.as_ref().map(|tex| (i, t, tex)))
        })
        .collect()
}

/// Copies readback `n` (of [`frame_textures`] order, its rows `padded` bytes apart in `mapped`)
/// into its frame's image in `out` (each image copied once, into its own vector).
pub(super) fn image_sink(
    slots: &[(usize, usize, &wgpu::Texture)],
    frames: &[Frame],
    out: &mut [FrameImages],
    n: usize,
    mapped: &[u8],
    padded: usize,
) {
    let (i, target, _) = slots[n];
    let (w, h) = (frames[i].intrinsics.width, frames[i].intrinsics.height);
    let row = w as usize * 4; // all three targets have 4-byte texels
    let img = &mut out[i];
    match target {
        0 => img.color = Some(Image::from_vec(w, h, pool::unpad_rows(mapped, padded, row, h as usize))),
        1 => img.depth = Some(Image::from_vec(w, h, pool::unpad_rows(mapped, padded, row, h as usize))),
        _ => img.ids = Some(Image::from_vec(w, h, pool::unpad_rows(mapped, padded, row, h as usize))),
    }
}
