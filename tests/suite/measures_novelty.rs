//! Exact pose novelty η by lower-bound pruning ([`PoseNovelty::search`] on the fast CPU backend):
//! bit-identical to the brute force `pose_novelty_f32` (`measures::novelty`) on trajectory-shaped and random
//! training sets of rendered depth, with the previous frame's winner as hint or none, ≥ 10× fewer
//! pixel evaluations than the brute force at 5,000 trajectory-shaped training poses, and negative
//! controls (a perturbed value and a wrong winner are told apart by the same comparison).
//!
//! Tolerance: none — equality of the f64 bits.

use relocbench_test_support as common;

use common::{cuboid, gpu, quad, Rng};
use relocbench::glam::{DQuat, DVec3, Vec3};
use relocbench::measures::{pose_novelty_approx, DcreBackend, NoveltySearch, PoseNovelty, ReduceStrategy};
use relocbench::{DepthImage, Intrinsics, Pose, RenderOptions, Renderer, Targets};

fn room() -> relocbench::Model {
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

/// A hand-held scan around the room: a loop with height and gaze wobble.
fn pose_at(t: f64, wobble: f64) -> Pose {
    let eye = DVec3::new(2.0 * (t * 0.9).cos(), 2.0 * (t * 0.9).sin(), 1.0 + 0.3 * (t * 2.3 + wobble).sin());
    let target = DVec3::new(0.3 * (t * 1.7).sin(), 0.3 * (t * 1.3).cos(), 0.4 + wobble);
    Pose::look_at(eye, target, DVec3::Z).unwrap()
}

/// `n` training poses along one loop of the scan (consecutive poses millimetres apart at 5,000).
fn trajectory(n: usize) -> Vec<Pose> {
    (0..n).map(|i| pose_at(i as f64 * 7.0 / n as f64, 0.0)).collect()
}

fn novelty() -> PoseNovelty {
    PoseNovelty::with_backend(Some(gpu()), DcreBackend::Fast, ReduceStrategy::Auto).unwrap()
}

fn depth_at(r: &Renderer, g: &relocbench::GpuModel, pose: &Pose, k: &Intrinsics) -> DepthImage {
    r.render_images(g, pose, k, Targets::DEPTH).unwrap().depth.unwrap()
}

/// Runs `queries` (consecutive frames of a second pass through the room) against `train`, each
/// seeded with the previous frame's winner, checks every η against the brute force bit for bit and
/// returns the searches.
fn check_against_brute_force(train: &[Pose], queries: &[Pose], k: &Intrinsics) -> Vec<NoveltySearch> {
    let r = Renderer::new(gpu(), RenderOptions::default());
    let g = r.upload(&room()).unwrap();
    let nov = novelty();
    let mut hint = None;
    let mut out = Vec::new();
    for (q, gt) in queries.iter().enumerate() {
        let depth = depth_at(&r, &g, gt, k);
        let brute = common::brute_novelty_f32(&depth, k, gt, train);
        let s = nov.search(&depth, k, gt, train, hint).unwrap();
        assert_eq!(s.eta.to_bits(), brute.to_bits(), "query {q}: pruned {} vs brute force {brute}", s.eta);
        let unseeded = nov.search(&depth, k, gt, train, None).unwrap();
        assert_eq!(unseeded.eta.to_bits(), brute.to_bits(), "query {q} without hint");
        assert_eq!(nov.exact(relocbench::measures::DepthSource::Image(&depth), k, gt, train).unwrap(), brute);
        hint = s.best;
        out.push(s);
    }
    out
}

#[test]
fn pruned_equals_brute_force_on_a_trajectory() {
    let k = Intrinsics::RIO10.scaled(0.125); // 68×120
    let train = trajectory(600);
    let queries: Vec<Pose> = (0..6).map(|i| pose_at(1.0 + i as f64 * 0.004, 0.2)).collect();
    check_against_brute_force(&train, &queries, &k);
}

#[test]
fn pruned_equals_brute_force_on_random_poses() {
    let k = Intrinsics::RIO10.scaled(0.125);
    let mut rng = Rng::new(7);
    let mut random = || {
        let eye = DVec3::new(rng.range(-2.5, 2.5), rng.range(-2.5, 2.5), rng.range(-0.5, 2.0));
        let target = DVec3::new(rng.range(-2.5, 2.5), rng.range(-2.5, 2.5), rng.range(-0.5, 2.0));
        Pose::look_at(eye, target + DVec3::new(0.01, 0.0, 0.0), DVec3::Z).unwrap()
    };
    let train: Vec<Pose> = (0..400).map(|_| random()).collect();
    // Random queries, and one pose of the set itself (η = 0 exactly), and one pose a hair from it.
    let mut queries: Vec<Pose> = (0..4).map(|_| random()).collect();
    queries.push(train[17]);
    queries.push(train[17].transformed(relocbench::glam::DMat4::from_quat(DQuat::from_rotation_z(1e-4))));
    let s = check_against_brute_force(&train, &queries, &k);
    assert!(s[4].eta < 1e-3, "a training pose itself: η = {} px", s[4].eta);
}

/// At 5,000 trajectory-shaped training poses the pruned search evaluates ≥ 10× fewer pixels than
/// the brute force, per query (the figure is printed; benches/measures.rs times it). The saving
/// of any partial-sum bound in an even pixel order is about `n / Σ_j min(1, S*/S_j)` (`S*` the
/// winner's DCRE): it shrinks as η grows. Here the queries are a rescan 5 cm off the scan
/// (η ≈ 4 px, the floor 17×); at 15 cm (η ≈ 12.7 px) the floor, and the search, give 6.9×
/// (docs/scale.md).
#[test]
fn pruning_saves_tenfold_at_5000_trajectory_poses() {
    let k = Intrinsics::RIO10.scaled(0.25); // 135×240
    let train = trajectory(5000);
    let queries: Vec<Pose> = (0..4).map(|i| pose_at(3.0 + i as f64 * 0.003, 0.05)).collect();
    let s = check_against_brute_force(&train, &queries, &k);
    for (q, s) in s.iter().enumerate() {
        let ratio = s.brute_force_evaluations as f64 / s.pixel_evaluations as f64;
        println!(
            "query {q}: η = {:.3} px, {} of {} pixel evaluations ({ratio:.1}× fewer)",
            s.eta, s.pixel_evaluations, s.brute_force_evaluations
        );
        assert!(ratio >= 10.0, "query {q}: only {ratio:.1}× fewer pixel evaluations");
    }
}

/// Negative controls for the comparison itself: a value one ulp off, and the value of the
/// second-best training pose, both fail the bit equality the tests above rely on.
#[test]
fn the_comparison_tells_a_perturbed_value_and_a_wrong_winner() {
    let k = Intrinsics::RIO10.scaled(0.125);
    let r = Renderer::new(gpu(), RenderOptions::default());
    let g = r.upload(&room()).unwrap();
    let train = trajectory(300);
    let gt = pose_at(2.0, 0.2);
    let depth = depth_at(&r, &g, &gt, &k);
    let brute = common::brute_novelty_f32(&depth, &k, &gt, &train);
    let s = novelty().search(&depth, &k, &gt, &train, None).unwrap();
    assert_eq!(s.eta.to_bits(), brute.to_bits());
    assert_ne!(f64::from_bits(s.eta.to_bits() + 1).to_bits(), brute.to_bits());
    let best = s.best.unwrap();
    let others: Vec<Pose> = train.iter().enumerate().filter(|&(j, _)| j != best).map(|(_, p)| *p).collect();
    let second = common::brute_novelty_f32(&depth, &k, &gt, &others);
    assert!(second > brute, "the second best {second} should be above the best {brute}");
    assert_ne!(second.to_bits(), s.eta.to_bits());
}

/// The GPU backend's pruned search (interleaved row batches of the same pipeline, `prune.rs`)
/// equals the shader's brute force (`DcreScorer` on `DcreBackend::Gpu` over every pose) bit for
/// bit, on a trajectory and on random poses, with and without the previous frame's winner, and
/// evaluates fewer pixels on the trajectory. The negative control (an inflated bound loses the
/// minimum) is in `prune.rs`'s unit tests.
#[test]
fn gpu_pruned_equals_the_gpu_brute_force() {
    use relocbench::measures::{DcreOptions, DcreScorer, DepthSource};
    let k = Intrinsics::RIO10.scaled(0.125);
    let r = Renderer::new(gpu(), RenderOptions::default());
    let g = r.upload(&room()).unwrap();
    let nov = PoseNovelty::with_backend(Some(gpu()), DcreBackend::Gpu, ReduceStrategy::Auto).unwrap();
    let scorer = DcreScorer::new(
        Some(gpu()),
        DcreBackend::Gpu,
        DcreOptions { strict: false, strategy: ReduceStrategy::Auto },
    )
    .unwrap();
    let mut rng = Rng::new(3);
    let mut random = || {
        let eye = DVec3::new(rng.range(-2.5, 2.5), rng.range(-2.5, 2.5), rng.range(-0.5, 2.0));
        let target = DVec3::new(rng.range(-2.5, 2.5), rng.range(-2.5, 2.5), rng.range(-0.5, 2.0));
        Pose::look_at(eye, target + DVec3::new(0.01, 0.0, 0.0), DVec3::Z).unwrap()
    };
    let random_train: Vec<Pose> = (0..200).map(|_| random()).collect();
    let random_queries = vec![random(), random(), random_train[17]];
    let trajectory_queries: Vec<Pose> = (0..3).map(|i| pose_at(1.0 + i as f64 * 0.004, 0.2)).collect();
    for (train, queries, shaped) in
        [(trajectory(600), trajectory_queries, true), (random_train, random_queries, false)]
    {
        let mut hint = None;
        for (q, gt) in queries.iter().enumerate() {
            let depth = depth_at(&r, &g, gt, &k);
            let all = scorer.score(DepthSource::Image(&depth), &k, gt, &train).unwrap();
            let brute = all.iter().flatten().copied().fold(f64::INFINITY, f64::min) * k.diagonal();
            let s = nov.search(&depth, &k, gt, &train, hint).unwrap();
            assert_eq!(
                s.eta.to_bits(),
                brute.to_bits(),
                "query {q}: pruned {} vs brute force {brute}",
                s.eta
            );
            assert_eq!(
                nov.exact(DepthSource::Image(&depth), &k, gt, &train).unwrap().to_bits(),
                brute.to_bits()
            );
            if shaped {
                assert!(s.pixel_evaluations < s.brute_force_evaluations / 2, "query {q}: {s:?}");
            }
            hint = s.best;
        }
    }
}

/// Relative error of `--approx-novelty` ([`cpu::pose_novelty_approx`], default options) against
/// the exact η (the pruned search, bit-identical to the brute force) at 540×960: mean, p99 and
/// worst over the query frames of (a) a rescan along a trajectory-shaped training set, (b) random
/// training sets with random queries, (c) a generated full-size split (scene 1 of
/// `SynthSize::Full`: the 600-frame reference scan as the training poses, every 10th frame of the
/// 600-frame validation rescan as queries). Prints a table (docs/scale.md, BENCHMARKS.md); asserts
/// only what holds by construction (approx ≥ exact, up to the f32 rounding of its own summation;
/// differences below that rounding count as 0). `RELOCBENCH_FULL_SPLIT=DIR` reuses a
/// dataset already generated there (it generates one otherwise: minutes on lavapipe).
#[test]
#[ignore = "minutes: renders hundreds of 540×960 frames and generates a full-size scene"]
fn approx_novelty_error_against_exact() {
    use relocbench::measures::ApproxOptions;
    let k = Intrinsics::RIO10;
    let r = Renderer::new(gpu(), RenderOptions::default());
    let g = r.upload(&room()).unwrap();
    let nov = novelty();
    let report = |what: &str, errors: &mut Vec<f64>| {
        errors.sort_by(f64::total_cmp);
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let p99 = errors[((errors.len() as f64 * 0.99).ceil() as usize).clamp(1, errors.len()) - 1];
        let exact = errors.iter().filter(|&&e| e == 0.0).count();
        println!(
            "{what}: {} queries, mean {:.3} %, p99 {:.3} %, worst {:.3} %, exact in {exact}",
            errors.len(),
            mean * 100.0,
            p99 * 100.0,
            errors.last().unwrap() * 100.0
        );
    };
    let one = |depth: &DepthImage, k: &Intrinsics, gt: &Pose, train: &[Pose], hint: &mut Option<usize>| {
        let s = nov.search(depth, k, gt, train, *hint).unwrap();
        *hint = s.best;
        let a = pose_novelty_approx(depth, k, gt, train, &ApproxOptions::default());
        // A true DCRE of one training pose (its own f32 summation: equal up to rounding).
        assert!(a >= s.eta * (1.0 - 1e-6), "approx {a} below exact {}", s.eta);
        let rel = if s.eta > 0.0 { a / s.eta - 1.0 } else { 0.0 };
        if rel.abs() < 1e-6 {
            0.0
        } else {
            rel
        }
    };
    // (a) Trajectory-shaped: 2,000 poses of one loop, queries a rescan 5 and 15 cm off it.
    let train = trajectory(2000);
    for wobble in [0.05, 0.15] {
        let mut hint = None;
        let mut errors: Vec<f64> = (0..100)
            .map(|i| {
                let gt = pose_at(i as f64 * 0.07, wobble);
                one(&depth_at(&r, &g, &gt, &k), &k, &gt, &train, &mut hint)
            })
            .collect();
        report(&format!("trajectory, 2,000 poses, rescan {:.0} cm off", wobble * 100.0), &mut errors);
    }
    // (b) Random: poses anywhere in the room looking anywhere, 512 and 2,000 of them.
    let mut rng = Rng::new(11);
    let mut random = || {
        let eye = DVec3::new(rng.range(-2.5, 2.5), rng.range(-2.5, 2.5), rng.range(-0.5, 2.0));
        let target = DVec3::new(rng.range(-2.5, 2.5), rng.range(-2.5, 2.5), rng.range(-0.5, 2.0));
        Pose::look_at(eye, target + DVec3::new(0.01, 0.0, 0.0), DVec3::Z).unwrap()
    };
    for n in [512usize, 2000] {
        let train: Vec<Pose> = (0..n).map(|_| random()).collect();
        let queries: Vec<Pose> = (0..50).map(|_| random()).collect();
        let mut errors: Vec<f64> =
            queries.iter().map(|gt| one(&depth_at(&r, &g, gt, &k), &k, gt, &train, &mut None)).collect();
        report(&format!("random, {n} poses"), &mut errors);
    }
    // (c) A generated full-size split.
    let dir = match std::env::var_os("RELOCBENCH_FULL_SPLIT") {
        Some(d) => std::path::PathBuf::from(d),
        None => {
            use relocbench::dataset::Split;
            use relocbench::synth::{generate_on, SynthConfig, SynthSize};
            let dir = std::env::temp_dir().join(format!("relocbench-full-{}", std::process::id()));
            let config = SynthConfig {
                seed: 1,
                size: SynthSize::Full,
                scenes: Some(1),
                splits: Some(vec![Split::Train, Split::Val]),
                ..Default::default()
            };
            generate_on(gpu(), &config, &dir, &mut |_, _| {}).unwrap();
            dir
        }
    };
    let data = relocbench::dataset::Dataset::open(&dir).unwrap();
    let (train_seq, val) = (data.sequence("seq01_01").unwrap(), data.sequence("seq01_02").unwrap());
    let train: Vec<Pose> = train_seq.frames.iter().map(|f| train_seq.load_pose(f).unwrap()).collect();
    let k = val.intrinsics;
    let mut hint = None;
    let mut errors: Vec<f64> = val
        .frames
        .iter()
        .step_by(10)
        .map(|f| {
            let gt = val.load_pose(f).unwrap();
            let depth = val.load_depth(f).unwrap();
            one(&depth, &k, &gt, &train, &mut hint)
        })
        .collect();
    report(&format!("generated full-size scene 1, {} training poses", train.len()), &mut errors);
}
