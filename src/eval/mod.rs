//! The evaluation (docs/README.md §4, §5, §9, §11): score prediction files against a dataset's ground truth.
//!
//! Front doors: [`Evaluation`] (prepared from a [`crate::dataset::Dataset`] and a [`crate::dataset::Selection`],
//! or from explicit [`EvalFrame`]s), [`Evaluation::run`] → [`Report`], and
//! [`Report::write_to`] for every file `relocbench eval` writes. Predictions are read with
//! [`crate::dataset::Predictions`] (the pose-line format lives in `dataset`).
//!
//! ```no_run
//! use relocbench::dataset::{Dataset, ParseOptions, Predictions, Split};
//! use relocbench::dataset::Selection;
//! use relocbench::eval::{EvalOptions, Evaluation};
//! # fn main() -> relocbench::Result<()> {
//! let data = Dataset::open("data/rio10")?;
//! let eval = Evaluation::new(&data, &Selection::Split(Split::Val), EvalOptions::default())?;
//! let preds = Predictions::read("grove.txt", ParseOptions::default())?;
//! let report = eval.run(&[preds], &())?;
//! print!("{}", report.table_text());
//! report.write_to(std::path::Path::new("out"), None)?;
//! # Ok(()) }
//! ```
//!
//! A run goes in stages, chunk by chunk of at most 64 frames of one sequence: select the frames
//! each method predicted; prepare each frame's depth (rendered on the GPU in one batch, or its PNG
//! decoded into a reused buffer) and score every method on it in the same parallel task, while the
//! buffer is in cache (`Δt`, `Δθ` in f64, [`crate::measures::pose_error()`], and DCRE with the f32
//! kernel and f64 sums); look for object re-localizations among the failed frames (docs/measures.md#object-relocalization (§9)); then
//! assemble the report. Frames whose depth is missing or empty get no DCRE: they are counted
//! (`missing_depth`) and never count as successes.

mod depth;
mod from_dataset;
#[cfg(feature = "plot")]
mod html;
mod outputs;
mod report;
#[cfg(feature = "plot")]
mod sha256;
mod summary;

use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use glam::DMat4;
use rayon::prelude::*;

#[cfg(feature = "plot")]
pub use self::html::HtmlOptions;
pub use self::{
    outputs::Written,
    report::{DatasetProblems, MethodProblems, MethodReport, ProblemList, Report},
    summary::{FrameError, ProblemCounts, Summary},
};
use depth::FrameDepth;

use crate::camera::{Intrinsics, Pose};
use crate::dataset::{LineIssue, Predictions};
use crate::error::{Error, Result};
use crate::gpu::readback;
use crate::gpu::{Gpu, GpuOptions};
use crate::image::{png16, DepthImage, IdImage, Image};
use crate::measures::{pose_error, DcreBackend, DcreOptions, DcreScorer, ReduceStrategy};
use crate::model::Model;
use crate::progress::Progress;
use crate::render::{Frame, FrameImages, GpuModel, Renderer, Targets};

/// Where the depth `D` of a ground-truth frame comes from (docs/measures.md#dcre (§4)).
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
    /// Strict DCRE: points behind the predicted camera (`X̂z ≤ 0`) count as error 1 (docs/measures.md#dcre (§4); the
    /// public evaluation does not special-case them, the default).
    pub strict_dcre: bool,
    /// The GPU to render with; when `None`, one is created from [`EvalOptions::gpu_options`] on
    /// first need (an evaluation from depth PNGs needs none).
    pub gpu: Option<Gpu>,
    /// How to create the GPU when [`EvalOptions::gpu`] is `None`.
    pub gpu_options: GpuOptions,
    /// Worker threads of the run: `None` runs on the caller's current rayon pool; `Some(n)` builds
    /// a pool of `n` threads for each [`Evaluation::run`]. The CLI passes twice the cores: a
    /// frame's task reads its depth PNG, and with the page cache cold those reads wait on the disk
    /// while the extra threads keep the cores busy (BENCHMARKS.md, "Evaluation").
    pub threads: Option<usize>,
    /// Which DCRE implementation scores ([`DcreScorer`]). `None`: [`DcreBackend::auto`] on the
    /// evaluation's GPU — the shader on a real GPU (rendered depth then stays on the GPU and only
    /// scalars come back), the f32 CPU kernel on a CPU adapter; when no adapter can be created and
    /// no depth must be rendered, [`DcreBackend::Fast`] (with a warning). The report says which
    /// one scored ([`Report::dcre_backend`]).
    pub dcre_backend: Option<DcreBackend>,
}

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
    dataset_problems: DatasetProblems,
    gpu: OnceLock<Gpu>,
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

