//! Measures at RIO10 size (540×960, `Intrinsics::RIO10`): DCRE per frame (GPU from a rendered depth
//! texture, GPU and the f32 CPU kernel from a PNG-decoded depth, each through `DcreScorer` on its
//! backend), DCRE of one depth against many
//! poses, change measures per pose, σ (VoL), the hull volume ν, pose novelty per query. Both GPU
//! reduction strategies are measured where they apply.
//!
//! `RELOCBENCH_BENCH_QUICK=1` selects a small mode (10 samples, short warm-up and measurement).
//! The device is the default adapter (`RELOCBENCH_ADAPTER=cpu` for lavapipe).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion, SamplingMode, Throughput};
use relocbench::glam::{DMat4, DQuat, DVec3, Vec3};
use relocbench::measures::{
    context_volume, pose_novelty_approx, variance_of_laplacian, ApproxOptions, Change, DcreBackend, DcreItem,
    DcreOptions, DcreScorer, DepthSource, PoseNovelty, ReduceStrategy, VarianceOfLaplacian,
};
use relocbench::{DepthImage, Gpu, GpuModel, Intrinsics, Model, Pose, RenderOptions, Renderer, Targets};

// The tests' shared helpers (device options, the brute-force η).
use relocbench_test_support as common;

fn quick() -> bool {
    std::env::var_os("RELOCBENCH_BENCH_QUICK").is_some_and(|v| v != "0")
}

fn configure<M: criterion::measurement::Measurement>(g: &mut BenchmarkGroup<'_, M>, slow: bool) {
    if quick() {
        g.sample_size(10).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    } else {
        g.sample_size(if slow { 10 } else { 20 })
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(if slow { 5 } else { 3 }));
    }
    if slow {
        g.sampling_mode(SamplingMode::Flat);
    }
}

fn cuboid(lo: Vec3, hi: Vec3, id: u32, color: [u8; 4]) -> Model {
    let p = |x: bool, y: bool, z: bool| {
        Vec3::new(if x { hi.x } else { lo.x }, if y { hi.y } else { lo.y }, if z { hi.z } else { lo.z })
    };
    let positions = (0..8).map(|i| p(i & 1 != 0, i & 2 != 0, i & 4 != 0)).collect();
    let triangles = vec![
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ];
    Model {
        name: format!("box{id}"),
        positions,
        triangles,
        colors: Some(vec![color; 8]),
        instance_ids: Some(vec![id; 8]),
        ..Default::default()
    }
}

/// A room with furniture; `shift` moves one object (the "rescan").
fn room(shift: Vec3) -> Model {
    let mut m = cuboid(Vec3::new(-3., -3., -1.), Vec3::new(3., 3., 2.5), 1, [180, 180, 170, 255]);
    m.append(&cuboid(Vec3::new(-1., 0.5, -1.), Vec3::new(0.2, 1.5, 0.0), 2, [120, 40, 40, 255]));
    let mut chair = cuboid(Vec3::new(1.0, -2.0, -1.), Vec3::new(2.0, -1.0, 1.2), 3, [40, 40, 160, 255]);
    for p in &mut chair.positions {
        *p += shift;
    }
    m.append(&chair);
    for i in 0..20 {
        let x = -2.5 + 0.25 * i as f32;
        m.append(&cuboid(
            Vec3::new(x, 2.8, 0.0),
            Vec3::new(x + 0.12, 2.95, 1.0),
            10 + i,
            [(i * 12) as u8, 200, 90, 255],
        ));
    }
    m
}

struct Fixture {
    gpu: Gpu,
    renderer: Renderer,
    reference: GpuModel,
    rescan: GpuModel,
    k: Intrinsics,
    gt: Pose,
    depth_png: DepthImage,
    preds: Vec<Pose>,
}

fn fixture() -> Fixture {
    let gpu = Gpu::new(&common::env_gpu_options()).expect("a GPU adapter");
    eprintln!("device: {}", gpu.describe());
    let renderer = Renderer::new(&gpu, RenderOptions::default());
    let reference = renderer.upload(&room(Vec3::ZERO)).unwrap();
    let rescan = renderer.upload(&room(Vec3::new(0.2, 0.1, 0.0))).unwrap();
    let k = Intrinsics::RIO10;
    let gt = Pose::look_at(DVec3::new(-2.0, -2.0, 1.2), DVec3::new(1.0, 2.0, 0.5), DVec3::Z).unwrap();
    let depth = renderer.render_images(&rescan, &gt, &k, Targets::DEPTH).unwrap().depth.unwrap();
    // Through a real PNG, as the evaluation reads the dataset's depth.
    let path = std::env::temp_dir().join(format!("relocbench-bench-depth-{}.png", std::process::id()));
    depth.save_png_mm(&path).unwrap();
    let depth_png = DepthImage::load_png_mm(&path).unwrap();
    std::fs::remove_file(&path).ok();
    let preds = (0..4096)
        .map(|i| {
            let a = i as f64 * 0.37;
            let d = DMat4::from_rotation_translation(
                DQuat::from_euler(
                    relocbench::glam::EulerRot::XYZ,
                    0.05 * a.sin(),
                    0.07 * a.cos(),
                    0.03 * (2.0 * a).sin(),
                ),
                DVec3::new(0.3 * (a * 1.3).sin(), 0.2 * (a * 0.7).cos(), 0.25 * a.sin()),
            );
            Pose::new(gt.world_from_camera * d)
        })
        .collect();
    Fixture { gpu, renderer, reference, rescan, k, gt, depth_png, preds }
}

