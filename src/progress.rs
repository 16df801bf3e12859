//! Progress reporting for long runs (evaluation, statistics, rendering many views, generation).

/// Progress reporting for long runs (the CLI shows a progress bar). `()` reports nothing.
pub trait Progress: Sync {
    /// A stage with `total` steps begins.
    fn start(&self, _stage: &str, _total: u64) {}
    /// `n` more steps are done.
    fn advance(&self, _n: u64) {}
    /// The stage is done.
    fn finish(&self) {}
}

impl Progress for () {}
