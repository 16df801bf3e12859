//! The evaluation (SPEC §4, §5, §9, §11): score prediction files against a dataset's ground truth.
//!
//! ```no_run
//! use relocbench::dataset::{Dataset, Split};
//! use relocbench::eval::{EvalOptions, Evaluation, ParseOptions, Predictions, Selection};
//! # fn main() -> relocbench::Result<()> {
//! let data = Dataset::open("data/rio10")?;
//! let eval = Evaluation::new(&data, &Selection::Split(Split::Val), EvalOptions::default())?;
//! let preds = Predictions::read("grove.txt", ParseOptions::default())?;
//! let report = eval.run(&[preds], &())?;
//! print!("{}", report.table_text());
//! report.write(std::path::Path::new("out"))?;
//! # Ok(()) }
//! ```
//!
//! Per ground-truth frame, the depth is read once (decoded in parallel with rayon) and shared by
//! every method; each predicted frame gets `Δt`, `Δθ` (f64, [`crate::measures::pose_error()`]) and its
//! DCRE (f32 kernel with f64 sums). Frames whose depth is missing or empty get no DCRE: they are
//! counted (`missing_depth`) and never count as successes.

mod dataset;
mod depth;
pub mod predictions;
pub mod report;
pub mod summary;

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::sync::OnceLock;

use glam::DMat4;
use rayon::prelude::*;

pub use crate::dataset::write_predictions;
pub use dataset::Selection;
use depth::FrameDepth;
pub use depth::{dcre, load_depth_png};
pub use predictions::{ParseIssues, ParseOptions, Predictions};
pub use report::{MethodReport, ProblemList, Report};
pub use summary::{FrameError, ProblemCounts, Summary, TABLE3_COLUMNS};

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::gpu::{Gpu, GpuOptions};
use crate::image::{DepthImage, IdImage};
use crate::measures::pose_error;
use crate::model::Model;
use crate::render::{FrameImages, GpuModel, Renderer, Targets};

/// Where the depth `D` of a ground-truth frame comes from (SPEC §4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DepthMode {
    /// The dataset's `rendered.depth.png` when it exists, else rendered from the sequence's model.
    #[default]
    Auto,
    /// Only the dataset's depth PNGs; a missing file is an error for that frame (counted).
    Png,
    /// Always render `R_D(M_s, P, K)` from the sequence's model on the GPU.
    Render,
}

/// Options of an [`Evaluation`].
#[derive(Clone, Debug, Default)]
pub struct EvalOptions {
    /// Where depth comes from.
    pub depth: DepthMode,
    /// Strict DCRE: points behind the predicted camera (`X̂z ≤ 0`) count as error 1 (SPEC §4; the
    /// public evaluation does not special-case them, the default).
    pub strict_dcre: bool,
    /// The GPU to render with (created on first need when `None`).
    pub gpu: Option<Gpu>,
}

/// Progress reporting for long evaluations (the CLI shows a progress bar). `()` reports nothing.
pub trait Progress: Sync {
    /// A stage with `total` steps begins.
    fn start(&self, _stage: &str, _total: u64) {}
    /// `n` more steps are done.
    fn advance(&self, _n: u64) {}
    /// The stage is done.
    fn finish(&self) {}
}

impl Progress for () {}

/// One ground-truth frame to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalFrame {
    /// `seqXX_YY/frame-NNNNNN`.
    pub id: String,
    /// The sequence (`seqXX_YY`).
    pub sequence: String,
    /// The frame's intrinsics.
    pub intrinsics: Intrinsics,
    /// Ground-truth camera-to-world pose.
    pub ground_truth: Pose,
    /// The depth PNG (16-bit mm), when the dataset has the file.
    pub depth: Option<PathBuf>,
    /// The instance PNG (16-bit ids), when the dataset has the file.
    pub instances: Option<PathBuf>,
}

/// Loads the model of a sequence (for rendering depth): called at most once per sequence and run.
pub type ModelLoader<'a> = Box<dyn Fn(&str) -> Result<Model> + Sync + 'a>;

