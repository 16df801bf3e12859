//! `relocbench merge`: joins per-sequence outputs of `stats` or `eval` into the bytes of one run
//! ([`relocbench::stats::merge_stats`], [`relocbench::stats::merge_errors`]; docs/scale.md).

use std::path::{Path, PathBuf};

use relocbench::stats::{merge_errors, merge_stats, merge_stats_complete, write_stats};

use super::common::{lib, CliResult, Failure, Ui};
use super::outputs::Claims;

/// What the inputs are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum MergeKind {
    /// `stats.txt` files of `relocbench stats`.
    Stats,
    /// One method's `errors.txt` files of `relocbench eval`.
    Errors,
}

/// With `data` and `split`, the stats rows go in the selection's sequence order (the order of one
/// `stats --split …` run), and the inputs must be the whole selection
/// ([`relocbench::stats::merge_stats_complete`]): a row of a frame that is not a ground-truth frame
/// of the selection, a sequence of the selection with no row, or a frame without a row whose depth
/// has valid pixels (`stats` skips only a frame without one) is an input error. Without them, in
/// input order. `errors` takes neither (frame-id
/// order), and refuses them rather than ignore them.
pub(crate) fn run(
    ui: &Ui,
    kind: MergeKind,
    inputs: &[PathBuf],
    out: &Path,
    data: Option<&Path>,
    split: &[String],
) -> CliResult {
    if kind == MergeKind::Errors && (data.is_some() || !split.is_empty()) {
        return Err(Failure::Input(
            "--data and --split are for --kind stats (errors.txt lines are merged in frame-id order)".into(),
        ));
    }
    let input_paths: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    let mut claims = Claims::new("merge", &input_paths, data);
    claims.file(out)?;
    let written = match kind {
        MergeKind::Stats => {
            let rows = match data {
                Some(d) => {
                    let selection = super::selection(split)?;
                    let data = super::open_dataset(d)?;
                    let seqs = lib(selection.sequences(&data))?;
                    lib(merge_stats_complete(inputs, &data, &seqs))?
                }
                None if split.is_empty() => lib(merge_stats(inputs, None))?,
                None => {
                    return Err(Failure::Input("--split needs --data (to know the sequences' order)".into()))
                }
            };
            lib(write_stats(out, &rows))?;
            rows.len()
        }
        MergeKind::Errors => lib(merge_errors(inputs, out))?,
    };
    ui.note(format!("merged {} file(s): wrote {written} rows to {}", inputs.len(), out.display()));
    claims.finish()
}
