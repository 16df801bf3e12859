//! Pose-only scoring throughput of the benchmark protocols (`relocbench::protocols`), frames per
//! second, on poses already in memory; parsing measured separately.
//!
//! * `score/<protocol>` — one protocol over `RELOCBENCH_BENCH_FRAMES` frames (default 200 000, in
//!   10 scenes, 5 % missing; map-free with intrinsics and confidences, so VCRE and the AUCs run);
//! * `score/all` — pgt, ace, hloc, mapfree and ltvl together, as `eval --protocol` runs them;
//! * `parse/hloc` — `PoseFile::parse` of the same frames as hloc lines (text in memory);
//! * `dcre/pgt-max` — the pgt study's DCRE (`pgt_dcre`) on one 640×480 depth image in memory, the
//!   inputs of `python/bench/pgt_dcre.py` (its vectorised float64 numpy transcription, the peer:
//!   run both in the same session); the values are printed for comparison.
//!
//! Run: `cargo bench --bench protocols` (`RELOCBENCH_BENCH_FRAMES=20000` for a quick check).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use relocbench::dataset::ParseOptions;
use relocbench::formats::{PoseFile, PoseFormat};
use relocbench::glam::{DMat3, DMat4};
use relocbench::glam::{DQuat, DVec3};
use relocbench::protocols::{pgt_dcre, score, Protocol, ProtocolFrame, ProtocolOptions, SceneFrames};
use relocbench::{Intrinsics, Pose};

fn frames() -> usize {
    std::env::var("RELOCBENCH_BENCH_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(200_000)
}

fn scenes(n: usize) -> Vec<SceneFrames> {
    let k = Intrinsics::new(585.0, 585.0, 320.0, 240.0, 640, 480);
    let per = n.div_ceil(10);
    (0..10)
        .map(|s| SceneFrames {
            scene: format!("scene{s}"),
            frames: (0..per)
                .map(|i| {
                    let a = (s * per + i) as f64 * 0.01;
                    let gt = Pose::from_quat_translation(
                        DQuat::from_rotation_y(a.sin()) * DQuat::from_rotation_x(0.3 * a.cos()),
                        DVec3::new(a.sin(), 0.2 * a.cos(), a.cos()),
                    );
                    let est = (i % 20 != 7).then(|| {
                        Pose::from_quat_translation(
                            gt.quat() * DQuat::from_rotation_z(0.02 * (a * 7.0).sin()),
                            gt.center() + DVec3::new(0.03 * (a * 3.0).cos(), 0.01, -0.02),
                        )
                    });
                    ProtocolFrame {
                        name: format!("seq-01/frame-{i:06}.color.png"),
                        ground_truth: gt,
                        estimate: est,
                        confidence: Some((i % 997) as f64),
                        intrinsics: Some(k),
                        depth: None,
                        focal: None,
                    }
                })
                .collect(),
            unmatched_estimates: 0,
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let n = frames();
    let data = scenes(n);
    let total: usize = data.iter().map(|s| s.frames.len()).sum();
    let options = ProtocolOptions::default();
    let mut g = c.benchmark_group("score");
    g.sample_size(10);
    g.throughput(Throughput::Elements(total as u64));
    for p in [Protocol::Pgt, Protocol::Ace, Protocol::Hloc, Protocol::Mapfree, Protocol::Ltvl] {
        g.bench_function(p.name(), |b| b.iter(|| score("m", &data, &[p], &options)));
    }
    let all = [Protocol::Pgt, Protocol::Ace, Protocol::Hloc, Protocol::Mapfree, Protocol::Ltvl];
    g.bench_function("all", |b| b.iter(|| score("m", &data, &all, &options)));
    g.finish();

    let mut text = String::new();
    for s in &data[..1] {
        for f in &s.frames {
            let m = f.ground_truth.world_from_camera.inverse();
            let q = DQuat::from_mat4(&m);
            let t = m.w_axis;
            text.push_str(&format!("{} {} {} {} {} {} {} {}\n", f.name, q.w, q.x, q.y, q.z, t.x, t.y, t.z));
        }
    }
    let lines = data[0].frames.len();
    let mut g = c.benchmark_group("parse");
    g.sample_size(10);
    g.throughput(Throughput::Elements(lines as u64));
    g.bench_function("hloc", |b| {
        b.iter(|| PoseFile::parse(&text, "bench.txt", PoseFormat::Hloc, ParseOptions::default()).unwrap())
    });
    g.finish();
}

/// `python/bench/pgt_dcre.py`'s inputs: a tilted plane 1–4 m ahead with a hole, two poses.
fn dcre_inputs() -> (Vec<u16>, Pose, Pose) {
    let mut d = vec![0u16; 640 * 480];
    for r in 0..480 {
        for c in 0..640 {
            let hole = (100..140).contains(&r) && (200..260).contains(&c);
            d[r * 640 + c] = if hole { 0 } else { (1000 + 3 * c + 2 * r) as u16 };
        }
    }
    let (a, b) = (0.3f64, 0.02f64);
    let ry = DMat3::from_cols_array(&[a.cos(), 0.0, -a.sin(), 0.0, 1.0, 0.0, a.sin(), 0.0, a.cos()]);
    let rx = DMat3::from_cols_array(&[1.0, 0.0, 0.0, 0.0, b.cos(), b.sin(), 0.0, -b.sin(), b.cos()]);
    let gt = Pose::new(DMat4::from_mat3_translation(ry, DVec3::new(0.5, -0.2, 1.0)));
    let est = Pose::new(DMat4::from_mat3_translation(ry * rx, DVec3::new(0.53, -0.19, 0.98)));
    (d, gt, est)
}

fn bench_dcre(c: &mut Criterion) {
    let (d, gt, est) = dcre_inputs();
    let e = pgt_dcre(&d, 640, 480, &gt, &est, 525.0, 640.0).unwrap();
    println!("pgt_dcre: max {:.9} px, mean {:.9} px", e.max_px, e.mean_px);
    let mut g = c.benchmark_group("dcre");
    g.sample_size(20);
    g.throughput(Throughput::Elements(1));
    g.bench_function("pgt-max", |b| b.iter(|| pgt_dcre(&d, 640, 480, &gt, &est, 525.0, 640.0)));
    g.finish();
}

criterion_group!(benches, bench, bench_dcre);
criterion_main!(benches);
