//! A synthetic changing-scene dataset in the RIO10 layout (SPEC §11), the crate's embedded
//! default dataset.
//!
//! [`generate`] builds procedural rooms ([`scene`]) with 15–40 furniture-like objects, one
//! reference scan `seqXX_01` (train), one validation rescan `seqXX_02` and test rescans
//! `seqXX_03…` per scene. In every rescan some objects moved rigidly (the motions are written to
//! `3RScan.json`, scan ids = sequence names, column-major, metres), some were removed or added, a
//! blanket is deformed non-rigidly, and the illumination changed (global gain and colour shift,
//! highlights baked into the texture). Hand-held trajectories ([`trajectory`]) are rendered with
//! the crate's [`Renderer`]; colour frames get camera effects ([`effects`]); depth and instance
//! images are the exact renders (depth rounded to millimetres).
//!
//! Output per frame: `frame-NNNNNN.color.jpg`, `.pose.txt` (all splits: synthetic ground truth is
//! public), `.rendered.depth.png` (16-bit mm, written to decode fast, see
//! [`crate::dataset::png16`]), and `.instances.png` for train/val. Per sequence: `mesh.obj`,
//! `mesh.refined.mtl`, `mesh.refined_0.png`, `labels.ply`, `camera.yaml`. At the root:
//! `intrinsics.txt`, `metadata.json`, `GT_RIO10.txt` (validation poses), `3RScan.json`.
//!
//! Determinism: the same [`SynthConfig`] gives byte-identical files on the same device and
//! driver (all randomness comes from [`rng::Rng`] streams derived from the seed; lavapipe
//! rasterises deterministically). Different GPUs may differ in the last bit of a depth value.

pub mod effects;
/// Simulated re-localizers (see the module docs).
pub mod relocalizers;
pub mod rng;
pub mod scene;
pub mod textures;
pub mod trajectory;

use std::path::{Path, PathBuf};

use glam::DMat4;
use rayon::prelude::*;

use crate::camera::{Intrinsics, Pose};
use crate::dataset::rio10::{
    frame_stem, write_camera_yaml, write_intrinsics, write_metadata, write_pose_txt,
};
use crate::dataset::rscan::{write_rscan_json, RscanDatabase, RscanReference, RscanScan, Transform};
use crate::dataset::{png16, write_predictions, ObjectMotion, SceneInfo, Split};
use crate::error::{Error, Result};
use crate::gpu::{Gpu, GpuOptions};
use crate::render::{FrameImages, Renderer, Targets};
use rng::Rng;
use scene::{ScanState, Scene};

/// Preset dataset sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SynthSize {
    /// 2 scenes with 4 and 3 sequences, 64 frames each, 15–18 objects: tests and the demo.
    #[default]
    Small,
    /// 4 scenes × 5 sequences, 200 frames each, 15–30 objects.
    Medium,
    /// 10 scenes with RIO10's 74 sequences (10 train, 10 val, 54 test), 600 frames each by
    /// default, 15–40 objects.
    Full,
}

impl SynthSize {
    /// Test sequences per scene.
    pub fn tests_per_scene(self) -> Vec<usize> {
        match self {
            SynthSize::Small => vec![2, 1],
            SynthSize::Medium => vec![3; 4],
            // RIO10 has 54 test sequences over 10 scenes; this per-scene split is ours.
            SynthSize::Full => vec![8, 5, 4, 6, 5, 5, 5, 6, 5, 5],
        }
    }

    /// Default frames per sequence.
    pub fn frames_per_sequence(self) -> usize {
        match self {
            SynthSize::Small => 64,
            SynthSize::Medium => 200,
            SynthSize::Full => 600,
        }
    }

    /// Object count range per scene.
    pub fn objects(self) -> (usize, usize) {
        match self {
            SynthSize::Small => (15, 18),
            SynthSize::Medium => (15, 30),
            SynthSize::Full => (15, 40),
        }
    }
}

