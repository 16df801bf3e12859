//! The protocols' tables, printed with each public tool's digits, and the files they go to
//! (`<stem>.md`, `<stem>.csv`, `<stem>.json`, with `latex` `<stem>.tex`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{MethodScores, ProtocolOptions, HLOC_THRESHOLDS_DEG, HLOC_THRESHOLDS_M};
use crate::error::Result;

/// One protocol's table: a row per method and scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// The protocol's name (`pgt`, `ace`, …).
    pub protocol: &'static str,
    /// A title naming the public evaluator.
    pub title: String,
    /// Column names (with units).
    pub columns: Vec<String>,
    /// Decimals of each column as the public tool prints it (`None`: shortest round-trip).
    pub digits: Vec<Option<usize>>,
    /// `(method, scene, values)`; `None` = not available.
    pub rows: Vec<(String, String, Vec<Option<f64>>)>,
}

impl Table {
    fn new(protocol: &'static str, title: &str, columns: &[(&str, Option<usize>)]) -> Table {
        Table {
            protocol,
            title: title.to_string(),
            columns: columns.iter().map(|c| c.0.to_string()).collect(),
            digits: columns.iter().map(|c| c.1).collect(),
            rows: Vec::new(),
        }
    }

    /// Column `k`'s text of `v`, with the public tool's digits (`n/a` for `None`).
    pub fn cell(&self, k: usize, v: Option<f64>) -> String {
        match (v, self.digits[k]) {
            (None, _) => "n/a".into(),
            (Some(v), Some(d)) => format!("{v:.d$}"),
            (Some(v), None) => format!("{v}"),
        }
    }

    /// The table as Markdown.
    pub fn markdown(&self) -> String {
        let mut s = format!("## {}\n\n| method | scene |", self.title);
        for c in &self.columns {
            write!(s, " {c} |").expect("string");
        }
        s.push_str("\n|---|---|");
        s.push_str(&"---:|".repeat(self.columns.len()));
        s.push('\n');
        for (method, scene, values) in &self.rows {
            write!(s, "| {method} | {scene} |").expect("string");
            for (k, v) in values.iter().enumerate() {
                write!(s, " {} |", self.cell(k, *v)).expect("string");
            }
            s.push('\n');
        }
        s
    }

    /// The table as a LaTeX `tabular` (booktabs rules).
    pub fn latex(&self) -> String {
        let esc = |s: &str| {
            s.replace('\\', "\\textbackslash{}")
                .replace('&', "\\&")
                .replace('%', "\\%")
                .replace('_', "\\_")
                .replace('#', "\\#")
                .replace('°', "$^\\circ$")
        };
        let mut s = format!(
            "% {}\n\\begin{{tabular}}{{ll{}}}\n\\toprule\n",
            esc(&self.title),
            "r".repeat(self.columns.len())
        );
        s.push_str("Method & Scene");
        for c in &self.columns {
            write!(s, " & {}", esc(c)).expect("string");
        }
        s.push_str(" \\\\\n\\midrule\n");
        for (method, scene, values) in &self.rows {
            write!(s, "{} & {}", esc(method), esc(scene)).expect("string");
            for (k, v) in values.iter().enumerate() {
                write!(s, " & {}", esc(&self.cell(k, *v))).expect("string");
            }
            s.push_str(" \\\\\n");
        }
        s.push_str("\\bottomrule\n\\end{tabular}\n");
        s
    }
}

