//! The ICP normal equations on the GPU (`shaders/icp.wgsl`; f64 reference
//! [`super::icp_sums_reference`]).

use glam::DMat4;

use super::maps::PointMap;
use super::sums::{IcpGates, IcpSums};
use crate::camera::Intrinsics;
use crate::error::Result;
use crate::gpu::readback;
use crate::gpu::shaders;
use crate::gpu::types::{IcpParamsGpu, ICP_FIELDS, ICP_INVOCATIONS, ICP_WORKGROUP};
use crate::gpu::Gpu;
use crate::measures::kernels;

/// A [`PointMap`] uploaded once (points and normals interleaved), for many ICP steps.
#[derive(Debug)]
pub struct GpuPointMap {
    buffer: wgpu::Buffer,
    /// The map's intrinsics.
    pub intrinsics: Intrinsics,
    /// Its usable pixels.
    pub usable: usize,
}

/// One step to reduce: the source map moved by `target_from_source` against the target map.
#[derive(Clone, Copy, Debug)]
pub struct IcpJob<'a> {
    /// The map whose points are moved (the query).
    pub source: &'a GpuPointMap,
    /// The map they are associated with (the model rendered at the candidate pose).
    pub target: &'a GpuPointMap,
    /// The current estimate: source camera → target camera.
    pub target_from_source: DMat4,
    /// The association gates.
    pub gates: IcpGates,
}

/// Reduces ICP steps on the GPU: each job's `JᵀJ`, `Jᵀr`, `Σ r²` and pair count, the same sums as
/// [`super::icp_sums_reference`] up to f32 rounding. Each of 256 invocations sums its pixels in
/// f32 (a grid stride, no barriers), the host adds the partials in f64.
#[derive(Debug)]
pub struct IcpReducer {
    gpu: Gpu,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

impl IcpReducer {
    /// Builds the pipeline.
    pub fn new(gpu: &Gpu) -> IcpReducer {
        let module = shaders::ICP.module(&gpu.device);
        let entries = [
            kernels::storage(0, true),
            kernels::storage(1, true),
            kernels::storage(2, false),
            kernels::uniform(3),
        ];
        let (layout, mut pipes) = kernels::pipelines(gpu, "icp", &module, &entries, &["sums_main"]);
        IcpReducer { gpu: gpu.clone(), layout, pipeline: pipes.pop().expect("one pipeline") }
    }

    /// Uploads a point map.
    pub fn upload(&self, map: &PointMap) -> GpuPointMap {
        let mut data = Vec::with_capacity(map.points.len() * 2);
        for (p, n) in map.points.iter().zip(&map.normals) {
            data.push(*p);
            data.push(*n);
        }
        let buffer = kernels::buffer_init(
            &self.gpu,
            "relocbench::icp::map",
            bytemuck::cast_slice(&data),
            wgpu::BufferUsages::STORAGE,
        );
        GpuPointMap { buffer, intrinsics: map.intrinsics, usable: map.usable() }
    }

    /// The sums of every job, with one submission and one readback.
    pub fn sums(&self, jobs: &[IcpJob<'_>]) -> Result<Vec<IcpSums>> {
        if jobs.is_empty() {
            return Ok(Vec::new());
        }
        use wgpu::BufferUsages as U;
        let gpu = &self.gpu;
        let per_job = (ICP_INVOCATIONS * ICP_FIELDS) as u64;
        let size = per_job * jobs.len() as u64 * 4;
        let partials = kernels::buffer(gpu, "relocbench::icp::partials", size, U::STORAGE | U::COPY_SRC);
        let mut bind_groups = Vec::with_capacity(jobs.len());
        for (i, job) in jobs.iter().enumerate() {
            let m = job.target_from_source.as_mat4();
            let row = |r: usize| [m.x_axis[r], m.y_axis[r], m.z_axis[r], m.w_axis[r]];
            let k = &job.target.intrinsics;
            let src = &job.source.intrinsics;
            let params = IcpParamsGpu {
                rows: [row(0), row(1), row(2)],
                intrinsics: [k.fx as f32, k.fy as f32, k.cx as f32, k.cy as f32],
                gates: [
                    (job.gates.max_distance * job.gates.max_distance) as f32,
                    job.gates.max_angle_deg.to_radians().cos() as f32,
                    0.0,
                    0.0,
                ],
                dims: [src.width * src.height, k.width, k.height, (i as u64 * per_job) as u32],
            };
            let params_buf =
                kernels::buffer_init(gpu, "relocbench::icp::params", bytemuck::bytes_of(&params), U::UNIFORM);
            bind_groups.push(gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("relocbench::icp"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: job.source.buffer.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: job.target.buffer.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: partials.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 3, resource: params_buf.as_entire_binding() },
                ],
            }));
        }
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("relocbench::icp") });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("relocbench::icp"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            for bg in &bind_groups {
                pass.set_bind_group(0, bg, &[]);
                pass.dispatch_workgroups(ICP_INVOCATIONS / ICP_WORKGROUP, 1, 1);
            }
        }
        gpu.queue.submit([encoder.finish()]);
        let bytes = readback::read_buffer(gpu, &partials, size)?;
        let values: Vec<f32> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(values
            .chunks(per_job as usize)
            .map(|job| {
                let mut s = IcpSums::default();
                for part in job.chunks(ICP_FIELDS as usize) {
                    for (a, &v) in s.jtj.iter_mut().zip(&part[..21]) {
                        *a += v as f64;
                    }
                    for (a, &v) in s.jtr.iter_mut().zip(&part[21..27]) {
                        *a += v as f64;
                    }
                    s.residual_sq += part[27] as f64;
                    s.pairs += part[28] as u64;
                }
                s
            })
            .collect())
    }
}
