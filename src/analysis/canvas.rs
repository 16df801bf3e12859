//! The drawing toolkit of the plots: a figure is laid out once as a list of primitives
//! (polylines, circles, rectangles, text) in pixel units on a [`Canvas`]; one backend writes them
//! as SVG text, the other rasterises them with `tiny-skia` (anti-aliased) into a PNG. Text in the
//! PNG is drawn from the glyph outlines of DejaVu Sans (embedded from the `dejavu` crate, read with
//! `ttf-parser`), so the PNG needs no system font and no download; the SVG names `DejaVu Sans`
//! first and falls back to any sans-serif font, and the layout (legend widths) uses DejaVu's
//! advances. Axes, legends and titles are drawn on the canvas.

use std::ffi::OsString;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Stroke, StrokeDash, Transform};

use crate::atomic_write::{write_atomic, write_atomic_bytes};
use crate::error::{Error, Result};
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};
// -------------------------------------------------------------------------------------------
// Primitives

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Rgb(u8, u8, u8);

impl Rgb {
    fn hex(&self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

const BLACK: Rgb = Rgb(0, 0, 0);
const GRID: Rgb = Rgb(225, 225, 225);
pub(super) const MARKER: Rgb = Rgb(120, 120, 120);
const TEXT: Rgb = Rgb(30, 30, 30);

/// Method colours (the "tab10" palette), cycled.
pub(super) const PALETTE: [Rgb; 10] = [
    Rgb(31, 119, 180),
    Rgb(255, 127, 14),
    Rgb(44, 160, 44),
    Rgb(214, 39, 40),
    Rgb(148, 103, 189),
    Rgb(140, 86, 75),
    Rgb(227, 119, 194),
    Rgb(127, 127, 127),
    Rgb(188, 189, 34),
    Rgb(23, 190, 207),
];

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Anchor {
    Start,
    Middle,
    End,
}

#[derive(Clone, Debug)]
pub(super) enum Item {
    Line {
        pts: Vec<(f64, f64)>,
        color: Rgb,
        width: f64,
        dash: Option<(f64, f64)>,
        class: Option<&'static str>,
    },
    Circle {
        x: f64,
        y: f64,
        r: f64,
        color: Rgb,
        class: Option<&'static str>,
    },
    Rect {
        x: f64,
        y: f64,
        w: f64,
        h: f64,
        fill: Option<Rgb>,
        stroke: Option<Rgb>,
    },
    Text {
        x: f64,
        y: f64,
        size: f64,
        anchor: Anchor,
        vertical: bool,
        bold: bool,
        color: Rgb,
        text: String,
        class: Option<&'static str>,
    },
}

/// A figure: size in pixels and its primitives in drawing order.
#[derive(Clone, Debug)]
pub(super) struct Canvas {
    width: u32,
    height: u32,
    pub(super) items: Vec<Item>,
}

impl Canvas {
    pub(super) fn new(width: u32, height: u32) -> Self {
        Canvas { width, height, items: Vec::new() }
    }

    fn line(&mut self, pts: Vec<(f64, f64)>, color: Rgb, width: f64) {
        self.items.push(Item::Line { pts, color, width, dash: None, class: None });
    }

    fn text(&mut self, x: f64, y: f64, size: f64, anchor: Anchor, text: impl Into<String>) {
        self.items.push(Item::Text {
            x,
            y,
            size,
            anchor,
            vertical: false,
            bold: false,
            color: TEXT,
            text: text.into(),
            class: None,
        });
    }
}

// -------------------------------------------------------------------------------------------
// Font

struct Fonts {
    regular: ttf_parser::Face<'static>,
    bold: ttf_parser::Face<'static>,
}

fn fonts() -> &'static Fonts {
    static FONTS: OnceLock<Fonts> = OnceLock::new();
    FONTS.get_or_init(|| Fonts {
        regular: ttf_parser::Face::parse(dejavu::sans::regular(), 0).expect("embedded DejaVu Sans parses"),
        bold: ttf_parser::Face::parse(dejavu::sans::bold(), 0).expect("embedded DejaVu Sans Bold parses"),
    })
}

fn face(bold: bool) -> &'static ttf_parser::Face<'static> {
    if bold {
        &fonts().bold
    } else {
        &fonts().regular
    }
}

/// Advance width of `text` at `size` px (no kerning).
fn text_width(text: &str, size: f64, bold: bool) -> f64 {
    let f = face(bold);
    let scale = size / f.units_per_em() as f64;
    text.chars()
        .map(|c| {
            let g = f.glyph_index(c).unwrap_or(ttf_parser::GlyphId(0));
            f.glyph_hor_advance(g).unwrap_or(0) as f64 * scale
        })
        .sum()
}

/// Glyph outlines into a tiny-skia path, font units → pixels with y flipped.
struct OutlineSink<'a> {
    pb: &'a mut PathBuilder,
    dx: f32,
    scale: f32,
}

