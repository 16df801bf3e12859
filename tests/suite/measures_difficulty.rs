//! Frame difficulty (docs/measures.md#frame-difficulty (§7)): σ (GPU vs f64 CPU, checkerboard by hand), ν (pyramid by hand,
//! subsampling error), η (exact GPU vs f64 CPU; the approximate CPU mode's error, measured).
//!
//! Tolerances: σ relative 1e-12 (exact integer sums on the GPU); ν analytic 1e-9 relative; η exact
//! GPU vs CPU ≤ 1e-5 · diagonal px.

use relocbench_test_support as common;

use common::{cuboid, gpu, quad, Rng};
use relocbench::glam::{DMat4, DVec3, Vec3};
use relocbench::measures::VarianceOfLaplacian;
use relocbench::measures::{
    context_volume, pose_novelty_approx, variance_of_laplacian, ApproxOptions, DcreBackend, DepthSource,
    PoseNovelty, ReduceStrategy,
};
use relocbench::{ColorImage, Image, Intrinsics, Pose, RenderOptions, Renderer, Targets};

fn checkerboard(w: u32, h: u32) -> ColorImage {
    let data = (0..w * h)
        .map(|i| if ((i % w) + (i / w)).is_multiple_of(2) { [255, 255, 255, 255] } else { [0, 0, 0, 255] })
        .collect();
    Image::from_vec(w, h, data)
}

#[test]
fn checkerboard_variance_of_laplacian_by_hand() {
    let vol = VarianceOfLaplacian::new(gpu());
    // 1-pixel cells of 0 and 255: |L| = 4·255 = 1020 everywhere (reflect-101 keeps the pattern at
    // the borders), sign alternating. With n₊, n₋ pixels of each sign, Var = 1020²·(1 − ((n₊−n₋)/N)²).
    for (w, h) in [(8u32, 6u32), (7, 5), (1, 4)] {
        let img = checkerboard(w, h);
        let n = (w * h) as f64;
        let n_white = img.data.iter().filter(|p| p[0] == 255).count() as f64;
        let imbalance = (2.0 * n_white - n) / n;
        let mut expected = 1020.0f64.powi(2) * (1.0 - imbalance * imbalance);
        if w == 1 {
            // A 1-wide image reads its own column as both horizontal neighbours (OpenCV's
            // reflect-101 on a length-1 axis): L = up + down − 2·g = ±510.
            expected = 510.0f64.powi(2) * (1.0 - imbalance * imbalance);
        }
        let c = variance_of_laplacian(&img);
        let g = vol.of_image(&img).unwrap();
        assert!((c - expected).abs() <= 1e-9 * expected, "{w}×{h}: CPU {c} vs {expected}");
        assert!((g - expected).abs() <= 1e-9 * expected, "{w}×{h}: GPU {g} vs {expected}");
    }
    assert_eq!(variance_of_laplacian(&Image::filled(1, 1, [9, 9, 9, 255])), 0.0);
    assert_eq!(vol.of_image(&Image::filled(1, 1, [9, 9, 9, 255])).unwrap(), 0.0);
}

