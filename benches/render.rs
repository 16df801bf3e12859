//! Rendering throughput at 540×960 for models of ≈10k, 100k and 500k triangles:
//! all targets with readback, depth only kept on the GPU, and batches of poses; then
//! `render_batches`: depth with readback of a ≈90k-triangle wall, 32 poses one at a time against
//! one `render_batch` + `read_batch` (per frame), with reused targets and staging buffers
//! ("pooled") and without ("unpooled", `RenderOptions::pool_bytes` = 0), in wall time and in this
//! process's CPU time (`render_batches_cpu`, steadier on a shared machine).
//!
//! `RELOCBENCH_BENCH_QUICK=1` runs a small mode (10k only, few samples) so CI can prove it still runs.

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use relocbench::glam::{DVec3, Vec2, Vec3};
use relocbench::{Gpu, Image, Intrinsics, Model, Pose, RenderOptions, Renderer, Targets};

// The tests' shared helpers (here: the device options).
use relocbench_test_support as common;

/// A wavy textured height field in front of the camera with `2·n²` triangles, filling the view.
fn wavy_wall(n: u32) -> Model {
    let mut m = Model { name: format!("wall{n}"), ..Default::default() };
    let mut uvs = Vec::new();
    let mut ids = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
            let z = 3.0 + 0.2 * (u * 40.0).sin() * (v * 30.0).cos();
            m.positions.push(Vec3::new((u - 0.5) * 4.0, (v - 0.5) * 6.0, z));
            uvs.push(Vec2::new(u, v));
            ids.push(1 + (i / 8 + j / 8) % 50);
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            m.triangles.push([a, a + 1, a + n + 2]);
            m.triangles.push([a, a + n + 2, a + n + 1]);
        }
    }
    m.uvs = Some(uvs);
    m.instance_ids = Some(ids);
    m.texture = Some(Image::from_vec(
        1024,
        1024,
        (0..1024 * 1024u32)
            .map(|i| [(i % 251) as u8, (i / 1024 % 239) as u8, ((i * 7) % 256) as u8, 255])
            .collect(),
    ));
    m
}

