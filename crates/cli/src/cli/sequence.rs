//! `relocbench sequence`: sequence-based predictions (docs/measures.md#sequence (§10),
//! [`relocbench::analysis::dataset_sequence_predictions`]).

use std::path::Path;

use relocbench::analysis::dataset_sequence_predictions;
use relocbench::dataset::Selection;
use relocbench::dataset::{write_predictions, ParseOptions, Predictions};

use super::common::{lib, writing, CliResult, Failure, Ui};
use super::outputs::Claims;

/// `--out` is checked first (exit 1 before any work).
pub(crate) fn run(ui: &Ui, data: &Path, predictions: &Path, window: usize, out: &Path) -> CliResult {
    if window == 0 {
        return Err(Failure::Input("--window must be at least 1".into()));
    }
    let mut claims = Claims::new("sequence", &[predictions], Some(data));
    claims.file(out)?;
    let data = super::open_dataset(data)?;
    let preds = lib(Predictions::read(predictions, ParseOptions::default()))?;
    // The sequences the predictions name are the ones read.
    let mut named: Vec<String> =
        preds.poses.keys().filter_map(|id| id.split_once('/').map(|(s, _)| s.to_string())).collect();
    named.dedup();
    super::report_problems(ui, &data, &Selection::Sequences(named), false);
    let lines = lib(dataset_sequence_predictions(&data, &preds, window))?;
    writing(write_predictions(out, &lines))?;
    ui.note(format!(
        "{}: {} frames, window {window} → {}",
        predictions.display(),
        lines.len(),
        out.display()
    ));
    claims.finish()
}
