//! `relocbench merge`: joins per-sequence outputs of `stats` or `eval` into the bytes of one run
//! ([`relocbench::stats::merge_stats`], [`relocbench::stats::merge_errors`]; docs/scale.md).

use std::path::{Path, PathBuf};

use relocbench::stats::{merge_errors, merge_stats, write_stats};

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
/// `stats --split …` run), and the inputs must be the whole selection: a row of a frame that is not
/// a ground-truth frame of the selection, or a sequence of the selection with no row, is an input
/// error (frames missing inside a present sequence are warned about: `stats` skips a frame whose
/// depth has no valid pixel). Without them, in input order. `errors` takes neither (frame-id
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
            let order = match data {
                Some(d) => {
                    let selection = super::selection(split)?;
                    let data = super::open_dataset(d)?;
                    let seqs = lib(selection.sequences(&data))?;
                    check_complete(ui, &data, &seqs, inputs)?;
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
    claims.finish()
}

/// The completeness check of `merge --kind stats --data --split`: every row of every input is a
/// ground-truth frame of `seqs`, and every sequence of `seqs` with ground truth has rows.
fn check_complete(
    ui: &Ui,
    data: &relocbench::dataset::Dataset,
    seqs: &[&relocbench::dataset::Sequence],
    inputs: &[PathBuf],
) -> CliResult {
    use std::collections::{BTreeMap, HashSet};
    let gt = lib(data.ground_truth(seqs))?;
    let mut rows_of: BTreeMap<&str, usize> = BTreeMap::new();
    let mut seen: HashSet<String> = HashSet::new();
    for path in inputs {
        for row in lib(relocbench::stats::read_stats(path))? {
            if !gt.poses.contains_key(&row.frame) {
                return Err(Failure::Input(format!(
                    "{}: frame {} is not a ground-truth frame of the selection",
                    path.display(),
                    row.frame
                )));
            }
            seen.insert(row.frame);
        }
    }
    for id in gt.poses.keys() {
        let seq = id.split_once('/').map_or(id.as_str(), |(s, _)| s);
        *rows_of.entry(seq).or_default() += 0;
        if seen.contains(id) {
            *rows_of.entry(seq).or_default() += 1;
        }
    }
    let absent: Vec<&str> = rows_of.iter().filter(|(_, n)| **n == 0).map(|(s, _)| *s).collect();
    if !absent.is_empty() {
        return Err(Failure::Input(format!(
            "the inputs have no rows of {} sequence(s) of the selection ({}): a part is missing",
            absent.len(),
            absent.join(", ")
        )));
    }
    let missing = gt.poses.len() - seen.len();
    if missing > 0 {
        ui.warn(format!(
            "{missing} of the selection's {} ground-truth frames have no row in the inputs (stats skips a \
             frame whose depth has no valid pixel)",
            gt.poses.len()
        ));
    }
    Ok(())
}