/// Why a frame has no depth (its predictions get no DCRE, listed under `missing_depth`) or no
/// instance ids (no `Obj.` for it).
#[derive(Debug, thiserror::Error)]
enum FrameProblem {
    /// The dataset has no depth PNG for the frame (and it is not rendered).
    #[error("no depth PNG for this frame")]
    NoDepthPng,
    /// The frame's file could not be read or does not fit the frame.
    #[error("{0}")]
    Read(Error),
    /// The sequence's model could not be loaded or uploaded (shared by its frames).
    #[error("cannot render: {0}")]
    Render(Arc<Error>),
    /// The depth has no pixel with depth > 0.
    #[error("depth has no valid pixel")]
    NoValidPixel,
    /// The frame's depth was not prepared (no method predicted it).
    #[error("no depth")]
    NotPrepared,
}

/// A frame's rendered images, or why there are none.
type Rendered<T> = std::result::Result<T, FrameProblem>;

/// A rendered depth: read back (CPU backends), or still on the GPU (the GPU backend).
enum RenderedDepth {
    /// Read back to the CPU, metres.
    Image(DepthImage),
    /// The rendered frame, its depth texture on the GPU.
    Texture(Box<Frame>),
}
/// A frame's depth PNG decoded into its chunk buffer (the size), or why not; `None`: not needed.
type Decoded = Option<std::result::Result<(u32, u32), FrameProblem>>;

/// Per method, the errors of one frame (`None`: no valid prediction).
type FrameScores = Vec<Option<FrameError>>;
/// Per frame of a chunk, [`FrameScores`].
type Scored = Vec<FrameScores>;

/// Per method during a run: frame index → valid pose, the problems, the errors so far.
struct MethodRun {
    poses: Vec<Option<Pose>>,
    problems: MethodProblems,
    errors: Vec<FrameError>,
}

/// What a run gathers besides the methods' errors.
#[derive(Default)]
struct RunState {
    gpu: GpuState,
    used_png: bool,
    used_render: bool,
    no_instance_ids: ProblemList,
}

/// One chunk of frames: consecutive, of one sequence.
struct Chunk<'e> {
    /// Index of the chunk's first frame in [`Evaluation::frames`].
    start: usize,
    /// The sequence.
    sequence: &'e str,
    frames: &'e [EvalFrame],
    /// Per frame: whether some method predicted it.
    wanted: Vec<bool>,
}

/// The frames of a chunk with depth: rendered, or decoded into the chunk's buffers.
struct ChunkDepth<'b> {
    rendered: Vec<Option<Rendered<RenderedDepth>>>,
    decoded: Vec<Decoded>,
    buffers: &'b [Vec<u8>],
}

impl ChunkDepth<'_> {
    /// Frame `i`'s depth, or why there is none (`None`: not prepared).
    fn get(&self, i: usize) -> Option<std::result::Result<FrameDepth<'_>, &FrameProblem>> {
        frame_depth(&self.rendered[i], &self.decoded[i], &self.buffers[i])
    }
}

