//! Per-frame scene-change and difficulty statistics (docs/README.md §6–§8) of a dataset, and the RIO10
//! `stats.txt` file that holds them.
//!
//! Front doors:
//! - [`Statistics`]: prepared from a [`Dataset`] and a [`Selection`] with [`StatsOptions`]; yields
//!   one typed [`StatsRow`] per ground-truth frame as a stream ([`Statistics::rows`]) or writes
//!   `stats.txt` ([`Statistics::write`] → [`StatsWritten`]), reporting progress through
//!   [`Progress`];
//! - the file format: [`read_stats`], [`write_stats`], [`format_stats`];
//! - per-sequence runs joined into the bytes of one run: [`merge_stats`], and [`merge_errors`]
//!   for `eval`'s `errors.txt` (docs/scale.md).
//!
//! Per sequence: the rescan model `M` is the sequence's own, the reference `M'` the scene's train
//! sequence model, the training poses those of the train sequence. Per ground-truth frame:
//! `ζ_v, ρ_v, ζ_s, ζ_g` from renders of `M` and `M'` at the frame's pose, `σ` of the frame's colour
//! image (the rendered colour of `M` when the file is absent), `ν` of the frame's depth (the
//! dataset PNG, else rendered; pixel stride [`StatsOptions::context_stride`]), `η` exact through
//! [`PoseNovelty`] on [`DcreBackend::auto`] — the shader on a real GPU, the vectorized CPU kernel
//! on a CPU adapter (lavapipe: the same f32 arithmetic, ≈ 10× faster there) — or approximated on
//! the CPU ([`StatsOptions::approx_novelty`]), which [`Statistics::write`] then states in a
//! sidecar file `<stem>.approx-novelty.txt` beside it ([`approx_note_path`]).
//!
//! Hostile input: a depth PNG whose size differs from the sequence's intrinsics is an
//! [`Error::Invalid`] naming the file and both sizes. A frame whose depth has no valid pixel (all
//! zero) has no `ν` and no `η`: it is **skipped** (no row) with a warning naming the file, so
//! `stats.txt` never carries a `nan` for it. [`Statistics::write`] checks that the output can be
//! written before the first frame is read.
//!
//! Frames go in chunks of [`StatsOptions::chunk`] through a two-stage pipeline: a GPU stage in
//! order on a scoped thread (both models rendered in one batch per chunk, change measures, depth,
//! and the GPU σ/η on a real GPU) and a CPU stage on the caller's thread, in parallel over the
//! chunk on the current rayon pool (σ of the colour file and η on CPU adapters, ν always), which
//! reduces chunk `i` while the GPU stage renders chunk `i + 1`. On a CPU adapter (lavapipe, where
//! compute shaders run on the CPU too) the renders are read back as they are drawn and the change
//! measures are computed from the images on the CPU, with the bits lavapipe gives the change
//! shader; on a real GPU the shader reads the textures and only the sums come back
//! (docs/scale.md, "The stats pipeline on a CPU adapter"). A bounded channel between them
//! keeps at most three chunks of frames in memory. Rows come out in frame-id order within each
//! sequence, sequences in selection order, whatever the chunk size, and with the same bits as
//! one stage after the other.
//!
//! ```no_run
//! use relocbench::dataset::{Dataset, Split};
//! use relocbench::dataset::Selection;
//! use relocbench::stats::{Statistics, StatsOptions};
//!
//! let data = Dataset::open("rio10")?;
//! let stats = Statistics::new(&data, &Selection::Split(Split::Val), StatsOptions::default())?;
//! for row in stats.rows(&()) {
//!     let row = row?;
//!     println!("{} ζ_g = {:.1} mm, η = {:.1} px", row.frame, row.geometric_change, row.pose_novelty);
//! }
//! # Ok::<(), relocbench::Error>(())
//! ```

mod file;
mod merge;
mod rows;

use std::path::{Path, PathBuf};

use rayon::prelude::*;

pub use self::{
    file::{format_stats, read_stats, write_stats, StatsRow},
    merge::{merge_errors, merge_stats, merge_stats_complete},
};