impl ttf_parser::OutlineBuilder for OutlineSink<'_> {
    fn move_to(&mut self, x: f32, y: f32) {
        self.pb.move_to(self.dx + x * self.scale, -y * self.scale);
    }
    fn line_to(&mut self, x: f32, y: f32) {
        self.pb.line_to(self.dx + x * self.scale, -y * self.scale);
    }
    fn quad_to(&mut self, x1: f32, y1: f32, x: f32, y: f32) {
        self.pb.quad_to(
            self.dx + x1 * self.scale,
            -y1 * self.scale,
            self.dx + x * self.scale,
            -y * self.scale,
        );
    }
    fn curve_to(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, x: f32, y: f32) {
        let s = self.scale;
        self.pb.cubic_to(self.dx + x1 * s, -y1 * s, self.dx + x2 * s, -y2 * s, self.dx + x * s, -y * s);
    }
    fn close(&mut self) {
        self.pb.close();
    }
}

// -------------------------------------------------------------------------------------------
// Backends

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn to_svg(c: &Canvas) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" \
         font-family=\"DejaVu Sans, Verdana, Arial, sans-serif\">",
        w = c.width,
        h = c.height
    );
    let _ =
        writeln!(s, "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>", c.width, c.height);
    let class_attr =
        |class: &Option<&'static str>| class.map(|c| format!(" class=\"{c}\"")).unwrap_or_default();
    for item in &c.items {
        match item {
            Item::Line { pts, color, width, dash, class } => {
                let mut p = String::new();
                for (i, (x, y)) in pts.iter().enumerate() {
                    let _ = write!(p, "{}{x:.2},{y:.2}", if i == 0 { "" } else { " " });
                }
                let dash = dash.map(|(a, b)| format!(" stroke-dasharray=\"{a} {b}\"")).unwrap_or_default();
                let _ = writeln!(
                    s,
                    "<polyline points=\"{p}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{width}\" \
                     stroke-linejoin=\"round\"{dash}{}/>",
                    color.hex(),
                    class_attr(class)
                );
            }
            Item::Circle { x, y, r, color, class } => {
                let _ = writeln!(
                    s,
                    "<circle cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"{r}\" fill=\"{}\"{}/>",
                    color.hex(),
                    class_attr(class)
                );
            }
            Item::Rect { x, y, w, h, fill, stroke } => {
                let fill = fill.map_or("none".to_string(), |f| f.hex());
                let stroke = stroke
                    .map(|st| format!(" stroke=\"{}\" stroke-width=\"1\"", st.hex()))
                    .unwrap_or_default();
                let _ = writeln!(
                    s,
                    "<rect x=\"{x:.2}\" y=\"{y:.2}\" width=\"{w:.2}\" height=\"{h:.2}\" fill=\"{fill}\"{stroke}/>"
                );
            }
            Item::Text { x, y, size, anchor, vertical, bold, color, text, class } => {
                let anchor = match anchor {
                    Anchor::Start => "start",
                    Anchor::Middle => "middle",
                    Anchor::End => "end",
                };
                let rot = if *vertical {
                    format!(" transform=\"rotate(-90 {x:.2} {y:.2})\"")
                } else {
                    String::new()
                };
                let weight = if *bold { " font-weight=\"bold\"" } else { "" };
                let _ = writeln!(
                    s,
                    "<text x=\"{x:.2}\" y=\"{y:.2}\" font-size=\"{size}\" text-anchor=\"{anchor}\" fill=\"{}\"\
                     {weight}{rot}{}>{}</text>",
                    color.hex(),
                    class_attr(class),
                    xml_escape(text)
                );
            }
        }
    }
    s.push_str("</svg>\n");
    s
}

