//! Figures a person would rather see than read: the paper's cumulative error curves (Fig. 6) and
//! change-correlation plots (Fig. 7), each written as an SVG and a PNG, drawn with the toolkit of
//! [`super::canvas`].

use std::path::{Path, PathBuf};

use super::canvas::{
    draw_axes, legend, nice_ticks, title, write_both, Canvas, Item, Panel, Sample, MARKER, PALETTE,
};
use super::filters::{BinPoint, Measure, E_F_THRESHOLD};
use crate::error::{Error, Result};

// -------------------------------------------------------------------------------------------
// Fig. 6: cumulative curves

/// One method's errors for [`plot_cumulative`].
#[derive(Clone, Debug, PartialEq)]
pub struct MethodCurves {
    /// Legend name.
    pub name: String,
    /// DCRE of each **predicted** frame (fraction of the image diagonal).
    pub dcre: Vec<f64>,
    /// `Δt` of each predicted frame, metres.
    pub translation_m: Vec<f64>,
    /// `Δθ` of each predicted frame, degrees.
    pub rotation_deg: Vec<f64>,
    /// `p`: the number of ground-truth frames of the split, predicted or not (the denominator).
    pub total_frames: usize,
}

/// `y(x) = #{e < x} / total` sampled at `n + 1` points over `[0, xmax]` (NaN errors never count).
pub(super) fn cumulative(errors: &[f64], total: usize, xmax: f64, n: usize) -> Vec<(f64, f64)> {
    let mut e: Vec<f64> = errors.iter().copied().filter(|v| !v.is_nan()).collect();
    e.sort_by(f64::total_cmp);
    (0..=n)
        .map(|i| {
            let x = xmax * i as f64 / n as f64;
            (x, e.partition_point(|v| *v < x) as f64 / total as f64)
        })
        .collect()
}

/// Samples per cumulative curve (over the panel's x range).
const CURVE_SAMPLES: usize = 800;

/// Draws the paper's Fig. 6: three panels — DCRE over `[0, 0.25]`, `Δt` over `[0, 0.5]` m, `Δθ`
/// over `[0, 20]`° — with, per method, the fraction of **all** `total_frames` ground-truth frames
/// whose error is below x (a method with missing predictions plateaus below 1; NaN errors never
/// count), dashed marker lines at DCRE 0.05 and 0.15, 0.05 m and 5°, and a legend below the panels.
/// Writes `stem.svg` and `stem.png` (the same layout; 1500 px wide) and returns their paths.
///
/// Errors: [`Error::Invalid`] for no methods or a method with `total_frames == 0`; [`Error::Output`]
/// when a file cannot be written (the folder must exist).
pub fn plot_cumulative(stem: &Path, curves: &[MethodCurves]) -> Result<Vec<PathBuf>> {
    if curves.is_empty() {
        return Err(Error::invalid("plot_cumulative", "no methods to plot"));
    }
    if let Some(m) = curves.iter().find(|m| m.total_frames == 0) {
        return Err(Error::invalid("plot_cumulative", format!("method {:?} has total_frames = 0", m.name)));
    }
    let names: Vec<String> = curves.iter().map(|m| m.name.clone()).collect();
    let width = 1500u32;
    let panel_top = 80.0;
    let panel_h = 330.0;
    let legend_y = panel_top + panel_h + 70.0;
    let mut probe = Canvas::new(width, 0);
    let legend_h = legend(&mut probe, &names, legend_y, width as f64, Sample::Line, true);
    let mut c = Canvas::new(width, (legend_y + legend_h + 14.0).ceil() as u32);
    let p = curves[0].total_frames;
    let frames = if curves.iter().all(|m| m.total_frames == p) {
        format!("{p} ground-truth frames")
    } else {
        "each method's ground-truth frames".to_string()
    };
    title(&mut c, &format!("Cumulative error distributions (fraction of {frames})"));

    struct Spec {
        title: &'static str,
        xlabel: &'static str,
        xmax: f64,
        markers: &'static [f64],
        get: fn(&MethodCurves) -> &[f64],
    }
    let specs = [
        Spec {
            title: "DCRE",
            xlabel: "DCRE (fraction of the image diagonal)",
            xmax: 0.25,
            markers: &[0.05, 0.15],
            get: |m| &m.dcre,
        },
        Spec {
            title: "Translation error",
            xlabel: "Δt [m]",
            xmax: 0.5,
            markers: &[0.05],
            get: |m| &m.translation_m,
        },
        Spec {
            title: "Rotation error",
            xlabel: "Δθ [°]",
            xmax: 20.0,
            markers: &[5.0],
            get: |m| &m.rotation_deg,
        },
    ];
    for (k, s) in specs.iter().enumerate() {
        let panel = Panel {
            x0: 90.0 + k as f64 * 485.0,
            y0: panel_top,
            w: 410.0,
            h: panel_h,
            xmin: 0.0,
            xmax: s.xmax,
            ymin: 0.0,
            ymax: 1.0,
        };
        let (_, _, xt, xd) = nice_ticks(0.0, s.xmax, 5);
        let (_, _, yt, yd) = nice_ticks(0.0, 1.0, 5);
        draw_axes(&mut c, &panel, &xt, xd, &yt, yd, s.xlabel, "fraction of frames", s.title);
        for &m in s.markers {
            let x = panel.px(m);
            c.items.push(Item::Line {
                pts: vec![(x, panel.y0), (x, panel.y0 + panel.h)],
                color: MARKER,
                width: 1.2,
                dash: Some((5.0, 4.0)),
                class: Some("marker"),
            });
        }
        for (i, m) in curves.iter().enumerate() {
            let pts = cumulative((s.get)(m), m.total_frames, s.xmax, CURVE_SAMPLES)
                .into_iter()
                .map(|(x, y)| (panel.px(x), panel.py(y)))
                .collect();
            c.items.push(Item::Line {
                pts,
                color: PALETTE[i % PALETTE.len()],
                width: 2.2,
                dash: None,
                class: Some("curve"),
            });
        }
    }
    legend(&mut c, &names, legend_y, width as f64, Sample::Line, false);
    write_both(stem, &c)
}