use crate::camera::Pose;
use crate::dataset::Selection;
use crate::dataset::{Dataset, Sequence};
use crate::error::{Error, Result};
use crate::gpu::{Gpu, GpuOptions};
use crate::image::{ColorImage, DepthImage};
use crate::measures::ApproxOptions;
use crate::measures::{
    change_of_images, context_volume, variance_of_laplacian_cpu, Change, DcreBackend, DepthSource,
    PoseNovelty, ReduceStrategy, VarianceOfLaplacian,
};
use crate::progress::Progress;
use crate::render::{GpuModel, Renderer, Targets};

/// Options of [`Statistics`].
#[derive(Clone, Debug)]
pub struct StatsOptions {
    /// Approximate pose novelty `η` on the CPU with these options
    /// ([`crate::measures::pose_novelty_approx`], never below the exact value) instead of computing it
    /// exactly. `None` (the default): exact.
    pub approx_novelty: Option<ApproxOptions>,
    /// Pixel stride of the context volume `ν` (default 2; strides 2 and 4 stay within 1% of the
    /// full resolution, measured in `tests/suite/measures_difficulty.rs`). At least 1.
    pub context_stride: usize,
    /// Frames per pipeline chunk (default 16; at least 1): the GPU stage renders them in one
    /// batch per model, the CPU stage reduces them in parallel while the next chunk renders.
    pub chunk: usize,
    /// The device to render and measure on. `None`: a headless device chosen by
    /// [`GpuOptions::default`], created by [`Statistics::new`].
    pub gpu: Option<Gpu>,
}

impl Default for StatsOptions {
    fn default() -> Self {
        StatsOptions { approx_novelty: None, context_stride: 2, chunk: 16, gpu: None }
    }
}

/// One selected sequence, ready to measure.
#[derive(Debug)]
struct SequencePlan<'d> {
    seq: &'d Sequence,
    reference: &'d Sequence,
    /// Ground-truth frames in id order.
    frames: Vec<(String, Pose)>,
    /// The reference (training) sequence's ground-truth poses, in id order.
    train: Vec<Pose>,
}

/// The per-frame statistics of a selection of a dataset, prepared (ground truth read, devices and
/// pipelines created) and ready to run.
#[derive(Debug)]
pub struct Statistics<'d> {
    data: &'d Dataset,
    plan: Vec<SequencePlan<'d>>,
    problems: Vec<String>,
    options: StatsOptions,
    gpu: Gpu,
    renderer: Renderer,
    change: Change,
    vol: VarianceOfLaplacian,
    novelty: PoseNovelty,
    /// The change measures from read-back renders on the CPU (a CPU adapter), else in the
    /// shader on the device.
    change_on_cpu: bool,
}

/// The sidecar note of an approximate statistics file `out`: `<stem>.approx-novelty.txt` in
/// the folder of `out` (`stats.txt` → `stats.approx-novelty.txt`).
pub fn approx_note_path(out: &Path) -> PathBuf {
    out.with_extension("approx-novelty.txt")
}

/// What [`Statistics::write`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StatsWritten {
    /// Rows written to the statistics file.
    pub rows: usize,
    /// The sidecar note stating that `η` is approximate, when [`StatsOptions::approx_novelty`]
    /// was set.
    pub approx_note: Option<PathBuf>,
}

