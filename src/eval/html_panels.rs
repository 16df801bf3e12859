//! The worst frames of `report.html`: each method's worst frames by DCRE, rendered at their
//! ground-truth and predicted poses on the GPU (batched per sequence), with their DCRE maps,
//! overlays and moved-object maps.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use super::html::HtmlOptions;
use super::html_images::{downscale_color, jpeg_uri, moved_objects_map, overlay, png_uri, resample};
use super::report::Report;
use super::summary::FrameError;
use super::{EvalFrame, Evaluation};
use crate::camera::Pose;
use crate::dataset::Predictions;
use crate::error::Result;
use crate::image::{ColorImage, DepthImage};
use crate::measures::{DcreMap, DcreMapper, DcreOptions};
use crate::render::{FrameImages, Renderer, Targets};

/// Colour-map maximum of the DCRE maps: `Ē_f`'s outlier threshold; larger errors saturate.
const MAP_MAX: f64 = 0.5;
/// Largest width of a displayed image, pixels.
const DISPLAY_WIDTH: u32 = 160;

/// One worst frame of one method: what its panel shows.
pub(super) struct Panel {
    pub(super) method: usize,
    pub(super) error: FrameError,
    /// `(caption, data URI)` per image.
    pub(super) images: Vec<(String, String)>,
    /// The DCRE map's mean over valid pixels (equal to `error.dcre` to ~1e-6), when mapped.
    pub(super) map_mean: Option<f64>,
}

