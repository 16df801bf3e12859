//! Everything `relocbench eval` writes, as library calls: the text files of
//! [`Report::write_text_files`], the cumulative plots, and — with a per-frame statistics file —
//! the filter table (supplementary Table 7) and the change-correlation plots (Fig. 7).
//!
//! The plots need the `plot` feature; without it [`Report::write_to`] writes every text output and
//! no plot.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::report::{MethodReport, Report};
use crate::analysis::{self, FilterTable, StatsRow};
#[cfg(feature = "plot")]
use crate::analysis::{Measure, MethodCurves};
#[cfg(feature = "plot")]
use crate::error::Error;
use crate::error::Result;

/// Bins per change-correlation panel.
#[cfg(feature = "plot")]
const BINS: usize = 20;

/// What [`Report::write_to`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The plot files (PNG and SVG), in the order they were written.
    pub plots: Vec<PathBuf>,
    /// The filter table (written as `filters.md` and `filters.csv`), when statistics were given
    /// and some of their frames belong to the evaluated sequences.
    pub filters: Option<FilterTable>,
    /// Rows of the statistics that belong to the evaluated sequences (0 without statistics).
    pub stats_frames: usize,
}

/// Frame id → DCRE (`None` = no valid prediction or unavailable DCRE) of one method.
fn dcre_map(m: &MethodReport) -> HashMap<String, Option<f64>> {
    m.errors.iter().map(|e| (e.frame.clone(), e.dcre)).collect()
}

/// The plot writers report a failed write as [`Error::Io`]; here every path is an output.
#[cfg(feature = "plot")]
fn as_output(e: Error) -> Error {
    match e {
        Error::Io { path, source } => Error::Output { path, source },
        other => other,
    }
}

impl Report {
    /// Writes every output of `relocbench eval` into `out`: the text files of
    /// `Report::write_text_files`, `cumulative.{png,svg}`, and, when `stats` (rows of a
    /// `stats.txt`, see `analysis::read_stats`) has frames of the evaluated sequences,
    /// `filters.{md,csv}` and `change_correlation.{png,svg}`. Without the `plot` feature it writes
    /// the same text files and no plot ([`Written::plots`] is empty).
    ///
    /// Errors: [`Error::Output`] naming what could not be written.
    pub fn write_to(&self, out: &Path, stats: Option<&[StatsRow]>) -> Result<Written> {
        self.write_text_files(out)?;
        #[cfg(feature = "plot")]
        let plots = self.write_cumulative(out)?;
        #[cfg(not(feature = "plot"))]
        let plots = Vec::new();
        let mut written = Written { plots, filters: None, stats_frames: 0 };
        let Some(stats) = stats else { return Ok(written) };
        // Only the frames of the evaluated sequences.
        let rows: Vec<StatsRow> = stats
            .iter()
            .filter(|r| r.frame.split_once('/').is_some_and(|(s, _)| self.sequences.iter().any(|q| q == s)))
            .cloned()
            .collect();
        written.stats_frames = rows.len();
        if rows.is_empty() {
            return Ok(written);
        }
        let methods: Vec<(String, HashMap<String, Option<f64>>)> =
            self.methods.iter().map(|m| (m.summary.method.clone(), dcre_map(m))).collect();
        let table = analysis::filter_table(&rows, &methods);
        for (name, text) in [("filters.md", table.to_markdown()), ("filters.csv", table.to_csv())] {
            crate::atomic_write::write_atomic_bytes(&out.join(name), text.as_bytes())?;
        }
        written.filters = Some(table);
        #[cfg(feature = "plot")]
        written.plots.extend(Self::write_change_correlation(out, &rows, &methods)?);
        Ok(written)
    }

    /// `OUT/change_correlation.{png,svg}`: Fig. 7 of every method.
    #[cfg(feature = "plot")]
    fn write_change_correlation(
        out: &Path,
        rows: &[StatsRow],
        methods: &[(String, HashMap<String, Option<f64>>)],
    ) -> Result<Vec<PathBuf>> {
        let bins: Vec<analysis::MethodBins> = methods
            .iter()
            .map(|(name, dcre)| {
                let per = Measure::CHANGE
                    .iter()
                    .map(|&m| (m, analysis::change_correlation(rows, dcre, m, BINS)))
                    .collect();
                (name.clone(), per)
            })
            .collect();
        analysis::plot_change_correlation(&out.join("change_correlation"), &bins).map_err(as_output)
    }

    /// `OUT/cumulative.{png,svg}`: the cumulative error curves of every method.
    #[cfg(feature = "plot")]
    fn write_cumulative(&self, out: &Path) -> Result<Vec<PathBuf>> {
        let curves: Vec<MethodCurves> = self
            .methods
            .iter()
            .map(|m| MethodCurves {
                name: m.summary.method.clone(),
                dcre: m.errors.iter().map(|e| e.dcre.unwrap_or(f64::NAN)).collect(),
                translation_m: m.errors.iter().map(|e| e.translation_m).collect(),
                rotation_deg: m.errors.iter().map(|e| e.rotation_deg).collect(),
                total_frames: self.frames,
            })
            .collect();
        std::fs::create_dir_all(out).map_err(|e| Error::output(out, e))?;
        analysis::plot_cumulative(&out.join("cumulative"), &curves).map_err(as_output)
    }
}
