//! The baseline on rendered frames of synthetic rooms (lavapipe): deterministic for a seed,
//! re-querying a training frame retrieves itself, a held-out training frame retrieves a nearby
//! keyframe and ICP refines it, a query from another scene is rejected, and `run_split` writes
//! both prediction files. Each with a negative control.

use std::sync::OnceLock;

use relocbench::dataset::{Dataset, Predictions, Split};
use relocbench::glam::DQuat;
use relocbench::synth::{generate_on, room_model, trajectories, SynthConfig};
use relocbench::{ColorImage, DepthImage, Gpu, GpuOptions, Intrinsics, Model, Pose, Renderer, Targets};
use relocbench_ferns::{block_hamming, run_split, FernEncoder, FernsOptions, Relocalizer};

fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| Gpu::new(&GpuOptions::cpu()).expect("tests need a Vulkan adapter (lavapipe)"))
}

/// Half RIO10's portrait camera (270×480); the ICP levels start one halving down (135×240).
fn camera() -> Intrinsics {
    let mut k = Intrinsics::RIO10.scaled(0.5);
    k.width = 270;
    k.height = 480;
    k
}

fn options() -> FernsOptions {
    FernsOptions { icp_halvings: 1, ..Default::default() }
}

/// The spacing of the tests' frames: every 5th pose of the 30 Hz trajectory (6 frames per
/// second, the medium preset's spacing), so that a held-out frame is 1/6 s from its neighbours.
/// At the small preset's 10 (3 frames per second) the held-out rates are lower: docs/baseline.md.
const STRIDE: usize = 5;

/// A room (the reference scan of the dataset of `seed`) and the poses of 64 frames of its
/// reference trajectory, [`STRIDE`] apart.
fn room(seed: u64) -> (Model, Vec<Pose>) {
    let config = SynthConfig { seed, scenes: Some(1), ..Default::default() };
    let poses = trajectories(&config).unwrap().into_iter().find(|(n, ..)| n == "seq01_01").unwrap().2;
    (room_model(seed), poses.into_iter().step_by(STRIDE).take(64).collect())
}

type Views = Vec<(ColorImage, DepthImage)>;

fn render(model: &Model, poses: &[Pose]) -> Views {
    let renderer = Renderer::new(gpu(), Default::default());
    let scene = renderer.upload(model).unwrap();
    let frames =
        renderer.render_batch(&scene, poses, &camera(), Targets { ids: false, ..Targets::ALL }).unwrap();
    renderer.read_batch(&frames).unwrap().into_iter().map(|f| (f.color.unwrap(), f.depth.unwrap())).collect()
}

/// Scene 1 (seed 3): its model, poses and rendered views, once per test binary.
fn scene() -> &'static (Model, Vec<Pose>, Views) {
    static SCENE: OnceLock<(Model, Vec<Pose>, Views)> = OnceLock::new();
    SCENE.get_or_init(|| {
        let (model, poses) = room(3);
        let views = render(&model, &poses);
        (model, poses, views)
    })
}

fn relocalizer(frames: impl Iterator<Item = usize>) -> Relocalizer {
    let (model, poses, views) = scene();
    let k = camera();
    let mut r = Relocalizer::new(gpu(), model, (k.width, k.height), options()).unwrap();
    for i in frames {
        r.add_keyframe(format!("seq01_01/frame-{i:06}"), poses[i], &views[i].0, &views[i].1);
    }
    r
}

fn distance(a: &Pose, b: &Pose) -> (f64, f64) {
    let t = a.center().distance(b.center());
    let deg = a.quat().angle_between(b.quat()).to_degrees();
    (t, deg)
}

#[test]
fn block_hamming_counts_differing_ferns() {
    assert_eq!(block_hamming(&[1, 2, 3, 4], &[1, 2, 3, 4]), 0.0);
    assert_eq!(block_hamming(&[1, 2, 3, 4], &[1, 0, 3, 5]), 0.5);
    assert_eq!(block_hamming(&[15; 10], &[0; 10]), 1.0);
}

/// The same seed gives the same ferns and the same answers; another seed other ferns.
#[test]
fn deterministic_for_a_seed() {
    let a = FernEncoder::new(500, 45, 80, 2.5, (0.8, 4.0), 9);
    let b = FernEncoder::new(500, 45, 80, 2.5, (0.8, 4.0), 9);
    let c = FernEncoder::new(500, 45, 80, 2.5, (0.8, 4.0), 10);
    assert_eq!(a, b);
    assert_ne!(a.ferns, c.ferns, "negative control: another seed");
    let (_, _, views) = scene();
    let r1 = relocalizer((0..64).step_by(2));
    let r2 = relocalizer((0..64).step_by(2));
    for q in [5, 33] {
        let (x, y) = (
            r1.query(&views[q].0, &views[q].1, &camera()).unwrap(),
            r2.query(&views[q].0, &views[q].1, &camera()).unwrap(),
        );
        assert_eq!((x.ferns, x.ferns_icp, &x.nearest), (y.ferns, y.ferns_icp, &y.nearest));
    }
}

/// Every training frame, queried with its own images, retrieves itself (dissimilarity 0), and
/// its refined pose stays on it (within 1 cm, 0.5°).
#[test]
fn a_training_frame_retrieves_itself() {
    let (_, poses, views) = scene();
    let r = relocalizer(0..64);
    let mut itself = 0;
    for (i, (c, d)) in views.iter().enumerate() {
        let q = r.query(c, d, &camera()).unwrap();
        if q.nearest[0] == (i, 0.0) {
            itself += 1;
        }
        if i % 8 == 0 {
            let (t, deg) = distance(&q.ferns_icp.expect("a training frame is accepted"), &poses[i]);
            println!("frame {i}: refined {t} m, {deg}°");
            assert!(t < 0.01 && deg < 0.5, "frame {i}: refined {t} m, {deg}°");
        }
    }
    assert_eq!(itself, 64);
}

