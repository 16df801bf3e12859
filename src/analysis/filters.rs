//! Frame filters (docs/measures.md#filters (§8), supplementary Tables 6 and 7) and change-correlation data (paper Fig. 7).
//!
//! A [`Filter`] keeps the frames whose statistics ([`StatsRow`]) satisfy every constraint of its
//! row in docs/measures.md#filters (§8)'s table. Intervals are inclusive at both ends (`[0.2, 8]` keeps 0.2 and 8), `>` is
//! strict and `≤` inclusive, exactly as written. **A NaN (undefined) value in a constrained column
//! means the frame is not kept** by that filter (nothing is known to satisfy the constraint);
//! unconstrained columns are not looked at, so "no filter" keeps every frame.
//!
//! [`filter_table`] computes Table 7: `E_f(0.15)` of each method on the frames each filter keeps,
//! with the kept count as denominator; a frame the method has no DCRE for (`None` or absent from
//! its map) counts as a failure (docs/measures.md#dcre (§4)).

use std::collections::HashMap;
use std::fmt;

use crate::stats::StatsRow;

/// The DCRE threshold of Table 7 and Fig. 7: a frame is re-localized when `DCRE < 0.15`.
pub(crate) const E_F_THRESHOLD: f64 = 0.15;

/// One column constraint of a filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Constraint {
    /// No constraint: every value (NaN included) passes.
    Any,
    /// `v > x` (strict).
    Gt(f64),
    /// `v ≤ x` (inclusive).
    Le(f64),
    /// `lo ≤ v ≤ hi` (inclusive at both ends).
    Closed(f64, f64),
}

impl Constraint {
    /// Whether `v` satisfies the constraint. NaN satisfies only [`Constraint::Any`].
    pub(crate) fn accepts(&self, v: f64) -> bool {
        match *self {
            Constraint::Any => true,
            Constraint::Gt(x) => v > x,
            Constraint::Le(x) => v <= x,
            Constraint::Closed(lo, hi) => lo <= v && v <= hi,
        }
    }
}

impl fmt::Display for Constraint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Constraint::Any => Ok(()),
            Constraint::Gt(x) => write!(f, "> {x}"),
            Constraint::Le(x) => write!(f, "≤ {x}"),
            Constraint::Closed(lo, hi) => write!(f, "[{lo}, {hi}]"),
        }
    }
}

/// One row of docs/measures.md#filters (§8)'s filter table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Filter {
    /// Row number, 1–11.
    pub id: u8,
    /// Name as in the paper's Table 6 (`"default"`, `"texture-less"`, …).
    pub name: &'static str,
    /// Constraint on `ρ_v` (NCCOEFF).
    pub nccoeff: Constraint,
    /// Constraint on `ζ_s` (SemanticChange).
    pub semantic_change: Constraint,
    /// Constraint on `ζ_g` (GeometricChange, mm).
    pub geometric_change: Constraint,
    /// Constraint on `σ` (VoL).
    pub vol: Constraint,
    /// Constraint on `ν` (Context, m³).
    pub context: Constraint,
    /// Constraint on `η` (PoseNovelity, px).
    pub pose_novelty: Constraint,
}

impl Filter {
    /// Whether the filter keeps the frame: every constraint holds (NaN fails any real constraint).
    pub(crate) fn keeps(&self, row: &StatsRow) -> bool {
        self.nccoeff.accepts(row.nccoeff)
            && self.semantic_change.accepts(row.semantic_change)
            && self.geometric_change.accepts(row.geometric_change)
            && self.vol.accepts(row.vol)
            && self.context.accepts(row.context)
            && self.pose_novelty.accepts(row.pose_novelty)
    }
}

use Constraint::{Any, Closed, Gt, Le};

const fn filter(
    id: u8,
    name: &'static str,
    [nccoeff, semantic_change, geometric_change]: [Constraint; 3],
    vol: Constraint,
    context: Constraint,
    pose_novelty: Constraint,
) -> Filter {
    Filter { id, name, nccoeff, semantic_change, geometric_change, vol, context, pose_novelty }
}

