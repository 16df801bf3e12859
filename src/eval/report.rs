//! Output of an evaluation: per-frame `errors.txt`, and the Table 3 summary as a text table,
//! Markdown, CSV and JSON.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::summary::{FrameError, Summary, TABLE3_COLUMNS};
use crate::error::{Error, Result};

/// How many examples of each problem kind a report lists.
pub const LISTED_EXAMPLES: usize = 5;

/// One kind of input problem: how often it occurred and the first few occurrences.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ProblemList {
    /// Number of occurrences.
    pub count: usize,
    /// The first [`LISTED_EXAMPLES`] occurrences, human-readable (`file:line: frame: message`).
    pub examples: Vec<String>,
}

impl ProblemList {
    /// Records one occurrence.
    pub fn push(&mut self, example: impl FnOnce() -> String) {
        self.count += 1;
        if self.examples.len() < LISTED_EXAMPLES {
            self.examples.push(example());
        }
    }
}

/// The evaluation of one method.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodReport {
    /// Table 3 summary (with the problem counts).
    pub summary: Summary,
    /// Per predicted frame errors, in frame-id order (the contents of `errors.txt`).
    pub errors: Vec<FrameError>,
    /// Input problems by kind, with examples: `unknown_frames`, `duplicates`, `nan_predictions`,
    /// `non_unit_quaternions`, `skipped_lines`, `missing_depth`.
    pub problems: Vec<(String, ProblemList)>,
}

/// The result of [`crate::eval::Evaluation::run`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The sequences evaluated.
    pub sequences: Vec<String>,
    /// `p`: ground-truth frames of the selection.
    pub frames: usize,
    /// Whether `Obj.` was computed (the dataset has object motions for some evaluated sequence).
    pub with_objects: bool,
    /// How depth was obtained (`png`, `render`, `png+render`).
    pub depth_source: String,
    /// Dataset-level problems (frames without ground truth, dataset reader warnings).
    pub dataset_problems: Vec<String>,
    /// One entry per method, in input order.
    pub methods: Vec<MethodReport>,
}

fn fmt_err(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.6}")
    } else {
        "nan".into()
    }
}

impl MethodReport {
    /// `errors.txt` text: `seqXX_YY/frame-NNNNNN trans_err rot_err DCRE` per predicted frame
    /// (metres, degrees, fraction of the diagonal). An unavailable DCRE is written as `nan`.
    pub fn errors_text(&self) -> String {
        let mut s = String::with_capacity(self.errors.len() * 48);
        for e in &self.errors {
            let _ = writeln!(
                s,
                "{} {} {} {}",
                e.frame,
                fmt_err(e.translation_m),
                fmt_err(e.rotation_deg),
                e.dcre.map_or("nan".into(), fmt_err)
            );
        }
        s
    }
}

impl Report {
    /// The summaries, in method order.
    pub fn summaries(&self) -> Vec<&Summary> {
        self.methods.iter().map(|m| &m.summary).collect()
    }