/// What to generate.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct SynthConfig {
    /// The seed: same seed, same files.
    pub seed: u64,
    /// Preset size.
    pub size: SynthSize,
    /// Overrides the preset's frames per sequence (at least 2).
    pub frames_per_sequence: Option<usize>,
    /// Overrides the number of scenes (the first `n` of the preset; at least 1).
    pub scenes: Option<usize>,
    /// Image size override `(width, height)` (intrinsics scaled from RIO10's 540×960); `None` =
    /// 540×960.
    pub image_size: Option<(u32, u32)>,
    /// Write only the sequences of these splits (`None` = all). The root files still describe
    /// the whole dataset, so the result reads like a partial RIO10 download: the sequences not
    /// written are reported missing by [`crate::dataset::Dataset::problems`]. Every sequence is
    /// planned as in the whole dataset, so a written sequence is byte-identical to the same
    /// sequence of the whole dataset.
    pub splits: Option<Vec<Split>>,
}

/// What [`generate`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SynthSummary {
    /// The dataset root.
    pub root: PathBuf,
    /// Scenes.
    pub scenes: usize,
    /// Sequences.
    pub sequences: usize,
    /// Frames over all sequences.
    pub frames: usize,
    /// Rigid object motions over all rescans.
    pub rigid_motions: usize,
    /// Removed objects over all rescans.
    pub removed: usize,
}

/// Generates the dataset on a headless device chosen by [`GpuOptions::default`].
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
pub fn scene_models(config: &SynthConfig) -> Result<Vec<(String, crate::model::Model)>> {
    let (scenes, jobs, _, _) = plan(config)?;
    Ok(jobs.iter().map(|j| (j.state.name.clone(), scenes[j.scene].build_model(&j.state))).collect())
}

/// Frames rendered per GPU batch.
const BATCH: usize = 16;

/// One sequence to write.
struct Job {
    scene: usize,
    split: Split,
    state: ScanState,
    intrinsics: Intrinsics,
}

/// Generates the dataset into `out` (created if needed; existing files are overwritten) on `gpu`.
/// `progress(done, total)` is called after every batch of frames.
pub fn generate_on(
    gpu: &Gpu,
    config: &SynthConfig,
    out: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SynthSummary> {
    let frames = config.frames_per_sequence.unwrap_or(config.size.frames_per_sequence());
    if frames < 2 {
        return Err(Error::invalid("SynthConfig::frames_per_sequence", format!("{frames} < 2 frames")));
    }
    let (scenes, jobs, infos, db) = plan(config)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    // Root files first, so a partial dataset is already listable.
    write_metadata(&out.join("metadata.json"), &infos)?;
    write_intrinsics(
        &out.join("intrinsics.txt"),
        &jobs.iter().map(|j| (j.state.name.clone(), j.intrinsics)).collect::<Vec<_>>(),
    )?;
    write_rscan_json(&out.join("3RScan.json"), &db)?;
    let renderer = Renderer::new(gpu, Default::default());
    let wanted = |j: &Job| config.splits.as_ref().is_none_or(|s| s.contains(&j.split));
    let total = jobs.iter().filter(|j| wanted(j)).count() * frames;
    let mut done = 0;
    let mut gt: Vec<(String, Option<Pose>)> = Vec::new();
    progress(0, total);
    for job in jobs.iter().filter(|j| wanted(j)) {
        let scene = &scenes[job.scene];
        let dir = out.join(format!("seq{:02}", job.scene + 1)).join(&job.state.name);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let model = scene.build_model(&job.state);
        write_model(&dir, &model)?;
        write_camera_yaml(&dir.join("camera.yaml"), &job.intrinsics)?;
        let gpu_model = renderer.upload(&model)?;
        let mut trng = Rng::stream(config.seed, &format!("trajectory/{}", job.state.name));
        let focus: Vec<u32> = job.state.moved.iter().map(|m| m.0).collect();
        // A rescan revisits some of its reference scan's viewpoints: the reference's keyframes,
        // regenerated from the reference's own random stream.
        let revisit = match job.split {
            Split::Train => Vec::new(),
            _ => {
                let reference = jobs
                    .iter()
                    .find(|j| j.scene == job.scene && j.split == Split::Train)
                    .expect("every scene has a reference scan");
                let mut rrng = Rng::stream(config.seed, &format!("trajectory/{}", reference.state.name));
                let focus: Vec<u32> = reference.state.moved.iter().map(|m| m.0).collect();
                trajectory::keys(&mut rrng, scene, &reference.state, frames, &focus, &[])
            }
        };
        let traj = trajectory::trajectory(&mut trng, scene, &job.state, frames, &focus, &revisit);
        let exposure = effects::exposures(&mut trng, frames);
        let poses: Vec<Pose> = traj.iter().map(|t| t.pose).collect();
        // Render batch b+1 on a second thread while the CPU applies the camera effects to batch b
        // and encodes it (on lavapipe both are CPU work; overlapping them fills the idle gaps).
        std::thread::scope(|scope| -> Result<()> {
            let (tx, rx) = std::sync::mpsc::sync_channel::<Result<(usize, Vec<FrameImages>)>>(1);
            let (renderer, gpu_model, poses, k) = (&renderer, &gpu_model, &poses, &job.intrinsics);
            scope.spawn(move || {
                for start in (0..frames).step_by(BATCH) {
                    let end = (start + BATCH).min(frames);
                    let images = renderer
                        .render_batch(gpu_model, &poses[start..end], k, Targets::ALL)
                        .and_then(|batch| renderer.read_batch(&batch));
                    // A closed channel means the writer failed: stop rendering.
                    if tx.send(images.map(|im| (start, im))).is_err() {
                        break;
                    }
                }
            });
            for msg in rx {
                let (start, images) = msg?;
                let n = images.len();
                images
                    .into_par_iter()
                    .enumerate()
                    .map(|(j, img)| {
                        let i = start + j;
                        let ctx = FrameCtx {
                            dir: &dir,
                            index: i,
                            k,
                            poses,
                            gain: exposure[i],
                            seed: rng::derive(config.seed, &format!("noise/{}/{i}", job.state.name)),
                            instances: job.split != Split::Test,
                        };
                        write_frame(&ctx, img)
                    })
                    .collect::<Result<Vec<()>>>()?;
                done += n;
                progress(done, total);
            }
            Ok(())
        })?;
        if job.split == Split::Val {
            gt.extend(
                poses
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (format!("{}/{}", job.state.name, frame_stem(i as u32)), Some(*p))),
            );
        }
    }
    write_predictions(out.join("GT_RIO10.txt"), &gt)?;
    Ok(SynthSummary {
        root: out.to_path_buf(),
        scenes: scenes.len(),
        sequences: jobs.iter().filter(|j| wanted(j)).count(),
        frames: total,
        rigid_motions: db.references.iter().flat_map(|r| &r.scans).map(|s| s.rigid.len()).sum(),
        removed: db.references.iter().flat_map(|r| &r.scans).map(|s| s.removed.len()).sum(),
    })
}