fn paint(color: Rgb) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(color.0, color.1, color.2, 255);
    p.anti_alias = true;
    p
}

fn rasterize(c: &Canvas) -> Result<Pixmap> {
    let mut pm = Pixmap::new(c.width, c.height)
        .ok_or_else(|| Error::invalid("plot", format!("cannot allocate a {}×{} image", c.width, c.height)))?;
    pm.fill(tiny_skia::Color::WHITE);
    for item in &c.items {
        match item {
            Item::Line { pts, color, width, dash, .. } => {
                let mut pb = PathBuilder::new();
                for (i, (x, y)) in pts.iter().enumerate() {
                    if i == 0 {
                        pb.move_to(*x as f32, *y as f32);
                    } else {
                        pb.line_to(*x as f32, *y as f32);
                    }
                }
                let Some(path) = pb.finish() else { continue };
                let stroke = Stroke {
                    width: *width as f32,
                    line_join: tiny_skia::LineJoin::Round,
                    dash: dash.and_then(|(a, b)| StrokeDash::new(vec![a as f32, b as f32], 0.0)),
                    ..Stroke::default()
                };
                pm.stroke_path(&path, &paint(*color), &stroke, Transform::identity(), None);
            }
            Item::Circle { x, y, r, color, .. } => {
                if let Some(path) = PathBuilder::from_circle(*x as f32, *y as f32, *r as f32) {
                    pm.fill_path(&path, &paint(*color), FillRule::Winding, Transform::identity(), None);
                }
            }
            Item::Rect { x, y, w, h, fill, stroke } => {
                let Some(rect) = tiny_skia::Rect::from_xywh(*x as f32, *y as f32, *w as f32, *h as f32)
                else {
                    continue;
                };
                if let Some(f) = fill {
                    pm.fill_rect(rect, &paint(*f), Transform::identity(), None);
                }
                if let Some(st) = stroke {
                    let path = PathBuilder::from_rect(rect);
                    pm.stroke_path(&path, &paint(*st), &Stroke::default(), Transform::identity(), None);
                }
            }
            Item::Text { x, y, size, anchor, vertical, bold, color, text, .. } => {
                let f = face(*bold);
                let scale = (*size / f.units_per_em() as f64) as f32;
                let width = text_width(text, *size, *bold);
                let start = match anchor {
                    Anchor::Start => 0.0,
                    Anchor::Middle => -width / 2.0,
                    Anchor::End => -width,
                };
                let mut pb = PathBuilder::new();
                let mut pen = start as f32;
                for ch in text.chars() {
                    let g = f.glyph_index(ch).unwrap_or(ttf_parser::GlyphId(0));
                    f.outline_glyph(g, &mut OutlineSink { pb: &mut pb, dx: pen, scale });
                    pen += f.glyph_hor_advance(g).unwrap_or(0) as f32 * scale;
                }
                let Some(path) = pb.finish() else { continue };
                let mut t = Transform::from_translate(*x as f32, *y as f32);
                if *vertical {
                    t = t.pre_rotate(-90.0);
                }
                pm.fill_path(&path, &paint(*color), FillRule::Winding, t, None);
            }
        }
    }
    Ok(pm)
}

/// `stem` with `.ext` appended (keeps dots already in the file name).
fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s = OsString::from(stem.as_os_str());
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// Writes `stem.svg` and `stem.png` (RGB8), each atomically ([`write_atomic`]: complete or
/// absent); returns both paths. Errors: [`Error::Output`] naming the file.
pub(super) fn write_both(stem: &Path, c: &Canvas) -> Result<Vec<PathBuf>> {
    let svg = with_ext(stem, "svg");
    write_atomic_bytes(&svg, to_svg(c).as_bytes())?;
    let pm = rasterize(c)?;
    // Opaque background: premultiplied equals straight RGB.
    let rgb: Vec<u8> = pm.pixels().iter().flat_map(|p| [p.red(), p.green(), p.blue()]).collect();
    let png = with_ext(stem, "png");
    write_atomic(&png, |w| {
        PngEncoder::new(w)
            .write_image(&rgb, c.width, c.height, ExtendedColorType::Rgb8)
            .map_err(std::io::Error::other)
    })?;
    Ok(vec![svg, png])
}