/// A prepared evaluation: the ground-truth frames of a selection and how to get their depth.
pub struct Evaluation<'a> {
    frames: Vec<EvalFrame>,
    sequences: Vec<String>,
    /// Sequence → rigid object motions `(instance, reference→rescan)`.
    motions: BTreeMap<String, Vec<(u32, DMat4)>>,
    load_model: ModelLoader<'a>,
    options: EvalOptions,
    dataset_problems: Vec<String>,
    gpu: OnceLock<std::result::Result<Gpu, String>>,
}

impl std::fmt::Debug for Evaluation<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Evaluation")
            .field("frames", &self.frames.len())
            .field("sequences", &self.sequences)
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

/// Per method: frame index → valid pose, and the problem lists by kind.
type MethodInput = (Vec<Option<Pose>>, Vec<(String, ProblemList)>);
/// A predicted frame's errors and, when its DCRE is unavailable, why.
type FrameOutcome = (FrameError, Option<String>);

/// Depth (and, when needed, instance ids) of one frame, or why there is none.
type DepthResult = std::result::Result<DepthImage, String>;

impl<'a> Evaluation<'a> {
    /// An evaluation over explicit frames (no [`crate::dataset::Dataset`] needed): `motions` maps a
    /// sequence to its moved objects (for `Obj.`), `load_model` gives a sequence's model when depth
    /// must be rendered. Frames are sorted by id; duplicate ids are an error.
    pub fn from_frames(
        mut frames: Vec<EvalFrame>,
        motions: BTreeMap<String, Vec<(u32, DMat4)>>,
        load_model: ModelLoader<'a>,
        options: EvalOptions,
    ) -> Result<Self> {
        frames.sort_by(|a, b| a.id.cmp(&b.id));
        if let Some(w) = frames.windows(2).find(|w| w[0].id == w[1].id) {
            return Err(Error::invalid("ground truth", format!("frame {} appears twice", w[0].id)));
        }
        let mut sequences: Vec<String> = frames.iter().map(|f| f.sequence.clone()).collect();
        sequences.dedup();
        let gpu = OnceLock::new();
        if let Some(g) = &options.gpu {
            let _ = gpu.set(Ok(g.clone()));
        }
        Ok(Evaluation { frames, sequences, motions, load_model, options, dataset_problems: Vec::new(), gpu })
    }

    /// The ground-truth frames (`p` of SPEC §5), sorted by id.
    pub fn frames(&self) -> &[EvalFrame] {
        &self.frames
    }

    /// The evaluated sequences, in id order.
    pub fn sequences(&self) -> &[String] {
        &self.sequences
    }

    /// Problems found while preparing (frames without ground truth, dataset warnings).
    pub fn dataset_problems(&self) -> &[String] {
        &self.dataset_problems
    }

    /// Whether `Obj.` is computed: some evaluated sequence has a moved object.
    pub fn with_objects(&self) -> bool {
        self.sequences.iter().any(|s| self.motions.get(s).is_some_and(|m| !m.is_empty()))
    }

    fn gpu(&self) -> Result<&Gpu> {
        self.gpu
            .get_or_init(|| Gpu::new(&GpuOptions::default()).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| Error::Gpu(e.clone()))
    }