fn poses(count: usize) -> Vec<Pose> {
    (0..count)
        .map(|i| {
            let a = i as f64 * 0.01;
            Pose::look_at(DVec3::new(a, -a, 0.0), DVec3::new(0.0, 0.0, 3.0), DVec3::NEG_Y).unwrap()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let quick = std::env::var_os("RELOCBENCH_BENCH_QUICK").is_some();
    let gpu = Gpu::new(&common::env_gpu_options()).expect("a Vulkan adapter");
    eprintln!("render bench on {}", gpu.describe());
    let renderer = Renderer::new(&gpu, RenderOptions::default());
    let k = Intrinsics::RIO10;
    let sizes: &[(u32, &str)] =
        if quick { &[(71, "10k")] } else { &[(71, "10k"), (224, "100k"), (500, "500k")] };
    let mut group = c.benchmark_group("render");
    group.sample_size(if quick { 10 } else { 15 });
    for &(n, label) in sizes {
        let model = wavy_wall(n);
        let scene = renderer.upload(&model).unwrap();
        let pose = poses(1)[0];
        // Warm up: compile every pipeline once outside the measurement.
        for t in [Targets::ALL, Targets::DEPTH] {
            renderer.render_images(&scene, &pose, &k, t).unwrap();
        }
        group.throughput(Throughput::Elements(1));
        group.bench_function(BenchmarkId::new("all_targets_readback", label), |b| {
            b.iter(|| renderer.render_images(&scene, &pose, &k, Targets::ALL).unwrap())
        });
        group.bench_function(BenchmarkId::new("depth_on_gpu", label), |b| {
            b.iter(|| {
                let f = renderer.render(&scene, &pose, &k, Targets::DEPTH).unwrap();
                gpu.wait().unwrap();
                f
            })
        });
        let batch = poses(8);
        group.throughput(Throughput::Elements(batch.len() as u64));
        group.bench_function(BenchmarkId::new("depth_batch8_on_gpu", label), |b| {
            b.iter(|| {
                let f = renderer.render_batch(&scene, &batch, &k, Targets::DEPTH).unwrap();
                gpu.wait().unwrap();
                f
            })
        });
        group.bench_function(BenchmarkId::new("depth_one_at_a_time8_on_gpu", label), |b| {
            b.iter(|| {
                batch
                    .iter()
                    .map(|p| {
                        let f = renderer.render(&scene, p, &k, Targets::DEPTH).unwrap();
                        gpu.wait().unwrap();
                        f
                    })
                    .collect::<Vec<_>>()
            })
        });
        group.bench_function(BenchmarkId::new("all_batch8_readback", label), |b| {
            b.iter(|| {
                let f = renderer.render_batch(&scene, &batch, &k, Targets::ALL).unwrap();
                renderer.read_batch(&f).unwrap()
            })
        });
    }
    group.finish();
}

/// CPU time of this process so far (user + system, all threads: lavapipe's included), from
/// `/proc/self/stat` (10 ms ticks). On a loaded machine it varies far less than wall time.
fn process_cpu_time() -> Duration {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("/proc/self/stat (Linux)");
    let fields: Vec<&str> = stat[stat.rfind(')').expect("comm") + 2..].split(' ').collect();
    let ticks: u64 = fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap();
    Duration::from_millis(ticks * 10)
}

fn batches(c: &mut Criterion) {
    let quick = std::env::var_os("RELOCBENCH_BENCH_QUICK").is_some();
    let gpu = Gpu::new(&common::env_gpu_options()).expect("a Vulkan adapter");
    // Two renderers on one device: reuse on (the default bound) and off (every frame allocates
    // its targets and staging buffers).
    let pooled = Renderer::new(&gpu, RenderOptions::default());
    let unpooled = Renderer::new(&gpu, RenderOptions { pool_bytes: 0, ..Default::default() });
    let k = Intrinsics::RIO10;
    let (n, count, label) = if quick { (71, 8, "10k") } else { (212, 32, "90k") };
    let model = wavy_wall(n);
    let batch = poses(count);
    let cases = [("pooled", &pooled), ("unpooled", &unpooled)];
    let scenes: Vec<_> = cases.iter().map(|(_, r)| r.upload(&model).unwrap()).collect();
    for ((_, r), scene) in cases.iter().zip(&scenes) {
        r.render_images(scene, &batch[0], &k, Targets::ALL).unwrap();
        r.render_images(scene, &batch[0], &k, Targets::DEPTH).unwrap();
    }
    for (clock, cpu) in [("wall", false), ("cpu", true)] {
        let mut group = c.benchmark_group(format!("render_batches_{clock}"));
        group.sample_size(10);
        group.throughput(Throughput::Elements(batch.len() as u64));
        for (targets, what) in [(Targets::DEPTH, "depth"), (Targets::ALL, "all")] {
            for ((name, r), scene) in cases.iter().zip(&scenes) {
                let single = || {
                    batch.iter().map(|p| r.render_images(scene, p, &k, targets).unwrap()).collect::<Vec<_>>()
                };
                let batched = || r.read_batch(&r.render_batch(scene, &batch, &k, targets).unwrap()).unwrap();
                let id =
                    |mode: &str| BenchmarkId::new(format!("{what}_readback_{mode}{count}_{name}"), label);
                let timed = |f: &dyn Fn() -> Vec<relocbench::FrameImages>, iters: u64| {
                    let (t0, c0) = (Instant::now(), process_cpu_time());
                    for _ in 0..iters {
                        drop(std::hint::black_box(f()));
                    }
                    if cpu {
                        process_cpu_time() - c0
                    } else {
                        t0.elapsed()
                    }
                };
                group.bench_function(id("single"), |b| b.iter_custom(|iters| timed(&single, iters)));
                group.bench_function(id("batch"), |b| b.iter_custom(|iters| timed(&batched, iters)));
            }
        }
        group.finish();
    }
}

/// `synth_room`: all three targets with readback, 8 poses per batch, inside the synthetic
/// generator's dense textured room (`synth --size small --seed 1`, sequence `seq01_02`, ≈ 94k
/// triangles), from poses inside the room looking every way: the generator's render work, where
/// frustum culling skips the triangle runs behind and beside the camera. Wall and process CPU time.
/// Then the same poses one at a time through `render_images` (read back as drawn), for all
/// targets and for each alone.
fn synth_room(c: &mut Criterion) {
    let quick = std::env::var_os("RELOCBENCH_BENCH_QUICK").is_some();
    let gpu = Gpu::new(&common::env_gpu_options()).expect("a Vulkan adapter");
    let renderer = Renderer::new(&gpu, RenderOptions::default());
    let config = relocbench::synth::SynthConfig {
        seed: 1,
        size: relocbench::synth::SynthSize::Small,
        scenes: Some(1),
        ..Default::default()
    };
    let models = relocbench::synth::scene_models(&config).unwrap();
    let model = &models.iter().find(|(name, _)| name == "seq01_02").unwrap_or(&models[0]).1;
    let scene = renderer.upload(model).unwrap();
    let (lo, hi) = model.bounds().expect("a non-empty room");
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    // Eyes in the middle of the room at head height, turning around and looking slightly down.
    let batch: Vec<Pose> = (0..8)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 8.0;
            let eye = DVec3::new(
                lo.x + (hi.x - lo.x) * (0.4 + 0.2 * a.cos()),
                lo.y + (hi.y - lo.y) * (0.4 + 0.2 * a.sin()),
                lo.z + 1.5,
            );
            Pose::look_at(eye, eye + DVec3::new(a.cos(), a.sin(), -0.4), DVec3::Z).unwrap()
        })
        .collect();
    let k = Intrinsics::RIO10;
    renderer.read_batch(&renderer.render_batch(&scene, &batch, &k, Targets::ALL).unwrap()).unwrap();
    for targets in [
        Targets::ALL,
        Targets::DEPTH,
        Targets { color: false, depth: true, ids: true },
        Targets { color: true, depth: false, ids: false },
    ] {
        renderer.render_images(&scene, &batch[0], &k, targets).unwrap();
    }
    for (clock, cpu) in [("wall", false), ("cpu", true)] {
        let mut group = c.benchmark_group(format!("synth_room_{clock}"));
        group.sample_size(10);
        if quick {
            group.measurement_time(Duration::from_secs(2));
        }
        group.throughput(Throughput::Elements(batch.len() as u64));
        let label = format!("{}k", scene.triangle_count() / 1000);
        group.bench_function(BenchmarkId::new("all_batch8_readback", &label), |b| {
            b.iter_custom(|iters| {
                let (t0, c0) = (Instant::now(), process_cpu_time());
                for _ in 0..iters {
                    let frames = renderer.render_batch(&scene, &batch, &k, Targets::ALL).unwrap();
                    drop(std::hint::black_box(renderer.read_batch(&frames).unwrap()));
                }
                if cpu {
                    process_cpu_time() - c0
                } else {
                    t0.elapsed()
                }
            })
        });
        // Read back as drawn (`render_images`, the path of `stats` and the generator), all
        // targets and each alone, for the breakdown in BENCHMARKS.md (depth alone ≈ rasterising
        // and depth-testing; colour adds the atlas lookup and the RGBA8 write).
        for (targets, what) in [
            (Targets::ALL, "all"),
            (Targets::DEPTH, "depth"),
            (Targets { color: false, depth: true, ids: true }, "depth_ids"),
            (Targets { color: true, depth: false, ids: false }, "color"),
        ] {
            group.bench_function(BenchmarkId::new(format!("{what}_images8"), &label), |b| {
                b.iter_custom(|iters| {
                    let (t0, c0) = (Instant::now(), process_cpu_time());
                    for _ in 0..iters {
                        for pose in &batch {
                            drop(std::hint::black_box(
                                renderer.render_images(&scene, pose, &k, targets).unwrap(),
                            ));
                        }
                    }
                    if cpu {
                        process_cpu_time() - c0
                    } else {
                        t0.elapsed()
                    }
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench, batches, synth_room);
criterion_main!(benches);
