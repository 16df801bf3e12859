//! DCRE on the GPU (docs/measures.md#dcre (§4)): `shaders/dcre.wgsl`, batched over (depth, ground truth, prediction)
//! items and over many poses against one depth. Only one `(sum, count)` per item comes back.
//!
//! Per pixel `u = (c, r)` with `D(u) ≠ 0` (integer pixel centres, f32 arithmetic like the official
//! evaluation): `X̂ = P̂⁻¹·P·X(u)`, `û` its projection, `e(u) = min(‖û − u‖ / √(w²+h²), 1)` with NaN
//! and ±inf → 1 (and, in strict mode, `X̂z ≤ 0` → 1). `DCRE = mean e(u)`, dimensionless in
//! `[0, 1]`; `None` when no pixel has depth. Rows are summed in f32, an item's rows with a
//! compensated f32 sum, the two words added in f64 on the host. The f64 reference is
//! `cpu::dcre`; the front door over all backends is
//! [`crate::measures::DcreScorer`].

use std::collections::HashMap;

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::gpu::readback::{self, padded_bytes_per_row};
use crate::gpu::shaders;
use crate::gpu::types::{DcreItemGpu, DcreOut, ReduceParams, DCRE_FINISH_WORKGROUP, DCRE_ROW_WORKGROUP};
use crate::gpu::Gpu;
use crate::image::DepthImage;
use crate::measures::fast::dcre_rows_scaled;
use crate::measures::kernels;

/// How a reduction shader sums pixels (the right choice differs between lavapipe and real GPUs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReduceStrategy {
    /// [`ReduceStrategy::RowLoop`] on a CPU adapter (lavapipe), [`ReduceStrategy::Tree`] otherwise.
    #[default]
    Auto,
    /// One invocation per image row looping over its columns, workgroups of 64 rows, no barriers
    /// (much faster than a tree on lavapipe: BENCHMARKS.md), then a small per-item pass.
    RowLoop,
    /// One 256-invocation workgroup per row, grid-stride over the columns, shared-memory tree
    /// reduction with barriers (the usual shape on a real GPU), then the same per-item pass.
    Tree,
}

impl ReduceStrategy {
    /// The concrete strategy on `gpu` (resolves [`ReduceStrategy::Auto`]).
    pub(crate) fn resolve(self, gpu: &Gpu) -> ReduceStrategy {
        match self {
            ReduceStrategy::Auto if gpu.is_cpu() => ReduceStrategy::RowLoop,
            ReduceStrategy::Auto => ReduceStrategy::Tree,
            s => s,
        }
    }
}

/// Options of DCRE scoring ([`crate::measures::DcreScorer`], [`crate::measures::DcreMapper`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DcreOptions {
    /// Count points at or behind the predicted camera (`X̂z ≤ 0`) as error 1. Default `false`, as
    /// the official evaluation.
    pub strict: bool,
    /// Reduction shape.
    pub strategy: ReduceStrategy,
}

/// Where a depth image lives.
#[derive(Clone, Copy, Debug)]
pub enum DepthSource<'a> {
    /// An `R32Float` texture of metres with `COPY_SRC` usage, e.g. [`crate::Frame::depth_texture`].
    Texture(&'a wgpu::Texture),
    /// A depth image in metres on the CPU; uploaded per call on the GPU backend.
    Image(&'a DepthImage),
    /// The samples of a decoded 16-bit grayscale PNG as they come out of the decoder: `width ×
    /// height` big-endian `u16` millimetres, row-major, `bytes.len() == 2 · width · height`, 0 = no
    /// depth (docs/conventions.md (§1)). The CPU kernel reads them in place; the GPU backend uploads them as f32
    /// millimetres and folds the 1/1000 into its per-item matrix.
    MillimetresBe {
        /// `2 · width · height` bytes.
        bytes: &'a [u8],
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
}

impl DepthSource<'_> {
    pub(crate) fn size(&self) -> (u32, u32) {
        match self {
            DepthSource::Texture(t) => (t.width(), t.height()),
            DepthSource::Image(d) => (d.width, d.height),
            DepthSource::MillimetresBe { width, height, .. } => (*width, *height),
        }
    }

    fn key(&self) -> usize {
        match self {
            DepthSource::Texture(t) => *t as *const wgpu::Texture as usize,
            DepthSource::Image(d) => *d as *const DepthImage as usize,
            DepthSource::MillimetresBe { bytes, .. } => bytes.as_ptr() as usize,
        }
    }

    /// Metres per stored unit.
    pub(crate) fn scale(&self) -> f64 {
        match self {
            DepthSource::MillimetresBe { .. } => 1e-3,
            _ => 1.0,
        }
    }

    pub(crate) fn check(&self, k: &Intrinsics, what: &str) -> Result<()> {
        match self {
            DepthSource::Texture(t) => {
                if t.format() != wgpu::TextureFormat::R32Float {
                    return Err(Error::invalid(
                        what,
                        format!("depth texture is {:?}, not R32Float", t.format()),
                    ));
                }
                if !t.usage().contains(wgpu::TextureUsages::COPY_SRC) {
                    return Err(Error::invalid(what, "depth texture lacks COPY_SRC usage"));
                }
            }
            DepthSource::Image(d) => {
                if d.data.len() != d.width as usize * d.height as usize {
                    return Err(Error::invalid(what, "depth image data does not match its size"));
                }
            }
            DepthSource::MillimetresBe { bytes, width, height } => {
                if bytes.len() != 2 * *width as usize * *height as usize {
                    return Err(Error::invalid(
                        what,
                        format!("{} bytes are not 2 per pixel of {width}×{height}", bytes.len()),
                    ));
                }
            }
        }
        let (w, h) = self.size();
        if (w, h) != (k.width, k.height) || w == 0 || h == 0 {
            return Err(Error::invalid(
                what,
                format!("depth is {w}×{h} but the intrinsics are {}×{}", k.width, k.height),
            ));
        }
        Ok(())
    }
}

/// One DCRE evaluation: a depth rendered (or read) at `gt`, and the prediction `pred`.
#[derive(Clone, Copy, Debug)]
pub struct DcreItem<'a> {
    /// `D = R_D(M_s, P, K)`.
    pub depth: DepthSource<'a>,
    /// `K`; its size must equal the depth's.
    pub intrinsics: Intrinsics,
    /// Ground-truth pose `P` (camera-to-world).
    pub gt: Pose,
    /// Predicted pose `P̂` (camera-to-world).
    pub pred: Pose,
}