    /// Evaluates every method against the prepared frames.
    ///
    /// Runs on a rayon pool of twice the available cores: a frame's task reads its depth PNG, and
    /// with the page cache cold those reads wait on the disk; the extra threads keep the cores
    /// busy meanwhile. (Full synthetic val split, 34,410 frames, 2-core VM: 72–98 s with one
    /// thread per core, 62 s with two.)
    pub fn run(&self, predictions: &[Predictions], progress: &dyn Progress) -> Result<Report> {
        let threads = 2 * std::thread::available_parallelism().map_or(1, |n| n.get());
        match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
            Ok(pool) => pool.install(|| self.run_here(predictions, progress)),
            Err(_) => self.run_here(predictions, progress),
        }
    }

    /// [`Evaluation::run`] on the current rayon pool.
    fn run_here(&self, predictions: &[Predictions], progress: &dyn Progress) -> Result<Report> {
        let index: HashMap<&str, usize> =
            self.frames.iter().enumerate().map(|(i, f)| (f.id.as_str(), i)).collect();
        // Per method: frame index → valid pose, and the problem lists.
        let mut per_method: Vec<MethodInput> = Vec::new();
        for pred in predictions {
            let mut poses = vec![None; self.frames.len()];
            let mut unknown = ProblemList::default();
            for (id, pose) in &pred.poses {
                match index.get(id.as_str()) {
                    Some(&i) => poses[i] = *pose,
                    None => unknown.push(|| {
                        format!("{}: {id}: not a ground-truth frame of the selection", pred.path.display())
                    }),
                }
            }
            let list = |issues: &[predictions::LineIssue]| {
                let mut l = ProblemList::default();
                for i in issues {
                    l.push(|| format!("{}:{}: {}: {}", pred.path.display(), i.line, i.frame, i.message));
                }
                l
            };
            let problems = vec![
                ("unknown_frames".to_string(), unknown),
                ("duplicates".to_string(), list(&pred.issues.duplicates)),
                ("nan_predictions".to_string(), list(&pred.issues.no_prediction)),
                ("non_unit_quaternions".to_string(), list(&pred.issues.non_unit_quaternions)),
                ("skipped_lines".to_string(), list(&pred.issues.skipped)),
                ("missing_depth".to_string(), ProblemList::default()),
            ];
            per_method.push((poses, problems));
        }

        let mut errors: Vec<Vec<FrameError>> = vec![Vec::new(); predictions.len()];
        let mut object_problems = ProblemList::default();
        let mut used_png = false;
        let mut used_render = false;
        progress.start("evaluating", self.frames.len() as u64);
        let mut gpu_state = GpuState::default();
        let strict = self.options.strict_dcre;
        const CHUNK: usize = 64;
        let mut png_buffers: Vec<Vec<u8>> = vec![Vec::new(); CHUNK];
        let mut start = 0;
        while start < self.frames.len() {
            // A chunk never spans two sequences (one model at a time).
            let seq = &self.frames[start].sequence;
            let end = (start..self.frames.len().min(start + CHUNK))
                .find(|&i| &self.frames[i].sequence != seq)
                .unwrap_or(self.frames.len().min(start + CHUNK));
            let chunk = &self.frames[start..end];
            let wanted: Vec<bool> =
                (start..end).map(|i| per_method.iter().any(|(p, _)| p[i].is_some())).collect();
            // Depth that must be rendered: on the GPU, in one batch.
            let render_this = |f: &EvalFrame| match self.options.depth {
                DepthMode::Render => true,
                DepthMode::Auto => f.depth.is_none(),
                DepthMode::Png => false,
            };
            let mut rendered: Vec<Option<DepthResult>> = vec![None; chunk.len()];
            let to_render: Vec<usize> =
                (0..chunk.len()).filter(|&i| wanted[i] && render_this(&chunk[i])).collect();
            if !to_render.is_empty() {
                used_render = true;
                let frames: Vec<&EvalFrame> = to_render.iter().map(|&i| &chunk[i]).collect();
                let images = gpu_state.render(self, seq, &frames, Targets::DEPTH)?;
                for (&i, r) in to_render.iter().zip(images) {
                    rendered[i] = Some(r.map(|img| img.depth.expect("depth rendered")));
                }
            }
            used_png |= (0..chunk.len()).any(|i| wanted[i] && !render_this(&chunk[i]));
            // Decode each PNG into its reused buffer and score every method on it in the same task,
            // while the buffer is in cache: in parallel over frames, one thread per frame.
            let bufs = &mut png_buffers[..chunk.len()];
            type Decoded = Option<std::result::Result<(u32, u32), String>>;
            let (decoded, mut results): (Vec<Decoded>, Vec<Vec<Option<FrameOutcome>>>) = chunk
                .par_iter()
                .zip(bufs.par_iter_mut())
                .enumerate()
                .map(|(i, (f, buf))| {
                    let decoded = (wanted[i] && rendered[i].is_none()).then(|| match &f.depth {
                        Some(path) => crate::dataset::png16::decode_png16_into(path, buf)
                            .map_err(|e| e.to_string())
                            .and_then(|size| check_size(size, &f.intrinsics, path)),
                        None => Err("no depth PNG for this frame".to_string()),
                    });
                    let depth = frame_depth(&rendered[i], &decoded, buf);
                    let outcomes = per_method
                        .iter()
                        .map(|(poses, _)| {
                            let pred = poses[start + i]?;
                            let pe = pose_error(&f.ground_truth, &pred);
                            let (dcre, problem) = match &depth {
                                Some(Ok(d)) => match d.dcre(&f.intrinsics, &f.ground_truth, &pred, strict) {
                                    Some(v) => (Some(v), None),
                                    None => (None, Some("depth has no valid pixel".to_string())),
                                },
                                Some(Err(e)) => (None, Some(e.to_string())),
                                None => (None, Some("no depth".to_string())),
                            };
                            Some((
                                FrameError {
                                    frame: f.id.clone(),
                                    translation_m: pe.translation_m,
                                    rotation_deg: pe.rotation_deg,
                                    dcre,
                                    object_relocalized: false,
                                },
                                problem,
                            ))
                        })
                        .collect();
                    (decoded, outcomes)
                })
                .collect::<Vec<_>>()
                .into_iter()
                .unzip();
            let depth_of = |i: usize| frame_depth(&rendered[i], &decoded[i], &png_buffers[i]);
            // SPEC §9: failed predictions in sequences with moved objects need instance ids.
            if let Some(motions) = self.motions.get(seq).filter(|m| !m.is_empty()) {
                let failed = |r: &Vec<Option<FrameOutcome>>| {
                    r.iter().flatten().any(|(e, _)| e.dcre.is_some_and(|d| d >= 0.15))
                };
                let need: Vec<usize> = (0..chunk.len()).filter(|&i| failed(&results[i])).collect();
                let mut ids: Vec<Option<std::result::Result<IdImage, String>>> = vec![None; chunk.len()];
                let mut from_gpu = Vec::new();
                for &i in &need {
                    match &chunk[i].instances {
                        Some(path) if self.options.depth != DepthMode::Render => {
                            ids[i] = Some(IdImage::load_png16(path).map_err(|e| e.to_string()));
                        }
                        _ => from_gpu.push(i),
                    }
                }
                if !from_gpu.is_empty() {
                    let frames: Vec<&EvalFrame> = from_gpu.iter().map(|&i| &chunk[i]).collect();
                    let ids_only = Targets { color: false, depth: false, ids: true };
                    let rendered = gpu_state.render(self, seq, &frames, ids_only)?;
                    for (&i, r) in from_gpu.iter().zip(rendered) {
                        ids[i] = Some(r.map(|img| img.ids.expect("ids rendered")));
                    }
                }
                results.par_iter_mut().enumerate().for_each(|(i, per_frame)| {
                    let (Some(Ok(d)), Some(Ok(l))) = (depth_of(i), &ids[i]) else { return };
                    if d.size() != (l.width, l.height) {
                        return;
                    }
                    let d = &d.to_image();
                    let f = &chunk[i];
                    for (m, r) in per_frame.iter_mut().enumerate() {
                        let Some((e, _)) = r else { continue };
                        if e.dcre.is_some_and(|v| v >= 0.15) {
                            let pred = per_method[m].0[start + i].expect("predicted");
                            e.object_relocalized = crate::measures::object_relocalization(
                                d,
                                l,
                                &f.intrinsics,
                                &f.ground_truth,
                                &pred,
                                motions,
                            )
                            .is_some();
                        }
                    }
                });
                for &i in &need {
                    if let Some(Err(e)) = &ids[i] {
                        object_problems.push(|| format!("{}: no instance ids for Obj.: {e}", chunk[i].id));
                    }
                }
            }
            for (i, per_frame) in results.into_iter().enumerate() {
                for (m, r) in per_frame.into_iter().enumerate() {
                    if let Some((fe, problem)) = r {
                        if let Some(p) = problem {
                            let list = &mut per_method[m].1[5].1;
                            list.push(|| format!("{}: {p}", chunk[i].id));
                        }
                        errors[m].push(fe);
                    }
                }
            }
            progress.advance((end - start) as u64);
            start = end;
        }
        progress.finish();

        let with_objects = self.with_objects();
        let methods = predictions
            .iter()
            .zip(per_method)
            .zip(errors)
            .map(|((pred, (_, problems)), errors)| {
                let count = |k: &str| problems.iter().find(|(n, _)| n == k).map_or(0, |(_, l)| l.count);
                let counts = ProblemCounts {
                    unknown_frames: count("unknown_frames"),
                    duplicates: count("duplicates"),
                    nan_predictions: count("nan_predictions"),
                    non_unit_quaternions: count("non_unit_quaternions"),
                    skipped_lines: count("skipped_lines"),
                    missing_depth: count("missing_depth"),
                };
                let summary =
                    Summary::compute(&pred.method, self.frames.len(), &errors, with_objects, counts);
                MethodReport { summary, errors, problems }
            })
            .collect();
        let depth_source = match (used_png, used_render) {
            (true, true) => "png+render",
            (false, true) => "render",
            _ => "png",
        };
        let mut dataset_problems = self.dataset_problems.clone();
        if object_problems.count > 0 {
            dataset_problems.push(format!(
                "{} frame(s) without instance ids for Obj. (first: {})",
                object_problems.count,
                object_problems.examples.join("; ")
            ));
        }
        Ok(Report {
            sequences: self.sequences.clone(),
            frames: self.frames.len(),
            with_objects,
            depth_source: depth_source.to_string(),
            dataset_problems,
            methods,
        })
    }
}

