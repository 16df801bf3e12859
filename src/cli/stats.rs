//! `relocbench stats`: the per-frame statistics of a split ([`relocbench::stats`]), written in the
//! RIO10 `stats.txt` format.

use std::path::Path;

use relocbench::measures::ApproxOptions;
use relocbench::stats::{Statistics, StatsOptions};
use relocbench::{Gpu, GpuOptions};

use super::common::{input, runtime, CliResult, Ui};

pub fn run(ui: &Ui, data: &Path, split: &[String], out: &Path, approx: bool) -> CliResult {
    let selection = super::selection(split)?;
    let data = super::open_dataset(ui, data)?;
    let gpu = runtime(Gpu::new(&GpuOptions::default()))?;
    let options = StatsOptions {
        approx_novelty: approx.then(ApproxOptions::default),
        gpu: Some(gpu),
        ..Default::default()
    };
    let stats = input(Statistics::new(&data, &selection, options))?;
    for p in stats.problems() {
        ui.warn(p);
    }
    let written = runtime(stats.write(out, ui))?;
    if let Some(note) = &written.approx_note {
        ui.warn(format!("PoseNovelity is approximate (see {})", note.display()));
    }
    ui.note(format!("wrote {} rows to {}", written.rows, out.display()));
    Ok(())
}
