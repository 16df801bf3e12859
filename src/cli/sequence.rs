//! `relocbench sequence`: sequence-based predictions (SPEC §10,
//! [`relocbench::analysis::sequence::dataset_sequence_predictions`]).

use std::path::Path;

use relocbench::analysis::sequence::dataset_sequence_predictions;
use relocbench::dataset::{write_predictions, ParseOptions, Predictions};

use super::common::{input, runtime, CliResult, Failure, Ui};

pub fn run(ui: &Ui, data: &Path, predictions: &Path, window: usize, out: &Path) -> CliResult {
    if window == 0 {
        return Err(Failure::Input("--window must be at least 1".into()));
    }
    let data = super::open_dataset(ui, data)?;
    let preds = input(Predictions::read(predictions, ParseOptions::default()))?;
    let lines = input(dataset_sequence_predictions(&data, &preds, window))?;
    runtime(write_predictions(out, &lines))?;
    ui.note(format!(
        "{}: {} frames, window {window} → {}",
        predictions.display(),
        lines.len(),
        out.display()
    ));
    Ok(())
}