// -------------------------------------------------------------------------------------------
// Axes

/// "Nice" tick positions covering `[lo, hi]` (about `n` intervals of 1, 2, 2.5 or 5 × 10^k).
pub(super) fn nice_ticks(lo: f64, hi: f64, n: usize) -> (f64, f64, Vec<f64>, usize) {
    let (lo, hi) =
        if hi > lo { (lo, hi) } else { (lo - 0.5_f64.max(lo.abs() * 0.1), hi + 0.5_f64.max(hi.abs() * 0.1)) };
    let raw = (hi - lo) / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let mult = [1.0, 2.0, 2.5, 5.0, 10.0].into_iter().find(|m| norm <= *m + 1e-9).unwrap_or(10.0);
    let step = mult * mag;
    // Tolerate rounding: a bound within 1e-9 steps of a tick is that tick.
    let a = (lo / step + 1e-9).floor() * step;
    let b = (hi / step - 1e-9).ceil() * step;
    let count = ((b - a) / step).round() as usize;
    let ticks: Vec<f64> = (0..=count).map(|i| a + i as f64 * step).collect();
    let mut decimals = (-step.log10().floor()).max(0.0) as usize;
    if (mult - 2.5).abs() < 1e-9 {
        decimals += 1;
    }
    (a, b, ticks, decimals)
}

/// One panel's data→pixel mapping.
#[derive(Clone, Copy, Debug)]
pub(super) struct Panel {
    pub(super) x0: f64,
    pub(super) y0: f64,
    pub(super) w: f64,
    pub(super) h: f64,
    pub(super) xmin: f64,
    pub(super) xmax: f64,
    pub(super) ymin: f64,
    pub(super) ymax: f64,
}

impl Panel {
    pub(super) fn px(&self, x: f64) -> f64 {
        self.x0 + (x - self.xmin) / (self.xmax - self.xmin) * self.w
    }
    pub(super) fn py(&self, y: f64) -> f64 {
        self.y0 + self.h - (y - self.ymin) / (self.ymax - self.ymin) * self.h
    }
}

const TICK_SIZE: f64 = 13.0;
const LABEL_SIZE: f64 = 15.0;
const TITLE_SIZE: f64 = 20.0;

/// Frame, grid, ticks, tick labels, axis labels and panel title.
#[allow(clippy::too_many_arguments)]
pub(super) fn draw_axes(
    c: &mut Canvas,
    p: &Panel,
    xticks: &[f64],
    xdec: usize,
    yticks: &[f64],
    ydec: usize,
    xlabel: &str,
    ylabel: &str,
    title: &str,
) {
    for &t in xticks {
        let x = p.px(t);
        c.line(vec![(x, p.y0), (x, p.y0 + p.h)], GRID, 1.0);
        c.line(vec![(x, p.y0 + p.h), (x, p.y0 + p.h + 5.0)], BLACK, 1.0);
        c.text(x, p.y0 + p.h + 20.0, TICK_SIZE, Anchor::Middle, format!("{t:.xdec$}"));
    }
    for &t in yticks {
        let y = p.py(t);
        c.line(vec![(p.x0, y), (p.x0 + p.w, y)], GRID, 1.0);
        c.line(vec![(p.x0 - 5.0, y), (p.x0, y)], BLACK, 1.0);
        c.text(p.x0 - 8.0, y + TICK_SIZE * 0.35, TICK_SIZE, Anchor::End, format!("{t:.ydec$}"));
    }
    c.items.push(Item::Rect { x: p.x0, y: p.y0, w: p.w, h: p.h, fill: None, stroke: Some(BLACK) });
    c.text(p.x0 + p.w / 2.0, p.y0 + p.h + 42.0, LABEL_SIZE, Anchor::Middle, xlabel);
    c.items.push(Item::Text {
        x: p.x0 - 48.0,
        y: p.y0 + p.h / 2.0,
        size: LABEL_SIZE,
        anchor: Anchor::Middle,
        vertical: true,
        bold: false,
        color: TEXT,
        text: ylabel.to_string(),
        class: None,
    });
    c.items.push(Item::Text {
        x: p.x0 + p.w / 2.0,
        y: p.y0 - 10.0,
        size: LABEL_SIZE + 1.0,
        anchor: Anchor::Middle,
        vertical: false,
        bold: true,
        color: TEXT,
        text: title.to_string(),
        class: None,
    });
}