impl<'d> Statistics<'d> {
    /// Prepares the statistics of `selection` in `data`: reads the ground truth of every selected
    /// sequence and of its scene's train (reference) sequence, and creates the render and measure
    /// pipelines on the options' device. Frames without ground truth are skipped and listed in
    /// [`Statistics::problems`].
    ///
    /// Errors: an unknown sequence, a sequence without a reference sequence or a zero stride or
    /// chunk ([`Error::Invalid`]), an unreadable ground truth, no GPU adapter.
    pub fn new(data: &'d Dataset, selection: &Selection, options: StatsOptions) -> Result<Self> {
        if options.context_stride == 0 || options.chunk == 0 {
            return Err(Error::invalid(
                "StatsOptions",
                format!(
                    "context_stride {} and chunk {} must be at least 1",
                    options.context_stride, options.chunk
                ),
            ));
        }
        let mut plan = Vec::new();
        let mut problems = Vec::new();
        for seq in selection.sequences(data)? {
            let reference = data
                .reference_of(&seq.name)
                .ok_or_else(|| Error::invalid(seq.name.clone(), "no training (reference) sequence"))?;
            let gt = data.ground_truth(&[seq])?;
            if !gt.missing.is_empty() {
                problems.push(format!(
                    "{}: {} frame(s) without ground truth skipped",
                    seq.name,
                    gt.missing.len()
                ));
            }
            let train = data.ground_truth(&[reference])?.poses.into_values().collect();
            plan.push(SequencePlan { seq, reference, frames: gt.poses.into_iter().collect(), train });
        }
        let gpu = match &options.gpu {
            Some(g) => g.clone(),
            None => Gpu::new(&GpuOptions::default())?,
        };
        let novelty = PoseNovelty::with_backend(Some(&gpu), DcreBackend::auto(&gpu), ReduceStrategy::Auto)?;
        Ok(Statistics {
            data,
            plan,
            problems,
            renderer: Renderer::new(&gpu, Default::default()),
            change: Change::new(&gpu),
            vol: VarianceOfLaplacian::new(&gpu),
            novelty,
            change_on_cpu: gpu.is_cpu(),
            gpu,
            options,
        })
    }

    /// Problems found while preparing (frames without ground truth, per sequence).
    pub fn problems(&self) -> &[String] {
        &self.problems
    }

    /// The selection's ground-truth frames: the number of rows, less the frames skipped because
    /// their depth has no valid pixel.
    pub(crate) fn frame_count(&self) -> usize {
        self.plan.iter().map(|p| p.frames.len()).sum()
    }

    /// Every row, in [`Statistics::rows`] order.
    pub(crate) fn collect(&self, progress: &dyn Progress) -> Result<Vec<StatsRow>> {
        self.rows(progress).collect()
    }

    /// Computes every row and writes them to `out` as a statistics file ([`write_stats`]). With
    /// [`StatsOptions::approx_novelty`] it also writes the sidecar note
    /// [`approx_note_path`]`(out)` naming the approximation and its options. `out` is checked to
    /// be writable before any frame is read ([`Error::Output`] naming it).
    pub fn write(&self, out: &Path, progress: &dyn Progress) -> Result<StatsWritten> {
        crate::atomic_write::check_writable(out)?;
        let rows = self.collect(progress)?;
        write_stats(out, &rows)?;
        let approx_note = match &self.options.approx_novelty {
            None => None,
            Some(o) => {
                let note = approx_note_path(out);
                let text = format!(
                    "PoseNovelity in {} is APPROXIMATE: {o:?} (relocbench::measures::pose_novelty_approx; never below the exact value)\n",
                    out.display(),
                );
                crate::atomic_write::write_atomic_bytes(&note, text.as_bytes())?;
                Some(note)
            }
        };
        Ok(StatsWritten { rows: rows.len(), approx_note })
    }