/// Frames per chunk (at most; a chunk never spans two sequences).
const CHUNK: usize = 64;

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
            let _ = gpu.set(g.clone());
        }
        Ok(Evaluation {
            frames,
            sequences,
            motions,
            load_model,
            options,
            dataset_problems: DatasetProblems::default(),
            gpu,
        })
    }

    /// The ground-truth frames (`p` of docs/measures.md#pose-errors (§5)), sorted by id.
    pub fn frames(&self) -> &[EvalFrame] {
        &self.frames
    }

    /// The evaluated sequences, in id order.
    pub fn sequences(&self) -> &[String] {
        &self.sequences
    }

    /// Whether `Obj.` is computed: some evaluated sequence has a moved object.
    pub(crate) fn with_objects(&self) -> bool {
        self.sequences.iter().any(|s| self.motions.get(s).is_some_and(|m| !m.is_empty()))
    }

    /// The GPU: the one passed in [`EvalOptions::gpu`], else created once from
    /// [`EvalOptions::gpu_options`] (a failure is the run's error, with its variant).
    fn gpu(&self) -> Result<&Gpu> {
        if let Some(g) = self.gpu.get() {
            return Ok(g);
        }
        let g = Gpu::new(&self.options.gpu_options)?;
        Ok(self.gpu.get_or_init(|| g))
    }

    /// Evaluates every method against the prepared frames, on the caller's rayon pool or on a pool
    /// of [`EvalOptions::threads`] threads (built for this call; when it cannot be built, the
    /// caller's pool is used).
    ///
    /// Errors: a GPU failure while rendering depth or instance ids or scoring ([`Error::Gpu`],
    /// [`Error::NoAdapter`]); a sequence's model that cannot be loaded or uploaded when depth must
    /// be rendered from it (the model's error: its frames could not be scored). Problems of single
    /// frames (an unreadable depth PNG, a model missing only for the instance ids of `Obj.`) are
    /// not errors: they are counted and listed in the report.
    pub fn run(&self, predictions: &[Predictions], progress: &dyn Progress) -> Result<Report> {
        let pool =
            self.options.threads.and_then(|n| rayon::ThreadPoolBuilder::new().num_threads(n).build().ok());
        match pool {
            Some(pool) => pool.install(|| self.run_here(predictions, progress)),
            None => self.run_here(predictions, progress),
        }
    }

    /// [`Evaluation::run`] on the current rayon pool: the stages, chunk by chunk.
    fn run_here(&self, predictions: &[Predictions], progress: &dyn Progress) -> Result<Report> {
        let mut methods = self.select_frames(predictions);
        let mut state = RunState::default();
        let scorer = self.scorer()?;
        let mut buffers: Vec<Vec<u8>> = vec![Vec::new(); CHUNK];
        progress.start("evaluating", self.frames.len() as u64);
        let mut start = 0;
        while start < self.frames.len() {
            let chunk = self.chunk_at(start, &methods);
            let n = chunk.frames.len();
            let rendered = self.render_depth(&chunk, &scorer, &mut state)?;
            let (decoded, mut results) =
                self.score_chunk(&chunk, &rendered, &mut buffers[..n], &methods, &scorer)?;
            let depth = ChunkDepth { rendered, decoded, buffers: &buffers[..n] };
            self.relocalize_objects(&chunk, &depth, &methods, &mut results, &mut state)?;
            collect_chunk(&chunk, &depth, results, &mut methods);
            progress.advance(n as u64);
            start += n;
        }
        progress.finish();
        Ok(self.assemble(predictions, methods, state, scorer.backend()))
    }

    /// Whether some frame's depth must be rendered.
    fn needs_render(&self) -> bool {
        self.frames.iter().any(|f| self.renders(f))
    }

    /// The DCRE scorer of a run, on [`EvalOptions::dcre_backend`] or [`DcreBackend::auto`].
    fn scorer(&self) -> Result<DcreScorer> {
        let options = DcreOptions { strict: self.options.strict_dcre, strategy: ReduceStrategy::Auto };
        let backend = match self.options.dcre_backend {
            Some(b) => b,
            None => match self.gpu() {
                Ok(g) => DcreBackend::auto(g),
                Err(e) if !self.needs_render() => {
                    log::warn!("no GPU for DCRE ({e}); scoring with the CPU kernel");
                    DcreBackend::Fast
                }
                Err(e) => return Err(e),
            },
        };
        let gpu = match backend {
            DcreBackend::Gpu => Some(self.gpu()?),
            _ => self.gpu.get(),
        };
        DcreScorer::new(gpu, backend, options)
    }

    /// Stage 1, select frames: per method, the valid predicted pose of each ground-truth frame,
    /// and the input problems of its file (predicted frames outside the selection included).
    fn select_frames(&self, predictions: &[Predictions]) -> Vec<MethodRun> {
        let index: HashMap<&str, usize> =
            self.frames.iter().enumerate().map(|(i, f)| (f.id.as_str(), i)).collect();
        predictions
            .iter()
            .map(|pred| {
                let mut poses = vec![None; self.frames.len()];
                let mut problems = MethodProblems::default();
                for (id, pose) in &pred.poses {
                    match index.get(id.as_str()) {
                        Some(&i) => poses[i] = *pose,
                        None => problems.unknown_frames.push(|| {
                            format!(
                                "{}: {}: not a ground-truth frame of the selection",
                                pred.path.display(),
                                crate::dataset::poses::escaped(id)
                            )
                        }),
                    }
                }
                let list = |issues: &[LineIssue]| {
                    let mut l = ProblemList::default();
                    for i in issues {
                        l.push(|| {
                            let frame = crate::dataset::poses::escaped(&i.frame);
                            format!("{}:{}: {frame}: {}", pred.path.display(), i.line, i.message)
                        });
                    }
                    l
                };
                problems.duplicates = list(&pred.issues.duplicates);
                problems.nan_predictions = list(&pred.issues.no_prediction);
                problems.non_unit_quaternions = list(&pred.issues.non_unit_quaternions);
                problems.skipped_lines = list(&pred.issues.skipped);
                MethodRun { poses, problems, errors: Vec::new() }
            })
            .collect()
    }

    /// The chunk starting at frame `start`: at most [`CHUNK`] frames, never two sequences (one
    /// model at a time).
    fn chunk_at(&self, start: usize, methods: &[MethodRun]) -> Chunk<'_> {
        let sequence = self.frames[start].sequence.as_str();
        let limit = self.frames.len().min(start + CHUNK);
        let end = (start..limit).find(|&i| self.frames[i].sequence != sequence).unwrap_or(limit);
        let wanted = (start..end).map(|i| methods.iter().any(|m| m.poses[i].is_some())).collect();
        Chunk { start, sequence, frames: &self.frames[start..end], wanted }
    }

    /// Whether frame `f`'s depth is rendered (else read from its PNG).
    fn renders(&self, f: &EvalFrame) -> bool {
        match self.options.depth {
            DepthMode::Render => true,
            DepthMode::Auto => f.depth.is_none(),
            DepthMode::Png => false,
        }
    }

    /// Stage 2a, depth that must be rendered: the predicted frames of the chunk that
    /// [`Evaluation::renders`], on the GPU in one batch. The other frames get `None`.
    /// On the GPU backend the depth stays on the GPU (a texture per frame); the CPU backends read
    /// it back.
    fn render_depth(
        &self,
        chunk: &Chunk<'_>,
        scorer: &DcreScorer,
        state: &mut RunState,
    ) -> Result<Vec<Option<Rendered<RenderedDepth>>>> {
        let n = chunk.frames.len();
        let mut rendered: Vec<Option<Rendered<RenderedDepth>>> = (0..n).map(|_| None).collect();
        let to_render: Vec<usize> =
            (0..n).filter(|&i| chunk.wanted[i] && self.renders(&chunk.frames[i])).collect();
        if !to_render.is_empty() {
            state.used_render = true;
            let frames: Vec<&EvalFrame> = to_render.iter().map(|&i| &chunk.frames[i]).collect();
            let depth: Vec<Rendered<RenderedDepth>> = if scorer.backend() == DcreBackend::Gpu {
                match state.gpu.render_frames(self, chunk.sequence, &frames, Targets::DEPTH)? {
                    Ok(frames) => {
                        frames.into_iter().map(|f| Ok(RenderedDepth::Texture(Box::new(f)))).collect()
                    }
                    Err(_) => return Err(state.gpu.take_model_error(chunk.sequence)),
                }
            } else {
                let mut depth = Vec::with_capacity(frames.len());
                for r in state.gpu.render(self, chunk.sequence, &frames, Targets::DEPTH)? {
                    match r {
                        Ok(img) => depth.push(Ok(RenderedDepth::Image(img.depth.expect("depth rendered")))),
                        Err(_) => return Err(state.gpu.take_model_error(chunk.sequence)),
                    }
                }
                depth
            };
            for (&i, r) in to_render.iter().zip(depth) {
                rendered[i] = Some(r);
            }
        }
        state.used_png |= (0..n).any(|i| chunk.wanted[i] && !self.renders(&chunk.frames[i]));
        Ok(rendered)
    }

    /// Stages 2b and 3: decode each frame's depth PNG into its reused buffer (unless rendered)
    /// and score every method's prediction of the frame with one [`DcreScorer::score`] call. On
    /// the CPU backends both run in one parallel task per frame, while the buffer is in cache; on
    /// the GPU backend the frames are decoded in parallel, then scored one dispatch per frame.
    /// Returns per frame what was decoded, and per frame and method the errors (`None`: no
    /// valid prediction). Errors: a GPU failure while scoring.
    fn score_chunk(
        &self,
        chunk: &Chunk<'_>,
        rendered: &[Option<Rendered<RenderedDepth>>],
        buffers: &mut [Vec<u8>],
        methods: &[MethodRun],
        scorer: &DcreScorer,
    ) -> Result<(Vec<Decoded>, Scored)> {
        let decode = |i: usize, f: &EvalFrame, buf: &mut Vec<u8>| -> Decoded {
            (chunk.wanted[i] && rendered[i].is_none()).then(|| decode_depth(f, buf))
        };
        let score = |i: usize, decoded: &Decoded, buf: &[u8]| -> Result<Vec<Option<FrameError>>> {
            let depth = frame_depth(&rendered[i], decoded, buf);
            let preds: Vec<Option<Pose>> = methods.iter().map(|m| m.poses[chunk.start + i]).collect();
            score_frame(&chunk.frames[i], &preds, &depth, scorer)
        };
        if scorer.backend() == DcreBackend::Gpu {
            let decoded: Vec<Decoded> = chunk
                .frames
                .par_iter()
                .zip(buffers.par_iter_mut())
                .enumerate()
                .map(|(i, (f, buf))| decode(i, f, buf))
                .collect();
            let results =
                (0..chunk.frames.len()).map(|i| score(i, &decoded[i], &buffers[i])).collect::<Result<_>>()?;
            return Ok((decoded, results));
        }
        let (decoded, results): (Vec<Decoded>, Vec<Result<FrameScores>>) = chunk
            .frames
            .par_iter()
            .zip(buffers.par_iter_mut())
            .enumerate()
            .map(|(i, (f, buf))| {
                let decoded = decode(i, f, buf);
                let errors = score(i, &decoded, buf);
                (decoded, errors)
            })
            .collect::<Vec<_>>()
            .into_iter()
            .unzip();
        Ok((decoded, results.into_iter().collect::<Result<_>>()?))
    }

    /// Stage 4, object re-localization (docs/measures.md#object-relocalization (§9)): in sequences with moved objects, each failed
    /// prediction is checked against the camera pose relative to each moved object; the frame's
    /// instance ids come from its PNG or are rendered.
    fn relocalize_objects(
        &self,
        chunk: &Chunk<'_>,
        depth: &ChunkDepth<'_>,
        methods: &[MethodRun],
        results: &mut [Vec<Option<FrameError>>],
        state: &mut RunState,
    ) -> Result<()> {
        let Some(motions) = self.motions.get(chunk.sequence).filter(|m| !m.is_empty()) else {
            return Ok(());
        };
        let n = chunk.frames.len();
        let need: Vec<usize> =
            (0..n).filter(|&i| results[i].iter().flatten().any(FrameError::failed)).collect();
        let mut ids: Vec<Option<Rendered<IdImage>>> = (0..n).map(|_| None).collect();
        let mut from_gpu = Vec::new();
        for &i in &need {
            match &chunk.frames[i].instances {
                Some(path) if self.options.depth != DepthMode::Render => {
                    ids[i] = Some(IdImage::load_png16(path).map_err(FrameProblem::Read));
                }
                _ => from_gpu.push(i),
            }
        }
        if !from_gpu.is_empty() {
            let frames: Vec<&EvalFrame> = from_gpu.iter().map(|&i| &chunk.frames[i]).collect();
            let ids_only = Targets { color: false, depth: false, ids: true };
            let rendered = state.gpu.render(self, chunk.sequence, &frames, ids_only)?;
            for (&i, r) in from_gpu.iter().zip(rendered) {
                ids[i] = Some(r.map(|img| img.ids.expect("ids rendered")));
            }
        }
        // Depth still on the GPU is read back for these frames only.
        let on_gpu: Vec<(usize, &wgpu::Texture)> = need
            .iter()
            .filter_map(|&i| match depth.get(i) {
                Some(Ok(FrameDepth::Texture(t))) if matches!(ids[i], Some(Ok(_))) => Some((i, t)),
                _ => None,
            })
            .collect();
        let mut read_back: Vec<Option<DepthImage>> = (0..n).map(|_| None).collect();
        if !on_gpu.is_empty() {
            let textures: Vec<&wgpu::Texture> = on_gpu.iter().map(|&(_, t)| t).collect();
            let data = readback::read_textures(self.gpu()?, &textures)?;
            for (&(i, t), bytes) in on_gpu.iter().zip(data) {
                read_back[i] =
                    Some(Image::from_vec(t.width(), t.height(), bytemuck::pod_collect_to_vec(&bytes)));
            }
        }
        results.par_iter_mut().enumerate().for_each(|(i, per_frame)| {
            let (Some(Ok(d)), Some(Ok(l))) = (depth.get(i), &ids[i]) else { return };
            if d.size() != (l.width, l.height) {
                return;
            }
            let Some(d) = &d.to_image().or_else(|| read_back[i].clone()) else { return };
            let f = &chunk.frames[i];
            for (m, r) in per_frame.iter_mut().enumerate() {
                let Some(e) = r else { continue };
                if e.failed() {
                    let pred = methods[m].poses[chunk.start + i].expect("predicted");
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
                state
                    .no_instance_ids
                    .push(|| format!("{}: no instance ids for Obj.: {e}", chunk.frames[i].id));
            }
        }
        Ok(())
    }

    /// Stage 5, assemble the report: the summaries, the depth source, the dataset problems.
    fn assemble(
        &self,
        predictions: &[Predictions],
        methods: Vec<MethodRun>,
        state: RunState,
        dcre_backend: DcreBackend,
    ) -> Report {
        let with_objects = self.with_objects();
        let mut renamed = ProblemList::default();
        let names = method_names(predictions, &mut renamed);
        let methods = names
            .iter()
            .zip(methods)
            .map(|(name, m)| {
                let summary =
                    Summary::compute(name, self.frames.len(), &m.errors, with_objects, m.problems.counts());
                MethodReport { summary, errors: m.errors, problems: m.problems }
            })
            .collect();
        let depth_source = match (state.used_png, state.used_render) {
            (true, true) => "png+render",
            (false, true) => "render",
            _ => "png",
        };
        let dataset_problems = DatasetProblems {
            no_instance_ids: state.no_instance_ids,
            renamed_methods: renamed,
            ..self.dataset_problems.clone()
        };
        Report {
            sequences: self.sequences.clone(),
            frames: self.frames.len(),
            with_objects,
            depth_source: depth_source.to_string(),
            dcre_backend,
            dataset_problems,
            methods,
        }
    }
}

/// The report's own files and folders in `--out`, which a method's folder must not be or shadow.
const RESERVED: [&str; 6] = ["summary", "cumulative", "problems", "filters", "change_correlation", "report"];

/// The methods' names (their folders in `--out`): the file stems, except that a name that would
/// escape `--out` or collide with the report's files (empty, `.`, `..`, a path separator, a
/// leading `.`, a name starting with one of [`RESERVED`]) is prefixed with `method-`
/// (separators become `_`), and a repeated name gets `-2`, `-3`, …. Each rename is warned about
/// and listed in `renamed`, naming the file.
fn method_names(predictions: &[Predictions], renamed: &mut ProblemList) -> Vec<String> {
    let mut used: std::collections::HashSet<String> = std::collections::HashSet::new();
    predictions
        .iter()
        .map(|p| {
            let stem = p.method.as_str();
            let bad = stem.is_empty()
                || stem.starts_with('.')
                || stem.contains(['/', '\\'])
                || RESERVED.iter().any(|r| stem.starts_with(r));
            let base =
                if bad { format!("method-{}", stem.replace(['/', '\\'], "_")) } else { stem.to_string() };
            let mut name = base.clone();
            let mut n = 1;
            while !used.insert(name.clone()) {
                n += 1;
                name = format!("{base}-{n}");
            }
            if name != stem {
                let why =
                    if bad { "would escape --out or collide with the report's files" } else { "is taken" };
                let msg = format!("{}: method name {stem:?} {why}; written as {name:?}", p.path.display());
                log::warn!("{msg}");
                renamed.push(|| msg);
            }
            name
        })
        .collect()
}

/// Moves a chunk's errors into the methods, listing each frame without DCRE under
/// `missing_depth` with the reason.
fn collect_chunk(
    chunk: &Chunk<'_>,
    depth: &ChunkDepth<'_>,
    results: Vec<Vec<Option<FrameError>>>,
    methods: &mut [MethodRun],
) {
    for (i, per_frame) in results.into_iter().enumerate() {
        for (m, r) in per_frame.into_iter().enumerate() {
            let Some(e) = r else { continue };
            if e.dcre.is_none() {
                methods[m].problems.missing_depth.push(|| {
                    let why = match depth.get(i) {
                        Some(Err(p)) => p.to_string(),
                        Some(Ok(_)) => FrameProblem::NoValidPixel.to_string(),
                        None => FrameProblem::NotPrepared.to_string(),
                    };
                    format!("{}: {why}", chunk.frames[i].id)
                });
            }
            methods[m].errors.push(e);
        }
    }
}

/// Decodes frame `f`'s depth PNG into `buf`; its size must match the frame's intrinsics.
fn decode_depth(f: &EvalFrame, buf: &mut Vec<u8>) -> std::result::Result<(u32, u32), FrameProblem> {
    let path = f.depth.as_ref().ok_or(FrameProblem::NoDepthPng)?;
    let (w, h) = png16::decode_png16_into(path, buf).map_err(FrameProblem::Read)?;
    let k = &f.intrinsics;
    if (w, h) != (k.width, k.height) {
        return Err(FrameProblem::Read(Error::invalid(
            path.display().to_string(),
            format!("depth is {w}×{h}, the intrinsics say {}×{}", k.width, k.height),
        )));
    }
    Ok((w, h))
}

/// `Δt`, `Δθ` and DCRE of every method's prediction (`preds`, per method; `None`: no valid
/// prediction) on one frame, the DCRE of all of them with one [`DcreScorer::score`] call (DCRE
/// `None` when the depth is unavailable or has no valid pixel).
fn score_frame(
    f: &EvalFrame,
    preds: &[Option<Pose>],
    depth: &Option<std::result::Result<FrameDepth<'_>, &FrameProblem>>,
    scorer: &DcreScorer,
) -> Result<Vec<Option<FrameError>>> {
    let poses: Vec<Pose> = preds.iter().flatten().copied().collect();
    let mut dcre = match depth {
        Some(Ok(d)) if !poses.is_empty() => {
            scorer.score(d.source(), &f.intrinsics, &f.ground_truth, &poses)?.into_iter()
        }
        _ => vec![None; poses.len()].into_iter(),
    };
    Ok(preds
        .iter()
        .map(|pred| {
            let pred = (*pred)?;
            let pe = pose_error(&f.ground_truth, &pred);
            Some(FrameError {
                frame: f.id.clone(),
                translation_m: translation_error(&f.ground_truth, &pred, pe.translation_m),
                rotation_deg: pe.rotation_deg,
                dcre: dcre.next().expect("one score per pose"),
                object_relocalized: false,
            })
        })
        .collect())
}

/// `Δt`: `plain` (`‖t̂ − t‖`) unless it overflowed (a prediction ~1e308 m away), then the norm
/// computed scaled; a distance beyond f64 (components near ±1.8e308, whose difference overflows)
/// saturates at `f64::MAX`, so `Δt` is always a finite number.
fn translation_error(gt: &Pose, pred: &Pose, plain: f64) -> f64 {
    if plain.is_finite() {
        return plain;
    }
    let (a, b) = (pred.center(), gt.center());
    // Scaled before the difference, so that 1.7e308 − (−1.7e308) does not overflow.
    let m = a.abs().max_element().max(b.abs().max_element());
    if !(m.is_finite() && m > 0.0) {
        return f64::MAX;
    }
    let d = a / m - b / m;
    (m * d.length()).min(f64::MAX)
}

/// The depth of a frame of a chunk: rendered, or decoded into `buf` (`decoded` = its size), or why
/// there is none (`None`: not needed).
fn frame_depth<'b>(
    rendered: &'b Option<Rendered<RenderedDepth>>,
    decoded: &'b Decoded,
    buf: &'b [u8],
) -> Option<std::result::Result<FrameDepth<'b>, &'b FrameProblem>> {
    match (rendered, decoded) {
        (Some(Ok(RenderedDepth::Image(d))), _) => Some(Ok(FrameDepth::Metres(d))),
        (Some(Ok(RenderedDepth::Texture(f))), _) => {
            Some(Ok(FrameDepth::Texture(f.depth_texture().expect("depth rendered"))))
        }
        (Some(Err(e)), _) | (None, Some(Err(e))) => Some(Err(e)),
        (None, Some(Ok((w, h)))) => Some(Ok(FrameDepth::from_png_buffer(buf, *w, *h))),
        (None, None) => None,
    }
}