/// The tables of `scores`, one per protocol present, in the order pgt, ace, hloc, mapfree, ltvl.
pub fn tables(scores: &[MethodScores], options: &ProtocolOptions) -> Vec<Table> {
    let mut out = Vec::new();
    let all = options.median_all;
    if scores.iter().any(|m| m.pgt.is_some()) {
        let first = scores.iter().find_map(|m| m.pgt.as_ref()).expect("one");
        let (threshold, error) = (first.threshold, first.error);
        let dcre = error != super::PgtError::Pose;
        let recall = match error {
            super::PgtError::Pose => "recall max(°, cm) < threshold (%)",
            super::PgtError::DcreMax => "recall DCRE max (px) < threshold (%)",
            super::PgtError::DcreMean => "recall DCRE mean (px) < threshold (%)",
        };
        let mut cols = vec![("frames", Some(0)), ("missing", Some(0)), (recall, Some(1))];
        if dcre {
            cols.push(("no depth", Some(0)));
        }
        if all {
            cols.push(("median-all error", Some(2)));
        }
        let mut t = Table::new(
            "pgt",
            &format!(
                "pgt (visloc_pseudo_gt_limitations evaluate_estimates.py, error {}, threshold {threshold})",
                error.name()
            ),
            &cols,
        );
        for m in scores {
            let Some(p) = &m.pgt else { continue };
            for s in &p.scenes {
                let mut v = vec![Some(s.frames as f64), Some(s.missing as f64), Some(s.recall * 100.0)];
                if dcre {
                    v.push(Some(s.no_depth as f64));
                }
                if all {
                    v.push(s.median_all_error);
                }
                t.rows.push((m.method.clone(), s.scene.clone(), v));
            }
            let mut v = vec![None, None, Some(p.mean_recall * 100.0)];
            if dcre {
                v.push(None);
            }
            if all {
                v.push(None);
            }
            t.rows.push((m.method.clone(), "Average".into(), v));
        }
        out.push(t);
    }
    if scores.iter().any(|m| m.ace.is_some()) {
        let mut cols = vec![
            ("10cm/5deg (%)", Some(1)),
            ("5cm/5deg (%)", Some(1)),
            ("2cm/2deg (%)", Some(1)),
            ("1cm/1deg (%)", Some(1)),
            ("median rot (°)", Some(1)),
            ("median trans (cm)", Some(1)),
            ("missing", Some(0)),
        ];
        if all {
            cols.push(("median-all rot (°)", Some(1)));
            cols.push(("median-all trans (cm)", Some(1)));
        }
        let mut t = Table::new("ace", "ace (ACE test_ace.py, DSAC* test.py)", &cols);
        for m in scores {
            let Some(a) = &m.ace else { continue };
            for s in a.scenes.iter().chain([&a.mean]) {
                let mut v: Vec<Option<f64>> = s.accuracy.iter().map(|x| Some(*x)).collect();
                v.extend([
                    Some(s.median_rotation_deg),
                    Some(s.median_translation_cm),
                    Some(s.missing as f64),
                ]);
                if all {
                    v.push(s.median_all.map(|m| m.0));
                    v.push(s.median_all.map(|m| m.1));
                }
                t.rows.push((m.method.clone(), s.scene.clone(), v));
            }
        }
        out.push(t);
    }
    if scores.iter().any(|m| m.hloc.is_some()) {
        let ladder: Vec<String> = HLOC_THRESHOLDS_M
            .iter()
            .zip(HLOC_THRESHOLDS_DEG)
            .map(|(t, r)| format!("{:.0}cm, {r:.0}deg (%)", t * 100.0))
            .collect();
        let mut cols: Vec<(&str, Option<usize>)> =
            vec![("median t (m)", Some(3)), ("median R (deg)", Some(3))];
        cols.extend(ladder.iter().map(|l| (l.as_str(), Some(2))));
        cols.push(("localized", Some(0)));
        cols.push(("frames", Some(0)));
        if all {
            cols.push(("median-all t (m)", Some(3)));
            cols.push(("median-all R (deg)", Some(3)));
        }
        let only = scores.iter().find_map(|m| m.hloc.as_ref()).is_some_and(|h| h.only_localized);
        let title = format!(
            "hloc (Hierarchical-Localization pipelines evaluate{})",
            if only { ", only_localized" } else { "" }
        );
        let mut t = Table::new("hloc", &title, &cols);
        for m in scores {
            let Some(h) = &m.hloc else { continue };
            for s in &h.scenes {
                let mut v = vec![Some(s.median_translation_m), Some(s.median_rotation_deg)];
                v.extend(s.recall.iter().map(|x| Some(*x)));
                v.extend([Some(s.localized as f64), Some(s.frames as f64)]);
                if all {
                    v.push(s.median_all.map(|m| m.0));
                    v.push(s.median_all.map(|m| m.1));
                }
                t.rows.push((m.method.clone(), s.scene.clone(), v));
            }
        }
        out.push(t);
    }
    if scores.iter().any(|m| m.mapfree.is_some()) {
        let mut cols = vec![
            ("Average Median Translation Error (m)", None),
            ("Average Median Rotation Error (deg)", None),
            ("Average Median Reprojection Error (px)", None),
            ("Precision @ Pose Error < (25.0cm, 5deg)", None),
            ("AUC @ Pose Error < (25.0cm, 5deg)", None),
            ("Precision @ VCRE < 90px", None),
            ("AUC @ VCRE < 90px", None),
            ("Estimates for % of frames", None),
        ];
        if all {
            cols.push(("median-all t (m)", None));
            cols.push(("median-all R (deg)", None));
        }
        let mut t = Table::new("mapfree", "mapfree (map-free-reloc benchmark/mapfree.py)", &cols);
        for m in scores {
            let Some(f) = &m.mapfree else { continue };
            let mut v = vec![
                Some(f.avg_median_translation_m),
                Some(f.avg_median_rotation_deg),
                f.avg_median_vcre_px,
                Some(f.precision_pose),
                f.auc_pose,
                f.precision_vcre,
                f.auc_vcre,
                Some(f.estimated_fraction),
            ];
            if all {
                v.push(f.median_all.map(|m| m.0));
                v.push(f.median_all.map(|m| m.1));
            }
            t.rows.push((m.method.clone(), "all".into(), v));
        }
        out.push(t);
    }
    if scores.iter().any(|m| m.ltvl.is_some()) {
        let thresholds = &options.ltvl_thresholds;
        let names: Vec<String> = thresholds.iter().map(|(t, r)| format!("({t} m, {r}°) (%)")).collect();
        let mut cols: Vec<(&str, Option<usize>)> = names.iter().map(|n| (n.as_str(), Some(1))).collect();
        cols.push(("frames", Some(0)));
        if all {
            cols.push(("median-all t (m)", Some(3)));
            cols.push(("median-all R (deg)", Some(3)));
        }
        let mut t = Table::new("ltvl", "ltvl (long-term visual localization thresholds)", &cols);
        for m in scores {
            let Some(l) = &m.ltvl else { continue };
            for s in l.scenes.iter().chain([&l.all]) {
                let mut v: Vec<Option<f64>> = s.percent.iter().map(|x| Some(*x)).collect();
                v.push(Some(s.frames as f64));
                if all {
                    v.push(s.median_all.map(|m| m.0));
                    v.push(s.median_all.map(|m| m.1));
                }
                t.rows.push((m.method.clone(), s.scene.clone(), v));
            }
        }
        out.push(t);
    }
    out
}

