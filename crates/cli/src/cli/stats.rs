//! `relocbench stats`: the per-frame statistics of a split ([`relocbench::stats`]), written in the
//! RIO10 `stats.txt` format.

use std::path::Path;

use relocbench::measures::ApproxOptions;
use relocbench::stats::{Statistics, StatsOptions};
use relocbench::Gpu;

use super::common::{gpu_options, lib, CliResult, Ui};
use super::outputs::Claims;

/// `--out` (and with `approx`, its sidecar note) is claimed first (exit 1 before any frame is
/// read).
pub(crate) fn run(ui: &Ui, data: &Path, split: &[String], out: &Path, approx: bool) -> CliResult {
    let selection = super::selection(split)?;
    let mut claims = Claims::new("stats", &[], Some(data));
    claims.file(out)?;
    if approx {
        let note = relocbench::stats::approx_note_path(out);
        let what =
            format!("{} (the --approx-novelty note written beside --out {})", note.display(), out.display());
        claims.file_as(&note, &what)?;
    }
    let data = super::open_dataset(data)?;
    // The statistics compare each sequence with its scene's reference scan.
    super::report_problems(ui, &data, &selection, true);
    let gpu = lib(Gpu::new(&gpu_options()))?;
    // The library picks each measure's path from the adapter (docs/scale.md); say which.
    ui.note(if gpu.is_cpu() {
        format!("{}: a CPU adapter, so the change measures, σ and exact η run on the CPU", gpu.describe())
    } else {
        format!("{}: the change measures, σ and exact η run on the GPU", gpu.describe())
    });
    let options = StatsOptions {
        approx_novelty: approx.then(ApproxOptions::default),
        gpu: Some(gpu),
        ..Default::default()
    };
    let stats = lib(Statistics::new(&data, &selection, options))?;
    for p in stats.problems() {
        ui.warn(p);
    }
    let written = lib(stats.write(out, ui))?;
    if let Some(note) = &written.approx_note {
        ui.warn(format!("PoseNovelity is approximate (see {})", note.display()));
    }
    ui.note(format!("wrote {} rows to {}", written.rows, out.display()));
    claims.finish()
}
