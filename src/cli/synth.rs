//! `relocbench synth`.
use std::path::Path;

use super::common::{CliResult, Failure, Ui};

pub fn run(_ui: &Ui, _out: &Path, _seed: u64, _size: u8, _frames: Option<usize>) -> CliResult {
    Err(Failure::Runtime("WIP: synth needs the synth branch".into()))
}