fn benches(c: &mut Criterion) {
    let f = fixture();
    let pixels = f.k.width as u64 * f.k.height as u64;
    let frame = f.renderer.render(&f.rescan, &f.gt, &f.k, Targets::ALL).unwrap();
    let tex = frame.depth_texture().unwrap();
    let strategies = [ReduceStrategy::RowLoop, ReduceStrategy::Tree];
    let dcres: Vec<DcreScorer> = strategies
        .iter()
        .map(|&s| {
            DcreScorer::new(Some(&f.gpu), DcreBackend::Gpu, DcreOptions { strict: false, strategy: s })
                .unwrap()
        })
        .collect();

    let mut g = c.benchmark_group("dcre_frame");
    configure(&mut g, false);
    g.throughput(Throughput::Elements(1));
    for (s, d) in strategies.iter().zip(&dcres) {
        let item =
            [DcreItem { depth: DepthSource::Texture(tex), intrinsics: f.k, gt: f.gt, pred: f.preds[0] }];
        g.bench_function(format!("gpu_texture_{s:?}"), |b| b.iter(|| black_box(d.frames(&item).unwrap())));
        let item = [DcreItem {
            depth: DepthSource::Image(&f.depth_png),
            intrinsics: f.k,
            gt: f.gt,
            pred: f.preds[0],
        }];
        g.bench_function(format!("gpu_png_depth_{s:?}"), |b| b.iter(|| black_box(d.frames(&item).unwrap())));
    }
    // The front door on each backend, one prediction; the CPU kernel runs in one thread per pose.
    for backend in [DcreBackend::Fast, DcreBackend::Gpu] {
        let scorer = DcreScorer::new(Some(&f.gpu), backend, DcreOptions::default()).unwrap();
        let src = DepthSource::Image(&f.depth_png);
        g.bench_function(format!("scorer_{backend}_png_depth"), |b| {
            b.iter(|| black_box(scorer.score(src, &f.k, &f.gt, &f.preds[..1]).unwrap()))
        });
    }
    g.finish();

    // 16 different rendered frames per call: the batched per-frame cost.
    let frames = f.renderer.render_batch(&f.rescan, &f.preds[..16], &f.k, Targets::DEPTH).unwrap();
    let mut g = c.benchmark_group("dcre_frame_batch16");
    configure(&mut g, false);
    g.throughput(Throughput::Elements(16));
    for (s, d) in strategies.iter().zip(&dcres) {
        let items: Vec<DcreItem> = frames
            .iter()
            .map(|fr| DcreItem {
                depth: DepthSource::Texture(fr.depth_texture().unwrap()),
                intrinsics: f.k,
                gt: fr.pose,
                pred: f.gt,
            })
            .collect();
        g.bench_function(format!("gpu_texture_{s:?}"), |b| b.iter(|| black_box(d.frames(&items).unwrap())));
    }
    g.finish();

    let mut g = c.benchmark_group("dcre_one_depth_many_poses");
    configure(&mut g, true);
    for (s, d) in strategies.iter().zip(&dcres) {
        // The tree reduction is ~18x slower on lavapipe: fewer poses keep its run short.
        let n_poses = if *s == ReduceStrategy::Tree && f.gpu.is_cpu() { 16 } else { 256 };
        g.throughput(Throughput::Elements(pixels * n_poses as u64));
        g.bench_function(format!("gpu_{n_poses}_poses_{s:?}"), |b| {
            b.iter(|| {
                black_box(d.score(DepthSource::Texture(tex), &f.k, &f.gt, &f.preds[..n_poses]).unwrap())
            })
        });
    }
    g.finish();

    let change = Change::new(&f.gpu);
    let ref_frame = f.renderer.render(&f.reference, &f.gt, &f.k, Targets::ALL).unwrap();
    let mut g = c.benchmark_group("change");
    configure(&mut g, false);
    g.throughput(Throughput::Elements(1));
    g.bench_function("gpu_render_both_and_reduce", |b| {
        b.iter(|| black_box(change.measure(&f.renderer, &f.rescan, &f.reference, &f.gt, &f.k).unwrap()))
    });
    g.bench_function("gpu_reduce_only", |b| {
        b.iter(|| black_box(change.from_frames(&frame, &ref_frame).unwrap()))
    });
    let (ia, ib) = (f.renderer.read(&frame).unwrap(), f.renderer.read(&ref_frame).unwrap());
    g.bench_function("cpu_f64_reference", |b| b.iter(|| black_box(relocbench::measures::change(&ia, &ib))));
    g.finish();

    let vol = VarianceOfLaplacian::new(&f.gpu);
    let color = ia.color.clone().unwrap();
    let mut g = c.benchmark_group("variance_of_laplacian");
    configure(&mut g, false);
    g.throughput(Throughput::Elements(1));
    g.bench_function("gpu_texture", |b| {
        b.iter(|| black_box(vol.of_texture(frame.color_texture().unwrap()).unwrap()))
    });
    g.bench_function("gpu_image_upload", |b| b.iter(|| black_box(vol.of_image(&color).unwrap())));
    g.bench_function("cpu_f64_reference", |b| b.iter(|| black_box(variance_of_laplacian(&color))));
    g.finish();

    let depth = ia.depth.clone().unwrap();
    let full = context_volume(&depth, &f.k, 1);
    for s in [2, 4] {
        let v = context_volume(&depth, &f.k, s);
        eprintln!(
            "context volume: stride 1 {full:.4} m³, stride {s} {v:.4} m³ ({:+.3}%)",
            (v - full) / full * 100.0
        );
    }
    let mut g = c.benchmark_group("context_volume");
    configure(&mut g, true);
    g.throughput(Throughput::Elements(1));
    for s in [1usize, 2, 4] {
        g.bench_function(format!("cpu_hull_stride_{s}"), |b| {
            b.iter(|| black_box(context_volume(&depth, &f.k, s)))
        });
    }
    g.finish();

    let train = &f.preds[..512];
    let exact_nov = PoseNovelty::with_backend(Some(&f.gpu), DcreBackend::Gpu, ReduceStrategy::Auto).unwrap();
    let exact = exact_nov.exact(DepthSource::Texture(tex), &f.k, &f.gt, train).unwrap();
    let approx = pose_novelty_approx(&f.depth_png, &f.k, &f.gt, train, &ApproxOptions::default());
    let exact_cpu = common::brute_novelty_f32(&f.depth_png, &f.k, &f.gt, train);
    eprintln!(
        "pose novelty over {} poses: exact GPU {exact:.3} px, exact CPU f32 {exact_cpu:.3} px, approx {approx:.3} px",
        train.len()
    );
    let mut g = c.benchmark_group("pose_novelty");
    configure(&mut g, true);
    g.throughput(Throughput::Elements(1));
    for s in strategies {
        let nov = PoseNovelty::with_backend(Some(&f.gpu), DcreBackend::Gpu, s).unwrap();
        let train = if s == ReduceStrategy::Tree && f.gpu.is_cpu() { &train[..16] } else { train };
        g.bench_function(format!("gpu_exact_{}_poses_{s:?}", train.len()), |b| {
            b.iter(|| black_box(nov.exact(DepthSource::Texture(tex), &f.k, &f.gt, train).unwrap()))
        });
    }
    g.bench_function("cpu_exact_f32_512_poses", |b| {
        b.iter(|| black_box(common::brute_novelty_f32(&f.depth_png, &f.k, &f.gt, train)))
    });
    g.bench_function("cpu_approx_512_poses", |b| {
        b.iter(|| black_box(pose_novelty_approx(&f.depth_png, &f.k, &f.gt, train, &ApproxOptions::default())))
    });
    g.finish();

    trajectory_novelty(c, &f);
}

