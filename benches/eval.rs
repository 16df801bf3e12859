//! Evaluation throughput: full-resolution (540×960) depth PNGs → DCRE for one method.
//!
//! Three measurements, each per frame:
//! * `decode/load_png_mm` — PNG decode alone (`DepthImage::load_png_mm`), files written as the
//!   generator writes them (`DepthImage::save_png_mm`, the crate's one 16-bit PNG writer),
//! * `dcre` — the f32 CPU DCRE on already decoded depth (`DcreScorer` on `DcreBackend::Fast`),
//! * `eval/one-method` — [`Evaluation::run`] over `RELOCBENCH_BENCH_FRAMES` frames (default 256):
//!   parallel decode + DCRE + pose errors, what `relocbench eval` does per method, on a pool of
//!   twice the cores as the CLI passes it (`EvalOptions::threads`).
//!
//! Run: `cargo bench --bench eval` (`RELOCBENCH_BENCH_FRAMES=64` for a quick check).

use std::collections::BTreeMap;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use relocbench::dataset::{ParseOptions, Predictions};
use relocbench::eval::{DepthMode, EvalFrame, EvalOptions, Evaluation};
use relocbench::glam::{DMat3, DMat4, DQuat, DVec3};
use relocbench::{DepthImage, Image, Intrinsics, Pose};

/// z-depth of a box room `[-2,2]×[-1.5,1.5]×[-2,3]` seen from `pose`, millimetre-quantised, with a
/// hole where a "window" is (depth 0).
fn room_depth(pose: &Pose, k: &Intrinsics) -> DepthImage {
    let (lo, hi) = (DVec3::new(-2.0, -1.5, -2.0), DVec3::new(2.0, 1.5, 3.0));
    let r = DMat3::from_mat4(pose.world_from_camera);
    let c = pose.center();
    let mut d = Image::filled(k.width, k.height, 0.0f32);
    for row in 0..k.height {
        for col in 0..k.width {
            let dir = r * DVec3::new((col as f64 - k.cx) / k.fx, (row as f64 - k.cy) / k.fy, 1.0);
            let mut t = f64::INFINITY;
            for a in 0..3 {
                for bound in [lo[a], hi[a]] {
                    let ta = (bound - c[a]) / dir[a];
                    if ta > 0.0 {
                        t = t.min(ta);
                    }
                }
            }
            let p = c + dir * t;
            let window = p.z > 2.99 && p.x.abs() < 0.5 && p.y.abs() < 0.4;
            if t.is_finite() && !window {
                *d.get_mut(col, row) = t as f32;
            }
        }
    }
    d.quantized_mm()
}

fn pose(i: usize) -> Pose {
    let a = i as f64 * 0.05;
    Pose::from_quat_translation(
        DQuat::from_rotation_y(a.sin()) * DQuat::from_rotation_x(0.2 * a.cos()),
        DVec3::new(0.5 * a.sin(), 0.1 * a.cos(), -0.5 + 0.3 * a.cos()),
    )
}

struct Fixture {
    dir: PathBuf,
    frames: Vec<EvalFrame>,
    preds: Predictions,
}

fn fixture(n: usize) -> Fixture {
    let k = Intrinsics::RIO10;
    let dir = std::env::temp_dir().join(format!("relocbench-bench-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // 16 distinct depth images, reused (files are distinct, so the OS cache, not the decoder, is shared).
    let images: Vec<DepthImage> = (0..16).map(|i| room_depth(&pose(i * 7), &k)).collect();
    let mut frames = Vec::new();
    let mut lines = String::new();
    for i in 0..n {
        let id = format!("seq01_02/frame-{i:06}");
        let path = dir.join(format!("frame-{i:06}.rendered.depth.png"));
        images[i % 16].save_png_mm(&path).unwrap();
        let gt = pose((i % 16) * 7);
        let pred = gt.transformed(DMat4::from_translation(DVec3::new(0.02, -0.01, 0.03)));
        let (q, t) = (pred.quat(), pred.center());
        lines += &format!("{id} {} {} {} {} {} {} {}\n", q.w, q.x, q.y, q.z, t.x, t.y, t.z);
        frames.push(EvalFrame {
            id,
            sequence: "seq01_02".into(),
            intrinsics: k,
            ground_truth: gt,
            depth: Some(path),
            instances: None,
        });
    }
    let preds = Predictions::parse(&lines, "bench.txt", "bench", ParseOptions::default()).unwrap();
    Fixture { dir, frames, preds }
}

fn bench(c: &mut Criterion) {
    let n: usize = std::env::var("RELOCBENCH_BENCH_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(256);
    let fx = fixture(n);
    let one = fx.frames[0].depth.clone().unwrap();
    let bytes = std::fs::read(&one).unwrap();
    println!("depth PNG size: {} bytes (540×960, 16-bit)", bytes.len());

    let mut g = c.benchmark_group("per-frame");
    g.throughput(Throughput::Elements(1));
    g.bench_function("decode/load_png_mm", |b| b.iter(|| DepthImage::load_png_mm(&one).unwrap()));
    let depth = DepthImage::load_png_mm(&one).unwrap();
    let gt = fx.frames[0].ground_truth;
    let pred = fx.preds.poses[&fx.frames[0].id].unwrap();
    let fast = relocbench::measures::DcreScorer::new(
        None,
        relocbench::measures::DcreBackend::Fast,
        Default::default(),
    )
    .unwrap();
    g.bench_function("dcre", |b| {
        b.iter(|| {
            fast.score(relocbench::measures::DepthSource::Image(&depth), &Intrinsics::RIO10, &gt, &[pred])
                .unwrap()[0]
                .unwrap()
        })
    });
    g.finish();

    let eval = Evaluation::from_frames(
        fx.frames.clone(),
        BTreeMap::new(),
        Box::new(|_| unreachable!("PNG depth only")),
        EvalOptions {
            depth: DepthMode::Png,
            threads: Some(2 * std::thread::available_parallelism().map_or(1, |n| n.get())),
            ..Default::default()
        },
    )
    .unwrap();
    let mut g = c.benchmark_group("eval");
    g.sample_size(10);
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("one-method", |b| b.iter(|| eval.run(std::slice::from_ref(&fx.preds), &()).unwrap()));
    g.finish();
    std::fs::remove_dir_all(&fx.dir).ok();
}

criterion_group!(benches, bench);
criterion_main!(benches);
