//! Benchmarks of `relocbench::analysis` at the paper's scale: Table 7 and the statistics file
//! (`relocbench::stats`) over 165,744 frames, sequence blending of one 3,000-frame sequence at
//! N = 10/30/100, and the Fig. 6 plot of five methods. Run
//! `cargo bench --bench analysis -- --quick` for a short run.

use std::collections::HashMap;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use relocbench::analysis::*;
use relocbench::glam::{DQuat, DVec3};
use relocbench::stats::{read_stats, write_stats, StatsRow};
use relocbench::Pose;

use relocbench_rng::Rng;

const FRAMES: usize = 165_744;

fn stats(n: usize) -> Vec<StatsRow> {
    let mut r = Rng::new(1);
    (0..n)
        .map(|i| StatsRow {
            frame: format!("seq{:02}_{:02}/frame-{:06}", i % 10 + 1, i % 7 + 3, i),
            nssd: r.f64(),
            nccoeff: 2.0 * r.f64() - 1.0,
            semantic_change: r.f64(),
            geometric_change: 500.0 * r.f64(),
            vol: 100.0 * r.f64(),
            context: 10.0 * r.f64(),
            pose_novelty: 19.0 + 1000.0 * r.f64(),
        })
        .collect()
}

fn dcre_maps(rows: &[StatsRow], methods: usize) -> Vec<(String, HashMap<String, Option<f64>>)> {
    let mut r = Rng::new(2);
    (0..methods)
        .map(|m| {
            let map =
                rows.iter().map(|row| (row.frame.clone(), (r.f64() > 0.2).then(|| 0.5 * r.f64()))).collect();
            (format!("method {m}"), map)
        })
        .collect()
}

fn bench_tables(c: &mut Criterion) {
    let rows = stats(FRAMES);
    let methods = dcre_maps(&rows, 5);
    let mut g = c.benchmark_group("analysis/table7");
    g.throughput(Throughput::Elements(FRAMES as u64));
    g.sample_size(10);
    g.bench_function("filter_table 5 methods", |b| b.iter(|| black_box(filter_table(&rows, &methods))));
    g.bench_function("change_correlation 4 measures", |b| {
        b.iter(|| {
            // The four change measures of Fig. 7.
            for m in [Measure::SemanticChange, Measure::GeometricChange, Measure::Nssd, Measure::Nccoeff] {
                black_box(change_correlation(&rows, &methods[0].1, m, 20));
            }
        })
    });
    let dir = std::env::temp_dir().join(format!("relocbench-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("stats.txt");
    write_stats(&path, &rows).unwrap();
    g.bench_function("read_stats", |b| b.iter(|| black_box(read_stats(&path).unwrap())));
    g.finish();

    let mut g = c.benchmark_group("analysis/plot");
    g.sample_size(10);
    let mut r = Rng::new(3);
    let curves: Vec<MethodCurves> = (0..5)
        .map(|m| {
            let n = FRAMES * (5 - m) / 5;
            MethodCurves {
                name: format!("method {m}"),
                dcre: (0..n).map(|_| 0.3 * r.f64().powi(2)).collect(),
                translation_m: (0..n).map(|_| 0.6 * r.f64().powi(2)).collect(),
                rotation_deg: (0..n).map(|_| 25.0 * r.f64().powi(2)).collect(),
                total_frames: FRAMES,
            }
        })
        .collect();
    g.bench_function("plot_cumulative 5 methods (svg + png)", |b| {
        b.iter(|| black_box(plot_cumulative(&dir.join("fig6"), &curves).unwrap()))
    });
    g.finish();
}

fn bench_sequence(c: &mut Criterion) {
    const N: usize = 3000;
    let mut r = Rng::new(4);
    let gt: Vec<Pose> = (0..N)
        .map(|i| {
            let t = i as f64 * 0.01;
            Pose::from_quat_translation(
                DQuat::from_rotation_z(t) * DQuat::from_rotation_x(0.3),
                DVec3::new(t.cos(), t.sin(), 1.5),
            )
        })
        .collect();
    // 60 % near the truth (≤ 1 cm, ≤ 1°), 30 % scattered outliers, 10 % missing.
    let pred: Vec<Option<Pose>> = gt
        .iter()
        .map(|p| {
            let u = r.f64();
            if u < 0.6 {
                let q = DQuat::from_rotation_y((r.f64() - 0.5).to_radians());
                Some(Pose::from_quat_translation(
                    p.quat() * q,
                    p.center() + DVec3::splat(0.01 * (r.f64() - 0.5)),
                ))
            } else if u < 0.9 {
                Some(Pose::from_quat_translation(
                    DQuat::from_rotation_z(6.0 * r.f64()),
                    DVec3::new(r.f64(), r.f64(), r.f64()) * 3.0,
                ))
            } else {
                None
            }
        })
        .collect();
    let mut g = c.benchmark_group("analysis/sequence");
    g.throughput(Throughput::Elements(N as u64));
    g.sample_size(10);
    for window in [10, 30, 100] {
        g.bench_with_input(BenchmarkId::new("sequence_predictions", window), &window, |b, &w| {
            b.iter(|| black_box(sequence_predictions(&gt, &pred, w)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_tables, bench_sequence);
criterion_main!(benches);