/// Plans the dataset: scenes, their scan states and the sequences to write.
#[allow(clippy::type_complexity)]
fn plan(config: &SynthConfig) -> Result<(Vec<Scene>, Vec<Job>, Vec<SceneInfo>, RscanDatabase)> {
    let mut tests = config.size.tests_per_scene();
    if let Some(n) = config.scenes {
        if n == 0 {
            return Err(Error::invalid("SynthConfig::scenes", "0 scenes"));
        }
        tests.resize(n, *tests.last().expect("presets have scenes"));
    }
    let base_k = match config.image_size {
        Some((w, h)) => Intrinsics { width: w, height: h, ..Intrinsics::RIO10.scaled(w as f64 / 540.0) },
        None => Intrinsics::RIO10,
    };
    let (lo, hi) = config.size.objects();
    let mut scenes: Vec<Scene> = Vec::new();
    let mut jobs: Vec<Job> = Vec::new();
    let mut infos: Vec<SceneInfo> = Vec::new();
    let mut db = RscanDatabase::default();
    for (s, &n_tests) in tests.iter().enumerate() {
        let sname = format!("seq{:02}", s + 1);
        let mut rng = Rng::stream(config.seed, &format!("scene/{sname}"));
        let n_obj = lo + rng.below(hi - lo + 1);
        let (mut scene, reference) = Scene::generate(&mut rng, n_obj, &format!("{sname}_01"));
        let mut next_id = scene.objects.iter().map(|o| o.id).max().unwrap_or(scene::FIRST_OBJECT_ID) + 1;
        let mut info =
            SceneInfo { name: sname.clone(), train: reference.name.clone(), val: None, test: Vec::new() };
        let mut rref = RscanReference { id: reference.name.clone(), kind: "train".into(), scans: Vec::new() };
        let mut states = vec![(Split::Train, reference.clone())];
        for r in 0..1 + n_tests {
            let name = format!("{sname}_{:02}", r + 2);
            let state = scene.rescan(&mut rng, &reference, &name, &mut next_id);
            if r == 0 {
                info.val = Some(name.clone());
            } else {
                info.test.push(name.clone());
            }
            rref.scans.push(RscanScan {
                id: name.clone(),
                transform: Transform { matrix: DMat4::IDENTITY, millimetres: false },
                rigid: state
                    .moved
                    .iter()
                    .map(|&(instance, t)| ObjectMotion { instance, reference_to_rescan: t })
                    .collect(),
                removed: state.removed.clone(),
                nonrigid: state.nonrigid.clone(),
            });
            states.push((if r == 0 { Split::Val } else { Split::Test }, state));
        }
        for (split, state) in states {
            let mut krng = Rng::stream(config.seed, &format!("intrinsics/{}", state.name));
            let k = Intrinsics {
                fx: base_k.fx * (1.0 + krng.range(-0.006, 0.006)),
                fy: base_k.fy * (1.0 + krng.range(-0.006, 0.006)),
                cx: base_k.cx + krng.range(-2.0, 2.0) * base_k.width as f64 / 540.0,
                cy: base_k.cy + krng.range(-2.0, 2.0) * base_k.width as f64 / 540.0,
                ..base_k
            };
            // Round to 0.01 px like a calibration file.
            let r2 = |v: f64| (v * 100.0).round() / 100.0;
            let k = Intrinsics { fx: r2(k.fx), fy: r2(k.fy), cx: r2(k.cx), cy: r2(k.cy), ..k };
            jobs.push(Job { scene: s, split, state, intrinsics: k });
        }
        infos.push(info);
        db.references.push(rref);
        scenes.push(scene);
    }
    Ok((scenes, jobs, infos, db))
}

