//! Output of an evaluation: per-frame `errors.txt`, and the Table 3 summary as a text table,
//! Markdown, CSV and JSON.

use std::fmt::Write as _;
use std::path::Path;

use serde::ser::SerializeSeq;
use serde::{Serialize, Serializer};

use super::summary::{FrameError, ProblemCounts, Summary, TABLE3_COLUMNS};
use crate::error::Result;

/// How many examples of each problem kind a report lists.
pub(crate) const LISTED_EXAMPLES: usize = 5;

/// One kind of input problem: how often it occurred and the first few occurrences.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ProblemList {
    /// Number of occurrences.
    pub count: usize,
    /// The first `LISTED_EXAMPLES` occurrences, human-readable (`file:line: frame: message`).
    pub examples: Vec<String>,
}

impl ProblemList {
    /// Records one occurrence; `example` is called for the first few only.
    pub fn push(&mut self, example: impl FnOnce() -> String) {
        self.count += 1;
        if self.examples.len() < LISTED_EXAMPLES {
            self.examples.push(example());
        }
    }
}

/// The input problems of one method, by kind, with examples.
///
/// Serialised (in `summary.json`) as a list of `[kind, {count, examples}]` pairs in the order of
/// `MethodProblems::KINDS`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MethodProblems {
    /// Predicted frame ids that are not ground-truth frames of the selection (ignored).
    pub unknown_frames: ProblemList,
    /// Lines repeating an earlier frame (the later one was used).
    pub duplicates: ProblemList,
    /// Lines with NaN/infinite values or a zero quaternion ("no prediction").
    pub nan_predictions: ProblemList,
    /// Quaternions with `|‖q‖ − 1| > 1e-3` (normalised and used).
    pub non_unit_quaternions: ProblemList,
    /// Malformed lines skipped in lenient mode.
    pub skipped_lines: ProblemList,
    /// Predicted frames whose depth was missing or had no valid pixel (DCRE unavailable).
    pub missing_depth: ProblemList,
}

impl MethodProblems {
    /// The kinds, in report order (the keys of `summary.json` and `summary.csv`).
    pub(crate) const KINDS: [&'static str; 6] = [
        "unknown_frames",
        "duplicates",
        "nan_predictions",
        "non_unit_quaternions",
        "skipped_lines",
        "missing_depth",
    ];

    /// `(kind, list)` in the order of [`MethodProblems::KINDS`].
    pub(crate) fn by_kind(&self) -> [(&'static str, &ProblemList); 6] {
        let k = Self::KINDS;
        [
            (k[0], &self.unknown_frames),
            (k[1], &self.duplicates),
            (k[2], &self.nan_predictions),
            (k[3], &self.non_unit_quaternions),
            (k[4], &self.skipped_lines),
            (k[5], &self.missing_depth),
        ]
    }

    /// The counts alone (as the summary carries them: [`crate::eval::Summary::problems`]).
    pub(crate) fn counts(&self) -> ProblemCounts {
        ProblemCounts {
            unknown_frames: self.unknown_frames.count,
            duplicates: self.duplicates.count,
            nan_predictions: self.nan_predictions.count,
            non_unit_quaternions: self.non_unit_quaternions.count,
            skipped_lines: self.skipped_lines.count,
            missing_depth: self.missing_depth.count,
        }
    }
}

impl Serialize for MethodProblems {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        let mut seq = serializer.serialize_seq(Some(Self::KINDS.len()))?;
        for kind in self.by_kind() {
            seq.serialize_element(&kind)?;
        }
        seq.end()
    }
}

/// Problems of the dataset side of an evaluation (not of one method).
///
/// Serialised (in `summary.json`) as the list of `DatasetProblems::lines`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct DatasetProblems {
    /// Listed frames without a ground-truth pose (not evaluated); the examples are frame ids.
    pub no_ground_truth: ProblemList,
    /// Failed predicted frames of sequences with moved objects whose instance ids could not be
    /// read or rendered (no `Obj.` for them); examples are `frame: no instance ids for Obj.: why`.
    pub no_instance_ids: ProblemList,
    /// Methods whose file stem could not be their folder in `--out` (it would escape it, collide
    /// with the report's files, or repeat another method's name) and were renamed; examples are
    /// `file: method name "..": …; written as "method-.."`.
    pub renamed_methods: ProblemList,
    /// Rows of the statistics file (`eval --stats`) for frames that are not evaluated
    /// ground-truth frames, left out of Table 7 and Fig. 7; examples are `file: frame`.
    pub stats_rows_left_out: ProblemList,
    /// Evaluated frames without a row in the statistics file (not in Table 7 and Fig. 7);
    /// examples are `file: frame`.
    pub frames_without_stats: ProblemList,
}

