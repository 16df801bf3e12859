//! The subcommands of the `relocbench` binary.

pub mod common;
pub mod demo;
pub mod eval;
pub mod render;
pub mod sequence;
pub mod stats;
pub mod synth;

use relocbench::dataset::{Dataset, Split};
use relocbench::eval::Selection;

use common::{CliResult, Failure};

/// `--split train|val|test|SEQ…` → a selection.
pub fn selection(split: &[String]) -> CliResult<Selection> {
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

/// Opens a dataset (an input error when it cannot be read) and warns about its problems.
pub fn open_dataset(ui: &common::Ui, root: &std::path::Path) -> CliResult<Dataset> {
    let data = common::input(Dataset::open(root))?;
    for p in data.problems() {
        ui.warn(format!("dataset: {p}"));
    }
    Ok(data)
}
