//! `relocbench merge`: joins per-sequence outputs of `stats` or `eval` into the bytes of one run
//! ([`relocbench::stats::merge_stats`], [`relocbench::stats::merge_errors`]; docs/scale.md).

use std::path::{Path, PathBuf};

use relocbench::stats::{merge_errors, merge_stats, write_stats};

use super::common::{check_out_file, lib, CliResult, Failure, Ui};

/// What the inputs are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum MergeKind {
    /// `stats.txt` files of `relocbench stats`.
    Stats,
    /// One method's `errors.txt` files of `relocbench eval`.
    Errors,
}

/// With `data` and `split`, the stats rows go in the selection's sequence order (the order of one
/// `stats --split …` run); without, in input order. `errors` needs neither (frame-id order).
pub(crate) fn run(
    ui: &Ui,
    kind: MergeKind,
    inputs: &[PathBuf],
    out: &Path,
    data: Option<&Path>,
    split: &[String],
) -> CliResult {
    check_out_file(out)?;
    let written = match kind {
        MergeKind::Stats => {
            let order = match data {
                Some(d) => {
                    let selection = super::selection(split)?;
                    let data = super::open_dataset(d)?;
                    let seqs = lib(selection.sequences(&data))?;
                    Some(seqs.iter().map(|s| s.name.clone()).collect::<Vec<_>>())
                }
                None if split.is_empty() => None,
                None => {
                    return Err(Failure::Input("--split needs --data (to know the sequences' order)".into()))
                }
            };
            let rows = lib(merge_stats(inputs, order.as_deref()))?;
            lib(write_stats(out, &rows))?;
            rows.len()
        }
        MergeKind::Errors => lib(merge_errors(inputs, out))?,
    };
    ui.note(format!("merged {} file(s): wrote {written} rows to {}", inputs.len(), out.display()));
    Ok(())
}
