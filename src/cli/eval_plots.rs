//! Plots and filter tables of `relocbench eval`.
use std::path::Path;

use relocbench::eval::Report;

use super::common::{CliResult, Ui};

pub fn write(_ui: &Ui, _report: &Report, _stats: Option<&Path>, _out: &Path) -> CliResult {
    Ok(())
}
