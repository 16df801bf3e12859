//! The soak run of RELIABILITY.md: `relocbench eval` over a generated val split of 30,000 frames
//! (10 sequences × 3,000) with every simulated method, one of them with a tenth of its lines
//! deleted. It checks that every ground-truth frame is accounted for (predicted + N/A = total, for
//! each method) and that the peak resident memory of the CLI does not grow with the frame count:
//! the same command is run over 3,000, 9,000 and 30,000 frames and its peak RSS (from
//! `/usr/bin/time -v`) compared.
//!
//! Not part of `cargo test` (it generates 30,000 frames; about 10 minutes on 2 cores):
//!
//! ```text
//! cargo test --release -p relocbench-cli --test cli soak:: -- --ignored --nocapture
//! ```
//!
//! Images are 54×96 (RIO10's intrinsics scaled by 0.1) so that the generation stays short; the
//! evaluation's per-frame work is then small, which makes any per-frame memory growth *more*
//! visible, not less.

use std::path::Path;
use std::process::Command;

use relocbench::dataset::{write_predictions, Dataset, Split};
use relocbench::synth::{self, simulate, SimKind, SynthConfig, SynthSize};
use serde_json::Value;

const FRAMES: usize = 3000;

/// Peak RSS in KiB and the summary of `relocbench eval` over `split`.
fn eval(data: &Path, preds: &[std::path::PathBuf], split: &[&str], out: &Path) -> (u64, Value) {
    let mut cmd = Command::new("/usr/bin/time");
    cmd.arg("-v").arg(env!("CARGO_BIN_EXE_relocbench")).arg("eval").arg("--quiet");
    cmd.arg("--data").arg(data).arg("--out").arg(out).arg("--depth").arg("png");
    cmd.arg("--split").args(split);
    cmd.arg("--predictions").args(preds);
    let t0 = std::time::Instant::now();
    let o = cmd.output().expect("/usr/bin/time runs (Debian package `time`)");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "eval failed:\n{err}");
    let rss = err
        .lines()
        .find_map(|l| l.trim().strip_prefix("Maximum resident set size (kbytes): "))
        .expect("time -v prints the peak RSS")
        .trim()
        .parse()
        .unwrap();
    eprintln!("eval over {split:?}: {:.1} s, peak RSS {} MiB", t0.elapsed().as_secs_f64(), rss / 1024);
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    (rss, serde_json::from_str(&summary).unwrap())
}

/// predicted + N/A = total for every method; returns the total.
fn accounted(summary: &Value) -> u64 {
    let frames = summary["frames"].as_u64().unwrap();
    for m in summary["methods"].as_array().unwrap() {
        let s = &m["summary"];
        let predicted = s["predicted"].as_u64().unwrap();
        let na = (s["na"].as_f64().unwrap() * frames as f64).round() as u64;
        assert_eq!(s["frames"].as_u64(), Some(frames), "{}", s["method"]);
        assert_eq!(predicted + na, frames, "{}: predicted {predicted} + N/A {na}", s["method"]);
    }
    frames
}

#[test]
#[ignore = "soak run: 30,000 frames, about 10 minutes; see RELIABILITY.md"]
fn soak_30k_frames() {
    let root = std::env::temp_dir().join(format!("relocbench-soak-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let data_dir = root.join("data");
    let config = SynthConfig {
        seed: 30_000,
        size: SynthSize::Full,
        frames_per_sequence: Some(FRAMES),
        image_size: Some((54, 96)),
        splits: Some(vec![Split::Val]),
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    synth::generate(&config, &data_dir, &mut |_, _| {}).unwrap();
    eprintln!("generated in {:.0} s", t0.elapsed().as_secs_f64());
    let data = Dataset::open(&data_dir).unwrap();
    let seqs = data.split(Split::Val);
    let total: usize = seqs.iter().map(|s| s.frames.len()).sum();
    assert!(total >= 30_000, "{total} frames");

    let mut preds = Vec::new();
    for (i, kind) in SimKind::ALL.into_iter().enumerate() {
        let mut lines = simulate(&data, kind, &seqs, 7).unwrap();
        if i == 1 {
            // A tenth of the frames have no line at all: they must be counted as N/A.
            let mut n = 0;
            lines.retain(|_| {
                n += 1;
                n % 10 != 0
            });
        }
        let path = root.join(format!("{}.txt", kind.name()));
        write_predictions(&path, &lines).unwrap();
        preds.push(path);
    }

    let names: Vec<String> = seqs.iter().map(|s| s.name.clone()).collect();
    let mut peaks = Vec::new();
    for n in [1, 3, names.len()] {
        let split: Vec<&str> = names[..n].iter().map(String::as_str).collect();
        let (rss, summary) = eval(&data_dir, &preds, &split, &root.join(format!("eval{n}")));
        let frames = accounted(&summary);
        assert_eq!(frames as usize, n * FRAMES);
        peaks.push((frames, rss));
    }
    eprintln!("frames  peak RSS MiB");
    for (f, r) in &peaks {
        eprintln!("{f:>6}  {:>6.1}", *r as f64 / 1024.0);
    }
    // What a run keeps per frame is metadata: the frame's entry in the dataset, its ground truth,
    // each method's prediction and per-frame error (about 1.5 KiB for 6 methods). An image kept
    // per frame would add at least 20 KiB (a 54×96 f32 depth image); the bound is a fifth of it.
    let (f0, r0) = (peaks[0].0 as f64, peaks[0].1 as f64);
    let (f2, r2) = (peaks[2].0 as f64, peaks[2].1 as f64);
    let per_frame_kib = (r2 - r0) / (f2 - f0);
    eprintln!("growth: {per_frame_kib:.2} KiB per frame");
    assert!(per_frame_kib < 4.0, "peak RSS grows {per_frame_kib:.2} KiB per frame: {peaks:?}");
    let _ = std::fs::remove_dir_all(&root);
}