impl Evaluation<'_> {
    /// The index in [`Evaluation::frames`] of frame `id`.
    fn frame_index(&self, id: &str) -> Option<usize> {
        self.frames.binary_search_by(|f| f.id.as_str().cmp(id)).ok()
    }

    /// The worst frames of every method, rendered and mapped.
    pub(super) fn worst_panels(
        &self,
        report: &Report,
        predictions: &[Predictions],
        options: &HtmlOptions,
    ) -> Result<Vec<Panel>> {
        // (method, frame index, error, predicted pose), worst first per method.
        let mut picks: Vec<(usize, usize, FrameError, Pose)> = Vec::new();
        for (mi, m) in report.methods.iter().enumerate() {
            let mut ranked: Vec<&FrameError> = m.errors.iter().filter(|e| e.dcre.is_some()).collect();
            ranked.sort_by(|a, b| {
                b.dcre.unwrap().total_cmp(&a.dcre.unwrap()).then_with(|| a.frame.cmp(&b.frame))
            });
            for e in ranked.into_iter().take(options.worst) {
                let pose = predictions[mi].poses.get(&e.frame).copied().flatten();
                if let (Some(fi), Some(pose)) = (self.frame_index(&e.frame), pose) {
                    picks.push((mi, fi, e.clone(), pose));
                }
            }
        }
        if picks.is_empty() {
            return Ok(Vec::new());
        }
        let mut by_seq: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
        for (i, p) in picks.iter().enumerate() {
            by_seq.entry(self.frames[p.1].sequence.as_str()).or_default().push(i);
        }
        let gpu = self.gpu()?;
        let renderer = Renderer::new(gpu, Default::default());
        let mapper = DcreMapper::new(
            Some(gpu),
            report.dcre_backend,
            DcreOptions { strict: self.options.strict_dcre, ..Default::default() },
        )?;
        let mut panels: Vec<Option<Panel>> = (0..picks.len()).map(|_| None).collect();
        for (seq, idx) in by_seq {
            let moved: BTreeSet<u32> =
                self.motions.get(seq).map(|m| m.iter().map(|(id, _)| *id).collect()).unwrap_or_default();
            // The distinct ground-truth frames of this sequence, then every (method, frame)
            // prediction: one list of poses, rendered in batches.
            let frames: Vec<usize> =
                idx.iter().map(|&i| picks[i].1).collect::<BTreeSet<_>>().into_iter().collect();
            // A predicted pose the renderer cannot render at (an entry beyond f32) gets no render:
            // its panel shows the rest, and a warning names the method and the frame.
            let pred_rendered: Vec<bool> = idx
                .iter()
                .map(|&i| {
                    let (mi, fi, _, pose) = &picks[i];
                    let why = crate::render::unrenderable(pose);
                    if let Some(why) = &why {
                        log::warn!(
                            "report: method {}: frame {}: no render at the predicted pose: {why}",
                            crate::error::escaped(&report.methods[*mi].summary.method),
                            self.frames[*fi].id
                        );
                    }
                    why.is_none()
                })
                .collect();
            let jobs: Vec<(Pose, usize)> = frames
                .iter()
                .map(|&fi| (self.frames[fi].ground_truth, fi))
                .chain(
                    idx.iter()
                        .zip(&pred_rendered)
                        .filter(|(_, ok)| **ok)
                        .map(|(&i, _)| (picks[i].3, picks[i].1)),
                )
                .collect();
            // Colour and ids at display size; full-size depth only where the evaluation rendered
            // it (else the map reads the dataset's PNG, as the evaluation did).
            let display = Targets { color: true, depth: false, ids: true };
            let depth_jobs: Vec<(Pose, usize)> = frames
                .iter()
                .filter(|&&fi| self.renders(&self.frames[fi]))
                .map(|&fi| (self.frames[fi].ground_truth, fi))
                .collect();
            let (images, depths): (Vec<Option<FrameImages>>, HashMap<usize, DepthImage>) =
                match (self.load_model)(seq).and_then(|m| renderer.upload(&m)) {
                    Ok(model) => {
                        let images = render_jobs(self, &renderer, &model, &jobs, display, true)?;
                        let depths =
                            render_jobs(self, &renderer, &model, &depth_jobs, Targets::DEPTH, false)?;
                        let depths = depth_jobs
                            .iter()
                            .zip(depths)
                            .filter_map(|((_, fi), d)| d.depth.map(|d| (*fi, d)))
                            .collect();
                        (images.into_iter().map(Some).collect(), depths)
                    }
                    Err(e) => {
                        log::warn!("report: sequence {seq}: no renders of its worst frames: {e}");
                        (jobs.iter().map(|_| None).collect(), HashMap::new())
                    }
                };
            let (gt_images, pred_images) = images.split_at(frames.len());
            let gt_of: HashMap<usize, &Option<FrameImages>> = frames.iter().copied().zip(gt_images).collect();
            let mut pred_images = pred_images.iter();
            for (&i, &rendered) in idx.iter().zip(&pred_rendered) {
                let (mi, fi, ref e, pose) = picks[i];
                let f = &self.frames[fi];
                let pred = if rendered { pred_images.next().and_then(Option::as_ref) } else { None };
                let shown = Shown { gt: gt_of[&fi].as_ref(), pred, depth: depths.get(&fi) };
                panels[i] = Some(self.panel(mi, e, f, shown, &pose, &mapper, &moved, options)?);
            }
        }
        Ok(panels.into_iter().flatten().collect())
    }

    /// The images of one worst frame at display size.
    #[allow(clippy::too_many_arguments)]
    fn panel(
        &self,
        method: usize,
        e: &FrameError,
        f: &EvalFrame,
        shown: Shown<'_>,
        pose: &Pose,
        mapper: &DcreMapper,
        moved: &BTreeSet<u32>,
        options: &HtmlOptions,
    ) -> Result<Panel> {
        let k = &f.intrinsics;
        let factor = display_factor(k);
        let Shown { gt, pred, depth: rendered_depth } = shown;
        let (dw, dh) = (k.width.div_ceil(factor), k.height.div_ceil(factor));
        let mut images = Vec::new();
        if let Some(data) = options.dataset {
            match data.frame(&f.id).and_then(|(_, fe)| fe.color.clone()) {
                Some(path) => match ColorImage::load(&path) {
                    Ok(img) => {
                        let img = if (img.width, img.height) == (k.width, k.height) {
                            downscale_color(&img, factor)
                        } else {
                            resample(&img, dw, dh)
                        };
                        images.push(("query colour".to_string(), jpeg_uri(&img)?));
                    }
                    Err(err) => log::warn!("report: {}: query colour not shown: {err}", f.id),
                },
                None => log::warn!("report: {}: no query colour image in the dataset", f.id),
            }
        }
        // The renders are at display size already.
        let color = |fi: Option<&FrameImages>| fi.and_then(|x| x.color.clone());
        let ids = |fi: Option<&FrameImages>| fi.and_then(|x| x.ids.clone());
        if let Some(c) = color(gt) {
            images.push(("ground-truth render".to_string(), jpeg_uri(&c)?));
        }
        if let Some(c) = color(pred) {
            images.push(("render at the predicted pose".to_string(), jpeg_uri(&c)?));
        }
        // The map's depth is the one the evaluation scored with: the PNG unless it renders.
        let depth: Option<DepthImage> = if self.renders(f) {
            rendered_depth.cloned()
        } else {
            match f.depth.as_ref().map(DepthImage::load_png_mm) {
                Some(Ok(d)) => Some(d),
                Some(Err(err)) => {
                    log::warn!("report: {}: depth for the DCRE map: {err}", f.id);
                    None
                }
                None => None,
            }
        };
        let mut map_mean = None;
        if let Some(d) = depth.filter(|d| (d.width, d.height) == (k.width, k.height)) {
            let map: DcreMap = mapper.map(&d, k, &f.ground_truth, pose)?;
            map_mean = map.mean();
            if let (Some(a), Some(b)) = (map_mean, e.dcre) {
                if (a - b).abs() > 1e-5 {
                    log::warn!("report: {}: DCRE map mean {a} differs from its DCRE {b}", f.id);
                }
            }
            images.push((
                format!("DCRE map (0 … {MAP_MAX}+)"),
                png_uri(&map.downscaled(factor).colorize(MAP_MAX))?,
            ));
        }
        if let (Some(gc), Some(pc), Some(gl), Some(pl)) = (color(gt), color(pred), ids(gt), ids(pred)) {
            images.push((
                "overlay: GT edges green, predicted magenta".to_string(),
                png_uri(&overlay(&gc, &pc, &gl, &pl))?,
            ));
        }
        if let Some(gl) = ids(gt) {
            let visible: BTreeSet<u32> = gl.data.iter().copied().filter(|id| moved.contains(id)).collect();
            let caption = if moved.is_empty() {
                "instances (no object moved in this scan)".to_string()
            } else {
                format!(
                    "instances: {} of the scan's {} moved object(s) in view, orange",
                    visible.len(),
                    moved.len()
                )
            };
            images.push((caption, png_uri(&moved_objects_map(&gl, moved))?));
        }
        Ok(Panel { method, error: e.clone(), images, map_mean })
    }
}

