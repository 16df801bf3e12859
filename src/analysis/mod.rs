//! Analysis under the evaluation tool: the per-frame statistics file and its filters (SPEC §8,
//! supplementary Tables 6/7), change-correlation data (paper Fig. 7), sequence-based
//! re-localization (SPEC §10) and plots (paper Figs. 6 and 7, SVG + PNG).
//!
//! Everything here is plain CPU code over plain inputs (rows, maps frame id → DCRE, pose lists),
//! independent of how the evaluation produced them.

pub mod filters;
pub mod plot;
pub mod sequence;
pub mod stats_file;

pub use filters::{
    change_correlation, filter_table, BinPoint, Constraint, Filter, FilterRow, FilterTable, Measure, FILTERS,
};
pub use plot::{plot_change_correlation, plot_cumulative, MethodBins, MethodCurves};
pub use sequence::{blend_poses, dataset_sequence_predictions, sequence_predictions, DualQuat};
pub use stats_file::{read_stats, write_stats, StatsRow};