/// The GPU DCRE pipelines (the GPU backend of [`crate::measures::DcreScorer`]). Build once with
/// `Dcre::new`, reuse for every frame.
#[derive(Debug)]
pub(crate) struct Dcre {
    gpu: Gpu,
    options: DcreOptions,
    strategy: ReduceStrategy,
    layout: wgpu::BindGroupLayout,
    pass1: wgpu::ComputePipeline,
    finish: wgpu::ComputePipeline,
}

/// Largest number of items in one dispatch (the y dimension of the grid).
const MAX_ITEMS: usize = 4096;
/// Partials per dispatch are bounded to this many bytes (sum + count per row).
const MAX_PARTIAL_BYTES: u64 = 64 << 20;

impl Dcre {
    /// Builds the pipelines of `shaders/dcre.wgsl` for `options.strategy`.
    pub(crate) fn new(gpu: &Gpu, options: DcreOptions) -> Dcre {
        let module = shaders::DCRE.module(&gpu.device);
        let entries = [
            kernels::storage(0, true),
            kernels::storage(1, true),
            kernels::storage(2, false),
            kernels::storage(3, false),
            kernels::storage(4, false),
            kernels::uniform(5),
        ];
        let strategy = options.strategy.resolve(gpu);
        let first = if strategy == ReduceStrategy::Tree { "tree_main" } else { "row_main" };
        let (layout, mut pipes) = kernels::pipelines(gpu, "dcre", &module, &entries, &[first, "finish_main"]);
        let finish = pipes.pop().expect("two pipelines");
        let pass1 = pipes.pop().expect("two pipelines");
        Dcre { gpu: gpu.clone(), options, strategy, layout, pass1, finish }
    }

    /// DCRE of each item, in order (`None` where the depth has no valid pixel). All items go to
    /// the GPU in as few dispatches as the buffer limits allow; one wait at the end.
    /// Errors when an item's depth size differs from its intrinsics or a texture is not `R32Float`.
    pub(crate) fn frames(&self, items: &[DcreItem]) -> Result<Vec<Option<f64>>> {
        for (i, it) in items.iter().enumerate() {
            it.depth.check(&it.intrinsics, &format!("DCRE item {i}"))?;
        }
        let jobs: Vec<(DepthSource, DcreItemGpu)> = items
            .iter()
            .map(|it| (it.depth, self.item(&it.intrinsics, &it.gt, &it.pred, it.depth.scale())))
            .collect();
        self.run(&jobs)
    }

    /// DCRE of one depth (rendered or read at `gt`) against every pose of `poses` as the
    /// prediction: the kernel of pose novelty (docs/measures.md#frame-difficulty (§7)). Thousands of poses per dispatch.
    pub(crate) fn one_depth_many_poses(
        &self,
        depth: DepthSource,
        k: &Intrinsics,
        gt: &Pose,
        poses: &[Pose],
    ) -> Result<Vec<Option<f64>>> {
        depth.check(k, "DCRE depth")?;
        let jobs: Vec<(DepthSource, DcreItemGpu)> =
            poses.iter().map(|p| (depth, self.item(k, gt, p, depth.scale()))).collect();
        self.run(&jobs)
    }

