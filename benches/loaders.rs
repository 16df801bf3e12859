//! Model I/O speed: writing and reading a ~100k-triangle textured OBJ + labels PLY, and loading a
//! 500k-vertex OBJ whose labels PLY needs the nearest-vertex join. `RELOCBENCH_BENCH_SMALL=1` shrinks every size 25×
//! so CI can prove the bench still runs.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use relocbench::glam::{Vec2, Vec3};
use relocbench::{ColorImage, Model};

fn small() -> bool {
    std::env::var_os("RELOCBENCH_BENCH_SMALL").is_some()
}

/// An `n × n` grid of positions on a wavy sheet, textured, ids per 8×8 block.
fn grid(n: usize) -> Model {
    let mut m = Model { name: "grid".into(), ..Default::default() };
    for r in 0..n {
        for c in 0..n {
            let (x, y) = (c as f32 * 0.01, r as f32 * 0.01);
            m.positions.push(Vec3::new(x, y, (x * 7.0).sin() * 0.1));
        }
    }
    for r in 0..n - 1 {
        for c in 0..n - 1 {
            let i = (r * n + c) as u32;
            let n = n as u32;
            m.triangles.push([i, i + 1, i + n + 1]);
            m.triangles.push([i, i + n + 1, i + n]);
        }
    }
    m.uvs =
        Some((0..n * n).map(|i| Vec2::new((i % n) as f32 / n as f32, (i / n) as f32 / n as f32)).collect());
    m.texture = Some(ColorImage::filled(64, 64, [200, 100, 50, 255]));
    m.instance_ids = Some((0..n * n).map(|i| 1 + ((i % n) / 8 + (i / n) / 8 * 64) as u32).collect());
    m
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("relocbench-bench-loaders-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn io(c: &mut Criterion) {
    let n = if small() { 45 } else { 224 }; // 224² grid ≈ 99.4k triangles
    let m = grid(n);
    let d = dir();
    let mut g = c.benchmark_group("model_io");
    g.sample_size(10);
    g.throughput(Throughput::Elements(m.triangles.len() as u64));
    g.bench_function("save_obj", |b| b.iter(|| m.save_obj(&d).unwrap()));
    g.bench_function("save_labels_ply_binary", |b| {
        b.iter(|| m.save_labels_ply(&d.join("labels.ply"), true).unwrap())
    });
    g.bench_function("save_labels_ply_ascii", |b| {
        b.iter(|| m.save_labels_ply(&d.join("ascii.ply"), false).unwrap())
    });
    m.save_obj(&d).unwrap();
    m.save_labels_ply(&d.join("labels.ply"), true).unwrap();
    m.save_labels_ply(&d.join("ascii.ply"), false).unwrap();
    g.bench_function("load_ply_binary", |b| b.iter(|| Model::load(d.join("labels.ply")).unwrap()));
    g.bench_function("load_ply_ascii", |b| b.iter(|| Model::load(d.join("ascii.ply")).unwrap()));
    g.bench_function("load_obj_with_labels", |b| b.iter(|| Model::load(d.join("mesh.obj")).unwrap()));
    g.finish();
    std::fs::remove_dir_all(&d).ok();
}

fn join(c: &mut Criterion) {
    let n = if small() { 141 } else { 708 }; // 708² ≈ 501k vertices
    let m = grid(n);
    // The labels: the same sheet, shifted half a cell, one row fewer, so counts differ.
    let mut labels_model = grid(n);
    labels_model.positions.truncate(n * (n - 1));
    labels_model.instance_ids.as_mut().unwrap().truncate(n * (n - 1));
    labels_model.uvs.as_mut().unwrap().truncate(n * (n - 1));
    let kept = (n * (n - 1)) as u32;
    labels_model.triangles.retain(|t| t.iter().all(|&i| i < kept));
    for p in &mut labels_model.positions {
        *p += Vec3::new(0.005, 0.005, 0.0);
    }
    let d = dir().join("join");
    m.save_obj(&d).unwrap();
    labels_model.save_labels_ply(&d.join("labels.ply"), true).unwrap();
    let mut g = c.benchmark_group("label_join");
    g.sample_size(10);
    g.throughput(Throughput::Elements(m.positions.len() as u64));
    // Through the front door: OBJ parse + labels PLY + the nearest-vertex join (counts differ).
    g.bench_function(format!("load_obj_nearest_{}k", m.positions.len() / 1000), |b| {
        b.iter(|| Model::load(d.join("mesh.obj")).unwrap())
    });
    g.finish();
    std::fs::remove_dir_all(&d).ok();
}

criterion_group!(benches, io, join);
criterion_main!(benches);