/// The files [`write_tables`] wrote.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Written {
    /// Every file, in the order written.
    pub files: Vec<PathBuf>,
}

/// Writes `<dir>/<stem>.md` (every table), `<stem>.csv` (`protocol,method,scene,metric,value`,
/// full precision), `<stem>.json` (the options and every method's scores) and, with `latex`,
/// `<stem>.tex` (one `tabular` per protocol); each atomically. Returns the tables' Markdown.
pub fn write_tables(
    dir: &Path,
    stem: &str,
    scores: &[MethodScores],
    options: &ProtocolOptions,
    latex: bool,
) -> Result<(String, Written)> {
    let tables = tables(scores, options);
    let mut md = String::new();
    let mut csv = String::from("protocol,method,scene,metric,value\n");
    let mut tex = String::new();
    let quote = |s: &str| {
        if s.contains([',', '"', '\n']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    for t in &tables {
        md.push_str(&t.markdown());
        md.push('\n');
        tex.push_str(&t.latex());
        tex.push('\n');
        for (method, scene, values) in &t.rows {
            for (c, v) in t.columns.iter().zip(values) {
                let v = v.map_or_else(|| "nan".to_string(), |v| format!("{v}"));
                writeln!(csv, "{},{},{},{},{v}", t.protocol, quote(method), quote(scene), quote(c))
                    .expect("string");
            }
        }
    }
    let json = serde_json::to_string_pretty(&serde_json::json!({ "options": options, "methods": scores }))
        .expect("serialisable");
    let mut written = Written::default();
    let mut put = |name: String, bytes: &[u8]| -> Result<()> {
        let path = dir.join(name);
        crate::atomic_write::write_atomic_bytes(&path, bytes)?;
        written.files.push(path);
        Ok(())
    };
    put(format!("{stem}.md"), md.as_bytes())?;
    put(format!("{stem}.csv"), csv.as_bytes())?;
    put(format!("{stem}.json"), format!("{json}\n").as_bytes())?;
    if latex {
        put(format!("{stem}.tex"), tex.as_bytes())?;
    }
    Ok((md, written))
}
