//! A synthetic changing-scene dataset in the RIO10 layout (docs/formats.md (§11)), the crate's embedded
//! default dataset, and simulated re-localizers to evaluate on it.
//!
//! # Front door
//!
//! - [`generate`] (on a device of its own) or [`generate_on`] (on the caller's [`Gpu`]) writes a
//!   dataset described by a [`SynthConfig`] into a folder, calling `progress(done, total)` after
//!   every batch of frames, and returns a [`SynthSummary`].
//! - [`SynthSize`] is the preset: [`Small`](SynthSize::Small) (2 scenes, 7 sequences of 64
//!   frames, every 10th frame of a 30 Hz trajectory: tests and the demo),
//!   [`Medium`](SynthSize::Medium) (4 scenes × 5 sequences of 200 frames, every 5th) and
//!   [`Full`](SynthSize::Full) (10 scenes with RIO10's 74 sequences, every frame at 30 Hz, lengths
//!   varying like RIO10's). [`SynthConfig`] overrides frames per sequence, the frame spacing, the
//!   number of scenes, the image size and the splits written.
//! - [`trajectories`] gives every sequence's 30 Hz camera path without rendering;
//!   [`write_contact_sheet`] writes a PNG of reference vs rescan colour frames.
//! - [`room_model`] builds one room in memory (no GPU, no files): the textured,
//!   instance-labelled [`Model`] that [`generate`] writes as `seq01/seq01_01/mesh.obj`.
//!   [`scene_models`] builds every sequence's model of a configuration.
//! - [`simulate`] runs a simulated re-localizer ([`SimKind`]) on a dataset's frames with ground
//!   truth, for exercising the evaluation.
//! - Every random stream of the generator is drawn from the crate's seeded PRNG (`rng.rs`,
//!   crate-private; the tests compile the same file).
//!
//! # What it generates
//!
//! Procedural rooms with 15–40 furniture-like objects (boxes, stacks, tables, chairs, shelves with
//! books, beds with a blanket, sofas, wardrobes, cabinets, lamps, pictures), one reference scan
//! `seqXX_01` (train), one validation rescan `seqXX_02` and test rescans `seqXX_03…` per scene. In
//! every rescan some objects moved rigidly (the motions are written to `3RScan.json`, scan ids =
//! sequence names, column-major, metres), some were removed or added, a blanket is deformed
//! non-rigidly. Every capture has its own light (exposure, white balance, local shading baked into
//! its texture) and its own reconstruction (smooth mm–cm noise, rounded edges, small holes, and for
//! a rescan a residual misalignment of a few mm), tessellated as densely as a 3RScan mesh
//! (docs/synthetic.md). Hand-held 30 Hz trajectories are rendered with the crate's
//! [`Renderer`](crate::render::Renderer); colour frames get camera effects (motion blur from the
//! true motion, optics blur, auto-exposure, vignetting, sensor noise); depth and instance images
//! are the exact renders of the sequence's own mesh (depth rounded to millimetres).
//!
//! Output per frame: `frame-NNNNNN.color.jpg`, `.pose.txt` (all splits: synthetic ground truth is
//! public), `.rendered.depth.png` (16-bit mm, written to decode fast, see
//! the crate's one 16-bit PNG writer), and `.instances.png` for train/val. Per sequence: `mesh.obj`,
//! `mesh.refined.mtl`, `mesh.refined_0.png`, `labels.ply`, `camera.yaml`. At the root:
//! `intrinsics.txt`, `metadata.json`, `GT_RIO10.txt` (validation poses), `3RScan.json`,
//! `README.synth.txt` (seed, frame spacing, sequence lengths).
//!
//! Determinism: the same [`SynthConfig`] gives byte-identical files on the same device and
//! driver (all randomness comes from the crate's PRNG, in streams derived from the seed; lavapipe rasterises
//! deterministically). Different GPUs may differ in the last bit of a depth value.
//!
//! ```no_run
//! use relocbench::synth::{generate, SynthConfig, SynthSize};
//!
//! let config = SynthConfig { seed: 7, size: SynthSize::Small, frames_per_sequence: Some(8), ..Default::default() };
//! let summary = generate(&config, "data".as_ref(), &mut |done, total| eprint!("\r{done}/{total}"))?;
//! println!("{} sequences, {} frames", summary.sequences, summary.frames);
//! # Ok::<(), relocbench::Error>(())
//! ```
//!
//! Inside the module: `config.rs` (the configuration), `plan.rs` (scenes, scan states and
//! sequences, before anything is rendered), `writer.rs` (rendering and writing the files),
//! `scene/` (rooms: catalogue, layout, meshing), `textures.rs`, `trajectory.rs`, `effects.rs`,
//! `relocalizers.rs` and `rng.rs`.

