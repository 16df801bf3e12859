//! Plots and filter tables of `relocbench eval` (via `relocbench::analysis`).

use std::collections::HashMap;
use std::path::Path;

use relocbench::analysis::{self, Measure, MethodCurves};
use relocbench::eval::Report;

use super::common::{input, runtime, CliResult, Failure, Ui};

/// Bins per change-correlation panel.
const BINS: usize = 20;

/// Frame id → DCRE (`None` = no valid prediction or unavailable DCRE) of one method.
fn dcre_map(m: &relocbench::eval::MethodReport) -> HashMap<String, Option<f64>> {
    m.errors.iter().map(|e| (e.frame.clone(), e.dcre)).collect()
}

/// Writes `OUT/cumulative.{png,svg}` and, with a statistics file, `OUT/filters.{md,csv}` and
/// `OUT/change_correlation.{png,svg}`.
pub fn write(ui: &Ui, report: &Report, stats: Option<&Path>, out: &Path) -> CliResult {
    let curves: Vec<MethodCurves> = report
        .methods
        .iter()
        .map(|m| MethodCurves {
            name: m.summary.method.clone(),
            dcre: m.errors.iter().map(|e| e.dcre.unwrap_or(f64::NAN)).collect(),
            translation_m: m.errors.iter().map(|e| e.translation_m).collect(),
            rotation_deg: m.errors.iter().map(|e| e.rotation_deg).collect(),
            total_frames: report.frames,
        })
        .collect();
    std::fs::create_dir_all(out).map_err(|e| Failure::Runtime(format!("{}: {e}", out.display())))?;
    let files = runtime(analysis::plot_cumulative(&out.join("cumulative"), &curves))?;
    for f in files {
        ui.note(format!("wrote {}", f.display()));
    }
    let Some(stats) = stats else { return Ok(()) };
    let rows = input(analysis::read_stats(stats))?;
    let methods: Vec<(String, HashMap<String, Option<f64>>)> =
        report.methods.iter().map(|m| (m.summary.method.clone(), dcre_map(m))).collect();
    // Only the frames of the evaluated sequences.
    let rows: Vec<_> = rows
        .into_iter()
        .filter(|r| r.frame.split_once('/').is_some_and(|(s, _)| report.sequences.iter().any(|q| q == s)))
        .collect();
    if rows.is_empty() {
        ui.warn(format!("{}: no statistics for the evaluated sequences; no filter table", stats.display()));
        return Ok(());
    }
    let table = analysis::filter_table(&rows, &methods);
    let md = table.to_markdown();
    print!("\nE_f(0.15) per filter (supplementary Table 7, {} frames with statistics):\n{md}", rows.len());
    let write = |name: &str, text: &str| -> CliResult {
        let p = out.join(name);
        std::fs::write(&p, text).map_err(|e| Failure::Runtime(format!("{}: {e}", p.display())))
    };
    write("filters.md", &md)?;
    write("filters.csv", &table.to_csv())?;
    let bins: Vec<analysis::MethodBins> = methods
        .iter()
        .map(|(name, dcre)| {
            let per = Measure::CHANGE
                .iter()
                .map(|&m| (m, analysis::change_correlation(&rows, dcre, m, BINS)))
                .collect();
            (name.clone(), per)
        })
        .collect();
    let files = runtime(analysis::plot_change_correlation(&out.join("change_correlation"), &bins))?;
    for f in files {
        ui.note(format!("wrote {}", f.display()));
    }
    Ok(())
}