    /// The Table 3 rows as an aligned plain-text table (method column first).
    pub fn table_text(&self) -> String {
        let mut rows: Vec<Vec<String>> = vec![std::iter::once("method".to_string())
            .chain(TABLE3_COLUMNS.iter().map(|c| c.to_string()))
            .collect()];
        for m in &self.methods {
            rows.push(std::iter::once(m.summary.method.clone()).chain(m.summary.row()).collect());
        }
        let ncol = rows[0].len();
        let widths: Vec<usize> =
            (0..ncol).map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0)).collect();
        let mut s = String::new();
        for (i, r) in rows.iter().enumerate() {
            let cells: Vec<String> = r
                .iter()
                .enumerate()
                .map(|(c, v)| {
                    let pad = widths[c] - v.chars().count();
                    if c == 0 {
                        format!("{v}{}", " ".repeat(pad))
                    } else {
                        format!("{}{v}", " ".repeat(pad))
                    }
                })
                .collect();
            let _ = writeln!(s, "{}", cells.join("  ").trim_end());
            if i == 0 {
                let total = widths.iter().sum::<usize>() + 2 * (ncol - 1);
                let _ = writeln!(s, "{}", "-".repeat(total));
            }
        }
        s
    }

    /// The Table 3 rows as a Markdown table.
    pub fn table_markdown(&self) -> String {
        let mut s = format!("| method | {} |\n", TABLE3_COLUMNS.join(" | "));
        let _ = writeln!(s, "|---{}|", "|---:".repeat(TABLE3_COLUMNS.len()));
        for m in &self.methods {
            let _ = writeln!(s, "| {} | {} |", m.summary.method, m.summary.row().join(" | "));
        }
        s
    }

    /// The summaries as CSV: a header with the Table 3 columns (medians split into two columns),
    /// full-precision values, then the frame and problem counts. Empty cells for undefined values.
    pub fn table_csv(&self) -> String {
        let header = [
            "method",
            "E_a(0.05m;5deg)",
            "median_dt_m",
            "median_dtheta_deg",
            "E_f(0.05)",
            "E_f(0.15)",
            "N/A",
            "Ebar_a(0.5m;25deg)",
            "Ebar_f(0.5)",
            "Obj.",
            "frames",
            "predicted",
            "failed",
            "object_relocalized",
            "unknown_frames",
            "duplicates",
            "nan_predictions",
            "non_unit_quaternions",
            "skipped_lines",
            "missing_depth",
        ];
        let mut s = header.join(",") + "\n";
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
        for m in &self.methods {
            let x = &m.summary;
            let p = &x.problems;
            let method = if x.method.contains([',', '"']) {
                format!("\"{}\"", x.method.replace('"', "\"\""))
            } else {
                x.method.clone()
            };
            let cells = [
                method,
                x.e_a.to_string(),
                opt(x.median_translation_m),
                opt(x.median_rotation_deg),
                x.e_f_005.to_string(),
                x.e_f_015.to_string(),
                x.na.to_string(),
                x.outliers_a.to_string(),
                x.outliers_f.to_string(),
                opt(x.obj),
                x.frames.to_string(),
                x.predicted.to_string(),
                x.failed.to_string(),
                x.object_relocalized.to_string(),
                p.unknown_frames.to_string(),
                p.duplicates.to_string(),
                p.nan_predictions.to_string(),
                p.non_unit_quaternions.to_string(),
                p.skipped_lines.to_string(),
                p.missing_depth.to_string(),
            ];
            let _ = writeln!(s, "{}", cells.join(","));
        }
        s
    }

    /// Human-readable problem report: counts and the first few occurrences, per method.
    pub fn problems_text(&self) -> String {
        let mut s = String::new();
        for p in &self.dataset_problems {
            let _ = writeln!(s, "dataset: {p}");
        }
        for m in &self.methods {
            for (kind, list) in &m.problems {
                if list.count == 0 {
                    continue;
                }
                let _ = writeln!(s, "{}: {} {}", m.summary.method, list.count, kind.replace('_', " "));
                for e in &list.examples {
                    let _ = writeln!(s, "    {e}");
                }
                if list.count > list.examples.len() {
                    let _ = writeln!(s, "    … and {} more", list.count - list.examples.len());
                }
            }
        }
        s
    }

    /// Writes `OUT/<method>/errors.txt`, `OUT/<method>/summary.json`, `OUT/summary.md`,
    /// `OUT/summary.csv`, `OUT/summary.json` (the whole report without per-frame errors) and
    /// `OUT/problems.txt`.
    pub fn write(&self, out: &Path) -> Result<()> {
        let write = |path: &Path, text: &str| -> Result<()> {
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
            }
            std::fs::write(path, text).map_err(|e| Error::io(path, e))
        };
        for m in &self.methods {
            let dir = out.join(&m.summary.method);
            write(&dir.join("errors.txt"), &m.errors_text())?;
            let json = serde_json::to_string_pretty(&serde_json::json!({
                "summary": &m.summary,
                "problems": &m.problems,
            }))
            .expect("summary serialises");
            write(&dir.join("summary.json"), &json)?;
        }
        write(&out.join("summary.md"), &self.table_markdown())?;
        write(&out.join("summary.csv"), &self.table_csv())?;
        let json = serde_json::to_string_pretty(&serde_json::json!({
            "sequences": &self.sequences,
            "frames": self.frames,
            "with_objects": self.with_objects,
            "depth_source": &self.depth_source,
            "dataset_problems": &self.dataset_problems,
            "methods": self.methods.iter().map(|m| serde_json::json!({
                "summary": &m.summary, "problems": &m.problems })).collect::<Vec<_>>(),
        }))
        .expect("report serialises");
        write(&out.join("summary.json"), &json)?;
        write(&out.join("problems.txt"), &self.problems_text())?;
        Ok(())
    }
}
