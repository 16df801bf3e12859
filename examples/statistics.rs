//! Per-frame scene-change and difficulty statistics (the RIO10 `stats.txt`) of a tiny generated
//! dataset, streamed row by row through `relocbench::stats`, then written and read back.
//!
//! ```text
//! cargo run --release --example statistics
//! ```
//!
//! The dataset (one scene, its training and validation sequences, 3 frames each, 135×240
//! images) is written to a temporary directory and removed afterwards.

use relocbench::dataset::Selection;
use relocbench::dataset::{Dataset, Split};
use relocbench::progress::Progress;
use relocbench::stats::{read_stats, write_stats, Statistics, StatsOptions};
use relocbench::synth::{self, SynthConfig};
use relocbench::{Gpu, GpuOptions};

/// Progress on stderr: one line per finished chunk.
struct Lines;

impl Progress for Lines {
    fn start(&self, stage: &str, total: u64) {
        eprintln!("{stage}: {total} frames");
    }
    fn advance(&self, n: u64) {
        eprintln!("  {n} more");
    }
}

fn main() -> relocbench::Result<()> {
    let dir = std::env::temp_dir().join(format!("relocbench-example-statistics-{}", std::process::id()));
    let config = SynthConfig {
        seed: 11,
        frames_per_sequence: Some(3),
        scenes: Some(1),
        image_size: Some((135, 240)),
        splits: Some(vec![Split::Train, Split::Val]),
        ..Default::default()
    };
    let gpu = Gpu::new(&GpuOptions::default())?;
    synth::generate_on(&gpu, &config, &dir, &mut |_, _| {})?;
    let data = Dataset::open(&dir)?;

    let options = StatsOptions { gpu: Some(gpu), chunk: 2, ..Default::default() };
    let stats = Statistics::new(&data, &Selection::Split(Split::Val), options)?;
    println!(
        "{:<24} {:>7} {:>7} {:>6} {:>8} {:>8} {:>6} {:>7}",
        "frame", "ζ_v", "ρ_v", "ζ_s", "ζ_g mm", "σ", "ν m³", "η px"
    );
    let mut rows = Vec::new();
    for row in stats.rows(&Lines) {
        let r = row?;
        println!(
            "{:<24} {:>7.3} {:>7.3} {:>6.3} {:>8.1} {:>8.1} {:>6.2} {:>7.1}",
            r.frame,
            r.nssd,
            r.nccoeff,
            r.semantic_change,
            r.geometric_change,
            r.vol,
            r.context,
            r.pose_novelty
        );
        rows.push(r);
    }
    let file = dir.join("stats.txt");
    write_stats(&file, &rows)?;
    // NaN (undefined) values compare unequal, so compare the text instead of the rows.
    let back = read_stats(&file)?;
    assert_eq!(relocbench::stats::format_stats(&back), relocbench::stats::format_stats(&rows));
    println!("{} rows written to stats.txt and read back", back.len());
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
