//! Reused render targets and readback staging buffers, in re_renderer's manner
//! (`allocator/gpu_readback_belt.rs`, `wgpu_resources/texture_pool.rs`).
//!
//! A [`TargetPool`] keeps the textures of dropped [`super::Frame`]s, keyed by size, format and
//! usage, and hands them to the next render of that key; a [`ReadbackBelt`] keeps the staging
//! buffers of finished readbacks, keyed by size, and hands them to the next readback once the
//! previous one has been mapped, copied out and unmapped. Each keeps at most a fixed number of
//! bytes of *free* resources (the ones in use are the caller's); a resource given back beyond the
//! bound is dropped.
//!
//! Reuse is safe without fences: wgpu orders every submission on the queue, so a texture given
//! back while its frame's render or copy is still in flight is only written again by a later
//! submission. A reused target holds the previous frame's images until its render pass clears
//! every attachment (`LoadOp::Clear`); a reused staging buffer is overwritten by the copy before
//! it is mapped. Both are checked byte for byte against unpooled renders in the tests below.

use std::collections::HashMap;
use std::sync::Mutex;

use crate::error::Result;
use crate::gpu::readback;
use crate::gpu::Gpu;

/// Bytes of free render targets a [`TargetPool`] keeps by default: one 32-frame batch of all
/// three targets at 540×960 (32 × 3 × 2.07 MB ≈ 199 MB) fits.
pub(crate) const TARGET_POOL_BYTES: u64 = 256 << 20;
/// Bytes of free staging buffers a [`ReadbackBelt`] keeps by default: the readback of one 32-frame
/// batch of all three targets at 540×960 (rows padded to 256 bytes: 32 × 3 × 2.21 MB ≈ 212 MB) fits.
pub(crate) const READBACK_BELT_BYTES: u64 = 256 << 20;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct TextureKey {
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
}

/// How often a pool or belt created a resource and how often it reused one (for tests and
/// benches).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct PoolCounts {
    pub(crate) created: u64,
    pub(crate) reused: u64,
    /// Bytes of free resources held now.
    pub(crate) free_bytes: u64,
}

#[derive(Debug, Default)]
struct Shelf<K, R> {
    free: HashMap<K, Vec<R>>,
    counts: PoolCounts,
}

impl<K: std::hash::Hash + Eq, R> Shelf<K, R> {
    fn take(&mut self, key: &K, bytes: u64) -> Option<R> {
        let r = self.free.get_mut(key).and_then(Vec::pop);
        if r.is_some() {
            self.counts.reused += 1;
            self.counts.free_bytes -= bytes;
        } else {
            self.counts.created += 1;
        }
        r
    }

    fn give(&mut self, key: K, r: R, bytes: u64, max_bytes: u64) {
        if self.counts.free_bytes + bytes <= max_bytes {
            self.counts.free_bytes += bytes;
            self.free.entry(key).or_default().push(r);
        }
    }
}

/// Free render targets, keyed by size, format and usage, bounded in bytes.
pub(crate) struct TargetPool {
    shelf: Mutex<Shelf<TextureKey, wgpu::Texture>>,
    max_bytes: u64,
}

/// The counts and the bound, not every free resource (a [`super::Frame`]'s `Debug` shows its pool).
fn fmt_shelf<K, R>(
    f: &mut std::fmt::Formatter<'_>,
    name: &str,
    shelf: &Mutex<Shelf<K, R>>,
    max_bytes: u64,
) -> std::fmt::Result {
    let counts = shelf.lock().map(|s| s.counts).unwrap_or_default();
    f.debug_struct(name).field("counts", &counts).field("max_bytes", &max_bytes).finish()
}

impl std::fmt::Debug for TargetPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        fmt_shelf(f, "TargetPool", &self.shelf, self.max_bytes)
    }
}

impl std::fmt::Debug for ReadbackBelt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        fmt_shelf(f, "ReadbackBelt", &self.shelf, self.max_bytes)
    }
}

fn texture_bytes(key: &TextureKey) -> u64 {
    key.width as u64 * key.height as u64 * key.format.block_copy_size(None).unwrap_or(4) as u64
}

impl TargetPool {
    /// A pool keeping at most `max_bytes` of free textures (0: no reuse).
    pub(crate) fn new(max_bytes: u64) -> TargetPool {
        TargetPool {
            shelf: Mutex::new(Shelf { free: HashMap::new(), counts: PoolCounts::default() }),
            max_bytes,
        }
    }

