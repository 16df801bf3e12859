//! The scene seen from above in `report.html` (docs/report.md): the ground-truth trajectory as
//! a line and every estimated camera centre as a dot coloured by its error, drawn over a render
//! of the scene's mesh from a camera high above it looking straight down (or over a plain
//! background without a mesh), one view per scene with a method selector (radio buttons and CSS,
//! no script).
//!
//! The view camera is a pinhole camera [`VIEW_HEIGHT_M`] above the clip height (the highest
//! ground-truth camera plus [`CLIP_ABOVE_M`]): its near plane cuts the ceiling away, its narrow
//! field of view keeps the parallax between heights at a few percent, and the overlay is
//! projected with the same camera, so a dot lies exactly over the rendered point it stands for.

use glam::{DMat4, DVec3};
use maud::{html, Markup, PreEscaped};

use super::html_images::{jpeg_uri, png_uri};
use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::image::ColorImage;
use crate::model::Model;
use crate::render::{RenderOptions, Renderer, Targets};

/// Height of the view camera above the clip height, metres.
pub(super) const VIEW_HEIGHT_M: f64 = 100.0;
/// The clip height is this far above the highest ground-truth camera, metres.
pub(super) const CLIP_ABOVE_M: f64 = 0.4;
/// The longer side of a view, pixels.
const VIEW_PX: u32 = 560;
/// Colour stops of the error scale, from no error to the scale's maximum (and above).
const SCALE: [(u8, u8, u8); 5] =
    [(26, 152, 80), (145, 207, 96), (254, 224, 139), (252, 141, 89), (215, 48, 39)];
/// Background where no surface is rendered (or without a mesh).
const BACKGROUND: [u8; 4] = [244, 244, 244, 255];

/// One method's estimates in a [`TopDownScene`].
#[derive(Clone, Debug, PartialEq)]
pub struct TopDownMethod {
    /// The method's name.
    pub name: String,
    /// Per ground-truth frame of the scene: the estimated camera centre (world frame) and its
    /// error, or `None` without an estimate.
    pub estimates: Vec<Option<(DVec3, f64)>>,
}

/// One scene seen from above.
#[derive(Clone, Debug)]
pub struct TopDownScene {
    /// The scene's name.
    pub scene: String,
    /// Its ground-truth frames' names, in trajectory order.
    pub frames: Vec<String>,
    /// Their ground-truth poses, camera-to-world.
    pub ground_truth: Vec<Pose>,
    /// The world's up direction (unit).
    pub up: DVec3,
    /// The scene's mesh, drawn under the trajectory when given.
    pub mesh: Option<Model>,
    /// What the dots' colour shows, with its unit.
    pub error_label: String,
    /// The error at the top of the colour scale (larger errors saturate).
    pub error_max: f64,
    /// Each method's estimates.
    pub methods: Vec<TopDownMethod>,
}

/// The camera a scene is seen from: a pinhole camera above the scene looking along `−up`,
/// image x along the first horizontal axis and image up along the second.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TopDownCamera {
    /// Camera-to-world.
    pub pose: Pose,
    /// Its intrinsics (the view's size).
    pub k: Intrinsics,
    /// Distance from the camera to the clip height (the near plane), metres.
    pub near: f64,
    /// Distance to the far plane, metres.
    pub far: f64,
}

/// A horizontal unit axis: the world axis least aligned with `up`, made perpendicular to it.
fn horizontal(up: DVec3) -> DVec3 {
    let axes = [DVec3::X, DVec3::Y, DVec3::Z];
    let a = axes.into_iter().min_by(|a, b| a.dot(up).abs().total_cmp(&b.dot(up).abs())).expect("three");
    (a - up * a.dot(up)).normalize()
}

