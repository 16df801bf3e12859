//! `relocbench synth`: a synthetic RIO10-layout dataset.

use std::path::Path;

use relocbench::eval::Progress;
use relocbench::synth::{self, SynthConfig, SynthSize};

use super::common::{runtime, CliResult, Failure, Ui};

/// Generates the dataset and returns its summary line.
pub fn generate(ui: &Ui, out: &Path, config: &SynthConfig) -> CliResult<synth::SynthSummary> {
    if config.frames_per_sequence.is_some_and(|f| f < 2) {
        return Err(Failure::Input("--frames must be at least 2".into()));
    }
    let mut started = false;
    let summary = runtime(synth::generate(config, out, &mut |done, total| {
        if !started {
            ui.start("synth", total as u64);
            started = true;
        }
        ui.set_position(done as u64);
    }))?;
    ui.finish();
    ui.note(format!(
        "wrote {}: {} scenes, {} sequences, {} frames, {} moved objects, {} removed",
        summary.root.display(),
        summary.scenes,
        summary.sequences,
        summary.frames,
        summary.rigid_motions,
        summary.removed
    ));
    Ok(summary)
}

pub fn run(ui: &Ui, out: &Path, seed: u64, size: SynthSize, frames: Option<usize>) -> CliResult {
    let config = SynthConfig { seed, size, frames_per_sequence: frames, ..Default::default() };
    generate(ui, out, &config).map(|_| ())
}
