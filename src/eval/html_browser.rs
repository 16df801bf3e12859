//! The frame browser of `report.html`: per sequence, the DCRE of every method over the frame
//! index as an SVG of clickable points.

use std::collections::HashMap;
use std::fmt::Write as _;

use super::html::{esc, PALETTE};
use super::report::Report;
use super::summary::FrameError;
use super::EvalFrame;

/// The frame browser of one sequence: DCRE over the frame index, one polyline and clickable
/// points per method.
pub(super) fn browser_svg(seq: &str, frames: &[&EvalFrame], report: &Report) -> String {
    let (w, h, left, right, top, bottom) = (900.0, 240.0, 46.0, 12.0, 10.0, 30.0);
    let n = frames.len().max(2) as f64 - 1.0;
    let x = |i: usize| left + (w - left - right) * i as f64 / n;
    let y = |d: f64| top + (h - top - bottom) * (1.0 - d.clamp(0.0, 1.0));
    let mut s = format!(
        "<svg class=\"browser\" data-seq=\"{}\" xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {w} {h}\" width=\"{w}\" height=\"{h}\">",
        esc(seq)
    );
    let _ = write!(
        s,
        "<rect x=\"{left}\" y=\"{top}\" width=\"{}\" height=\"{}\" fill=\"#fafafa\" stroke=\"#999\"/>",
        w - left - right,
        h - top - bottom
    );
    for t in [0.0, 0.05, 0.15, 0.5, 1.0] {
        // 0.05 gets a grid line only: its label would overlap 0's.
        let label = if t == 0.05 { String::new() } else { t.to_string() };
        let _ = write!(
            s,
            "<line x1=\"{left}\" x2=\"{}\" y1=\"{y:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"end\">{label}</text>",
            w - right,
            left - 4.0,
            y(t) + 4.0,
            y = y(t)
        );
    }
    let _ = write!(s, "<text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\">frame index in {} (click a point)</text>", (left + w - right) / 2.0, h - 8.0, esc(seq));
    let _ = write!(s, "<text x=\"12\" y=\"{}\" font-size=\"11\" transform=\"rotate(-90 12 {})\" text-anchor=\"middle\">DCRE</text>", h / 2.0, h / 2.0);
    for (mi, m) in report.methods.iter().enumerate() {
        let color = PALETTE[mi % PALETTE.len()];
        let errors: HashMap<&str, &FrameError> = m.errors.iter().map(|e| (e.frame.as_str(), e)).collect();
        let mut pts = String::new();
        let mut dots = String::new();
        for (i, f) in frames.iter().enumerate() {
            let Some(e) = errors.get(f.id.as_str()) else { continue };
            let Some(d) = e.dcre else { continue };
            let _ = write!(pts, "{:.1},{:.1} ", x(i), y(d));
            let _ = write!(
                dots,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3.5\" fill=\"{color}\" data-f=\"{}\" data-m=\"{mi}\"><title>{} {}: DCRE {:.4}</title></circle>",
                x(i),
                y(d),
                esc(&f.id),
                esc(&m.summary.method),
                esc(&f.id),
                d
            );
        }
        let _ = write!(s, "<polyline points=\"{}\" fill=\"none\" stroke=\"{color}\" stroke-width=\"1.2\" opacity=\"0.7\"/>{dots}", pts.trim_end());
    }
    s.push_str("</svg>");
    s
}
