//! The protocol plots of the report: panels of curves (the cumulative distribution of each
//! protocol's per-frame errors, map-free's precision–recall curves), one colour per method,
//! written as an SVG and a PNG with the toolkit of [`super::canvas`]. The inputs are plain
//! curves: how they are computed is the caller's.

use std::path::{Path, PathBuf};

use super::canvas::{
    draw_axes, legend, nice_ticks, title, write_both, Canvas, Item, Panel, Sample, MARKER, PALETTE,
};
use crate::error::{Error, Result};

/// Samples of a cumulative curve over its panel's x range.
const CURVE_SAMPLES: usize = 200;

/// One panel of [`plot_panels`].
#[derive(Clone, Debug, PartialEq)]
pub struct CurvePanel {
    /// The panel's title.
    pub title: String,
    /// The x axis label.
    pub xlabel: String,
    /// The y axis label.
    pub ylabel: String,
    /// The x range is `[0, xmax]`, the y range `[0, 1]`.
    pub xmax: f64,
    /// Dashed vertical lines (thresholds), in x units.
    pub markers: Vec<f64>,
    /// One polyline per method (the legend's order), in data units; an empty one is not drawn.
    pub lines: Vec<Vec<(f64, f64)>>,
}

/// The cumulative curve `y(x) = #{e < x} / total` of `errors` sampled over `[0, xmax]` (an
/// error that is NaN or infinite never counts, so a curve with missing frames tops out at the
/// fraction counted).
pub fn cumulative_curve(errors: &[f64], total: usize, xmax: f64) -> Vec<(f64, f64)> {
    super::plot::cumulative(errors, total.max(1), xmax, CURVE_SAMPLES)
}

/// The step polyline of a precision–recall curve given as `(recall, precision)` points in
/// increasing recall: precision `pᵢ` over `(rᵢ₋₁, rᵢ]` from `r₋₁ = 0`, so that the area under
/// the polyline is `Σ (rᵢ − rᵢ₋₁) · pᵢ`.
pub fn precision_recall_steps(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(2 * points.len());
    let mut prev = 0.0;
    for &(r, p) in points {
        out.push((prev, p));
        out.push((r, p));
        prev = r;
    }
    out
}

