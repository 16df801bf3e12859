//! `relocbench sequence`: sequence-based predictions (SPEC §10).

use std::path::Path;

use relocbench::analysis;
use relocbench::dataset::{write_predictions, ParseOptions, Predictions};

use super::common::{input, runtime, CliResult, Failure, Ui};

pub fn run(ui: &Ui, data: &Path, predictions: &Path, window: usize, out: &Path) -> CliResult {
    if window == 0 {
        return Err(Failure::Input("--window must be at least 1".into()));
    }
    let data = super::open_dataset(ui, data)?;
    let preds = input(Predictions::read(predictions, ParseOptions::default()))?;
    let lines = sequence_lines(&data, &preds, window)?;
    runtime(write_predictions(out, &lines))?;
    ui.note(format!(
        "{}: {} frames, window {window} → {}",
        predictions.display(),
        lines.len(),
        out.display()
    ));
    Ok(())
}

/// The sequence-based predictions of every sequence that `preds` mentions, frame by frame in
/// order (the relative motion comes from the ground truth, SPEC §10).
pub fn sequence_lines(
    data: &relocbench::dataset::Dataset,
    preds: &Predictions,
    window: usize,
) -> CliResult<Vec<(String, Option<relocbench::Pose>)>> {
    let mut seqs: Vec<&str> =
        preds.poses.keys().filter_map(|id| id.split_once('/').map(|(s, _)| s)).collect();
    seqs.dedup();
    let mut out = Vec::new();
    for name in seqs {
        let Some(seq) = data.sequence(name) else {
            return Err(Failure::Input(format!(
                "{}: sequence {name} is not in the dataset",
                preds.path.display()
            )));
        };
        let gt = input(data.ground_truth(&[seq]))?;
        // In frame order (ids sort by index: frame-NNNNNN is zero-padded).
        let frames: Vec<(&String, &relocbench::Pose)> = gt.poses.iter().collect();
        let gt_poses: Vec<relocbench::Pose> = frames.iter().map(|(_, p)| **p).collect();
        let pred: Vec<Option<relocbench::Pose>> =
            frames.iter().map(|(id, _)| preds.poses.get(*id).copied().flatten()).collect();
        let blended = analysis::sequence_predictions(&gt_poses, &pred, window);
        out.extend(frames.iter().map(|(id, _)| (*id).clone()).zip(blended));
    }
    Ok(out)
}
