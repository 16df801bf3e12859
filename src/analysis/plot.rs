//! Figures a person would rather see than read: the paper's cumulative error curves (Fig. 6) and
//! change-correlation plots (Fig. 7), each written as an SVG and a PNG.
//!
//! How: each figure is laid out once as a list of primitives (polylines, circles, rectangles,
//! text) in pixel units; one backend writes them as SVG text, the other rasterises them with
//! `tiny-skia` (anti-aliased) into a PNG. Text in the PNG is drawn from the glyph outlines of
//! DejaVu Sans (embedded from the `dejavu` crate, read with `ttf-parser`), so the PNG needs no
//! system font and no download; the SVG names `DejaVu Sans` first and falls back to any sans-serif
//! font, and the layout (legend widths) uses DejaVu's advances.

use std::ffi::OsString;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use tiny_skia::{FillRule, Paint, PathBuilder, Pixmap, Stroke, StrokeDash, Transform};

use super::filters::{BinPoint, Measure, E_F_THRESHOLD};
use crate::atomic_write::{write_atomic, write_atomic_bytes};
use crate::error::{Error, Result};
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};

// -------------------------------------------------------------------------------------------
// Primitives

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rgb(u8, u8, u8);

impl Rgb {
    fn hex(&self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

const BLACK: Rgb = Rgb(0, 0, 0);
const GRID: Rgb = Rgb(225, 225, 225);
const MARKER: Rgb = Rgb(120, 120, 120);
const TEXT: Rgb = Rgb(30, 30, 30);

/// Method colours (the "tab10" palette), cycled.
const PALETTE: [Rgb; 10] = [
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
enum Anchor {
    Start,
    Middle,
    End,
}

#[derive(Clone, Debug)]
enum Item {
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
struct Canvas {
    width: u32,
    height: u32,
    items: Vec<Item>,
}

impl Canvas {
    fn new(width: u32, height: u32) -> Self {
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
fn write_both(stem: &Path, c: &Canvas) -> Result<Vec<PathBuf>> {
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
fn nice_ticks(lo: f64, hi: f64, n: usize) -> (f64, f64, Vec<f64>, usize) {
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
struct Panel {
    x0: f64,
    y0: f64,
    w: f64,
    h: f64,
    xmin: f64,
    xmax: f64,
    ymin: f64,
    ymax: f64,
}

impl Panel {
    fn px(&self, x: f64) -> f64 {
        self.x0 + (x - self.xmin) / (self.xmax - self.xmin) * self.w
    }
    fn py(&self, y: f64) -> f64 {
        self.y0 + self.h - (y - self.ymin) / (self.ymax - self.ymin) * self.h
    }
}

const TICK_SIZE: f64 = 13.0;
const LABEL_SIZE: f64 = 15.0;
const TITLE_SIZE: f64 = 20.0;

/// Frame, grid, ticks, tick labels, axis labels and panel title.
#[allow(clippy::too_many_arguments)]
fn draw_axes(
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
enum Sample {
    Line,
    DotAndDash,
}

/// Lays legend entries out in rows centred in `[0, width)` starting at `y`; returns the height used.
fn legend(c: &mut Canvas, names: &[String], y: f64, width: f64, sample: Sample, dry_run: bool) -> f64 {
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

fn title(c: &mut Canvas, text: &str) {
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
fn cumulative(errors: &[f64], total: usize, xmax: f64, n: usize) -> Vec<(f64, f64)> {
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
    fn cumulative_counts_below() {
        let c = cumulative(&[0.1, 0.2, f64::NAN, 0.2], 8, 0.4, 4);
        let ys: Vec<f64> = c.iter().map(|p| p.1).collect();
        // x = 0, 0.1, 0.2, 0.3, 0.4: strictly below.
        assert_eq!(ys, [0.0, 0.0, 1.0 / 8.0, 3.0 / 8.0, 3.0 / 8.0]);
    }

    #[test]
    fn text_has_width() {
        assert!(text_width("Δθ [°]", 15.0, false) > 20.0);
        assert!(text_width("WWW", 15.0, true) > text_width("iii", 15.0, true));
    }
}