/// Frames rendered per batch (bounds the GPU memory of the worst-frame renders).
const RENDER_BATCH: usize = 16;

/// The integer factor from a frame's size to its display size (at most [`DISPLAY_WIDTH`] wide).
fn display_factor(k: &crate::camera::Intrinsics) -> u32 {
    k.width.div_ceil(DISPLAY_WIDTH).max(1)
}

/// What the renders give one panel: display-size colour and ids at the ground truth and at the
/// prediction, and the full-size ground-truth depth where the evaluation rendered depth.
struct Shown<'a> {
    gt: Option<&'a FrameImages>,
    pred: Option<&'a FrameImages>,
    depth: Option<&'a DepthImage>,
}

/// Renders `(pose, frame index)` jobs with `targets` (at display size when `display`, with the
/// intrinsics scaled by 1 / [`display_factor`]): consecutive jobs with equal intrinsics in one
/// `Renderer::render_read_batch` of at most [`RENDER_BATCH`] poses (each frame's copy encoded
/// right after its render pass).
fn render_jobs(
    eval: &Evaluation<'_>,
    renderer: &Renderer,
    model: &crate::render::GpuModel,
    jobs: &[(Pose, usize)],
    targets: Targets,
    display: bool,
) -> Result<Vec<FrameImages>> {
    let mut out = Vec::with_capacity(jobs.len());
    let mut i = 0;
    while i < jobs.len() {
        let k = eval.frames[jobs[i].1].intrinsics;
        let mut j = i + 1;
        while j < jobs.len() && j - i < RENDER_BATCH && eval.frames[jobs[j].1].intrinsics == k {
            j += 1;
        }
        let poses: Vec<Pose> = jobs[i..j].iter().map(|(p, _)| *p).collect();
        let k = if display { k.scaled(1.0 / display_factor(&k) as f64) } else { k };
        out.extend(renderer.render_read_batch(model, &poses, &k, targets)?);
        i = j;
    }
    Ok(out)
}