#[test]
fn variance_of_laplacian_gpu_matches_cpu_and_a_negative_control_fails() {
    let vol = VarianceOfLaplacian::new(gpu());
    let mut rng = Rng::new(4);
    for (w, h) in [(2u32, 2u32), (37, 23), (65, 2), (3, 70), (64, 48)] {
        let img: ColorImage = Image::from_vec(
            w,
            h,
            (0..w * h)
                .map(|_| {
                    [(rng.next() * 256.0) as u8, (rng.next() * 256.0) as u8, (rng.next() * 256.0) as u8, 255]
                })
                .collect(),
        );
        let c = variance_of_laplacian(&img);
        let g = vol.of_image(&img).unwrap();
        assert!((g - c).abs() <= 1e-12 * c.max(1.0), "{w}×{h}: GPU {g} vs CPU {c}");
        // Negative control: one pixel changed must change the value beyond the tolerance.
        let mut wrong = img.clone();
        wrong.data[0] = [wrong.data[0][0] ^ 0x40, 0, 0, 255];
        let cw = variance_of_laplacian(&wrong);
        assert!((g - cw).abs() > 1e-12 * c.max(1.0), "{w}×{h}: wrong image passed");
    }
    // From a rendered colour texture directly.
    let r = Renderer::new(gpu(), RenderOptions::default());
    let mut m = cuboid(Vec3::new(-1., -1., 2.), Vec3::new(1., 0.5, 3.), 1, [200, 30, 90, 255]);
    m.append(&cuboid(Vec3::new(-5., -5., 6.), Vec3::new(5., 5., 7.), 2, [20, 120, 40, 255]));
    let g = r.upload(&m).unwrap();
    let k = Intrinsics::new(60.0, 60.0, 33.0, 24.0, 67, 49);
    let f = r.render(&g, &Pose::IDENTITY, &k, Targets::ALL).unwrap();
    let c = variance_of_laplacian(&r.read(&f).unwrap().color.unwrap());
    let t = vol.of_texture(f.color_texture().unwrap()).unwrap();
    assert!(c > 0.0 && (t - c).abs() <= 1e-12 * c, "texture {t} vs CPU {c}");
}

#[test]
fn context_volume_of_a_plane_is_a_pyramid() {
    // A fronto-parallel plane at depth z seen by every pixel: hull = pyramid with apex at the
    // camera centre over the rectangle spanned by the pixel centres:
    // V = (1/3)·z·((w−1)/fx·z)·((h−1)/fy·z).
    let (w, h, z) = (41u32, 31u32, 2.5f64);
    let k = Intrinsics::new(50.0, 52.0, 20.3, 14.8, w, h);
    let depth = Image::filled(w, h, z as f32);
    let expected = z.powi(3) * (w - 1) as f64 * (h - 1) as f64 / (3.0 * k.fx * k.fy);
    // The hull snaps points to 2^26 steps of their extent: relative error ~1e-7 at most.
    let v = context_volume(&depth, &k, 1);
    assert!((v - expected).abs() <= 1e-6 * expected, "{v} vs {expected}");
    // Strides 2 and 5 keep the corners here (w−1, h−1 are multiples of them): same volume.
    for s in [2, 5] {
        assert!((context_volume(&depth, &k, s) - expected).abs() <= 1e-6 * expected);
    }
    // No valid pixel, a single pixel, one row: degenerate, 0 (and no panic).
    assert_eq!(context_volume(&Image::filled(w, h, 0.0), &k, 1), 0.0);
    let mut one = Image::filled(w, h, 0.0f32);
    one.data[5] = 1.0;
    assert_eq!(context_volume(&one, &k, 1), 0.0);
    let k1 = Intrinsics::new(50.0, 52.0, 20.3, 0.0, w, 1);
    assert_eq!(context_volume(&Image::filled(w, 1, 1.0), &k1, 1), 0.0);
}

fn room() -> relocbench::Model {
    // A room (inside of a box) with furniture, seen from inside.
    let mut m = cuboid(Vec3::new(-3., -3., -1.), Vec3::new(3., 3., 2.5), 1, [180, 180, 170, 255]);
    m.append(&cuboid(Vec3::new(-1., 0.5, -1.), Vec3::new(0.2, 1.5, 0.0), 2, [120, 40, 40, 255]));
    m.append(&cuboid(Vec3::new(1.0, -2.0, -1.), Vec3::new(2.0, -1.0, 1.2), 3, [40, 40, 160, 255]));
    m.append(&quad(
        Vec3::new(-2.5, 2.9, 0.0),
        Vec3::new(-1.5, 2.9, 0.0),
        Vec3::new(-1.5, 2.9, 1.0),
        Vec3::new(-2.5, 2.9, 1.0),
        4,
    ));
    m
}