const NO_CHANGE: [Constraint; 3] = [Any, Any, Any];
const DEFAULT_CONTEXT: Constraint = Closed(0.2, 8.0);

/// The 11 filters of docs/measures.md#filters (§8), in table order.
pub(crate) const FILTERS: [Filter; 11] = [
    filter(1, "no filter", NO_CHANGE, Any, Any, Any),
    filter(2, "default", NO_CHANGE, Gt(7.2), DEFAULT_CONTEXT, Le(650.0)),
    filter(3, "well-textured", NO_CHANGE, Gt(33.0), DEFAULT_CONTEXT, Le(650.0)),
    filter(4, "texture-less", NO_CHANGE, Le(33.0), DEFAULT_CONTEXT, Le(650.0)),
    filter(5, "high context", NO_CHANGE, Gt(7.2), Gt(2.4), Le(650.0)),
    filter(6, "medium context", NO_CHANGE, Gt(7.2), Closed(0.9, 2.4), Le(650.0)),
    filter(7, "low context", NO_CHANGE, Gt(7.2), Le(0.9), Le(650.0)),
    filter(8, "novel poses", NO_CHANGE, Gt(7.2), DEFAULT_CONTEXT, Gt(500.0)),
    filter(9, "not novel poses", NO_CHANGE, Gt(7.2), DEFAULT_CONTEXT, Le(150.0)),
    filter(10, "easy changes", [Gt(0.8), Le(0.1), Le(30.0)], Gt(7.2), DEFAULT_CONTEXT, Le(650.0)),
    filter(11, "hard changes", [Le(0.7), Gt(0.4), Gt(30.0)], Gt(7.2), DEFAULT_CONTEXT, Le(650.0)),
];

/// Whether a frame with this optional DCRE counts as re-localized for `E_f(0.15)`.
fn success(dcre: Option<&Option<f64>>) -> bool {
    matches!(dcre, Some(Some(d)) if *d < E_F_THRESHOLD)
}

/// One row of [`FilterTable`].
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct FilterRow {
    /// The filter.
    pub filter: Filter,
    /// Number of frames of the statistics the filter keeps.
    pub kept: usize,
    /// `E_f(0.15)` per method, in the order of [`FilterTable::methods`]; `None` when `kept == 0`.
    pub e_f: Vec<Option<f64>>,
}

/// Table 7: `E_f(0.15)` of each method per filter.
#[derive(Clone, Debug, PartialEq)]
pub struct FilterTable {
    /// Method names, in input order.
    pub(crate) methods: Vec<String>,
    /// Number of frames in the statistics (what "no filter" keeps).
    pub(crate) total: usize,
    /// One row per filter of [`FILTERS`], in order.
    pub(crate) rows: Vec<FilterRow>,
}

/// Computes Table 7 over the frames of `stats`. `methods` holds, per method, its name and a map
/// frame id → DCRE (`None` = no valid prediction; frames absent from the map also count as
/// failures). `E_f(0.15) = #{kept frames with DCRE < 0.15} / #kept`. Frames in a method's map that
/// are not in `stats` are ignored.
pub fn filter_table(stats: &[StatsRow], methods: &[(String, HashMap<String, Option<f64>>)]) -> FilterTable {
    // One lookup per (method, frame), shared by the 11 filters.
    let ok: Vec<Vec<bool>> =
        methods.iter().map(|(_, dcre)| stats.iter().map(|r| success(dcre.get(&r.frame))).collect()).collect();
    let rows = FILTERS
        .iter()
        .map(|f| {
            let kept: Vec<usize> = (0..stats.len()).filter(|&i| f.keeps(&stats[i])).collect();
            let e_f = ok
                .iter()
                .map(|ok| {
                    (!kept.is_empty())
                        .then(|| kept.iter().filter(|&&i| ok[i]).count() as f64 / kept.len() as f64)
                })
                .collect();
            FilterRow { filter: *f, kept: kept.len(), e_f }
        })
        .collect();
    FilterTable { methods: methods.iter().map(|(n, _)| n.clone()).collect(), total: stats.len(), rows }
}