impl TopDownCamera {
    /// The camera that sees `points` (the ground-truth camera centres; at least one) and, when
    /// given, the horizontal extent of `mesh_bounds` (min and max corners, clamped to 5 m
    /// around the points), with a margin, from 100 m above the clip height. The
    /// longer side of the image is 560 pixels. Errors: no points, a zero `up`.
    pub fn frame(points: &[DVec3], up: DVec3, mesh_bounds: Option<(DVec3, DVec3)>) -> Result<TopDownCamera> {
        let up = up.try_normalize().ok_or_else(|| Error::invalid("top-down view", "up direction is zero"))?;
        if points.is_empty() {
            return Err(Error::invalid("top-down view", "no ground-truth camera"));
        }
        let e1 = horizontal(up);
        let e2 = up.cross(e1);
        let coords = |p: DVec3| (p.dot(e1), p.dot(e2), p.dot(up));
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let grow = |c: (f64, f64, f64), lo: &mut [f64; 3], hi: &mut [f64; 3]| {
            for (k, v) in [c.0, c.1, c.2].into_iter().enumerate() {
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
            }
        };
        for p in points {
            grow(coords(*p), &mut lo, &mut hi);
        }
        let (cam_lo, cam_hi) = (lo, hi);
        if let Some((a, b)) = mesh_bounds {
            for corner in 0..8 {
                let p = DVec3::new(
                    if corner & 1 == 0 { a.x } else { b.x },
                    if corner & 2 == 0 { a.y } else { b.y },
                    if corner & 4 == 0 { a.z } else { b.z },
                );
                let (x, y, h) = coords(p);
                let clamp = |v: f64, k: usize| v.clamp(cam_lo[k] - 5.0, cam_hi[k] + 5.0);
                grow((clamp(x, 0), clamp(y, 1), clamp(h, 2)), &mut lo, &mut hi);
            }
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0);
        let margin = (0.1 * extent).max(0.5);
        let (ex, ey) = ((hi[0] - lo[0]).max(1.0) + 2.0 * margin, (hi[1] - lo[1]).max(1.0) + 2.0 * margin);
        let (w, h) = if ex >= ey {
            (VIEW_PX, ((VIEW_PX as f64 * ey / ex).round() as u32).max(120))
        } else {
            (((VIEW_PX as f64 * ex / ey).round() as u32).max(120), VIEW_PX)
        };
        let clip = cam_hi[2] + CLIP_ABOVE_M;
        let eye_h = clip + VIEW_HEIGHT_M;
        let (m1, m2) = ((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0);
        let eye = e1 * m1 + e2 * m2 + up * eye_h;
        // The image spans the extent at the mean camera height.
        let mean_h = points.iter().map(|p| p.dot(up)).sum::<f64>() / points.len() as f64;
        let depth = eye_h - mean_h;
        let f = (w as f64 / ex).min(h as f64 / ey) * depth;
        let k = Intrinsics::new(f, f, (w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0, w, h);
        // Camera axes: x = e1, y = −e2 (image up is e2), z = −up.
        let pose = Pose::new(DMat4::from_cols(
            e1.extend(0.0),
            (-e2).extend(0.0),
            (-up).extend(0.0),
            eye.extend(1.0),
        ));
        let floor = lo[2].min(cam_lo[2] - 3.0);
        Ok(TopDownCamera { pose, k, near: VIEW_HEIGHT_M, far: eye_h - floor + 1.0 })
    }

    /// The pixel (centres at integers) a world point projects to.
    pub fn project(&self, p: DVec3) -> (f64, f64) {
        let c = self.pose.world_from_camera.inverse().transform_point3(p);
        self.k.project(c)
    }
}

/// The scene's mesh rendered by `camera` (colour, and the instance ids for tests), the pixels
/// without a surface set to the background colour.
pub(crate) fn render_view(
    gpu: &Gpu,
    mesh: &Model,
    camera: &TopDownCamera,
) -> Result<(ColorImage, crate::image::IdImage)> {
    let options = RenderOptions { near: camera.near as f32, far: camera.far as f32, ..Default::default() };
    let renderer = Renderer::new(gpu, options);
    let model = renderer.upload(mesh)?;
    let targets = Targets { color: true, depth: false, ids: true };
    let mut images = renderer.render_read_batch(&model, &[camera.pose], &camera.k, targets)?;
    let images = images.pop().ok_or_else(|| Error::invalid("top-down view", "no render"))?;
    let (Some(mut color), Some(ids)) = (images.color, images.ids) else {
        return Err(Error::invalid("top-down view", "the render has no colour or ids"));
    };
    for (c, id) in color.data.iter_mut().zip(&ids.data) {
        if *id == 0 && c[3] == 0 {
            *c = BACKGROUND;
        }
    }
    Ok((color, ids))
}

/// The error scale's colour at `v` of `max` (saturating; NaN is the top colour).
fn scale_color(v: f64, max: f64) -> String {
    let t = if v.is_finite() { (v / max).clamp(0.0, 1.0) } else { 1.0 };
    let x = t * (SCALE.len() - 1) as f64;
    let i = (x.floor() as usize).min(SCALE.len() - 2);
    let f = x - i as f64;
    let (a, b) = (SCALE[i], SCALE[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * f).round() as u8;
    format!("#{:02x}{:02x}{:02x}", mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The axis-aligned bounds of a model's vertices.
fn bounds(m: &Model) -> Option<(DVec3, DVec3)> {
    let mut it = m.positions.iter().map(|p| p.as_dvec3());
    let first = it.next()?;
    Some(it.fold((first, first), |(a, b), p| (a.min(p), b.max(p))))
}

/// A dot of a view: the ground-truth centre and the estimated centre (SVG coordinates), the
/// frame's name, the error.
type Dot<'a> = ((f64, f64), (f64, f64), &'a str, f64);

/// One method's layer of a view: its estimates inside the view as dots (with the line from
/// each dot's ground truth), and the counts of the frames without an estimate and outside it.
struct Layer<'a> {
    name: &'a str,
    dots: Vec<Dot<'a>>,
    missing: usize,
    outside: usize,
    frames: usize,
}

/// The HTML of the views of `scenes` (a heading each, the method selector, the SVG) and the CSS
/// rules of the selector. A scene's mesh is rendered on `gpu`; without a GPU or when the render
/// fails (warned), the trajectory is drawn alone. Every text and attribute value is escaped by
/// the template; the CSS rules (built from indices only) are the one raw part.
pub(crate) fn views_html(gpu: Option<&Gpu>, scenes: &[TopDownScene]) -> Result<Markup> {
    let methods = scenes.iter().map(|s| s.methods.len()).max().unwrap_or(0);
    let mut css = String::from(
        ".td g.tdm{display:none}.td label{margin-right:12px;font-size:13px}.td svg.topdown{display:block;margin-top:6px}",
    );
    for m in 0..methods {
        css.push_str(&format!(".td input.r{m}:checked~svg g.tdm{m}{{display:inline}}"));
    }
    let mut views = Vec::with_capacity(scenes.len());
    for (si, s) in scenes.iter().enumerate() {
        let centres: Vec<DVec3> = s.ground_truth.iter().map(Pose::center).collect();
        let camera = TopDownCamera::frame(&centres, s.up, s.mesh.as_ref().and_then(bounds))?;
        let (w, ht) = (camera.k.width as f64, camera.k.height as f64);
        let base = match (gpu, &s.mesh) {
            (Some(gpu), Some(mesh)) => match render_view(gpu, mesh, &camera) {
                Ok((color, _)) => Some(jpeg_uri(&color).or_else(|_| png_uri(&color))?),
                Err(e) => {
                    log::warn!("report: scene {}: no render from above: {e}", s.scene);
                    None
                }
            },
            _ => None,
        };
        // Pixel (u, v) covers [u − 0.5, u + 0.5): its centre is at u + 0.5 in the SVG.
        let xy = |p: DVec3| {
            let (u, v) = camera.project(p);
            (u + 0.5, v + 0.5)
        };
        let inside = |(x, y): (f64, f64)| x >= 0.0 && y >= 0.0 && x <= w && y <= ht;
        let trajectory: Vec<String> = centres
            .iter()
            .map(|c| {
                let (x, y) = xy(*c);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let layers: Vec<Layer> = s
            .methods
            .iter()
            .map(|m| {
                let mut layer = Layer {
                    name: &m.name,
                    dots: Vec::new(),
                    missing: 0,
                    outside: 0,
                    frames: m.estimates.len(),
                };
                for (fi, e) in m.estimates.iter().enumerate() {
                    let Some((c, err)) = e else {
                        layer.missing += 1;
                        continue;
                    };
                    let p = xy(*c);
                    if !inside(p) {
                        layer.outside += 1;
                        continue;
                    }
                    layer.dots.push((xy(centres[fi]), p, &s.frames[fi], *err));
                }
                layer
            })
            .collect();
        let legend_h = 72.0;
        let (x0, bar_w, steps) = (10.0, 200.0, 20);
        views.push(html! {
            div class="td" data-scene=(s.scene) {
                h3 { (s.scene) }
                p class="meta" {
                    @if base.is_some() {
                        "Over a render of the scene's mesh seen from above (the ceiling cut away)."
                    } @else {
                        "No mesh: the ground-truth trajectory alone."
                    }
                }
                @for (mi, m) in s.methods.iter().enumerate() {
                    input type="radio" class=(format!("r{mi}")) name=(format!("td{si}")) id=(format!("td{si}-{mi}")) checked[mi == 0];
                    label for=(format!("td{si}-{mi}")) { (m.name) }
                }
                // The view is a block under the selector row (`display:block`).
                svg class="topdown" xmlns="http://www.w3.org/2000/svg" viewBox=(format!("0 0 {w} {}", ht + legend_h))
                    width=(w) height=(ht + legend_h) {
                    @if let Some(uri) = &base {
                        image href=(uri) x="0" y="0" width=(w) height=(ht) {}
                    } @else {
                        rect x="0" y="0" width=(w) height=(ht) fill="#f4f4f4" {}
                    }
                    polyline points=(trajectory.join(" ")) fill="none" stroke="#111" stroke-width="1.6" opacity="0.85" {}
                    @for (mi, l) in layers.iter().enumerate() {
                        g class=(format!("tdm tdm{mi}")) {
                            @for ((gx, gy), (x, y), _, _) in &l.dots {
                                line x1=(format!("{gx:.1}")) y1=(format!("{gy:.1}")) x2=(format!("{x:.1}")) y2=(format!("{y:.1}"))
                                    stroke="#555" stroke-width="0.7" {}
                            }
                            @for (_, (x, y), frame, err) in &l.dots {
                                circle cx=(format!("{x:.1}")) cy=(format!("{y:.1}")) r="3.6" fill=(scale_color(*err, s.error_max))
                                    stroke="#222" stroke-width="0.6" {
                                    title {
                                        (frame) ": " (s.error_label) " "
                                        @if err.is_finite() { (format!("{err:.3}")) } @else { "n/a" }
                                    }
                                }
                            }
                            text x="10" y=(format!("{:.1}", ht + 64.0)) font-size="12" {
                                (l.name) ": " (l.missing) " of " (l.frames) " frames without an estimate"
                                @if l.outside > 0 { ", " (l.outside) " outside the view" }
                            }
                        }
                    }
                    // The colour scale.
                    @for i in 0..steps {
                        rect x=(format!("{:.1}", x0 + bar_w * i as f64 / steps as f64)) y=(ht + 8.0)
                            width=(format!("{:.1}", bar_w / steps as f64 + 0.2)) height="10"
                            fill=(scale_color(s.error_max * (i as f64 + 0.5) / steps as f64, s.error_max)) {}
                    }
                    text x=(x0) y=(format!("{:.1}", ht + 31.0)) font-size="11" { "0" }
                    text x=(format!("{:.1}", x0 + bar_w)) y=(format!("{:.1}", ht + 31.0)) font-size="11" text-anchor="end" {
                        (s.error_max) "+"
                    }
                    text x=(format!("{:.1}", x0 + bar_w + 10.0)) y=(format!("{:.1}", ht + 17.0)) font-size="12" { (s.error_label) }
                    text x=(x0) y=(format!("{:.1}", ht + 47.0)) font-size="12" { "black line: ground truth" }
                }
            }
        });
    }
    Ok(html! {
        style { (PreEscaped(css)) }
        @for v in &views { (v) }
    })
}

/// The scenes' errors collected into the colour scale's maximum: the smallest of 1, 2, 2.5, 5 ×
/// 10ᵏ at or above the 90th percentile of the finite errors, at least `floor`.
pub(crate) fn scale_max(errors: impl IntoIterator<Item = f64>, floor: f64) -> f64 {
    let mut e: Vec<f64> = errors.into_iter().filter(|v| v.is_finite()).collect();
    if e.is_empty() {
        return floor;
    }
    e.sort_by(f64::total_cmp);
    let p90 = e[((e.len() - 1) as f64 * 0.9).round() as usize];
    nice_ceil(p90).max(floor)
}

/// The smallest of 1, 2, 2.5, 5 × 10ᵏ at or above `v` (> 0).
pub(crate) fn nice_ceil(v: f64) -> f64 {
    if v.is_nan() || v <= 0.0 {
        return 0.0;
    }
    let mag = 10f64.powf(v.log10().floor());
    let m = [1.0, 2.0, 2.5, 5.0, 10.0].into_iter().find(|m| m * mag >= v * (1.0 - 1e-12)).unwrap_or(10.0);
    m * mag
}

/// The up direction of a world frame whose up is not documented. Hand-held cameras are held
/// without roll, so their image-right axes (`x`) are horizontal while they pitch and turn: up is
/// the direction most nearly perpendicular to all of them (the eigenvector of `Σ x xᵀ` with the
/// smallest eigenvalue, by power iteration on `tr·I − Σ x xᵀ` from the mean image-up `−y`), on
/// the side of the mean image-up, and snapped to the nearest world axis when within 20° of it.
/// Cameras that all face one way leave that direction undetermined; the mean image-up (tilted by
/// their pitch) is then the answer. Z without cameras.
pub fn up_from_cameras(poses: &[Pose]) -> DVec3 {
    let sum: DVec3 = poses.iter().map(|p| -p.world_from_camera.y_axis.truncate()).sum();
    let Some(image_up) = sum.try_normalize() else { return DVec3::Z };
    let mut m = glam::DMat3::ZERO;
    for p in poses {
        let x = p.world_from_camera.x_axis.truncate();
        m += glam::DMat3::from_cols(x * x.x, x * x.y, x * x.z);
    }
    let trace = m.x_axis.x + m.y_axis.y + m.z_axis.z;
    let shifted = glam::DMat3::from_diagonal(DVec3::splat(trace)) - m;
    let mut v = image_up;
    for _ in 0..200 {
        match (shifted * v).try_normalize() {
            Some(next) => v = next,
            None => break,
        }
    }
    let up = if v.dot(image_up) < 0.0 { -v } else { v };
    for axis in [DVec3::X, DVec3::Y, DVec3::Z, -DVec3::X, -DVec3::Y, -DVec3::Z] {
        if up.dot(axis) > 20f64.to_radians().cos() {
            return axis;
        }
    }
    up
}

impl super::Evaluation<'_> {
    /// The evaluation's sequences seen from above: the ground truth of each sequence, every
    /// method's predicted centres coloured by their DCRE (scale 0 … 0.5, `Ē_f`'s outlier
    /// threshold), over the sequence's model; up is the world's z axis (docs/conventions.md:
    /// 3RScan meshes are z-up, as are the generated scans). A model that cannot be loaded leaves
    /// the trajectory alone (warned).
    pub(super) fn topdown_scenes(
        &self,
        report: &super::Report,
        predictions: &[crate::dataset::Predictions],
    ) -> Vec<TopDownScene> {
        let dcre: Vec<std::collections::HashMap<&str, Option<f64>>> = report
            .methods
            .iter()
            .map(|m| m.errors.iter().map(|e| (e.frame.as_str(), e.dcre)).collect())
            .collect();
        let mut out: Vec<TopDownScene> = Vec::new();
        for seq in self.sequences() {
            let frames: Vec<&super::EvalFrame> = self.frames.iter().filter(|f| &f.sequence == seq).collect();
            if frames.is_empty() {
                continue;
            }
            let mesh = match (self.load_model)(seq) {
                Ok(m) => Some(m),
                Err(e) => {
                    log::warn!("report: sequence {seq}: no mesh for the view from above: {e}");
                    None
                }
            };
            let methods = report
                .methods
                .iter()
                .zip(predictions)
                .zip(&dcre)
                .map(|((m, p), d)| TopDownMethod {
                    name: m.summary.method.clone(),
                    estimates: frames
                        .iter()
                        .map(|f| {
                            let pose = p.poses.get(&f.id).copied().flatten()?;
                            let e = d.get(f.id.as_str()).copied().flatten().unwrap_or(f64::NAN);
                            Some((pose.center(), e))
                        })
                        .collect(),
                })
                .collect();
            out.push(TopDownScene {
                scene: seq.clone(),
                frames: frames.iter().map(|f| f.id.clone()).collect(),
                ground_truth: frames.iter().map(|f| f.ground_truth).collect(),
                up: DVec3::Z,
                mesh,
                error_label: "DCRE".into(),
                error_max: 0.5,
                methods,
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cameras() -> Vec<DVec3> {
        vec![DVec3::new(1.0, 1.0, 1.5), DVec3::new(4.0, 2.0, 1.2), DVec3::new(2.0, 3.0, 1.6)]
    }

    #[test]
    fn a_known_point_lands_on_a_known_pixel() {
        let cam = TopDownCamera::frame(&cameras(), DVec3::Z, None).unwrap();
        let k = cam.k;
        // The centre of the cameras' bounds, at any height, projects to the image centre.
        for h in [0.0, 1.5] {
            let (u, v) = cam.project(DVec3::new(2.5, 2.0, h));
            assert!((u - k.cx).abs() < 1e-9 && (v - k.cy).abs() < 1e-9, "{u} {v}");
        }
        // 1 m along +x at depth d is f / d pixels to the right; +y is up in the image.
        let d = VIEW_HEIGHT_M + CLIP_ABOVE_M + 1.6 - 1.0;
        let (u, _) = cam.project(DVec3::new(3.5, 2.0, 1.0));
        assert!((u - (k.cx + k.fx / d)).abs() < 1e-9);
        let (_, v) = cam.project(DVec3::new(2.5, 3.0, 1.0));
        assert!((v - (k.cy - k.fy / d)).abs() < 1e-9);
        // Every camera is inside the image; the longer side is 560 px.
        assert_eq!(k.width.max(k.height), VIEW_PX);
        for c in cameras() {
            let (u, v) = cam.project(c);
            assert!(u > 0.0 && v > 0.0 && u < k.width as f64 - 1.0 && v < k.height as f64 - 1.0);
        }
        // Negative control: with y up the same point lands elsewhere.
        let other = TopDownCamera::frame(&cameras(), DVec3::Y, None).unwrap();
        let (u2, v2) = other.project(DVec3::new(3.5, 2.0, 1.0));
        assert!((u2 - u).abs() + (v2 - k.cy).abs() > 1.0);
        assert!(TopDownCamera::frame(&[], DVec3::Z, None).is_err());
        assert!(TopDownCamera::frame(&cameras(), DVec3::ZERO, None).is_err());
    }

    #[test]
    fn up_from_upright_cameras_snaps_to_the_axis() {
        let poses: Vec<Pose> = (0..8)
            .map(|i| {
                let a = i as f64 * 0.8;
                let eye = DVec3::new(a.cos(), a.sin(), 1.4);
                Pose::look_at(eye, eye + DVec3::new(-a.sin(), a.cos(), -0.3), DVec3::Z).unwrap()
            })
            .collect();
        assert_eq!(up_from_cameras(&poses), DVec3::Z);
        // Pitched 40° down while turning 40°: the mean image-up is far off z, the level x axes are not.
        let pitched: Vec<Pose> = (0..8)
            .map(|i| {
                let a = i as f64 * 0.1;
                let eye = DVec3::new(a.cos(), a.sin(), 1.4);
                let ahead = DVec3::new(-a.sin(), a.cos(), 0.0) * 40f64.to_radians().cos();
                Pose::look_at(eye, eye + ahead - DVec3::Z * 40f64.to_radians().sin(), DVec3::Z).unwrap()
            })
            .collect();
        let mean_up: DVec3 = pitched.iter().map(|p| -p.world_from_camera.y_axis.truncate()).sum();
        assert!(mean_up.normalize().dot(DVec3::Z) < 30f64.to_radians().cos(), "the control is tilted");
        assert_eq!(up_from_cameras(&pitched), DVec3::Z);
        let flipped: Vec<Pose> = poses
            .iter()
            .map(|p| p.transformed(DMat4::from_rotation_x(-std::f64::consts::FRAC_PI_2)))
            .collect();
        assert_eq!(up_from_cameras(&flipped), DVec3::Y);
        assert_eq!(up_from_cameras(&[]), DVec3::Z);
    }

    #[test]
    fn scale_max_and_colours() {
        assert_eq!(nice_ceil(0.07), 0.1);
        assert_eq!(nice_ceil(0.2), 0.2);
        assert_eq!(nice_ceil(2.1), 2.5);
        assert_eq!(scale_max([0.01, 0.02, f64::INFINITY], 0.05), 0.05);
        assert_eq!(scale_max((1..=10).map(|i| i as f64 / 10.0), 0.05), 1.0);
        assert_eq!(scale_color(0.0, 1.0), "#1a9850");
        assert_eq!(scale_color(5.0, 1.0), "#d73027");
        assert_eq!(scale_color(f64::NAN, 1.0), "#d73027");
    }

    #[cfg(feature = "synth")]
    #[test]
    fn the_render_puts_the_floor_under_the_cameras() {
        use crate::synth::{scene_models, trajectories, SynthConfig, SynthSize};
        let config = SynthConfig { seed: 7, size: SynthSize::Small, scenes: Some(1), ..Default::default() };
        let (name, _, poses) = trajectories(&config).unwrap().into_iter().next().unwrap();
        let model = scene_models(&config).unwrap().into_iter().find(|(n, _)| *n == name).unwrap().1;
        let centres: Vec<DVec3> = poses.iter().step_by(10).map(Pose::center).collect();
        let gpu = Gpu::new(&crate::gpu::GpuOptions::cpu()).unwrap();
        let cam = TopDownCamera::frame(&centres, DVec3::Z, bounds(&model)).unwrap();
        let (color, ids) = render_view(&gpu, &model, &cam).unwrap();
        assert_eq!((color.width, color.height), (cam.k.width, cam.k.height));
        let floor_under = |model_shift: f64| {
            centres
                .iter()
                .filter(|c| {
                    // The floor point below the camera (the generated floor is z = 0).
                    let (u, v) = cam.project(DVec3::new(c.x + model_shift, c.y, 0.0));
                    let id = *ids.get(u.round() as u32, v.round() as u32);
                    id == 1 || id >= 8
                })
                .count()
        };
        // The pixel under each camera is floor (id 1) or an object standing on it.
        let hit = floor_under(0.0);
        assert!(hit * 10 >= centres.len() * 9, "{hit} of {}", centres.len());
        let floor = centres
            .iter()
            .filter(|c| {
                let (u, v) = cam.project(DVec3::new(c.x, c.y, 0.0));
                *ids.get(u.round() as u32, v.round() as u32) == 1
            })
            .count();
        assert!(floor * 2 >= centres.len(), "floor under {floor} of {}", centres.len());
        // The ceiling is cut away: no pixel shows it.
        assert!(!ids.data.contains(&2));
        // Negative control: 30 m away from the cameras there is no surface.
        assert_eq!(
            centres
                .iter()
                .filter(|c| {
                    let (u, v) = cam.project(DVec3::new(c.x + 30.0, c.y, 0.0));
                    u >= 0.0 && u < cam.k.width as f64 && *ids.get(u as u32, v.round() as u32) != 0
                })
                .count(),
            0
        );
    }
}