    fn item(&self, k: &Intrinsics, gt: &Pose, pred: &Pose, scale: f64) -> DcreItemGpu {
        DcreItemGpu {
            m: dcre_rows_scaled(k, gt, pred, scale),
            dims: [0, 0, k.width, k.height],
            extra: [(1.0 / k.diagonal()) as f32, if self.options.strict { 1.0 } else { 0.0 }, 0.0, 0.0],
        }
    }

    fn run(&self, jobs: &[(DepthSource, DcreItemGpu)]) -> Result<Vec<Option<f64>>> {
        let max_depth_bytes = self.gpu.device.limits().max_storage_buffer_binding_size;
        let mut out = Vec::with_capacity(jobs.len());
        let mut start = 0;
        while start < jobs.len() {
            // Greedy group: as many items as the item, partial and depth limits allow.
            let mut depth_bytes = 0u64;
            let mut seen: HashMap<usize, ()> = HashMap::new();
            let mut max_h = 0u64;
            let mut end = start;
            while end < jobs.len() && end - start < MAX_ITEMS {
                let (src, _) = &jobs[end];
                let (w, h) = src.size();
                let bytes = padded_bytes_per_row(w, 4) as u64 * h as u64;
                let new_depth = !seen.contains_key(&src.key());
                let d = depth_bytes + if new_depth { bytes } else { 0 };
                let mh = max_h.max(h as u64);
                let partial = (end - start + 1) as u64 * mh * 8;
                if end > start && (d > max_depth_bytes || partial > MAX_PARTIAL_BYTES) {
                    break;
                }
                if bytes > max_depth_bytes {
                    return Err(Error::TooLarge {
                        what: format!("a {w}×{h} depth"),
                        size: bytes,
                        limit: max_depth_bytes,
                    });
                }
                seen.insert(src.key(), ());
                depth_bytes = d;
                max_h = mh;
                end += 1;
            }
            out.extend(self.run_group(&jobs[start..end], None)?.values);
            start = end;
        }
        Ok(out)
    }

    /// The row partials of pass 1 over the rows `offset, offset + stride, …` of one depth against
    /// each of `poses`, pose after pose (`⌈(h − offset) / stride⌉` f32 sums of `e(u)` per pose,
    /// in row order): the same pipeline, hence the same bits, as those rows' partials in
    /// [`Dcre::one_depth_many_poses`]. For the pruned pose novelty search (`prune.rs`).
    pub(crate) fn row_partials(
        &self,
        depth: DepthSource,
        k: &Intrinsics,
        gt: &Pose,
        poses: &[Pose],
        stride: u32,
        offset: u32,
    ) -> Result<Vec<f32>> {
        depth.check(k, "DCRE depth")?;
        assert!(stride > 0 && offset < k.height.max(1), "row stride {stride}, offset {offset}");
        let rows = (k.height.saturating_sub(offset)).div_ceil(stride) as usize;
        let per_dispatch = (MAX_PARTIAL_BYTES as usize / (rows.max(1) * 8)).clamp(1, MAX_ITEMS);
        let mut out = Vec::with_capacity(poses.len() * rows);
        for chunk in poses.chunks(per_dispatch) {
            let jobs: Vec<(DepthSource, DcreItemGpu)> =
                chunk.iter().map(|p| (depth, self.item(k, gt, p, depth.scale()))).collect();
            out.extend(self.run_group(&jobs, Some((stride, offset)))?.rows);
        }
        Ok(out)
    }