mod config;
pub(crate) mod effects;
mod layouts;
mod plan;
mod relocalizers;
pub(crate) mod scene;
mod sheet;
pub(crate) mod textures;
pub(crate) mod trajectory;
mod writer;

use std::path::Path;

use crate::error::Result;
use crate::gpu::{Gpu, GpuOptions};
use crate::model::Model;

pub use self::{
    config::{SynthConfig, SynthSize, SynthSummary},
    layouts::{export_layout, ExportLayout},
    relocalizers::{simulate, SimKind},
    sheet::write_contact_sheet,
    writer::generate_on,
};

/// Generates the dataset described by `config` into `out` (created if needed; existing files are
/// overwritten) on a headless device chosen by [`GpuOptions::default`]; see [`generate_on`].
pub fn generate(
    config: &SynthConfig,
    out: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SynthSummary> {
    let gpu = Gpu::new(&GpuOptions::default())?;
    generate_on(&gpu, config, out, progress)
}

/// The scene models of every sequence `config` generates, `(sequence name, model)`, without
/// rendering anything: what [`generate_on`] writes as `mesh.obj` + texture + `labels.ply`.
///
/// Fails only on an invalid `config` (`scenes: Some(0)`).
pub fn scene_models(config: &SynthConfig) -> Result<Vec<(String, Model)>> {
    let plan::Plan { scenes, jobs, .. } = plan::plan(config)?;
    Ok(jobs.iter().map(|j| (j.state.name.clone(), scenes[j.scene].build_model(&j.state))).collect())
}

/// The names of the sequences `config` writes (all of its `splits`), in the order
/// [`generate_on`] writes them, without building or rendering anything: a sequence `seqXX_YY`
/// lies in the scene folder `seqXX` of the dataset.
///
/// Fails only on an invalid `config`.
pub fn sequence_names(config: &SynthConfig) -> Result<Vec<String>> {
    let plan = plan::plan(config)?;
    let wanted = |j: &plan::Job| config.splits.as_ref().is_none_or(|s| s.contains(&j.split));
    Ok(plan.jobs.iter().filter(|j| wanted(j)).map(|j| j.state.name.clone()).collect())
}

/// The 30 Hz camera trajectory of every sequence `config` writes (all of its `splits`),
/// `(sequence name, split, camera poses)`, without rendering anything. The sequence's frame `i` is
/// pose `i · config.stride()` of its trajectory (docs/synthetic.md).
///
/// Fails only on an invalid `config`.
pub fn trajectories(
    config: &SynthConfig,
) -> Result<Vec<(String, crate::dataset::Split, Vec<crate::camera::Pose>)>> {
    let plan = plan::plan(config)?;
    let wanted = |j: &plan::Job| config.splits.as_ref().is_none_or(|s| s.contains(&j.split));
    Ok(plan
        .jobs
        .iter()
        .filter(|j| wanted(j))
        .map(|j| {
            let (poses, _) = writer::job_trajectory(config, &plan.scenes, &plan.jobs, j);
            (j.state.name.clone(), j.split, poses)
        })
        .collect())
}

/// One furnished room in memory, built on the CPU: the reference scan `seq01_01` of the dataset
/// `SynthConfig { seed, ..Default::default() }` (the same model [`generate`] writes as
/// `seq01/seq01_01/mesh.obj`).
///
/// World frame z up, metres; the room spans `[0, w] × [0, d] × [0, h]` with `w` in 3.8–6 m, `d` in
/// 3.4–5.1 m and `h` in 2.5–2.9 m. The model has UVs into one atlas texture and instance ids: floor 1,
/// ceiling 2, walls 3–6, objects from 10 on (15–18 objects at least two of them large).
pub fn room_model(seed: u64) -> Model {
    let config = SynthConfig { seed, scenes: Some(1), ..Default::default() };
    let plan::Plan { scenes, jobs, .. } = plan::plan(&config).expect("one scene is a valid configuration");
    let reference = &jobs[0];
    scenes[reference.scene].build_model(&reference.state)
}
