//! `relocbench sequence`.
use std::path::Path;

use super::common::{CliResult, Failure, Ui};

pub fn run(_ui: &Ui, _data: &Path, _p: &Path, _w: usize, _out: &Path) -> CliResult {
    Err(Failure::Runtime("WIP: sequence needs the analysis branch".into()))
}