impl DatasetProblems {
    /// One human-readable line per kind that occurred.
    pub(crate) fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.no_ground_truth.count > 0 {
            out.push(format!(
                "{} frame(s) have no ground-truth pose and are not evaluated (first: {})",
                self.no_ground_truth.count,
                self.no_ground_truth.examples.join(", ")
            ));
        }
        if self.no_instance_ids.count > 0 {
            out.push(format!(
                "{} frame(s) without instance ids for Obj. (first: {})",
                self.no_instance_ids.count,
                self.no_instance_ids.examples.join("; ")
            ));
        }
        if self.renamed_methods.count > 0 {
            out.push(format!(
                "{} method(s) renamed (first: {})",
                self.renamed_methods.count,
                self.renamed_methods.examples.join("; ")
            ));
        }
        if self.stats_rows_left_out.count > 0 {
            out.push(format!(
                "{} statistics row(s) for frames that are not evaluated, left out of Table 7 (first: {})",
                self.stats_rows_left_out.count,
                self.stats_rows_left_out.examples.join("; ")
            ));
        }
        if self.frames_without_stats.count > 0 {
            out.push(format!(
                "{} evaluated frame(s) without a statistics row, not in Table 7 (first: {})",
                self.frames_without_stats.count,
                self.frames_without_stats.examples.join("; ")
            ));
        }
        out
    }
}

impl Serialize for DatasetProblems {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        self.lines().serialize(serializer)
    }
}

/// The evaluation of one method.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodReport {
    /// Table 3 summary (with the problem counts).
    pub summary: Summary,
    /// Per predicted frame errors, in frame-id order (the contents of `errors.txt`).
    pub errors: Vec<FrameError>,
    /// Input problems by kind, with examples.
    pub problems: MethodProblems,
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
    /// The DCRE implementation that scored ([`crate::eval::EvalOptions::dcre_backend`]); not
    /// written to `summary.json`.
    #[serde(skip)]
    pub dcre_backend: crate::measures::DcreBackend,
    /// Dataset-level problems (frames without ground truth, missing instance ids).
    pub dataset_problems: DatasetProblems,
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
    pub(crate) fn errors_text(&self) -> String {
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
    pub(crate) fn table_markdown(&self) -> String {
        let mut s = format!("| method | {} |\n", TABLE3_COLUMNS.join(" | "));
        let _ = writeln!(s, "|---{}|", "|---:".repeat(TABLE3_COLUMNS.len()));
        for m in &self.methods {
            let _ = writeln!(s, "| {} | {} |", m.summary.method, m.summary.row().join(" | "));
        }
        s
    }

    /// The summaries as CSV: a header with the Table 3 columns (medians split into two columns),
    /// full-precision values, then the frame and problem counts. Empty cells for undefined values.
    pub(crate) fn table_csv(&self) -> String {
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
        ];
        // The problem columns are the problem kinds, in their one listed order.
        let mut s =
            header.iter().chain(MethodProblems::KINDS.iter()).copied().collect::<Vec<_>>().join(",") + "\n";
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
        for p in self.dataset_problems.lines() {
            let _ = writeln!(s, "dataset: {p}");
        }
        for m in &self.methods {
            for (kind, list) in m.problems.by_kind() {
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

    /// Writes the text outputs: `OUT/<method>/errors.txt`, `OUT/<method>/summary.json`,
    /// `OUT/summary.md`, `OUT/summary.csv`, `OUT/summary.json` (the whole report without per-frame
    /// errors) and `OUT/problems.txt`. [`Report::write_to`] writes these and the plots.
    ///
    /// Each file is written atomically (complete or absent). Errors: [`Error::Output`] naming the
    /// file or folder that could not be written.
    pub(crate) fn write_text_files(&self, out: &Path) -> Result<()> {
        let write = |path: &Path, text: &str| crate::atomic_write::write_atomic_bytes(path, text.as_bytes());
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
