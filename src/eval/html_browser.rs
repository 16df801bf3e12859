//! The frame browser of `report.html`: per sequence, the DCRE of every method over the frame
//! index as an SVG of clickable points.

use std::collections::HashMap;

use maud::{html, Markup};

use super::html::PALETTE;
use super::report::Report;
use super::summary::FrameError;
use super::EvalFrame;

/// A point of the browser: x, y, the frame id, its DCRE.
type Point<'a> = (f64, f64, &'a str, f64);

/// The frame browser of one sequence: DCRE over the frame index, one polyline and clickable
/// points per method. Every text and attribute value is escaped by the template.
pub(super) fn browser_svg(seq: &str, frames: &[&EvalFrame], report: &Report) -> Markup {
    let (w, h, left, right, top, bottom) = (900.0, 240.0, 46.0, 12.0, 10.0, 30.0);
    let n = frames.len().max(2) as f64 - 1.0;
    let x = |i: usize| left + (w - left - right) * i as f64 / n;
    let y = |d: f64| top + (h - top - bottom) * (1.0 - d.clamp(0.0, 1.0));
    // Per method: its colour, its name and its points.
    let lines: Vec<(&str, &str, Vec<Point>)> = report
        .methods
        .iter()
        .enumerate()
        .map(|(mi, m)| {
            let errors: HashMap<&str, &FrameError> = m.errors.iter().map(|e| (e.frame.as_str(), e)).collect();
            let points = frames
                .iter()
                .enumerate()
                .filter_map(|(i, f)| {
                    let d = errors.get(f.id.as_str())?.dcre?;
                    Some((x(i), y(d), f.id.as_str(), d))
                })
                .collect();
            (PALETTE[mi % PALETTE.len()], m.summary.method.as_str(), points)
        })
        .collect();
    html! {
        svg class="browser" data-seq=(seq) xmlns="http://www.w3.org/2000/svg"
            viewBox=(format!("0 0 {w} {h}")) width=(w) height=(h) {
            rect x=(left) y=(top) width=(w - left - right) height=(h - top - bottom) fill="#fafafa" stroke="#999" {}
            @for t in [0.0, 0.05, 0.15, 0.5, 1.0] {
                line x1=(left) x2=(w - right) y1=(format!("{:.1}", y(t))) y2=(format!("{:.1}", y(t))) stroke="#ddd" {}
                text x=(left - 4.0) y=(format!("{:.1}", y(t) + 4.0)) font-size="11" text-anchor="end" {
                    // 0.05 gets a grid line only: its label would overlap 0's.
                    @if t != 0.05 { (t) }
                }
            }
            text x=((left + w - right) / 2.0) y=(h - 8.0) font-size="11" text-anchor="middle" {
                "frame index in " (seq) " (click a point)"
            }
            text x="12" y=(h / 2.0) font-size="11" transform=(format!("rotate(-90 12 {})", h / 2.0)) text-anchor="middle" { "DCRE" }
            @for (mi, (color, method, points)) in lines.iter().enumerate() {
                polyline points=(points.iter().map(|p| format!("{:.1},{:.1}", p.0, p.1)).collect::<Vec<_>>().join(" "))
                    fill="none" stroke=(color) stroke-width="1.2" opacity="0.7" {}
                @for (px, py, id, d) in points {
                    circle cx=(format!("{px:.1}")) cy=(format!("{py:.1}")) r="3.5" fill=(color) data-f=(id) data-m=(mi) {
                        title { (method) " " (id) ": DCRE " (format!("{d:.4}")) }
                    }
                }
            }
        }
    }
}
