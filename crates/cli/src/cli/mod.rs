//! The subcommands of the `relocbench` binary.

pub(crate) mod common;
pub(crate) mod demo;
pub(crate) mod eval;
pub(crate) mod merge;
pub(crate) mod outputs;
pub(crate) mod protocols;
pub(crate) mod relocalize;
pub(crate) mod render;
pub(crate) mod sequence;
pub(crate) mod stats;
pub(crate) mod synth;
pub(crate) mod text;

use relocbench::dataset::Selection;
use relocbench::dataset::{Dataset, Split};

use common::{CliResult, Failure};

/// `--split train|val|test|SEQ…` → a selection.
pub(crate) fn selection(split: &[String]) -> CliResult<Selection> {
    match split {
        [one] if one == "train" => Ok(Selection::Split(Split::Train)),
        [one] if one == "val" => Ok(Selection::Split(Split::Val)),
        [one] if one == "test" => Ok(Selection::Split(Split::Test)),
        [] => Err(Failure::Input("--split needs a split name or sequence names".into())),
        seqs => {
            if let Some(bad) = seqs.iter().find(|s| ["train", "val", "test"].contains(&s.as_str())) {
                return Err(Failure::Input(format!(
                    "--split: `{bad}` is a split name; give either one split or sequence names"
                )));
            }
            Ok(Selection::Sequences(seqs.to_vec()))
        }
    }
}

/// Opens a dataset (an input error when it cannot be read). Its problems are for the command to
/// report with [`common::Ui::dataset_problems`], once it knows which sequences it needs.
pub(crate) fn open_dataset(root: &std::path::Path) -> CliResult<Dataset> {
    common::lib(Dataset::open(root))
}

/// The names of the sequences `selection` picks in `data` (names that are not in the dataset are
/// kept, so that their problems are still shown); with `references`, each one's scene reference
/// (training) sequence too.
pub(crate) fn needed_sequences(data: &Dataset, selection: &Selection, references: bool) -> Vec<String> {
    let mut names: Vec<String> = match selection {
        Selection::Split(s) => data.split(*s).iter().map(|q| q.name.clone()).collect(),
        Selection::Sequences(n) => n.clone(),
    };
    if references {
        let refs: Vec<String> =
            names.iter().filter_map(|n| data.reference_of(n)).map(|r| r.name.clone()).collect();
        names.extend(refs);
    }
    names
}

/// [`common::Ui::dataset_problems`] with the sequences of [`needed_sequences`].
pub(crate) fn report_problems(ui: &common::Ui, data: &Dataset, selection: &Selection, references: bool) {
    let needed = needed_sequences(data, selection, references);
    let needed: Vec<&str> = needed.iter().map(String::as_str).collect();
    ui.dataset_problems(data, &needed);
}