/// Draws `panels` (three per row) with one colour per method of `names` and a legend below,
/// under `heading`. Writes `stem.svg` and `stem.png` and returns their paths.
///
/// Errors: [`Error::Invalid`] for no panels, no methods, a panel whose lines are not one per
/// method or whose `xmax` is not positive; [`Error::Output`] when a file cannot be written.
pub fn plot_panels(
    stem: &Path,
    heading: &str,
    names: &[String],
    panels: &[CurvePanel],
) -> Result<Vec<PathBuf>> {
    let what = stem.display().to_string();
    if panels.is_empty() || names.is_empty() {
        return Err(Error::invalid(what, "no panels or no methods to plot"));
    }
    if let Some(p) = panels.iter().find(|p| p.lines.len() != names.len() || p.xmax.is_nan() || p.xmax <= 0.0)
    {
        return Err(Error::invalid(
            what,
            format!(
                "panel {:?}: {} lines for {} methods, x range [0, {}]",
                p.title,
                p.lines.len(),
                names.len(),
                p.xmax
            ),
        ));
    }
    let cols = panels.len().min(3);
    let rows = panels.len().div_ceil(cols);
    let (panel_w, panel_h, col_step, row_step) = (380.0, 280.0, 485.0, 380.0);
    let width = 1500u32;
    let panel_top = 80.0;
    let legend_y = panel_top + (rows as f64 - 1.0) * row_step + panel_h + 70.0;
    let mut probe = Canvas::new(width, 0);
    let legend_h = legend(&mut probe, names, legend_y, width as f64, Sample::Line, true);
    let mut c = Canvas::new(width, (legend_y + legend_h + 14.0).ceil() as u32);
    title(&mut c, heading);
    let x_offset = (width as f64 - cols as f64 * col_step) / 2.0 + 80.0;
    for (k, p) in panels.iter().enumerate() {
        let panel = Panel {
            x0: x_offset + (k % cols) as f64 * col_step,
            y0: panel_top + (k / cols) as f64 * row_step,
            w: panel_w,
            h: panel_h,
            xmin: 0.0,
            xmax: p.xmax,
            ymin: 0.0,
            ymax: 1.0,
        };
        let (_, _, xt, xd) = nice_ticks(0.0, p.xmax, 5);
        let xt: Vec<f64> = xt.into_iter().filter(|t| *t <= p.xmax * (1.0 + 1e-9)).collect();
        let (_, _, yt, yd) = nice_ticks(0.0, 1.0, 5);
        draw_axes(&mut c, &panel, &xt, xd, &yt, yd, &p.xlabel, &p.ylabel, &p.title);
        for &m in p.markers.iter().filter(|m| **m > 0.0 && **m < p.xmax) {
            let x = panel.px(m);
            c.items.push(Item::Line {
                pts: vec![(x, panel.y0), (x, panel.y0 + panel.h)],
                color: MARKER,
                width: 1.2,
                dash: Some((5.0, 4.0)),
                class: Some("marker"),
            });
        }
        for (i, line) in p.lines.iter().enumerate().filter(|(_, l)| !l.is_empty()) {
            let pts = line
                .iter()
                .map(|&(x, y)| (panel.px(x.clamp(0.0, p.xmax)), panel.py(y.clamp(0.0, 1.0))))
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
    legend(&mut c, names, legend_y, width as f64, Sample::Line, false);
    write_both(stem, &c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cumulative_curve_counts_below_x_of_all_frames() {
        // Reference: a direct count at each sample.
        let e = [0.1, 0.4, 0.4, f64::INFINITY, f64::NAN];
        let c = cumulative_curve(&e, 8, 1.0);
        assert_eq!(c.len(), CURVE_SAMPLES + 1);
        for &(x, y) in &c {
            let n = e.iter().filter(|v| **v < x).count();
            assert_eq!(y, n as f64 / 8.0, "at {x}");
        }
        // Missing and infinite errors never count: the curve tops out at 3 of 8.
        assert_eq!(c.last().unwrap().1, 3.0 / 8.0);
        // Negative control: counting over the estimated frames only would reach 3/5.
        assert_ne!(c.last().unwrap().1, 3.0 / 5.0);
    }

    #[test]
    fn steps_hold_each_precision_over_its_recall_interval() {
        let pts = [(0.25, 1.0), (0.5, 0.5), (0.75, 2.0 / 3.0)];
        let s = precision_recall_steps(&pts);
        assert_eq!(s[0], (0.0, 1.0));
        assert_eq!(s[1], (0.25, 1.0));
        assert_eq!(s[2], (0.25, 0.5));
        // The trapezoids of the polyline (vertical segments add nothing) are the sum.
        let area: f64 = s.windows(2).map(|w| (w[1].0 - w[0].0) * (w[0].1 + w[1].1) / 2.0).sum();
        assert!((area - (0.25 + 0.125 + 0.25 * 2.0 / 3.0)).abs() < 1e-12);
    }

    #[test]
    fn panels_write_svg_and_png_and_refuse_mismatched_lines() {
        let dir = std::env::temp_dir().join(format!("relocbench-protocol-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let names = vec!["a<&>".to_string(), "b".to_string()];
        let panel = CurvePanel {
            title: "translation".into(),
            xlabel: "t (m)".into(),
            ylabel: "fraction of frames".into(),
            xmax: 0.5,
            markers: vec![0.25],
            lines: vec![cumulative_curve(&[0.1, 0.2], 4, 0.5), vec![]],
        };
        let files = plot_panels(&dir.join("p"), "heading", &names, std::slice::from_ref(&panel)).unwrap();
        let svg = std::fs::read_to_string(&files[0]).unwrap();
        assert!(svg.contains("a&lt;&amp;&gt;") && !svg.contains("a<&>"), "names are escaped");
        assert_eq!(svg.matches("class=\"curve\"").count(), 1, "the empty line is not drawn");
        let img = image::open(&files[1]).unwrap().into_rgb8();
        assert!(img.width() == 1500 && img.pixels().any(|p| p.0 != [255, 255, 255]));
        let bad = CurvePanel { lines: vec![vec![]], ..panel };
        assert!(plot_panels(&dir.join("q"), "h", &names, &[bad]).is_err());
        assert!(!dir.join("q.svg").exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
