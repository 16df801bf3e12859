//! `relocbench demo`.
use std::path::Path;

use super::common::{CliResult, Failure, Ui};

pub fn run(_ui: &Ui, _out: &Path) -> CliResult {
    Err(Failure::Runtime("WIP: demo needs the synth branch".into()))
}
