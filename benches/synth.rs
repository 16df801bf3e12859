//! Synthetic dataset generation speed, and the decode speed of the depth PNGs it writes.
//!
//! `cargo bench --bench synth` generates the `small` preset once (timed: frames written per second),
//! then benchmarks decoding one of its 540×960 depth PNGs (and, with `RELOCBENCH_BENCH_DEPTH_PNG`,
//! another build's) and encoding it again. (The measurements behind the settings of the crate's
//! one 16-bit PNG writer, zlib-rs level 4 + Up, are in BENCHMARKS.md.)
//! `RELOCBENCH_BENCH_SMALL_FRAMES=N` shortens the one-shot generation (CI smoke runs).

use std::path::Path;
use std::time::Instant;

use criterion::{criterion_group, Criterion, Throughput};
use relocbench::synth::{generate, SynthConfig, SynthSize};
use relocbench::DepthImage;

/// User + system CPU time of this process (all threads, lavapipe's included), seconds; 0 where
/// `/proc` is unavailable.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // After the command name: state is field 0, utime 11, stime 12; 100 ticks per second on Linux.
    (ticks(11) + ticks(12)) / 100.0
}

fn out_dir() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("relocbench-bench-synth-{}", std::process::id()))
}

/// Generates `small` once and prints frames per second; returns a depth PNG path of it.
fn generate_small(dir: &Path) -> std::path::PathBuf {
    let frames = std::env::var("RELOCBENCH_BENCH_SMALL_FRAMES").ok().and_then(|s| s.parse().ok());
    let config =
        SynthConfig { seed: 1, size: SynthSize::Small, frames_per_sequence: frames, ..Default::default() };
    let t = Instant::now();
    let cpu0 = cpu_seconds();
    let s = generate(&config, dir, &mut |_, _| {}).expect("generate small");
    let secs = t.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - cpu0;
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "synth small: {} sequences, {} frames in {secs:.1} s wall = {:.1} frames/s; {cpu:.1} CPU-s = {:.2} frames per CPU-second \
         (all files: color.jpg, pose, depth, instances, models); load average {}",
        s.sequences,
        s.frames,
        s.frames as f64 / secs,
        s.frames as f64 / cpu.max(1e-9),
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    );
    dir.join("seq01/seq01_01/frame-000010.rendered.depth.png")
}

fn decode(c: &mut Criterion) {
    let dir = out_dir();
    let sample = generate_small(&dir);
    let depth = DepthImage::load_png_mm(&sample).expect("sample depth");
    let (w, h) = (depth.width, depth.height);
    println!("written depth PNG: {} bytes", std::fs::metadata(&sample).unwrap().len());
    let mut g = c.benchmark_group("depth_png_decode_540x960");
    g.throughput(Throughput::Elements(w as u64 * h as u64));
    g.sample_size(30);
    g.bench_function("written(zlib-rs 4 + up)/load_png_mm", |b| {
        b.iter(|| DepthImage::load_png_mm(&sample).unwrap())
    });
    // A depth PNG written by another build (e.g. before the zlib backend changed):
    // `RELOCBENCH_BENCH_DEPTH_PNG=path`.
    if let Ok(other) = std::env::var("RELOCBENCH_BENCH_DEPTH_PNG") {
        println!("other depth PNG: {} bytes", std::fs::metadata(&other).map(|m| m.len()).unwrap_or(0));
        g.bench_function("other/load_png_mm", |b| b.iter(|| DepthImage::load_png_mm(&other).unwrap()));
    }
    g.finish();
    // The generator's depth encoder (zlib-rs level 4 + Up, `DepthImage::save_png_mm`), written to a file.
    let mut g = c.benchmark_group("depth_png_encode_540x960");
    g.throughput(Throughput::Elements(w as u64 * h as u64));
    g.sample_size(20);
    let target = dir.join("encode-bench.png");
    g.bench_function("save_png_mm", |b| b.iter(|| depth.save_png_mm(&target).unwrap()));
    g.finish();
    std::fs::remove_dir_all(&dir).ok();
}

criterion_group!(benches, decode);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
}
