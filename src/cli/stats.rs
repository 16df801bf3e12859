//! `relocbench stats`.
use std::path::Path;

use super::common::{CliResult, Failure, Ui};

pub fn run(_ui: &Ui, _data: &Path, _split: &[String], _out: &Path, _approx: bool) -> CliResult {
    Err(Failure::Runtime("WIP: stats needs the measures and analysis branches".into()))
}