/// The depth of a frame of a chunk: rendered, or decoded into `buf` (`decoded` = its size), or why
/// there is none (`None`: not needed).
fn frame_depth<'b>(
    rendered: &'b Option<DepthResult>,
    decoded: &'b Option<std::result::Result<(u32, u32), String>>,
    buf: &'b [u8],
) -> Option<std::result::Result<FrameDepth<'b>, &'b str>> {
    match (rendered, decoded) {
        (Some(Ok(d)), _) => Some(Ok(FrameDepth::Metres(d))),
        (Some(Err(e)), _) | (None, Some(Err(e))) => Some(Err(e.as_str())),
        (None, Some(Ok((w, h)))) => Some(Ok(FrameDepth::from_png_buffer(buf, *w, *h))),
        (None, None) => None,
    }
}

/// Rejects a depth image whose size `(w, h)` differs from the frame's intrinsics.
fn check_size(
    (w, h): (u32, u32),
    k: &Intrinsics,
    path: &std::path::Path,
) -> std::result::Result<(u32, u32), String> {
    if (w, h) != (k.width, k.height) {
        return Err(format!(
            "{}: depth is {w}×{h}, the intrinsics say {}×{}",
            path.display(),
            k.width,
            k.height
        ));
    }
    Ok((w, h))
}