    /// The GPU stage of `frames` of one sequence, in order: both models rendered in one batch
    /// each, the change measures, the depth (PNG or rendered), and σ/η where they run on the GPU.
    /// Frames whose depth has no valid pixel are dropped here, with a warning.
    fn gpu_stage<'a>(
        &'a self,
        p: &SequencePlan,
        m: &GpuModel,
        m_ref: &GpuModel,
        frames: &'a [(String, Pose)],
    ) -> Result<Vec<Staged<'a, 'a>>> {
        // On a CPU adapter (lavapipe) the CPU measures are faster and run in parallel over frames:
        // σ on the colour file (the f64 reference; agrees with the GPU's exact integer sums to
        // ~1e-11 relative) and exact η with the vectorized kernel.
        let cpu_adapter = self.gpu.is_cpu();
        let exact_on_gpu = self.novelty.backend() == DcreBackend::Gpu;
        let approx = self.options.approx_novelty.as_ref();
        let k = p.seq.intrinsics;
        let poses: Vec<Pose> = frames.iter().map(|(_, pose)| *pose).collect();
        // The renders of both models, on the device (a real GPU: the change shader and σ read the
        // textures there) or read back (a CPU adapter: the change measures and σ are computed
        // from the images on the CPU, with the shader's bits, cheaper than lavapipe's compute).
        let renders: Vec<(Render, Render)> = if self.change_on_cpu {
            let a = self.renderer.render_read_batch(m, &poses, &k, Targets::ALL)?;
            let b = self.renderer.render_read_batch(m_ref, &poses, &k, Targets::ALL)?;
            a.into_iter().zip(b).map(|(a, b)| (Render::Images(a), Render::Images(b))).collect()
        } else {
            let a = self.renderer.render_batch(m, &poses, &k, Targets::ALL)?;
            let b = self.renderer.render_batch(m_ref, &poses, &k, Targets::ALL)?;
            a.into_iter()
                .zip(b)
                .map(|(a, b)| (Render::Frame(Box::new(a)), Render::Frame(Box::new(b))))
                .collect()
        };
        // On the device: the chunk's change measures in one submission and one readback.
        let on_device: Vec<(&crate::render::Frame, &crate::render::Frame)> = renders
            .iter()
            .filter_map(|(a, b)| match (a, b) {
                (Render::Frame(a), Render::Frame(b)) => Some((&**a, &**b)),
                _ => None,
            })
            .collect();
        let mut device_changes = self.change.measure_pairs(&on_device)?.into_iter();
        drop(on_device);
        let mut staged = Vec::with_capacity(frames.len());
        // Each pair of frames goes back to the renderer's pool (or is freed) once measured.
        for ((id, pose), (a, b)) in frames.iter().zip(renders) {
            let entry = self.data.frame(id).map(|(_, f)| f);
            let change = match (&a, &b) {
                (Render::Images(a), Render::Images(b)) => change_of_images(a, b)?,
                _ => device_changes.next().expect("one change per pair on the device"),
            };
            let sigma = match (entry.and_then(|f| f.color.clone()), &a) {
                (Some(path), _) if cpu_adapter => Sigma::FromFile(path),
                (Some(path), _) => Sigma::Done(self.vol.of_image(&ColorImage::load(&path)?)?),
                (None, Render::Images(a)) => {
                    Sigma::Done(variance_of_laplacian_cpu(a.color.as_ref().expect("colour rendered")))
                }
                (None, Render::Frame(a)) => {
                    Sigma::Done(self.vol.of_texture(a.color_texture().expect("colour rendered"))?)
                }
            };
            let depth_png = entry.and_then(|f| f.depth.as_ref());
            let depth = match depth_png {
                Some(path) => depth_of_png(path, &k)?,
                None => match a {
                    Render::Images(a) => a.depth.expect("depth rendered"),
                    Render::Frame(a) => self.renderer.read(&a)?.depth.expect("depth rendered"),
                },
            };
            if !has_valid_depth(&depth) {
                let what =
                    depth_png.map_or_else(|| format!("{id}: rendered depth"), |p| p.display().to_string());
                log::warn!("{what}: no valid depth pixel; frame {id} skipped (no Context, no PoseNovelity)");
                continue;
            }
            let eta = match approx {
                Some(o) => Eta::Approx(o),
                None if !exact_on_gpu => Eta::ExactCpu,
                None => Eta::Done(self.novelty.exact(DepthSource::Image(&depth), &k, pose, &p.train)?),
            };
            staged.push(Staged { id, pose, change, sigma, depth, eta });
        }
        Ok(staged)
    }

    /// The CPU stage of one chunk, on the current rayon pool: exact η on the CPU frame after frame
    /// (each search parallel over its candidates, seeded with the previous frame's winner:
    /// consecutive frames are millimetres apart), beside σ from the colour file, ν and approximate
    /// η in parallel over the frames.
    fn cpu_stage(
        &self,
        p: &SequencePlan,
        staged: Vec<Staged>,
        hint: &mut Option<usize>,
    ) -> Result<Vec<StatsRow>> {
        let k = p.seq.intrinsics;
        let (stride, train) = (self.options.context_stride, &p.train);
        let (exact, rest) = rayon::join(
            || -> Result<Vec<Option<f64>>> {
                staged
                    .iter()
                    .map(|s| match s.eta {
                        Eta::ExactCpu => {
                            let found = self.novelty.search(&s.depth, &k, s.pose, train, *hint)?;
                            *hint = found.best.or(*hint);
                            Ok(Some(found.eta))
                        }
                        _ => Ok(None),
                    })
                    .collect()
            },
            || -> Result<Vec<(f64, f64, Option<f64>)>> {
                staged
                    .par_iter()
                    .map(|s| {
                        let sigma = match &s.sigma {
                            Sigma::Done(v) => *v,
                            Sigma::FromFile(path) => variance_of_laplacian_cpu(&ColorImage::load(path)?),
                        };
                        let nu = context_volume(&s.depth, &k, stride);
                        let eta = match s.eta {
                            Eta::Done(v) => Some(v),
                            Eta::Approx(o) => {
                                Some(crate::measures::pose_novelty_approx(&s.depth, &k, s.pose, train, o))
                            }
                            Eta::ExactCpu => None,
                        };
                        Ok((sigma, nu, eta))
                    })
                    .collect()
            },
        );
        let (exact, rest) = (exact?, rest?);
        Ok(staged
            .iter()
            .zip(exact.into_iter().zip(rest))
            .map(|(s, (exact, (sigma, nu, eta)))| {
                let eta = exact.or(eta).expect("η computed by one of the two branches");
                StatsRow {
                    frame: s.id.clone(),
                    nssd: s.change.zeta_v,
                    nccoeff: s.change.rho_v,
                    semantic_change: s.change.zeta_s.unwrap_or(f64::NAN),
                    geometric_change: s.change.zeta_g_mm.unwrap_or(f64::NAN),
                    vol: sigma,
                    context: nu,
                    pose_novelty: if eta.is_finite() { eta } else { f64::NAN },
                }
            })
            .collect())
    }
}