    /// One dispatch group. `rows`: `None` for the full DCRE of each item (`values`), `Some((stride,
    /// offset))` for pass 1 alone over those rows, its partial sums read back (`rows`).
    fn run_group(&self, jobs: &[(DepthSource, DcreItemGpu)], rows: Option<(u32, u32)>) -> Result<GroupOut> {
        use wgpu::BufferUsages as U;
        let gpu = &self.gpu;
        // Lay out each distinct depth once, rows padded to 256 bytes (the texture-copy pitch).
        let mut offsets: HashMap<usize, (u32, u32)> = HashMap::new();
        let mut sources: Vec<(DepthSource, u64)> = Vec::new();
        let mut total = 0u64; // f32 elements
        for (src, _) in jobs {
            offsets.entry(src.key()).or_insert_with(|| {
                let (w, h) = src.size();
                let pitch = padded_bytes_per_row(w, 4) / 4;
                let at = total;
                sources.push((*src, at));
                total += pitch as u64 * h as u64;
                (at as u32, pitch)
            });
        }
        let depth_buf = kernels::buffer(gpu, "relocbench::dcre::depths", total * 4, U::STORAGE | U::COPY_DST);
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("relocbench::dcre") });
        for (src, at) in &sources {
            match src {
                DepthSource::Texture(t) => readback::encode_texture_copy(
                    &mut encoder,
                    t,
                    &depth_buf,
                    at * 4,
                    padded_bytes_per_row(t.width(), 4),
                ),
                DepthSource::Image(d) => upload_rows(gpu, &depth_buf, *at, d.width, &d.data),
                DepthSource::MillimetresBe { bytes, width, .. } => {
                    let mm: Vec<f32> =
                        bytes.chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]]) as f32).collect();
                    upload_rows(gpu, &depth_buf, *at, *width, &mm)
                }
            }
        }
        let items: Vec<DcreItemGpu> = jobs
            .iter()
            .map(|(src, it)| {
                let (at, pitch) = offsets[&src.key()];
                DcreItemGpu { dims: [at, pitch, it.dims[2], it.dims[3]], ..*it }
            })
            .collect();
        let n = items.len() as u32;
        let max_h = items.iter().map(|it| it.dims[3]).max().unwrap_or(1);
        let (stride, offset) = rows.unwrap_or((1, 0));
        let rows_per_item = max_h.saturating_sub(offset).div_ceil(stride).max(1);
        let item_buf =
            kernels::buffer_init(gpu, "relocbench::dcre::items", bytemuck::cast_slice(&items), U::STORAGE);
        let partial_len = n as u64 * rows_per_item as u64 * 4;
        let psum =
            kernels::buffer(gpu, "relocbench::dcre::partial_sum", partial_len, U::STORAGE | U::COPY_SRC);
        let pcount = kernels::buffer(gpu, "relocbench::dcre::partial_count", partial_len, U::STORAGE);
        let out_size = n as u64 * std::mem::size_of::<DcreOut>() as u64;
        let results = kernels::buffer(gpu, "relocbench::dcre::results", out_size, U::STORAGE | U::COPY_SRC);
        let params = ReduceParams { counts: [n, rows_per_item, stride, offset] };
        let params_buf =
            kernels::buffer_init(gpu, "relocbench::dcre::params", bytemuck::bytes_of(&params), U::UNIFORM);
        let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("relocbench::dcre"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: item_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: depth_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: psum.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: pcount.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 4, resource: results.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 5, resource: params_buf.as_entire_binding() },
            ],
        });
        let grid1 = match self.strategy {
            ReduceStrategy::Tree => [rows_per_item, n, 1],
            _ => [rows_per_item.div_ceil(DCRE_ROW_WORKGROUP), n, 1],
        };
        if rows.is_some() {
            kernels::dispatch(&mut encoder, &bind_group, &[(&self.pass1, grid1)]);
            gpu.queue.submit([encoder.finish()]);
            let bytes = readback::read_buffer(gpu, &psum, partial_len)?;
            return Ok(GroupOut { values: Vec::new(), rows: bytemuck::pod_collect_to_vec(&bytes) });
        }
        kernels::dispatch(
            &mut encoder,
            &bind_group,
            &[(&self.pass1, grid1), (&self.finish, [n.div_ceil(DCRE_FINISH_WORKGROUP), 1, 1])],
        );
        gpu.queue.submit([encoder.finish()]);
        let bytes = readback::read_buffer(gpu, &results, out_size)?;
        let outs: Vec<DcreOut> = bytemuck::pod_collect_to_vec(&bytes);
        let values = outs
            .iter()
            .map(|o| (o.count > 0).then(|| (o.sum as f64 + o.comp as f64) / o.count as f64))
            .collect();
        Ok(GroupOut { values, rows: Vec::new() })
    }
}

/// What [`Dcre::run_group`] read back: the DCRE per item, or the row partials of pass 1.
struct GroupOut {
    values: Vec<Option<f64>>,
    rows: Vec<f32>,
}

/// Writes rows of `width` f32 values to `buffer` at element offset `at`, each row padded to the
/// texture-copy pitch the shader indexes with.
fn upload_rows(gpu: &Gpu, buffer: &wgpu::Buffer, at: u64, width: u32, data: &[f32]) {
    let pitch = padded_bytes_per_row(width, 4) as usize / 4;
    if pitch == width as usize {
        gpu.queue.write_buffer(buffer, at * 4, bytemuck::cast_slice(data));
    } else {
        let mut padded = vec![0f32; pitch * (data.len() / width.max(1) as usize)];
        for (dst, row) in padded.chunks_mut(pitch).zip(data.chunks(width as usize)) {
            dst[..row.len()].copy_from_slice(row);
        }
        gpu.queue.write_buffer(buffer, at * 4, bytemuck::cast_slice(&padded));
    }
}