fn fmt_e_f(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_string(), |v| format!("{v:.3}"))
}

impl FilterTable {
    fn header(&self) -> Vec<String> {
        let mut h = vec!["#".to_string(), "filter".to_string(), "frames".to_string()];
        h.extend(self.methods.iter().cloned());
        h
    }

    fn cells(&self) -> Vec<Vec<String>> {
        self.rows
            .iter()
            .map(|r| {
                let mut c = vec![r.filter.id.to_string(), r.filter.name.to_string(), r.kept.to_string()];
                c.extend(r.e_f.iter().map(|v| fmt_e_f(*v)));
                c
            })
            .collect()
    }

    /// A GitHub-flavoured Markdown table: `# | filter | frames | <method>…`, `E_f(0.15)` with three
    /// decimals, `–` where a filter keeps no frame.
    pub(crate) fn to_markdown(&self) -> String {
        let mut out = format!("| {} |\n", self.header().join(" | "));
        out.push_str(&format!("|---|---|---:|{}\n", "---:|".repeat(self.methods.len())));
        for c in self.cells() {
            out.push_str(&format!("| {} |\n", c.join(" | ")));
        }
        out
    }

    /// CSV (RFC 4180 quoting): `id,filter,frames,<method>…`, full-precision `E_f(0.15)`, empty
    /// where a filter keeps no frame.
    pub(crate) fn to_csv(&self) -> String {
        fn q(s: &str) -> String {
            if s.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s.to_string()
            }
        }
        let mut out = String::from("id,filter,frames");
        for m in &self.methods {
            out.push(',');
            out.push_str(&q(m));
        }
        out.push('\n');
        for r in &self.rows {
            out.push_str(&format!("{},{},{}", r.filter.id, q(r.filter.name), r.kept));
            for v in &r.e_f {
                out.push(',');
                if let Some(v) = v {
                    out.push_str(&v.to_string());
                }
            }
            out.push('\n');
        }
        out
    }
}

/// The Markdown table of `FilterTable::to_markdown` (what `filters.md` holds and
/// `relocbench eval --stats` prints).
impl fmt::Display for FilterTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_markdown())
    }
}

/// A per-frame measure of the statistics file, to bin frames by (Fig. 7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Measure {
    /// `ζ_v` (column `NSSD`).
    Nssd,
    /// `ρ_v` (column `NCCOEFF`).
    Nccoeff,
    /// `ζ_s` (column `SemanticChange`).
    SemanticChange,
    /// `ζ_g` in mm (column `GeometricChange`).
    GeometricChange,
    /// `σ` (column `VoL`).
    Vol,
    /// `ν` in m³ (column `Context`).
    Context,
    /// `η` in px (column `PoseNovelity`).
    PoseNovelty,
}

#[cfg_attr(not(feature = "plot"), allow(dead_code))]
impl Measure {
    /// The four change measures of Fig. 7, in the paper's order (`ζ_s`, `ζ_g`, `ζ_v`, `ρ_v`).
    #[cfg_attr(not(feature = "plot"), allow(dead_code))]
    pub(crate) const CHANGE: [Measure; 4] =
        [Measure::SemanticChange, Measure::GeometricChange, Measure::Nssd, Measure::Nccoeff];

    /// The measure's value for a frame.
    pub(crate) fn value(&self, row: &StatsRow) -> f64 {
        match self {
            Measure::Nssd => row.nssd,
            Measure::Nccoeff => row.nccoeff,
            Measure::SemanticChange => row.semantic_change,
            Measure::GeometricChange => row.geometric_change,
            Measure::Vol => row.vol,
            Measure::Context => row.context,
            Measure::PoseNovelty => row.pose_novelty,
        }
    }