#[test]
fn context_volume_subsampling_stays_within_one_percent() {
    let r = Renderer::new(gpu(), RenderOptions::default());
    let g = r.upload(&room()).unwrap();
    let k = Intrinsics::RIO10.scaled(0.5); // 270×480, 130k points
    let mut worst = [0.0f64; 3];
    for (i, (eye, target)) in [
        (DVec3::new(-2.0, -2.0, 1.2), DVec3::new(1.0, 2.0, 0.5)),
        (DVec3::new(0.5, 0.0, 1.5), DVec3::new(-1.0, 1.0, -0.5)),
        (DVec3::new(2.5, 2.5, 0.3), DVec3::new(0.0, 0.0, 0.3)),
    ]
    .into_iter()
    .enumerate()
    {
        let pose = Pose::look_at(eye, target, DVec3::Z).unwrap();
        let depth = r.render_images(&g, &pose, &k, Targets::DEPTH).unwrap().depth.unwrap();
        let full = context_volume(&depth, &k, 1);
        assert!(full > 0.1, "view {i}: {full}");
        for (j, s) in [2usize, 4, 8].into_iter().enumerate() {
            let v = context_volume(&depth, &k, s);
            let rel = (v - full).abs() / full;
            worst[j] = worst[j].max(rel);
            assert!(v <= full * (1.0 + 1e-7), "a subsample cannot have a larger hull: {v} vs {full}");
        }
        println!("view {i}: ν = {full:.4} m³");
    }
    println!(
        "worst relative error of strides 2/4/8 vs full: {:.2e} {:.2e} {:.2e}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[0] < 0.01 && worst[1] < 0.01, "strides 2 and 4 must stay within 1%: {worst:?}");
}

#[test]
fn pose_novelty_exact_gpu_matches_cpu() {
    let mut rng = Rng::new(8);
    let (w, h) = (37u32, 23u32);
    let k = Intrinsics::new(35.0, 35.0, 18.0, 11.0, w, h);
    let depth = Image::from_vec(
        w,
        h,
        (0..w * h).map(|_| if rng.next() < 0.15 { 0.0 } else { rng.range(1.0, 4.0) as f32 }).collect(),
    );
    let gt = rng.pose(1.0, 1.0);
    let train: Vec<Pose> =
        (0..257).map(|_| Pose::new(gt.world_from_camera * rng.pose(0.4, 0.6).world_from_camera)).collect();
    let exact = common::reference_novelty(&depth, &k, &gt, &train);
    let f32_brute = common::brute_novelty_f32(&depth, &k, &gt, &train);
    assert!((f32_brute - exact).abs() <= 1e-5 * k.diagonal(), "CPU f32: {f32_brute} vs {exact}");
    assert_eq!(common::brute_novelty_f32(&depth, &k, &gt, &[]), f64::INFINITY);
    for strategy in [ReduceStrategy::RowLoop, ReduceStrategy::Tree] {
        let g = PoseNovelty::with_backend(Some(gpu()), DcreBackend::Gpu, strategy)
            .unwrap()
            .exact(DepthSource::Image(&depth), &k, &gt, &train)
            .unwrap();
        assert!((g - exact).abs() <= 1e-5 * k.diagonal(), "{strategy:?}: {g} vs {exact}");
    }
    // The same through each DCRE backend (tolerance 1e-5 · diagonal, bounded by lavapipe for gpu).
    for backend in [DcreBackend::Reference, DcreBackend::Fast, DcreBackend::Gpu] {
        let nov = PoseNovelty::with_backend(Some(gpu()), backend, ReduceStrategy::Auto).unwrap();
        let g = nov.exact(DepthSource::Image(&depth), &k, &gt, &train).unwrap();
        assert!((g - exact).abs() <= 1e-5 * k.diagonal(), "{backend:?}: {g} vs {exact}");
        if backend == DcreBackend::Fast {
            assert_eq!(g, f32_brute, "the fast backend is the f32 brute force");
        }
    }
    // The training pose equal to the query gives 0; no training pose gives infinity.
    let mut with_gt = train.clone();
    with_gt.push(gt);
    assert!(common::reference_novelty(&depth, &k, &gt, &with_gt) < 1e-9);
    assert_eq!(common::reference_novelty(&depth, &k, &gt, &[]), f64::INFINITY);
    let nov = PoseNovelty::with_backend(Some(gpu()), DcreBackend::Gpu, ReduceStrategy::Auto).unwrap();
    assert_eq!(nov.exact(DepthSource::Image(&depth), &k, &gt, &[]).unwrap(), f64::INFINITY);
    // Negative control: a different query pose must not give the same value.
    let moved = Pose::new(gt.world_from_camera * DMat4::from_translation(DVec3::new(0.05, 0.0, 0.0)));
    let wrong = nov.exact(DepthSource::Image(&depth), &k, &moved, &train).unwrap();
    assert!((wrong - exact).abs() > 1e-5 * k.diagonal());
}

/// The approximate mode's error against the exact GPU brute force, on a rendered room with a
/// training trajectory of 400 poses and 8 queries near it. Printed, and bounded here.
#[test]
fn approximate_pose_novelty_error() {
    let r = Renderer::new(gpu(), RenderOptions::default());
    let g = r.upload(&room()).unwrap();
    let k = Intrinsics::RIO10.scaled(0.25); // 135×240
    let pose_at = |t: f64, wobble: f64| {
        let eye =
            DVec3::new(2.0 * (t * 0.9).cos(), 2.0 * (t * 0.9).sin(), 1.0 + 0.3 * (t * 2.3 + wobble).sin());
        let target = DVec3::new(0.3 * (t * 1.7).sin(), 0.3 * (t * 1.3).cos(), 0.4 + wobble);
        Pose::look_at(eye, target, DVec3::Z).unwrap()
    };
    let train: Vec<Pose> = (0..400).map(|i| pose_at(i as f64 * 0.017, 0.0)).collect();
    let nov = PoseNovelty::with_backend(Some(gpu()), DcreBackend::Gpu, ReduceStrategy::Auto).unwrap();
    let modes = [
        ("default (stride 4, 64 candidates, refine)", ApproxOptions::default()),
        (
            "stride 8, 8 candidates, refine",
            ApproxOptions { pixel_stride: 8, max_candidates: 8, refine: true },
        ),
        (
            "stride 8, 64 candidates, no refine",
            ApproxOptions { pixel_stride: 8, max_candidates: 64, refine: false },
        ),
    ];
    let queries = 8;
    let mut stats = vec![(0.0f64, 0.0f64); modes.len()]; // (worst |rel|, mean |rel|)
    for q in 0..queries {
        let gt = pose_at(0.3 + q as f64 * 0.8, 0.25);
        let depth = r.render_images(&g, &gt, &k, Targets::DEPTH).unwrap().depth.unwrap();
        let exact = nov.exact(DepthSource::Image(&depth), &k, &gt, &train).unwrap();
        for (m, (_, options)) in modes.iter().enumerate() {
            let approx = pose_novelty_approx(&depth, &k, &gt, &train, options);
            if options.refine {
                // With `refine` the value is a true DCRE of one training pose: never below the minimum.
                assert!(approx >= exact - 1e-4, "query {q}: approx {approx} < exact {exact}");
            }
            let rel = ((approx - exact) / exact).abs();
            stats[m].0 = stats[m].0.max(rel);
            stats[m].1 += rel / queries as f64;
        }
        println!("query {q}: exact η = {exact:.3} px");
    }
    for ((name, _), (worst, mean)) in modes.iter().zip(&stats) {
        println!("approximate η, {name}: mean |error| {:.3}%, worst {:.3}%", mean * 100.0, worst * 100.0);
    }
    let worst = stats[0].0;
    assert!(worst < 0.05, "approximate pose novelty {:.2}% above exact", worst * 100.0);
}
