//! The protocols in `report.html` (docs/report.md#protocols): each protocol's table, the
//! cumulative curves of its per-frame errors ([`crate::protocols::frame_errors`]), map-free's
//! precision–recall curves where the estimates carry confidences, and the scenes seen from above
//! ([`super::topdown`]); as a section of the RIO10 report or as a page of its own for the runs
//! without a RIO10 dataset.

use std::path::{Path, PathBuf};

use maud::{html, Markup, DOCTYPE};

use super::html::{head, inline_svg};
use super::topdown::{nice_ceil, scale_max, views_html, TopDownMethod, TopDownScene};
use crate::analysis::{cumulative_curve, plot_panels, precision_recall_steps, CurvePanel};
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::protocols::{
    centre_distance_m, frame_errors, mapfree_precision_recall, tables, MethodScores, Protocol,
    ProtocolOptions, SceneFrames,
};

/// The protocol runs of one evaluation, for the report.
#[derive(Clone, Copy, Debug)]
pub struct ProtocolRuns<'a> {
    /// The protocols scored (RIO10 is left out here).
    pub protocols: &'a [Protocol],
    /// Their options.
    pub options: &'a ProtocolOptions,
    /// Every method's scores ([`crate::protocols::score`]).
    pub scores: &'a [MethodScores],
    /// Every method's scenes, in the order of `scores`.
    pub scenes: &'a [Vec<SceneFrames>],
}

impl ProtocolRuns<'_> {
    fn check(&self) -> Result<()> {
        if self.scores.len() != self.scenes.len() {
            return Err(Error::invalid(
                "report.html",
                format!("{} methods' scores for {} methods' scenes", self.scores.len(), self.scenes.len()),
            ));
        }
        Ok(())
    }

    fn others(&self) -> impl Iterator<Item = Protocol> + '_ {
        self.protocols.iter().copied().filter(|p| *p != Protocol::Rio10)
    }
}

/// The names of the plot files [`write_protocol_plots`] may write for `protocols` (for a
/// caller that claims its outputs first).
pub fn protocol_plot_names(protocols: &[Protocol]) -> Vec<String> {
    let mut out = Vec::new();
    for p in protocols.iter().filter(|p| **p != Protocol::Rio10) {
        for ext in ["svg", "png"] {
            out.push(format!("cumulative_{}.{ext}", p.name()));
        }
    }
    if protocols.contains(&Protocol::Mapfree) {
        out.extend(["precision_recall_mapfree.svg", "precision_recall_mapfree.png"].map(String::from));
    }
    out
}

/// The x range of a panel: the smallest 1, 2, 2.5, 5 × 10ᵏ covering the median over methods of
/// each method's 75th percentile of finite errors, clamped to twice the smallest and twice the
/// largest of the protocol's thresholds (so that its thresholds are in view).
fn x_range(lines: &[Vec<f64>], thresholds: &[f64]) -> f64 {
    let t: Vec<f64> = thresholds.iter().copied().filter(|t| *t > 0.0).collect();
    let lo = 2.0 * t.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = 2.0 * t.iter().copied().fold(0.0, f64::max);
    let mut p75: Vec<f64> = lines
        .iter()
        .filter_map(|l| {
            let mut e: Vec<f64> = l.iter().copied().filter(|v| v.is_finite()).collect();
            e.sort_by(f64::total_cmp);
            (!e.is_empty()).then(|| e[((e.len() - 1) as f64 * 0.75).round() as usize])
        })
        .collect();
    p75.sort_by(f64::total_cmp);
    let typical = p75.get(p75.len() / 2).copied().map_or(0.0, nice_ceil);
    if t.is_empty() {
        return if typical > 0.0 { typical } else { 1.0 };
    }
    typical.clamp(nice_ceil(lo), nice_ceil(hi))
}

