//! The tests that run the `relocbench` binary, one module per area (one test binary).

mod cli;
mod cli_pipeline;
mod golden_outputs;
mod hostile;
mod merge;
mod owned_outputs;
mod protocols;
mod report_browser;
mod soak;