/// The depth of a frame's PNG as `stats` measures it: read with
/// [`crate::image::png16::read_depth_png`], and of the size the intrinsics `k` give
/// ([`Error::Invalid`] naming the file otherwise).
pub(crate) fn depth_of_png(path: &Path, k: &crate::camera::Intrinsics) -> Result<DepthImage> {
    let d = crate::image::png16::read_depth_png(path)?;
    if (d.width, d.height) != (k.width, k.height) {
        return Err(Error::invalid(
            path.display().to_string(),
            format!("depth is {}×{}, the intrinsics say {}×{}", d.width, d.height, k.width, k.height),
        ));
    }
    Ok(d)
}

/// Whether a depth has a valid (positive) pixel: `stats` skips a frame whose depth has none (no
/// Context, no PoseNovelity), and `merge --kind stats` accepts a missing row only for such a frame.
pub(crate) fn has_valid_depth(depth: &DepthImage) -> bool {
    depth.data.iter().any(|&z| z > 0.0)
}

/// A frame rendered with all targets: on the device, or read back.
enum Render {
    Frame(Box<crate::render::Frame>),
    Images(crate::render::FrameImages),
}

/// `σ` after the GPU stage.
enum Sigma {
    Done(f64),
    /// From the colour file, on the CPU stage.
    FromFile(PathBuf),
}

/// `η` after the GPU stage.
enum Eta<'o> {
    Done(f64),
    Approx(&'o ApproxOptions),
    /// Exact on a CPU backend of [`PoseNovelty`], after the GPU stage.
    ExactCpu,
}

/// One frame between the GPU stage and the CPU stage.
struct Staged<'f, 'o> {
    id: &'f String,
    pose: &'f Pose,
    change: crate::measures::ChangeMeasures,
    sigma: Sigma,
    depth: DepthImage,
    eta: Eta<'o>,
}

#[cfg(all(test, feature = "synth"))]
mod tests;