struct FrameCtx<'a> {
    dir: &'a Path,
    index: usize,
    k: &'a Intrinsics,
    poses: &'a [Pose],
    gain: f32,
    seed: u64,
    instances: bool,
}

fn write_frame(ctx: &FrameCtx, img: FrameImages) -> Result<()> {
    let i = ctx.index;
    let stem = ctx.dir.join(frame_stem(i as u32));
    let color = img.color.ok_or_else(|| Error::Gpu("colour target missing".into()))?;
    let depth = img.depth.ok_or_else(|| Error::Gpu("depth target missing".into()))?;
    let ids = img.ids.ok_or_else(|| Error::Gpu("id target missing".into()))?;
    let prev = ctx.poses[i.saturating_sub(1)];
    let next = ctx.poses[(i + 1).min(ctx.poses.len() - 1)];
    let (blurred, _) = effects::motion_blur(&color, &depth, ctx.k, &ctx.poses[i], &prev, &next);
    let mut rng = Rng::new(ctx.seed);
    let shot = effects::expose(&blurred, color.width, color.height, ctx.gain, &mut rng);
    write_jpeg(&stem.with_extension("color.jpg"), &shot)?;
    write_pose_txt(&stem.with_extension("pose.txt"), &ctx.poses[i])?;
    png16::write_depth_png(&stem.with_extension("rendered.depth.png"), &depth)?;
    if ctx.instances {
        png16::write_ids_png(&stem.with_extension("instances.png"), &ids)?;
    }
    Ok(())
}

/// Writes the colour frame as a quality-92 JPEG with `jpeg-encoder` (SIMD; 15 ms per 540×960
/// frame on the 2-core VM against 29 ms with the `image` crate's encoder).
fn write_jpeg(path: &Path, img: &crate::image::ColorImage) -> Result<()> {
    let (w, h) = (u16::try_from(img.width), u16::try_from(img.height));
    let (Ok(w), Ok(h)) = (w, h) else {
        return Err(Error::invalid(path.display().to_string(), "image too large for JPEG (> 65535 px)"));
    };
    let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let enc = jpeg_encoder::Encoder::new(std::io::BufWriter::new(file), 92);
    enc.encode(bytemuck::cast_slice(&img.data), w, h, jpeg_encoder::ColorType::Rgba).map_err(|e| match e {
        jpeg_encoder::EncodingError::IoError(io) => Error::io(path, io),
        other => Error::invalid(path.display().to_string(), other.to_string()),
    })
}

/// Writes the sequence's model files (`mesh.obj`, `mesh.refined.mtl`, `mesh.refined_0.png`,
/// `labels.ply`).
fn write_model(dir: &Path, model: &crate::model::Model) -> Result<()> {
    model.save_obj(dir)?;
    model.save_labels_ply(&dir.join("labels.ply"), true)
}