/// A legend sample: how a method's entry is drawn.
#[derive(Clone, Copy)]
pub(super) enum Sample {
    Line,
    DotAndDash,
}

/// Lays legend entries out in rows centred in `[0, width)` starting at `y`; returns the height used.
pub(super) fn legend(
    c: &mut Canvas,
    names: &[String],
    y: f64,
    width: f64,
    sample: Sample,
    dry_run: bool,
) -> f64 {
    const SAMPLE_W: f64 = 34.0;
    const GAP: f64 = 8.0;
    const SPACING: f64 = 32.0;
    const ROW_H: f64 = 26.0;
    let entry_w: Vec<f64> = names.iter().map(|n| SAMPLE_W + GAP + text_width(n, LABEL_SIZE, false)).collect();
    let max_row = width - 40.0;
    let mut rows: Vec<Vec<usize>> = vec![Vec::new()];
    let mut row_w = 0.0;
    for (i, w) in entry_w.iter().enumerate() {
        let add = if rows.last().is_some_and(|r| r.is_empty()) { *w } else { SPACING + w };
        if row_w + add > max_row && !rows.last().is_some_and(|r| r.is_empty()) {
            rows.push(vec![i]);
            row_w = *w;
        } else {
            rows.last_mut().expect("non-empty").push(i);
            row_w += add;
        }
    }
    if !dry_run {
        for (r, row) in rows.iter().enumerate() {
            let total: f64 =
                row.iter().map(|i| entry_w[*i]).sum::<f64>() + SPACING * (row.len() as f64 - 1.0);
            let mut x = (width - total) / 2.0;
            let yc = y + r as f64 * ROW_H + ROW_H / 2.0;
            for &i in row {
                let color = PALETTE[i % PALETTE.len()];
                match sample {
                    Sample::Line => c.line(vec![(x, yc), (x + SAMPLE_W, yc)], color, 2.5),
                    Sample::DotAndDash => {
                        c.items.push(Item::Line {
                            pts: vec![(x, yc), (x + SAMPLE_W, yc)],
                            color,
                            width: 2.0,
                            dash: Some((6.0, 4.0)),
                            class: None,
                        });
                        c.items.push(Item::Circle {
                            x: x + SAMPLE_W / 2.0,
                            y: yc,
                            r: 4.0,
                            color,
                            class: None,
                        });
                    }
                }
                c.items.push(Item::Text {
                    x: x + SAMPLE_W + GAP,
                    y: yc + LABEL_SIZE * 0.35,
                    size: LABEL_SIZE,
                    anchor: Anchor::Start,
                    vertical: false,
                    bold: false,
                    color: TEXT,
                    text: names[i].clone(),
                    class: Some("legend-entry"),
                });
                x += entry_w[i] + SPACING;
            }
        }
    }
    rows.len() as f64 * ROW_H
}

pub(super) fn title(c: &mut Canvas, text: &str) {
    c.items.push(Item::Text {
        x: c.width as f64 / 2.0,
        y: 32.0,
        size: TITLE_SIZE,
        anchor: Anchor::Middle,
        vertical: false,
        bold: true,
        color: TEXT,
        text: text.to_string(),
        class: None,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks() {
        let (a, b, t, d) = nice_ticks(0.0, 0.25, 5);
        assert_eq!((a, b, t.len(), d), (0.0, 0.25, 6, 2));
        let (_, _, t, d) = nice_ticks(0.0, 20.0, 5);
        assert_eq!((t, d), (vec![0.0, 5.0, 10.0, 15.0, 20.0], 0));
        let (a, b, _, _) = nice_ticks(13.0, 287.0, 4);
        assert!(a <= 13.0 && b >= 287.0);
        let (a, b, _, _) = nice_ticks(3.0, 3.0, 4);
        assert!(a < 3.0 && b > 3.0);
    }

    #[test]
    fn text_has_width() {
        assert!(text_width("Δθ [°]", 15.0, false) > 20.0);
        assert!(text_width("WWW", 15.0, true) > text_width("iii", 15.0, true));
    }
}