    /// The statistics-file column name (`"NSSD"`, …, `"PoseNovelity"`).
    pub(crate) fn column(&self) -> &'static str {
        match self {
            Measure::Nssd => "NSSD",
            Measure::Nccoeff => "NCCOEFF",
            Measure::SemanticChange => "SemanticChange",
            Measure::GeometricChange => "GeometricChange",
            Measure::Vol => "VoL",
            Measure::Context => "Context",
            Measure::PoseNovelty => "PoseNovelity",
        }
    }

    /// An axis label with the paper's symbol and unit, e.g. `"ζ_g geometric change [mm]"`.
    pub(crate) fn label(&self) -> &'static str {
        match self {
            Measure::Nssd => "ζv  visual change (NSSD)",
            Measure::Nccoeff => "ρv  visual correlation (NCCOEFF)",
            Measure::SemanticChange => "ζs  semantic change",
            Measure::GeometricChange => "ζg  geometric change [mm]",
            Measure::Vol => "σ  variance of Laplacian",
            Measure::Context => "ν  context [m³]",
            Measure::PoseNovelty => "η  pose novelty [px]",
        }
    }
}

/// One bin of a change-correlation curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BinPoint {
    /// Centre of the bin, in the measure's unit.
    pub center: f64,
    /// `E_f(0.15)` of the frames in the bin; `None` for an empty bin.
    pub e_f: Option<f64>,
    /// Number of frames in the bin.
    pub count: usize,
    /// `E_f(0.15)` over the frames of this bin and its 2 neighbours on each side (i.e. the
    /// count-weighted moving average of `e_f`); `None` when those bins are empty.
    pub running_avg: Option<f64>,
}

/// Half-width, in bins, of the moving window of [`BinPoint::running_avg`] (window = 2·2+1 bins).
pub(crate) const RUNNING_AVERAGE_RADIUS: usize = 2;

/// Bins the frames of `stats` with a finite value of `measure` into `bins` equal-width bins over
/// `[min, max]` of those values (the last bin includes `max`; all values equal → every frame in
/// bin 0, width 1) and computes `E_f(0.15)` per bin from `dcre` (frame id → DCRE; `None` or
/// absent = failure) plus the moving average of [`BinPoint::running_avg`]. Returns `bins` points in
/// increasing order, empty bins included; no frame with a finite value → an empty vector.
///
/// # Panics
/// If `bins == 0`.
pub fn change_correlation(
    stats: &[StatsRow],
    dcre: &HashMap<String, Option<f64>>,
    measure: Measure,
    bins: usize,
) -> Vec<BinPoint> {
    assert!(bins > 0, "change_correlation needs at least one bin");
    let frames: Vec<(f64, bool)> = stats
        .iter()
        .map(|r| (measure.value(r), success(dcre.get(&r.frame))))
        .filter(|(v, _)| v.is_finite())
        .collect();
    if frames.is_empty() {
        return Vec::new();
    }
    let lo = frames.iter().map(|f| f.0).fold(f64::INFINITY, f64::min);
    let hi = frames.iter().map(|f| f.0).fold(f64::NEG_INFINITY, f64::max);
    let width = if hi > lo { (hi - lo) / bins as f64 } else { 1.0 };
    let mut count = vec![0usize; bins];
    let mut ok = vec![0usize; bins];
    for (v, s) in frames {
        let b = (((v - lo) / width).floor() as usize).min(bins - 1);
        count[b] += 1;
        ok[b] += s as usize;
    }
    (0..bins)
        .map(|b| {
            let w = b.saturating_sub(RUNNING_AVERAGE_RADIUS)..(b + RUNNING_AVERAGE_RADIUS + 1).min(bins);
            let wc: usize = count[w.clone()].iter().sum();
            let wo: usize = ok[w].iter().sum();
            BinPoint {
                center: lo + (b as f64 + 0.5) * width,
                e_f: (count[b] > 0).then(|| ok[b] as f64 / count[b] as f64),
                count: count[b],
                running_avg: (wc > 0).then(|| wo as f64 / wc as f64),
            }
        })
        .collect()
}
