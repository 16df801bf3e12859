//! The ICP step and one query of the baseline on a synthetic room at RIO10's camera (query
//! 540×960, ICP at 135×240, 67×120, 33×60; 5 candidates): the GPU normal equations of 5
//! candidates at each level (one submission), the coarse-to-fine alignment of 5 candidates, and
//! `Relocalizer::query` end to end (retrieval over 64 keyframes, renders, maps, ICP, refinement).
//!
//! `RELOCBENCH_BENCH_QUICK=1` selects a small mode (10 samples, short warm-up and measurement).
//! The device is lavapipe when present (`GpuOptions::cpu()`), else the default adapter.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use relocbench::glam::{DMat4, DQuat, DVec3};
use relocbench::icp::{depth_pyramid, GpuPointMap, Icp, IcpJob, IcpOptions, IcpPair, IcpReducer, PointMap};
use relocbench::synth::{room_model, trajectories, SynthConfig};
use relocbench::{DepthImage, Gpu, GpuOptions, Intrinsics, Pose, Renderer, Targets};
use relocbench_ferns::{halved, FernsOptions, Relocalizer};

fn quick() -> bool {
    std::env::var_os("RELOCBENCH_BENCH_QUICK").is_some_and(|v| v != "0")
}

fn maps(
    reducer: &IcpReducer,
    depth: &DepthImage,
    k: &Intrinsics,
    skip: usize,
    levels: usize,
) -> Vec<GpuPointMap> {
    depth_pyramid(depth, k, levels, 0.05).unwrap()[skip..]
        .iter()
        .map(|(d, kk)| reducer.upload(&PointMap::from_depth(d, kk, 0.05).unwrap()))
        .collect()
}

fn bench(c: &mut Criterion) {
    let gpu = Gpu::new(&GpuOptions::cpu()).or_else(|_| Gpu::new(&GpuOptions::default())).expect("a device");
    let config = SynthConfig { seed: 3, scenes: Some(1), ..Default::default() };
    let poses: Vec<Pose> =
        trajectories(&config).unwrap().into_iter().find(|(n, ..)| n == "seq01_01").unwrap().2;
    let poses: Vec<Pose> = poses.into_iter().step_by(config.stride()).collect();
    let model = room_model(3);
    let renderer = Renderer::new(&gpu, Default::default());
    let scene = renderer.upload(&model).unwrap();
    let k = Intrinsics::RIO10;
    let icp_k = halved(&k, 2);
    let truth = poses[20];
    let starts: Vec<Pose> = (0..5)
        .map(|i| {
            let a = i as f64;
            let m = DMat4::from_rotation_translation(
                DQuat::from_axis_angle(DVec3::new(1.0, a, 0.5).normalize(), (2.0 + a).to_radians()),
                DVec3::new(0.02 * a, -0.01, 0.03),
            );
            Pose::new(truth.world_from_camera * m)
        })
        .collect();
    let read = |poses: &[Pose], k: &Intrinsics, t: Targets| {
        renderer.read_batch(&renderer.render_batch(&scene, poses, k, t).unwrap()).unwrap()
    };
    let query = read(&[truth], &k, Targets { ids: false, ..Targets::ALL }).pop().unwrap();
    let (qc, qd) = (query.color.unwrap(), query.depth.unwrap());
    let cand_depths: Vec<DepthImage> =
        read(&starts, &icp_k, Targets::DEPTH).into_iter().map(|f| f.depth.unwrap()).collect();
    let options = IcpOptions::default();
    let reducer = IcpReducer::new(&gpu);
    let source = maps(&reducer, &qd, &k, 2, 5);
    let targets: Vec<Vec<GpuPointMap>> =
        cand_depths.iter().map(|d| maps(&reducer, d, &icp_k, 0, 3)).collect();

    let mut g = c.benchmark_group("icp");
    if quick() {
        g.sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    } else {
        g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
    }
    for (level, level_opts) in options.levels.iter().enumerate() {
        let jobs: Vec<IcpJob<'_>> = targets
            .iter()
            .map(|t| IcpJob {
                source: &source[level],
                target: &t[level],
                target_from_source: DMat4::IDENTITY,
                gates: level_opts.gates,
            })
            .collect();
        let (w, h) = (source[level].intrinsics.width, source[level].intrinsics.height);
        g.bench_function(format!("sums 5 candidates {w}x{h}"), |b| {
            b.iter(|| black_box(reducer.sums(&jobs).unwrap()))
        });
    }
    let icp = Icp::new(IcpReducer::new(&gpu), options.clone());
    let pairs: Vec<IcpPair<'_>> =
        targets.iter().map(|t| IcpPair { source: &source, target: t, initial: DMat4::IDENTITY }).collect();
    g.bench_function("align 5 candidates, 3 levels", |b| b.iter(|| black_box(icp.align(&pairs).unwrap())));
    g.bench_function("point maps 540x960 query (2 halvings + 3 levels)", |b| {
        b.iter(|| black_box(maps(&reducer, &qd, &k, 2, 5)))
    });
    let mut reloc = Relocalizer::new(&gpu, &model, (k.width, k.height), FernsOptions::default()).unwrap();
    let train: Vec<_> = poses.iter().step_by(2).copied().collect();
    for (i, f) in read(&train, &k, Targets { ids: false, ..Targets::ALL }).into_iter().enumerate() {
        reloc.add_keyframe(format!("seq01_01/frame-{i:06}"), train[i], &f.color.unwrap(), &f.depth.unwrap());
    }
    g.bench_function("query 540x960, 32 keyframes", |b| {
        b.iter(|| black_box(reloc.query(&qc, &qd, &k).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