/// The renderer and the one uploaded model of the sequence being evaluated.
#[derive(Default)]
struct GpuState {
    renderer: Option<Renderer>,
    model: Option<(String, std::result::Result<GpuModel, Arc<Error>>)>,
}

impl GpuState {
    /// The error of the sequence's model that could not be loaded or uploaded (taken from the
    /// cache: the run ends with it).
    fn take_model_error(&mut self, seq: &str) -> Error {
        match self.model.take() {
            Some((_, Err(e))) => Arc::try_unwrap(e).unwrap_or_else(|e| {
                Error::invalid(format!("sequence {seq}"), format!("cannot render depth: {e}"))
            }),
            _ => Error::invalid(format!("sequence {seq}"), "cannot render depth"),
        }
    }

    /// Renders `frames` (all of sequence `seq`) at their ground-truth poses and reads them back
    /// ([`Renderer::render_read_batch`]: each frame's copies encoded right after its render pass,
    /// runs of frames submitted one ahead). A model that cannot be loaded or uploaded is a problem
    /// of those frames; a GPU failure is an error for the run.
    fn render(
        &mut self,
        eval: &Evaluation<'_>,
        seq: &str,
        frames: &[&EvalFrame],
        targets: Targets,
    ) -> Result<Vec<Rendered<FrameImages>>> {
        let (r, model) = match self.model(eval, seq)? {
            Ok(rm) => rm,
            Err(e) => return Ok(frames.iter().map(|_| Err(FrameProblem::Render(e.clone()))).collect()),
        };
        let mut out = Vec::with_capacity(frames.len());
        for (k, poses) in batches(frames) {
            out.extend(r.render_read_batch(model, &poses, &k, targets)?.into_iter().map(Ok));
        }
        Ok(out)
    }

