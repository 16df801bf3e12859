//! Analysis under the evaluation tool: the filters of the per-frame statistics (docs/measures.md#filters (§8),
//! supplementary Tables 6/7), change-correlation data (paper Fig. 7), sequence-based
//! re-localization (docs/measures.md#sequence (§10)) and plots (paper Figs. 6 and 7, SVG + PNG).
//!
//! Everything here is plain CPU code over plain inputs (rows of [`crate::stats`], maps frame id →
//! DCRE, pose lists), independent of how the evaluation produced them. The front doors:
//!
//! - Table 7: [`filter_table`] → [`FilterTable`] (its `Display` is the Markdown table);
//! - Fig. 7 data: [`change_correlation`] of a [`Measure`] → [`BinPoint`]s;
//! - Fig. 6: `plot_cumulative` of `MethodCurves` (both figures are drawn by
//!   [`crate::eval::Report::write_to`]; the plots need the `plot` feature);
//! - docs/measures.md#sequence (§10): [`dataset_sequence_predictions`] (a dataset and a prediction file),
//!   [`sequence_predictions`] (one sequence's poses) and [`blend_poses`] (the dual-quaternion blend).
//!
//! Every file written here goes through the crate's atomic writer: complete or absent.

#[cfg(feature = "plot")]
mod canvas;
#[cfg(test)]
mod departures;
pub(crate) mod filters;
#[cfg(feature = "plot")]
mod plot;
#[cfg(all(test, feature = "plot"))]
mod plot_tests;
#[cfg(feature = "plot")]
mod protocol_plots;
pub(crate) mod sequence;
#[cfg(test)]
mod tests;

pub use self::{
    filters::{change_correlation, filter_table, BinPoint, FilterTable, Measure},
    sequence::{blend_poses, dataset_sequence_predictions, sequence_predictions},
};

#[cfg(feature = "plot")]
pub use self::plot::{plot_cumulative, MethodCurves};
#[cfg(feature = "plot")]
pub use self::protocol_plots::{cumulative_curve, plot_panels, precision_recall_steps, CurvePanel};
pub(crate) use crate::stats::StatsRow;
#[cfg(feature = "plot")]
pub(crate) use plot::{plot_change_correlation, MethodBins};