/// A hand-held scan around the room: a loop with height and gaze wobble (as tests/suite/measures_novelty.rs).
fn scan_pose(t: f64, wobble: f64) -> Pose {
    let eye = DVec3::new(2.0 * (t * 0.9).cos(), 2.0 * (t * 0.9).sin(), 1.0 + 0.3 * (t * 2.3 + wobble).sin());
    let target = DVec3::new(0.3 * (t * 1.7).sin(), 0.3 * (t * 1.3).cos(), 0.4 + wobble);
    Pose::look_at(eye, target, DVec3::Z).unwrap()
}

/// Exact η per query at 540×960 against trajectory-shaped training sets of 512, 2,000 and 5,000
/// poses (one loop of the scan), brute force vs pruned, seeded with the previous frame's winner,
/// for a rescan 5 cm and 15 cm off the scan: on the CPU (`brute_novelty_f32`: the f32 kernel over every pose, vs
/// `PoseNovelty::search` on the fast backend) and, at 5 cm, on the GPU backend (the shader's
/// brute force through `DcreScorer` vs `PoseNovelty::search` on the GPU backend). Prints the pixel
/// evaluations of each; asserts every pruned value equals its brute force bit for bit.
fn trajectory_novelty(c: &mut Criterion, f: &Fixture) {
    let nov = PoseNovelty::with_backend(Some(&f.gpu), DcreBackend::Fast, ReduceStrategy::Auto).unwrap();
    let nov_gpu = PoseNovelty::with_backend(Some(&f.gpu), DcreBackend::Gpu, ReduceStrategy::Auto).unwrap();
    let scorer_gpu = DcreScorer::new(
        Some(&f.gpu),
        DcreBackend::Gpu,
        DcreOptions { strict: false, strategy: ReduceStrategy::Auto },
    )
    .unwrap();
    let gpu_brute = |depth: &DepthImage, gt: &Pose, train: &[Pose]| {
        let all = scorer_gpu.score(DepthSource::Image(depth), &f.k, gt, train).unwrap();
        all.into_iter().flatten().fold(f64::INFINITY, f64::min) * f.k.diagonal()
    };
    let mut g = c.benchmark_group("pose_novelty_trajectory");
    configure(&mut g, true);
    g.throughput(Throughput::Elements(1));
    for wobble in [0.05, 0.15] {
        let gt = scan_pose(3.0, wobble);
        let depth = f.renderer.render_images(&f.reference, &gt, &f.k, Targets::DEPTH).unwrap().depth.unwrap();
        let previous = scan_pose(3.0 - 0.003, wobble);
        let cm = (wobble * 100.0).round();
        for n in [512usize, 2000, 5000] {
            let train: Vec<Pose> = (0..n).map(|i| scan_pose(i as f64 * 7.0 / n as f64, 0.0)).collect();
            let hint = nov.search(&depth, &f.k, &previous, &train, None).unwrap().best;
            let s = nov.search(&depth, &f.k, &gt, &train, hint).unwrap();
            let brute = common::brute_novelty_f32(&depth, &f.k, &gt, &train);
            assert_eq!(s.eta.to_bits(), brute.to_bits(), "pruned η differs from the brute force");
            let approx = pose_novelty_approx(&depth, &f.k, &gt, &train, &ApproxOptions::default());
            eprintln!(
                "η over {n} trajectory poses, rescan {cm} cm off: {:.3} px; CPU pruned {} of {} pixel evaluations ({:.1}× fewer); --approx-novelty {approx:.3} px ({:+.3}%)",
                s.eta,
                s.pixel_evaluations,
                s.brute_force_evaluations,
                s.brute_force_evaluations as f64 / s.pixel_evaluations as f64,
                (approx / s.eta - 1.0) * 100.0
            );
            g.bench_function(format!("brute_{n}_poses_{cm}cm"), |b| {
                b.iter(|| black_box(common::brute_novelty_f32(&depth, &f.k, &gt, &train)))
            });
            g.bench_function(format!("pruned_{n}_poses_{cm}cm"), |b| {
                b.iter(|| black_box(nov.search(&depth, &f.k, &gt, &train, hint).unwrap()))
            });
            g.bench_function(format!("approx_{n}_poses_{cm}cm"), |b| {
                b.iter(|| {
                    black_box(pose_novelty_approx(&depth, &f.k, &gt, &train, &ApproxOptions::default()))
                })
            });
            if wobble > 0.1 {
                continue;
            }
            let sg = nov_gpu.search(&depth, &f.k, &gt, &train, hint).unwrap();
            let bg = gpu_brute(&depth, &gt, &train);
            assert_eq!(sg.eta.to_bits(), bg.to_bits(), "GPU pruned η differs from the GPU brute force");
            eprintln!(
                "η over {n} trajectory poses on the GPU backend: {:.3} px; pruned {} of {} pixel evaluations ({:.1}× fewer)",
                sg.eta,
                sg.pixel_evaluations,
                sg.brute_force_evaluations,
                sg.brute_force_evaluations as f64 / sg.pixel_evaluations as f64
            );
            g.bench_function(format!("gpu_brute_{n}_poses_{cm}cm"), |b| {
                b.iter(|| black_box(gpu_brute(&depth, &gt, &train)))
            });
            g.bench_function(format!("gpu_pruned_{n}_poses_{cm}cm"), |b| {
                b.iter(|| black_box(nov_gpu.search(&depth, &f.k, &gt, &train, hint).unwrap()))
            });
        }
    }
    g.finish();
}

criterion_group!(measures, benches);
criterion_main!(measures);