    /// [`GpuState::render`] without the readback: the frames stay on the GPU, or all of them
    /// share the model's problem.
    fn render_frames(
        &mut self,
        eval: &Evaluation<'_>,
        seq: &str,
        frames: &[&EvalFrame],
        targets: Targets,
    ) -> Result<std::result::Result<Vec<Frame>, Arc<Error>>> {
        let (r, model) = match self.model(eval, seq)? {
            Ok(rm) => rm,
            Err(e) => return Ok(Err(e.clone())),
        };
        let mut out = Vec::with_capacity(frames.len());
        for (k, poses) in batches(frames) {
            out.extend(r.render_batch(model, &poses, &k, targets)?);
        }
        Ok(Ok(out))
    }

    /// The renderer and sequence `seq`'s uploaded model (loaded and uploaded when the sequence
    /// changes), or the model's problem.
    fn model(
        &mut self,
        eval: &Evaluation<'_>,
        seq: &str,
    ) -> Result<std::result::Result<(&Renderer, &GpuModel), &Arc<Error>>> {
        if self.model.as_ref().is_none_or(|(s, _)| s != seq) {
            self.model = None; // free the previous sequence's model first
                               // Load the model before creating a GPU, so a missing model needs no adapter.
            let model = match (eval.load_model)(seq) {
                Ok(m) => {
                    if self.renderer.is_none() {
                        self.renderer = Some(Renderer::new(eval.gpu()?, Default::default()));
                    }
                    self.renderer.as_ref().expect("created").upload(&m).map_err(Arc::new)
                }
                Err(e) => Err(Arc::new(e)),
            };
            self.model = Some((seq.to_string(), model));
        }
        let (_, model) = self.model.as_ref().expect("set");
        Ok(match model {
            Ok(m) => Ok((self.renderer.as_ref().expect("created with the model"), m)),
            Err(e) => Err(e),
        })
    }
}

/// `frames` in runs of equal intrinsics (all of them, in RIO10): each run's intrinsics and
/// ground-truth poses, in order.
fn batches(frames: &[&EvalFrame]) -> Vec<(Intrinsics, Vec<Pose>)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < frames.len() {
        let k = frames[i].intrinsics;
        let j = (i..frames.len()).find(|&j| frames[j].intrinsics != k).unwrap_or(frames.len());
        out.push((k, frames[i..j].iter().map(|f| f.ground_truth).collect()));
        i = j;
    }
    out
}