/// The renderer and the one uploaded model of the sequence being evaluated.
#[derive(Default)]
struct GpuState {
    renderer: Option<Renderer>,
    model: Option<(String, std::result::Result<GpuModel, String>)>,
}

impl GpuState {
    /// Renders `frames` (all of sequence `seq`) at their ground-truth poses. A model that cannot
    /// be loaded is an error for those frames; a GPU failure is an error for the run.
    fn render(
        &mut self,
        eval: &Evaluation<'_>,
        seq: &str,
        frames: &[&EvalFrame],
        targets: Targets,
    ) -> Result<Vec<std::result::Result<FrameImages, String>>> {
        if self.model.as_ref().is_none_or(|(s, _)| s != seq) {
            self.model = None; // free the previous sequence's model first
                               // Load the model before creating a GPU, so a missing model needs no adapter.
            let model = match (eval.load_model)(seq) {
                Ok(m) => {
                    if self.renderer.is_none() {
                        self.renderer = Some(Renderer::new(eval.gpu()?, Default::default()));
                    }
                    self.renderer.as_ref().expect("created").upload(&m).map_err(|e| e.to_string())
                }
                Err(e) => Err(e.to_string()),
            };
            self.model = Some((seq.to_string(), model));
        }
        let (_, model) = self.model.as_ref().expect("set");
        let model = match model {
            Ok(m) => m,
            Err(e) => return Ok(frames.iter().map(|_| Err(format!("cannot render: {e}"))).collect()),
        };
        let r = self.renderer.as_ref().expect("created with the model");
        let mut out = Vec::with_capacity(frames.len());
        // Batches of frames with equal intrinsics (all of them, in RIO10).
        let mut i = 0;
        while i < frames.len() {
            let k = frames[i].intrinsics;
            let j = (i..frames.len()).find(|&j| frames[j].intrinsics != k).unwrap_or(frames.len());
            let poses: Vec<Pose> = frames[i..j].iter().map(|f| f.ground_truth).collect();
            let rendered = r.render_batch(model, &poses, &k, targets)?;
            out.extend(r.read_batch(&rendered)?.into_iter().map(Ok));
            i = j;
        }
        Ok(out)
    }
}