    /// A free `width × height` texture of `format` and `usage`, or a new one.
    pub(crate) fn take(
        &self,
        gpu: &Gpu,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> wgpu::Texture {
        let key = TextureKey { width, height, format, usage };
        let reused = self.shelf.lock().expect("target pool poisoned").take(&key, texture_bytes(&key));
        reused.unwrap_or_else(|| {
            gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("relocbench::render::target"),
                size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        })
    }

    /// Gives `texture` back for reuse (dropped when the pool is full).
    pub(crate) fn give(&self, texture: wgpu::Texture) {
        let key = TextureKey {
            width: texture.width(),
            height: texture.height(),
            format: texture.format(),
            usage: texture.usage(),
        };
        let bytes = texture_bytes(&key);
        self.shelf.lock().expect("target pool poisoned").give(key, texture, bytes, self.max_bytes);
    }

    #[cfg(test)]
    pub(crate) fn counts(&self) -> PoolCounts {
        self.shelf.lock().expect("target pool poisoned").counts
    }
}

/// Free `MAP_READ | COPY_DST` staging buffers, keyed by size, bounded in bytes.
pub(crate) struct ReadbackBelt {
    shelf: Mutex<Shelf<u64, wgpu::Buffer>>,
    max_bytes: u64,
}

impl ReadbackBelt {
    /// A belt keeping at most `max_bytes` of free staging buffers (0: no reuse).
    pub(crate) fn new(max_bytes: u64) -> ReadbackBelt {
        ReadbackBelt {
            shelf: Mutex::new(Shelf { free: HashMap::new(), counts: PoolCounts::default() }),
            max_bytes,
        }
    }

    fn take(&self, gpu: &Gpu, size: u64) -> wgpu::Buffer {
        let reused = self.shelf.lock().expect("readback belt poisoned").take(&size, size);
        reused.unwrap_or_else(|| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("relocbench::render::readback_belt"),
                size,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            })
        })
    }

    fn give(&self, buffer: wgpu::Buffer) {
        let size = buffer.size();
        self.shelf.lock().expect("readback belt poisoned").give(size, buffer, size, self.max_bytes);
    }

    #[cfg(test)]
    pub(crate) fn counts(&self) -> PoolCounts {
        self.shelf.lock().expect("readback belt poisoned").counts
    }

    /// Encodes the copy of each whole 2D texture into a staging buffer taken from the belt; the
    /// buffers and their padded row bytes, for [`ReadbackBelt::finish`] once the encoder is
    /// submitted.
    pub(crate) fn encode(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        textures: &[&wgpu::Texture],
    ) -> Vec<(wgpu::Buffer, u32)> {
        textures
            .iter()
            .map(|tex| {
                let (width, height) = (tex.width(), tex.height());
                let padded = readback::padded_bytes_per_row(width, readback::bytes_per_pixel(tex.format()));
                let buffer = self.take(gpu, padded as u64 * height as u64);
                readback::encode_texture_copy(encoder, tex, &buffer, 0, padded);
                (buffer, padded)
            })
            .collect()
    }

    /// Waits for the copies [`ReadbackBelt::encode`] encoded (for their `submission` only, when
    /// given; else for everything submitted), maps the staging buffers with one wait, and hands
    /// `sink(i, mapped, padded_row_bytes)` each one's mapped rows (padded to 256 bytes) in order;
    /// each buffer goes back to the belt once unmapped.
    pub(crate) fn finish(
        &self,
        gpu: &Gpu,
        staging: Vec<(wgpu::Buffer, u32)>,
        submission: Option<wgpu::SubmissionIndex>,
        mut sink: impl FnMut(usize, &[u8], usize),
    ) -> Result<()> {
        let buffers: Vec<&wgpu::Buffer> = staging.iter().map(|(b, _)| b).collect();
        let mut result = readback::map_all_after(gpu, &buffers, submission);
        for (i, (buffer, padded)) in staging.into_iter().enumerate() {
            if result.is_ok() {
                match buffer.slice(..).get_mapped_range() {
                    Ok(view) => sink(i, &view, padded as usize),
                    Err(e) => result = Err(readback::map_range_err(e)),
                }
                buffer.unmap();
                self.give(buffer);
            }
            // After an error the buffers are dropped, not reused (their mapping state is unknown).
        }
        result
    }

    /// Copies whole 2D textures back with one submission and one wait, through staging buffers
    /// taken from the belt and given back once unmapped ([`ReadbackBelt::encode`], then
    /// [`ReadbackBelt::finish`] with `sink`).
    pub(crate) fn read_textures(
        &self,
        gpu: &Gpu,
        textures: &[&wgpu::Texture],
        sink: impl FnMut(usize, &[u8], usize),
    ) -> Result<()> {
        if textures.is_empty() {
            return Ok(());
        }
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("relocbench::readback") });
        let staging = self.encode(gpu, &mut encoder, textures);
        let submission = gpu.queue.submit([encoder.finish()]);
        self.finish(gpu, staging, Some(submission), sink)
    }
}