/// Writes `dir/cumulative_<protocol>.{svg,png}` for each protocol (one panel per error, one curve
/// per method: the fraction of its scored frames with an error below x, a missing estimate never
/// counted) and, where every method's estimates carry confidences for map-free,
/// `dir/precision_recall_mapfree.{svg,png}` (precision against the fraction of frames kept,
/// by descending confidence). Returns the files written, SVG before PNG.
pub fn write_protocol_plots(dir: &Path, runs: &ProtocolRuns) -> Result<Vec<PathBuf>> {
    runs.check()?;
    let names: Vec<String> = runs.scores.iter().map(|m| m.method.clone()).collect();
    let mut written = Vec::new();
    for p in runs.others() {
        // Per method: per error label, (errors of the estimated frames, scored frames).
        let mut labels: Vec<(String, Vec<f64>)> = Vec::new();
        let mut per_method: Vec<Vec<(Vec<f64>, usize)>> = Vec::new();
        let mut complete = true;
        for scenes in runs.scenes {
            let mut acc: Vec<(Vec<f64>, usize)> = Vec::new();
            for s in scenes {
                let Some(e) = frame_errors(s, p, runs.options) else { continue };
                for (k, series) in e.series.iter().enumerate() {
                    if labels.len() <= k {
                        labels.push((series.label.clone(), series.thresholds.clone()));
                    }
                    if acc.len() <= k {
                        acc.push((Vec::new(), 0));
                    }
                    acc[k].0.extend(series.values.iter().flatten());
                    acc[k].1 += series.values.len();
                }
                complete &= e.series.len() == labels.len();
            }
            per_method.push(acc);
        }
        // A series some scene lacks (map-free's VCRE without intrinsics) is not drawn.
        let kinds = per_method.iter().map(Vec::len).min().unwrap_or(0).min(if complete {
            labels.len()
        } else {
            labels.len().saturating_sub(1)
        });
        let mut panels = Vec::new();
        for (k, (label, thresholds)) in labels.iter().enumerate().take(kinds) {
            let errors: Vec<Vec<f64>> = per_method.iter().map(|m| m[k].0.clone()).collect();
            let xmax = x_range(&errors, thresholds);
            panels.push(CurvePanel {
                title: label.clone(),
                xlabel: label.clone(),
                ylabel: "fraction of frames".into(),
                xmax,
                markers: thresholds.clone(),
                lines: per_method.iter().map(|m| cumulative_curve(&m[k].0, m[k].1, xmax)).collect(),
            });
        }
        if panels.is_empty() {
            continue;
        }
        let heading = format!("{}: cumulative error distributions (fraction of the scored frames)", p.name());
        written.extend(plot_panels(
            &dir.join(format!("cumulative_{}", p.name())),
            &heading,
            &names,
            &panels,
        )?);
    }
    if runs.protocols.contains(&Protocol::Mapfree) {
        let curves: Vec<_> = runs.scenes.iter().map(|s| mapfree_precision_recall(s, runs.options)).collect();
        if curves.iter().any(Option::is_some) {
            let line = |c: Option<&Vec<(f64, f64)>>| c.map(|c| precision_recall_steps(c)).unwrap_or_default();
            let mut panels = vec![CurvePanel {
                title: "Pose error < (25 cm, 5°)".into(),
                xlabel: "fraction of frames kept (by confidence)".into(),
                ylabel: "precision".into(),
                xmax: 1.0,
                markers: Vec::new(),
                lines: curves.iter().map(|c| line(c.as_ref().map(|c| &c.pose))).collect(),
            }];
            if curves.iter().flatten().any(|c| c.vcre.is_some()) {
                panels.push(CurvePanel {
                    title: "VCRE < 90 px".into(),
                    lines: curves.iter().map(|c| line(c.as_ref().and_then(|c| c.vcre.as_ref()))).collect(),
                    ..panels[0].clone()
                });
            }
            let heading = "mapfree: precision–recall (area = the table's AUC)";
            written.extend(plot_panels(&dir.join("precision_recall_mapfree"), heading, &names, &panels)?);
        }
    }
    Ok(written)
}

/// The protocols' tables as HTML, every string escaped by the template; each cell carries its
/// full-precision value in `data-v`.
fn tables_html(runs: &ProtocolRuns) -> Markup {
    html! {
        @for t in tables(runs.scores, runs.options) {
            h3 { (t.title) }
            table class="protocol" data-protocol=(t.protocol) {
                tr {
                    th class="l" { "method" }
                    th class="l" { "scene" }
                    @for c in &t.columns { th { (c) } }
                }
                @for (method, scene, values) in &t.rows {
                    tr data-method=(method) {
                        td class="l" { (method) }
                        td class="l" { (scene) }
                        @for (k, v) in values.iter().enumerate() {
                            td data-v=(v.map_or("null".to_string(), |v| v.to_string())) { (t.cell(k, *v)) }
                        }
                    }
                }
            }
        }
    }
}