/// Keyframes of the even frames; for each odd (held-out) frame, one of the 5 retrieved keyframes
/// is within 0.5 m and 30° in ≥ 90% of the 32 (the nearest alone is printed: docs/baseline.md),
/// and `ferns_icp` re-localizes at least half of them within 5 cm and 2°. Negative controls: the
/// 5th-ranked keyframe alone is within the bound less often than the nearest, and the nearest
/// keyframe's pose (`ferns`) is within 5 cm and 2° less often than `ferns_icp`.
#[test]
fn a_held_out_frame_retrieves_a_nearby_keyframe() {
    let (_, poses, views) = scene();
    let r = relocalizer((0..64).step_by(2));
    let (mut any, mut near, mut last_near, mut oracle) = (0, 0, 0, 0);
    let (mut predicted, mut accurate, mut ferns_accurate) = (0, 0, 0);
    let mut fractions = Vec::new();
    let mut times = relocbench_ferns::StageTimes::default();
    for i in (1..64).step_by(2) {
        let q = r.query(&views[i].0, &views[i].1, &camera()).unwrap();
        let within = |k: usize| {
            let (t, deg) = distance(&r.keyframes().keyframes[k].pose, &poses[i]);
            t <= 0.5 && deg <= 30.0
        };
        any += q.nearest.iter().any(|&(k, _)| within(k)) as usize;
        near += within(q.nearest[0].0) as usize;
        last_near += within(q.nearest.last().unwrap().0) as usize;
        oracle += (0..r.keyframes().keyframes.len()).any(within) as usize;
        times.add(&q.times);
        fractions.push(q.inlier_fraction);
        let good = |p: &Pose| {
            let (t, deg) = distance(p, &poses[i]);
            t <= 0.05 && deg <= 2.0
        };
        ferns_accurate += q.ferns.as_ref().is_some_and(good) as usize;
        if let Some(p) = q.ferns_icp {
            predicted += 1;
            accurate += good(&p) as usize;
        }
    }
    println!(
        "held out (32): a retrieved keyframe within 0.5 m, 30° for {any}, the nearest for {near}, the 5th for \
         {last_near}, any keyframe for {oracle}; ferns_icp predicted {predicted}, {accurate} within 5 cm, 2° \
         (ferns {ferns_accurate}); inlier fractions {fractions:.2?}; times {times:?}"
    );
    assert!(any * 10 >= 32 * 9, "{any}/32 with a retrieved keyframe within 0.5 m and 30°");
    assert!(last_near < near, "negative control: the 5th candidate is as near ({last_near})");
    assert!(accurate >= 16, "ferns_icp: {accurate} of 32 within 5 cm, 2°");
    assert!(ferns_accurate < accurate, "negative control: retrieval alone as accurate ({ferns_accurate})");
}

/// Frames of another room (seed 4) are rejected by `ferns_icp` (inlier fraction under 0.5),
/// while held-out frames of the room itself are accepted (the previous test).
#[test]
fn a_query_from_another_scene_is_rejected() {
    let (model, poses) = room(4);
    let picks: Vec<Pose> = (0..64).step_by(8).map(|i| poses[i]).collect();
    let views = render(&model, &picks);
    let r = relocalizer(0..64);
    let mut fractions = Vec::new();
    for (c, d) in &views {
        let q = r.query(c, d, &camera()).unwrap();
        assert!(q.ferns.is_some(), "ferns always answers");
        fractions.push(q.inlier_fraction);
    }
    println!("another scene: inlier fractions {fractions:.2?}");
    assert!(fractions.iter().all(|f| *f < r.options().min_inlier_fraction), "another scene accepted");
    println!("another scene: inlier fractions {fractions:.2?}");
}

/// `run_split` on a small generated dataset (2 scenes, 6 frames per sequence, train and val):
/// both files list every val frame, and a second run writes the same bytes.
#[test]
fn run_split_writes_both_methods() {
    let dir = std::env::temp_dir().join(format!("relocbench-ferns-split-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = SynthConfig {
        seed: 5,
        frames_per_sequence: Some(6),
        image_size: Some((270, 480)),
        splits: Some(vec![Split::Train, Split::Val]),
        ..Default::default()
    };
    generate_on(gpu(), &config, &dir.join("data"), &mut |_, _| {}).unwrap();
    let data = Dataset::open(dir.join("data")).unwrap();
    let options = FernsOptions { icp_halvings: 1, ..Default::default() };
    let mut calls = 0;
    let run = run_split(gpu(), &data, Split::Val, &dir.join("a"), &options, &mut |_, _| calls += 1).unwrap();
    assert_eq!((run.frames, calls, run.missing_queries, run.keyframes), (12, 12, 0, 12));
    for (file, method) in run.files.iter().zip(["ferns", "ferns_icp"]) {
        let p = Predictions::read(file, Default::default()).unwrap();
        assert_eq!(p.poses.len(), 12, "{method}");
    }
    run_split(gpu(), &data, Split::Val, &dir.join("b"), &options, &mut |_, _| {}).unwrap();
    for name in ["ferns.txt", "ferns_icp.txt"] {
        assert_eq!(
            std::fs::read(dir.join("a").join(name)).unwrap(),
            std::fs::read(dir.join("b").join(name)).unwrap()
        );
    }
    let _ = DQuat::IDENTITY;
    std::fs::remove_dir_all(&dir).unwrap();
}
