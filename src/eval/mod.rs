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
#[cfg(feature = "plot")]
mod html_browser;
#[cfg(feature = "plot")]
mod html_images;
#[cfg(feature = "plot")]
mod html_panels;
mod objects;
mod outputs;
#[cfg(feature = "plot")]
mod protocol_report;
mod rendering;
mod report;
mod run;
#[cfg(feature = "plot")]
mod sha256;
mod summary;
#[cfg(feature = "plot")]
mod topdown;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::OnceLock;

use glam::DMat4;

#[cfg(feature = "plot")]
pub use self::html::HtmlOptions;
#[cfg(feature = "plot")]
pub use self::protocol_report::{
    protocol_plot_names, protocol_topdown, write_protocol_plots, write_protocol_report, ProtocolRuns,
};
#[cfg(feature = "plot")]
pub use self::topdown::{up_from_cameras, TopDownCamera, TopDownMethod, TopDownScene};
pub use self::{
    outputs::Written,
    report::{DatasetProblems, MethodProblems, MethodReport, ProblemList, Report},
    summary::{FrameError, ProblemCounts, Summary},
};

use crate::camera::{Intrinsics, Pose};
use crate::dataset::Predictions;
use crate::error::{Error, Result};
use crate::gpu::{Gpu, GpuOptions};
use crate::measures::DcreBackend;
use crate::model::Model;
use crate::progress::Progress;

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
    /// Which DCRE implementation scores ([`crate::measures::DcreScorer`]). `None`: [`DcreBackend::auto`] on the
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
}