// -------------------------------------------------------------------------------------------
// Fig. 7: change correlation

/// One method's change-correlation data for [`plot_change_correlation`]: its name and, per measure,
/// the bins of [`change_correlation`](super::filters::change_correlation).
pub(crate) type MethodBins = (String, Vec<(Measure, Vec<BinPoint>)>);

/// Draws the paper's Fig. 7: one panel per measure (in the order of the first method's list, then
/// any new ones), `E_f(0.15)` per bin as dots and the running average as a dashed line, one colour
/// per method, legend below. Empty bins are skipped. `data` is `(method, [(measure, bins)])` as
/// produced by [`change_correlation`](super::filters::change_correlation). Writes `stem.svg` and
/// `stem.png`; returns their paths.
///
/// Errors: [`Error::Invalid`] for no methods or no measures; [`Error::Output`] on write failure.
pub(crate) fn plot_change_correlation(stem: &Path, data: &[MethodBins]) -> Result<Vec<PathBuf>> {
    if data.is_empty() {
        return Err(Error::invalid("plot_change_correlation", "no methods to plot"));
    }
    let mut measures: Vec<Measure> = Vec::new();
    for (_, per) in data {
        for (m, _) in per {
            if !measures.contains(m) {
                measures.push(*m);
            }
        }
    }
    if measures.is_empty() {
        return Err(Error::invalid("plot_change_correlation", "no measures to plot"));
    }
    let names: Vec<String> = data.iter().map(|(n, _)| n.clone()).collect();
    let cols = measures.len().min(4);
    let rows = measures.len().div_ceil(cols);
    let (panel_w, panel_h, col_step, row_step) = (300.0, 250.0, 370.0, 340.0);
    let width = (70.0 + cols as f64 * col_step).max(700.0) as u32;
    let panel_top = 80.0;
    let legend_y = panel_top + (rows as f64 - 1.0) * row_step + panel_h + 70.0;
    let mut probe = Canvas::new(width, 0);
    let legend_h = legend(&mut probe, &names, legend_y, width as f64, Sample::DotAndDash, true);
    let mut c = Canvas::new(width, (legend_y + legend_h + 14.0).ceil() as u32);
    title(
        &mut c,
        &format!("Performance vs. scene change: E_f({E_F_THRESHOLD}) per bin (dashed: running average)"),
    );
    let x_offset = (width as f64 - cols as f64 * col_step) / 2.0 + 70.0;
    for (k, measure) in measures.iter().enumerate() {
        let series: Vec<(usize, &Vec<BinPoint>)> = data
            .iter()
            .enumerate()
            .filter_map(|(i, (_, per))| per.iter().find(|(m, _)| m == measure).map(|(_, b)| (i, b)))
            .collect();
        let centers = series.iter().flat_map(|(_, b)| b.iter().map(|p| p.center)).filter(|v| v.is_finite());
        let (lo, hi) = centers.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let (xmin, xmax, xt, xd) = nice_ticks(lo, hi, 4);
        let (_, _, yt, yd) = nice_ticks(0.0, 1.0, 5);
        let (r, col) = (k / cols, k % cols);
        let panel = Panel {
            x0: x_offset + col as f64 * col_step,
            y0: panel_top + r as f64 * row_step,
            w: panel_w,
            h: panel_h,
            xmin,
            xmax,
            ymin: 0.0,
            ymax: 1.0,
        };
        draw_axes(
            &mut c,
            &panel,
            &xt,
            xd,
            &yt,
            yd,
            measure.label(),
            &format!("E_f({E_F_THRESHOLD})"),
            measure.column(),
        );
        for (i, bins) in series {
            let color = PALETTE[i % PALETTE.len()];
            let avg: Vec<(f64, f64)> = bins
                .iter()
                .filter_map(|b| b.running_avg.map(|a| (panel.px(b.center), panel.py(a))))
                .collect();
            c.items.push(Item::Line {
                pts: avg,
                color,
                width: 2.0,
                dash: Some((6.0, 4.0)),
                class: Some("running-average"),
            });
            for b in bins {
                if let Some(e) = b.e_f {
                    c.items.push(Item::Circle {
                        x: panel.px(b.center),
                        y: panel.py(e),
                        r: 3.5,
                        color,
                        class: Some("bin"),
                    });
                }
            }
        }
    }
    legend(&mut c, &names, legend_y, width as f64, Sample::DotAndDash, false);
    write_both(stem, &c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cumulative_counts_below() {
        let c = cumulative(&[0.1, 0.2, f64::NAN, 0.2], 8, 0.4, 4);
        let ys: Vec<f64> = c.iter().map(|p| p.1).collect();
        // x = 0, 0.1, 0.2, 0.3, 0.4: strictly below.
        assert_eq!(ys, [0.0, 0.0, 1.0 / 8.0, 3.0 / 8.0, 3.0 / 8.0]);
    }
}
