//! `relocbench relocalize`: the random-ferns + ICP baseline (`relocbench-ferns`) on a split,
//! written as RIO10 prediction files `ferns.txt` and `ferns_icp.txt`.

use std::path::{Path, PathBuf};

use relocbench::dataset::{Dataset, Split};
use relocbench::progress::Progress;
use relocbench::Gpu;
use relocbench_ferns::{run_split, FernsOptions};

use super::common::{lib, CliResult, Ui};
use super::outputs::Claims;

/// Runs both methods on `split` of `data` into `out`, with a progress bar and the ms per frame of
/// each stage on stderr; returns the prediction files.
pub(crate) fn relocalize(
    ui: &Ui,
    gpu: &Gpu,
    data: &Dataset,
    split: Split,
    out: &Path,
) -> CliResult<Vec<PathBuf>> {
    let mut last = 0usize;
    let run = lib(run_split(gpu, data, split, out, &FernsOptions::default(), &mut |done, total| {
        if last == 0 {
            ui.start("relocalize", total as u64);
        }
        ui.advance(done.saturating_sub(last) as u64);
        last = done;
    }))?;
    ui.finish();
    for line in run.report().lines() {
        ui.note(line);
    }
    Ok(run.files)
}

/// `--out` is claimed first (exit 1 or 2 before any work).
pub(crate) fn run(ui: &Ui, data: &Path, split: &str, out: &Path, force: bool) -> CliResult {
    let split = super::common::split_named("--split", split)?;
    let mut claims = Claims::new("relocalize", &[], Some(data));
    claims.folder(out, force, &relocbench_ferns::METHODS.map(|m| format!("{m}.txt")))?;
    let data = super::open_dataset(data)?;
    let gpu = lib(Gpu::new(&super::common::gpu_options()))?;
    let files = relocalize(ui, &gpu, &data, split, out)?;
    for f in &files {
        ui.note(format!("wrote {}", f.display()));
    }
    claims.finish()
}