/// Copies `height` rows of `row_bytes` out of `mapped` (rows `padded` bytes apart) into a new
/// tightly packed vector of `T` (never casting the mapped slice in place).
pub(crate) fn unpad_rows<T: bytemuck::Pod>(
    mapped: &[u8],
    padded: usize,
    row_bytes: usize,
    height: usize,
) -> Vec<T> {
    let size = std::mem::size_of::<T>();
    assert_eq!(row_bytes % size, 0, "rows hold whole pixels");
    let mut out = vec![T::zeroed(); row_bytes / size * height];
    let bytes: &mut [u8] = bytemuck::cast_slice_mut(&mut out);
    for (r, dst) in bytes.chunks_exact_mut(row_bytes).enumerate() {
        dst.copy_from_slice(&mapped[r * padded..r * padded + row_bytes]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Intrinsics, Pose};
    use crate::gpu::GpuOptions;
    use crate::model::Model;
    use crate::render::{FrameImages, RenderOptions, Renderer, Targets};
    use glam::{DVec3, Vec3};

    #[test]
    fn unpad_rows_strips_the_padding() {
        // 3 pixels of 4 bytes per row, rows 16 bytes apart.
        let mapped: Vec<u8> = (0..48u8).collect();
        let out: Vec<u32> = unpad_rows(&mapped, 16, 12, 3);
        let mut want: Vec<u32> = Vec::new();
        for r in [0usize, 16, 32] {
            for p in 0..3 {
                want.push(u32::from_ne_bytes(mapped[r + 4 * p..r + 4 * p + 4].try_into().unwrap()));
            }
        }
        assert_eq!(out, want);
        let bytes: Vec<u8> = unpad_rows(&mapped, 16, 12, 3);
        assert_eq!(bytes.len(), 36);
        assert!(!bytes.contains(&12) && bytes.contains(&16));
    }

    #[test]
    fn shelves_are_bounded() {
        let mut shelf: Shelf<u32, &str> = Shelf { free: HashMap::new(), counts: PoolCounts::default() };
        assert_eq!(shelf.take(&1, 10), None);
        shelf.give(1, "a", 10, 25);
        shelf.give(1, "b", 10, 25);
        shelf.give(1, "c", 10, 25); // over the bound: dropped
        assert_eq!(shelf.counts, PoolCounts { created: 1, reused: 0, free_bytes: 20 });
        assert_eq!(shelf.take(&1, 10), Some("b"));
        assert_eq!(shelf.take(&2, 10), None);
        assert_eq!(shelf.counts, PoolCounts { created: 2, reused: 1, free_bytes: 10 });
    }

    /// A small textured, instance-labelled quad that covers part of the view only, so that a
    /// target reused without its clear would show the previous frame in the background.
    fn quad() -> Model {
        let mut m = Model::named("quad");
        m.positions = vec![
            Vec3::new(-1.0, -0.5, 3.0),
            Vec3::new(1.0, -0.5, 3.5),
            Vec3::new(1.0, 0.8, 3.2),
            Vec3::new(-1.0, 0.8, 2.8),
        ];
        m.triangles = vec![[0, 1, 2], [0, 2, 3]];
        m.colors = Some(vec![[200, 10, 10, 255], [10, 200, 10, 255], [10, 10, 200, 255], [90, 90, 90, 255]]);
        m.instance_ids = Some(vec![3, 3, 5, 5]);
        m
    }

    fn poses(shift: f64) -> Vec<Pose> {
        (0..4)
            .map(|i| {
                let x = shift + 0.15 * i as f64;
                Pose::look_at(DVec3::new(x, 0.1 * i as f64, 0.0), DVec3::new(0.0, 0.0, 3.0), DVec3::NEG_Y)
                    .unwrap()
            })
            .collect()
    }

    fn bytes(images: &[FrameImages]) -> Vec<u8> {
        let mut out = Vec::new();
        for im in images {
            out.extend_from_slice(bytemuck::cast_slice(&im.color.as_ref().unwrap().data));
            out.extend_from_slice(bytemuck::cast_slice(&im.depth.as_ref().unwrap().data));
            out.extend_from_slice(bytemuck::cast_slice(&im.ids.as_ref().unwrap().data));
        }
        out
    }

    /// Pooled renders and readbacks (targets and staging buffers reused from an earlier batch of
    /// other poses) are byte-identical to a renderer with no pool and no belt. Negative control:
    /// the earlier batch's images differ from the compared ones in every frame (so stale content
    /// in a reused target or buffer would be seen), and the comparison catches one changed byte.
    #[test]
    fn pooled_renders_are_byte_identical_to_unpooled() {
        let gpu = Gpu::new(&GpuOptions::cpu()).unwrap();
        let k = Intrinsics::new(80.0, 80.0, 31.5, 23.5, 67, 47); // rows not a multiple of 256 bytes
        let pooled = Renderer::new(&gpu, RenderOptions::default());
        let unpooled = Renderer::with_pool_bytes(&gpu, RenderOptions::default(), 0, 0);
        let model = quad();
        let (a, b) = (pooled.upload(&model).unwrap(), unpooled.upload(&model).unwrap());

        let first =
            pooled.read_batch(&pooled.render_batch(&a, &poses(-0.6), &k, Targets::ALL).unwrap()).unwrap();
        let before = (pooled.pool.counts(), pooled.belt.counts());
        let again =
            pooled.read_batch(&pooled.render_batch(&a, &poses(0.3), &k, Targets::ALL).unwrap()).unwrap();
        let (targets, belt) = (pooled.pool.counts(), pooled.belt.counts());
        // 4 frames × 3 targets + 1 z-buffer reused, 12 staging buffers reused; nothing new.
        assert_eq!(targets.reused - before.0.reused, 13, "{targets:?}");
        assert_eq!(targets.created, before.0.created);
        assert_eq!(belt.reused - before.1.reused, 12, "{belt:?}");
        assert_eq!(belt.created, before.1.created);

        let fresh =
            unpooled.read_batch(&unpooled.render_batch(&b, &poses(0.3), &k, Targets::ALL).unwrap()).unwrap();
        assert_eq!(unpooled.pool.counts().reused, 0);
        assert_eq!(unpooled.belt.counts().reused, 0);
        assert_eq!(bytes(&again), bytes(&fresh), "pooled vs unpooled");
        // One at a time through the pool: the same bytes again.
        let single: Vec<FrameImages> =
            poses(0.3).iter().map(|p| pooled.render_images(&a, p, &k, Targets::ALL).unwrap()).collect();
        assert_eq!(bytes(&single), bytes(&fresh), "single vs batch");
        // Rendered and read in one command buffer, each copy after its pass: the same bytes, and
        // the staging buffers come from the belt.
        let before = pooled.belt.counts();
        let interleaved = pooled.render_read_batch(&a, &poses(0.3), &k, Targets::ALL).unwrap();
        assert_eq!(bytes(&interleaved), bytes(&fresh), "render-and-read vs batch");
        assert_eq!(pooled.belt.counts().reused - before.reused, 12);
        let depth_only = pooled.render_read_batch(&a, &poses(0.3), &k, Targets::DEPTH).unwrap();
        for (d, f) in depth_only.iter().zip(&fresh) {
            assert!(d.color.is_none() && d.ids.is_none());
            assert_eq!(d.depth.as_ref().unwrap().data, f.depth.as_ref().unwrap().data);
        }

        // Negative controls.
        for (f, g) in first.iter().zip(&fresh) {
            assert_ne!(f.depth.as_ref().unwrap().data, g.depth.as_ref().unwrap().data);
            assert_ne!(f.ids.as_ref().unwrap().data, g.ids.as_ref().unwrap().data);
            assert!(g.depth.as_ref().unwrap().data.contains(&0.0), "background present");
            assert!(g.depth.as_ref().unwrap().data.iter().any(|&z| z > 0.0), "quad present");
        }
        let mut tampered = bytes(&fresh);
        tampered[1234] ^= 1;
        assert_ne!(bytes(&again), tampered);
    }

    /// Per-frame wall and CPU time (this process, lavapipe's threads included) of 32 frames of all
    /// three targets at 540×960 of a ≈90k-triangle wall, read back: one at a time
    /// (`render_images`), `read_batch(render_batch(…))`, and `render_read_batch` (each copy right
    /// after its pass) in runs of 32, 8, 4 and 2 frames, alternating, 8 rounds (median and best).
    /// Prints only (no timing assertion):
    /// `cargo test --release --lib render_read_batch_timing -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn render_read_batch_timing() {
        use std::time::{Duration, Instant};
        fn cpu_time() -> Duration {
            let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
            let f: Vec<&str> = stat[stat.rfind(')').unwrap() + 2..].split(' ').collect();
            Duration::from_millis((f[11].parse::<u64>().unwrap() + f[12].parse::<u64>().unwrap()) * 10)
        }
        let gpu = Gpu::new(&GpuOptions::cpu()).unwrap();
        let r = Renderer::new(&gpu, RenderOptions::default());
        let n = 212u32;
        let mut m = Model::named("wall");
        for j in 0..=n {
            for i in 0..=n {
                let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                let z = 3.0 + 0.2 * (u * 40.0).sin() * (v * 30.0).cos();
                m.positions.push(Vec3::new((u - 0.5) * 4.0, (v - 0.5) * 6.0, z));
            }
        }
        for j in 0..n {
            for i in 0..n {
                let a = j * (n + 1) + i;
                m.triangles.push([a, a + 1, a + n + 2]);
                m.triangles.push([a, a + n + 2, a + n + 1]);
            }
        }
        m.colors =
            Some((0..m.positions.len()).map(|i| [(i % 251) as u8, (i % 13) as u8 * 19, 40, 255]).collect());
        m.instance_ids = Some((0..m.positions.len() as u32).map(|i| 1 + i % 50).collect());
        let g = r.upload(&m).unwrap();
        let k = Intrinsics::RIO10;
        let poses: Vec<Pose> = (0..32)
            .map(|i| {
                let a = i as f64 * 0.01;
                Pose::look_at(DVec3::new(a, -a, 0.0), DVec3::new(0.0, 0.0, 3.0), DVec3::NEG_Y).unwrap()
            })
            .collect();
        let single =
            || poses.iter().map(|p| r.render_images(&g, p, &k, Targets::ALL).unwrap()).collect::<Vec<_>>();
        let batch = || r.read_batch(&r.render_batch(&g, &poses, &k, Targets::ALL).unwrap()).unwrap();
        let runs = |n: usize| {
            let (r, g, poses, k) = (&r, &g, &poses, &k);
            move || r.render_read_runs(g, poses, k, Targets::ALL, n).unwrap()
        };
        let (run32, run8, run4, run2) = (runs(32), runs(8), runs(4), runs(2));
        let cases: [(&str, &dyn Fn() -> Vec<FrameImages>); 6] = [
            ("single (render_images)", &single),
            ("read_batch(render_batch)", &batch),
            ("render_read_batch, one run of 32", &run32),
            ("render_read_batch, runs of 8", &run8),
            ("render_read_batch, runs of 4", &run4),
            ("render_read_batch, runs of 2", &run2),
        ];
        let fused = || r.render_read_batch(&g, &poses, &k, Targets::ALL).unwrap();
        assert_eq!(bytes(&single()), bytes(&fused()));
        let rounds = 8;
        let mut times = vec![(Vec::new(), Vec::new()); cases.len()];
        for _ in 0..rounds {
            for (i, (_, f)) in cases.iter().enumerate() {
                let (t0, c0) = (Instant::now(), cpu_time());
                drop(std::hint::black_box(f()));
                times[i].0.push(t0.elapsed());
                times[i].1.push(cpu_time() - c0);
            }
        }
        let ms = |d: Duration| d.as_secs_f64() * 1e3 / poses.len() as f64;
        for ((name, _), (mut wall, mut cpu)) in cases.iter().zip(times) {
            wall.sort();
            cpu.sort();
            println!(
                "{name}: wall {:.1} ms median, {:.1} best; CPU {:.1} ms median, {:.1} best (per frame)",
                ms(wall[rounds / 2]),
                ms(wall[0]),
                ms(cpu[rounds / 2]),
                ms(cpu[0])
            );
        }
    }

    /// The pool drops what exceeds its bound: a pool of one texture's bytes keeps one.
    #[test]
    fn target_pool_keeps_at_most_its_bound() {
        let gpu = Gpu::new(&GpuOptions::cpu()).unwrap();
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let format = wgpu::TextureFormat::R32Float;
        let pool = TargetPool::new(16 * 16 * 4);
        let t: Vec<wgpu::Texture> = (0..3).map(|_| pool.take(&gpu, 16, 16, format, usage)).collect();
        for t in t {
            pool.give(t);
        }
        assert_eq!(pool.counts(), PoolCounts { created: 3, reused: 0, free_bytes: 1024 });
        let _a = pool.take(&gpu, 16, 16, format, usage);
        let _b = pool.take(&gpu, 16, 16, format, usage);
        assert_eq!(pool.counts(), PoolCounts { created: 4, reused: 1, free_bytes: 0 });
        let _c = pool.take(&gpu, 16, 8, format, usage); // another key
        assert_eq!(pool.counts().created, 5);
    }
}