/// The "Protocols" section: tables, then the plots of `plots` (the SVGs the plots wrote,
/// inlined as they are).
pub(crate) fn section_html(runs: &ProtocolRuns, plots: &[PathBuf]) -> Result<Markup> {
    runs.check()?;
    let mut svgs = Vec::new();
    for p in plots.iter().filter(|p| p.extension().is_some_and(|e| e == "svg")) {
        let name = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        svgs.push((name, inline_svg(p)?));
    }
    let no_pr = runs.protocols.contains(&Protocol::Mapfree)
        && !plots.iter().any(|p| p.to_string_lossy().contains("precision_recall"));
    Ok(html! {
        h2 id="protocols" { "Protocols" }
        (tables_html(runs))
        @for (name, svg) in &svgs {
            div class="plot" id=(name) { (svg) }
        }
        @if no_pr {
            p class="meta" { "mapfree: the estimates carry no confidences, so there is no precision–recall curve." }
        }
    })
}

/// The scenes of `runs` seen from above: per scene (of the first method's scenes), each
/// method's estimated centres coloured by their translation error ([`centre_distance_m`],
/// metres); `up` and `mesh` give each scene's up direction and mesh.
pub fn protocol_topdown(
    runs: &ProtocolRuns,
    mut view_of: impl FnMut(&SceneFrames) -> (glam::DVec3, Option<crate::model::Model>),
) -> Vec<TopDownScene> {
    let Some(first) = runs.scenes.first() else { return Vec::new() };
    let mut out = Vec::new();
    for (si, s) in first.iter().enumerate() {
        let methods: Vec<TopDownMethod> = runs
            .scores
            .iter()
            .zip(runs.scenes)
            .map(|(m, scenes)| TopDownMethod {
                name: m.method.clone(),
                estimates: scenes
                    .get(si)
                    .filter(|o| o.scene == s.scene && o.frames.len() == s.frames.len())
                    .map(|o| {
                        o.frames
                            .iter()
                            .map(|f| f.estimate.map(|e| (e.center(), centre_distance_m(&f.ground_truth, &e))))
                            .collect()
                    })
                    .unwrap_or_else(|| vec![None; s.frames.len()]),
            })
            .collect();
        let max = scale_max(methods.iter().flat_map(|m| m.estimates.iter().flatten().map(|e| e.1)), 0.05);
        let (up, mesh) = view_of(s);
        out.push(TopDownScene {
            scene: s.scene.clone(),
            frames: s.frames.iter().map(|f| f.name.clone()).collect(),
            ground_truth: s.frames.iter().map(|f| f.ground_truth).collect(),
            up,
            mesh,
            error_label: "translation error (m)".into(),
            error_max: max,
            methods,
        });
    }
    out
}

/// Writes `out/report.html` (atomically) for protocol runs without a RIO10 dataset: the
/// protocols' tables and plots ([`write_protocol_plots`], written into `out` first) and the
/// scenes seen from above (`views`, meshes rendered on `gpu` when given). Returns the page's
/// path and the plot files.
pub fn write_protocol_report(
    out: &Path,
    runs: &ProtocolRuns,
    views: &[TopDownScene],
    gpu: Option<&Gpu>,
) -> Result<(PathBuf, Vec<PathBuf>)> {
    let plots = write_protocol_plots(out, runs)?;
    let frames: usize = runs.scenes.first().map_or(0, |s| s.iter().map(|s| s.frames.len()).sum());
    let section = section_html(runs, &plots)?;
    let views = if views.is_empty() { None } else { Some(views_html(gpu, views)?) };
    let page = html! {
        (DOCTYPE)
        html lang="en" {
            (head())
            body {
                h1 { "relocbench protocol report" }
                p class="meta" {
                    (runs.scores.len()) " method(s); " (frames) " ground-truth frames in "
                    (runs.scenes.first().map_or(0, Vec::len)) " scene(s); protocols: "
                    (runs.others().map(Protocol::name).collect::<Vec<_>>().join(", ")) "."
                }
                (section)
                @if let Some(v) = &views {
                    h2 id="topdown" { "Seen from above" }
                    (v)
                }
            }
        }
    };
    let path = out.join("report.html");
    crate::atomic_write::write_atomic_bytes(&path, page.into_string().as_bytes())?;
    Ok((path, plots))
}
