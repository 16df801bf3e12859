//! The stages of [`Evaluation::run`], chunk by chunk: select the frames, prepare their depth,
//! score every method, then assemble the report.

use std::collections::HashMap;
use std::sync::Arc;

use rayon::prelude::*;

use super::depth::FrameDepth;
use super::rendering::GpuState;
use super::{
    DatasetProblems, DepthMode, EvalFrame, Evaluation, FrameError, MethodProblems, MethodReport, ProblemList,
    Report, Summary,
};
use crate::camera::Pose;
use crate::dataset::{LineIssue, Predictions};
use crate::error::{Error, Result};
use crate::image::{png16, DepthImage};
use crate::measures::{pose_error, DcreBackend, DcreOptions, DcreScorer, ReduceStrategy};
use crate::progress::Progress;
use crate::render::{Frame, Targets};

/// Why a frame has no depth (its predictions get no DCRE, listed under `missing_depth`) or no
/// instance ids (no `Obj.` for it).
#[derive(Debug, thiserror::Error)]
pub(super) enum FrameProblem {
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
pub(super) type Rendered<T> = std::result::Result<T, FrameProblem>;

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
pub(super) struct MethodRun {
    pub(super) poses: Vec<Option<Pose>>,
    pub(super) problems: MethodProblems,
    pub(super) errors: Vec<FrameError>,
}

/// What a run gathers besides the methods' errors.
#[derive(Default)]
pub(super) struct RunState {
    pub(super) gpu: GpuState,
    pub(super) used_png: bool,
    pub(super) used_render: bool,
    pub(super) no_instance_ids: ProblemList,
}

/// One chunk of frames: consecutive, of one sequence.
pub(super) struct Chunk<'e> {
    /// Index of the chunk's first frame in [`Evaluation::frames`].
    pub(super) start: usize,
    /// The sequence.
    pub(super) sequence: &'e str,
    pub(super) frames: &'e [EvalFrame],
    /// Per frame: whether some method predicted it.
    pub(super) wanted: Vec<bool>,
}

/// The frames of a chunk with depth: rendered, or decoded into the chunk's buffers.
pub(super) struct ChunkDepth<'b> {
    rendered: Vec<Option<Rendered<RenderedDepth>>>,
    decoded: Vec<Decoded>,
    buffers: &'b [Vec<u8>],
}

impl ChunkDepth<'_> {
    /// Frame `i`'s depth, or why there is none (`None`: not prepared).
    pub(super) fn get(&self, i: usize) -> Option<std::result::Result<FrameDepth<'_>, &FrameProblem>> {
        frame_depth(&self.rendered[i], &self.decoded[i], &self.buffers[i])
    }
}

/// Frames per chunk (at most; a chunk never spans two sequences).
const CHUNK: usize = 64;
impl Evaluation<'_> {
    /// [`Evaluation::run`] on the current rayon pool: the stages, chunk by chunk.
    pub(super) fn run_here(&self, predictions: &[Predictions], progress: &dyn Progress) -> Result<Report> {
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
                                crate::error::escaped(id)
                            )
                        }),
                    }
                }
                let list = |issues: &[LineIssue]| {
                    let mut l = ProblemList::default();
                    for i in issues {
                        // A line that could not be split into fields has no frame id to name.
                        l.push(|| match i.frame.as_str() {
                            "" => format!("{}:{}: {}", pred.path.display(), i.line, i.message),
                            frame => format!(
                                "{}:{}: {}: {}",
                                pred.path.display(),
                                i.line,
                                crate::error::escaped(frame),
                                i.message
                            ),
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
    pub(super) fn renders(&self, f: &EvalFrame) -> bool {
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

/// The prefixes of every file a run writes at the top of `--out` beside the methods' folders
/// (the tables, plots and report of RIO10 and of the other protocols: `summary.*`,
/// `cumulative*.{svg,png}`, `problems.txt`, `filters.*`, `change_correlation*`, `report.html`,
/// `protocols.{md,csv,json,tex}`, `precision_recall_mapfree.*`), which a method's folder must
/// not be or shadow.
const RESERVED: [&str; 8] = [
    "summary",
    "cumulative",
    "problems",
    "filters",
    "change_correlation",
    "report",
    "protocols",
    "precision_recall",
];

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
