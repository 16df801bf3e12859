//! Writing a planned dataset: root files, then per sequence the model files and the frames,
//! rendered in batches on the GPU while the CPU applies the camera effects and encodes the
//! previous batch.

use std::path::Path;

use rayon::prelude::*;

use crate::camera::{Intrinsics, Pose};
use crate::dataset::png16;
use crate::dataset::rio10::{
    frame_stem, write_camera_yaml, write_intrinsics, write_metadata, write_pose_txt,
};
use crate::dataset::rscan::write_rscan_json;
use crate::dataset::write_predictions;
use crate::dataset::Split;
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::render::{FrameImages, Renderer, Targets};
use crate::synth::plan::{plan, Job, Plan};
use crate::synth::rng::{self, Rng};
use crate::synth::{effects, trajectory, SynthConfig, SynthSummary};

/// Frames rendered per GPU batch.
const BATCH: usize = 16;

/// Generates the dataset into `out` (created if needed; existing files are overwritten) on `gpu`.
/// `progress(done, total)` is called after every batch of frames.
pub fn generate_on(
    gpu: &Gpu,
    config: &SynthConfig,
    out: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SynthSummary> {
    if let Some(frames) = config.frames_per_sequence.filter(|&f| f < 2) {
        return Err(Error::invalid("SynthConfig::frames_per_sequence", format!("{frames} < 2 frames")));
    }
    let Plan { scenes, jobs, infos, db, stride } = plan(config)?;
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
    let total: usize = jobs.iter().filter(|j| wanted(j)).map(|j| j.frames).sum();
    write_readme(&out.join("README.synth.txt"), config, stride, &jobs)?;
    let mut done = 0;
    let mut gt: Vec<(String, Option<Pose>)> = Vec::new();
    progress(0, total);
    for job in jobs.iter().filter(|j| wanted(j)) {
        let frames = job.frames;
        let scene = &scenes[job.scene];
        let dir = out.join(format!("seq{:02}", job.scene + 1)).join(&job.state.name);
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let mut model = scene.build_model(&job.state);
        write_model(&dir, &mut model)?;
        write_camera_yaml(&dir.join("camera.yaml"), &job.intrinsics)?;
        let gpu_model = renderer.upload(&model)?;
        let (poses30, exposure30) = job_trajectory(config, &scenes, &jobs, job);
        let poses: Vec<Pose> = (0..frames).map(|i| poses30[i * stride]).collect();
        let exposure: Vec<f32> = (0..frames).map(|i| exposure30[i * stride]).collect();
        // Render batch b+1 on a second thread while the CPU applies the camera effects to batch b
        // and encodes it (on lavapipe both are CPU work; overlapping them fills the idle gaps).
        std::thread::scope(|scope| -> Result<()> {
            let (tx, rx) = std::sync::mpsc::sync_channel::<Result<(usize, Vec<FrameImages>)>>(1);
            let (renderer, gpu_model, poses, k) = (&renderer, &gpu_model, &poses, &job.intrinsics);
            let poses30 = &poses30;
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
                            poses30,
                            at30: i * stride,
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

/// The 30 Hz trajectory of `job` and its per-frame exposure gains, from the job's own random
/// stream (`trajectory/<sequence>`).
pub(super) fn job_trajectory(
    config: &SynthConfig,
    scenes: &[crate::synth::scene::Scene],
    jobs: &[Job],
    job: &Job,
) -> (Vec<Pose>, Vec<f32>) {
    let scene = &scenes[job.scene];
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
            trajectory::keys(&mut rrng, scene, &reference.state, reference.frames30, &focus, &[])
        }
    };
    let traj = trajectory::trajectory(&mut trng, scene, &job.state, job.frames30, &focus, &revisit);
    let exposure30 = effects::exposures(&mut trng, job.frames30);
    (traj.iter().map(|t| t.pose).collect(), exposure30)
}

struct FrameCtx<'a> {
    dir: &'a Path,
    index: usize,
    k: &'a Intrinsics,
    /// The 30 Hz trajectory and this frame's index in it.
    poses30: &'a [Pose],
    at30: usize,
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
    // Motion blur from the 30 Hz neighbours, whatever the written spacing.
    let j = ctx.at30;
    let pose = ctx.poses30[j];
    let prev = ctx.poses30[j.saturating_sub(1)];
    let next = ctx.poses30[(j + 1).min(ctx.poses30.len() - 1)];
    let (mut blurred, _) = effects::motion_blur(&color, &depth, ctx.k, &pose, &prev, &next);
    let mut rng = Rng::new(ctx.seed);
    // Focus and processing vary from frame to frame (log-normal around OPTICS_SIGMA).
    let sigma = effects::OPTICS_SIGMA * (effects::OPTICS_SPREAD * rng.normal()).exp() as f32;
    effects::optics(
        &mut blurred,
        color.width as usize,
        color.height as usize,
        sigma * ctx.k.width as f32 / 540.0,
    );
    let shot = effects::expose(&blurred, color.width, color.height, ctx.gain, &mut rng);
    write_jpeg(&stem.with_extension("color.jpg"), &shot)?;
    write_pose_txt(&stem.with_extension("pose.txt"), &pose)?;
    png16::write_depth_png(&stem.with_extension("rendered.depth.png"), &depth)?;
    if ctx.instances {
        png16::write_ids_png(&stem.with_extension("instances.png"), &ids)?;
    }
    Ok(())
}

/// Writes `README.synth.txt` at the dataset root: what generated it, the frame spacing and the
/// sequence lengths (docs/synthetic.md).
fn write_readme(path: &Path, config: &SynthConfig, stride: usize, jobs: &[Job]) -> Result<()> {
    let mut s = String::new();
    s.push_str("relocbench synthetic dataset (docs/synthetic.md of relocbench)\n");
    s.push_str(&format!("seed {}, size {:?}\n", config.seed, config.size));
    s.push_str(&format!(
        "frame spacing: every {stride}-th frame of a {} Hz hand-held trajectory ({:.1} frames per second)\n",
        trajectory::FPS,
        trajectory::FPS / stride as f64
    ));
    s.push_str("sequence  split  frames  trajectory_frames_30hz\n");
    for j in jobs {
        let split = match j.split {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        };
        s.push_str(&format!("{}  {split}  {}  {}\n", j.state.name, j.frames, j.frames30));
    }
    crate::output::write_atomic_bytes(path, s.as_bytes())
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
/// `labels.ply`). The 2048² atlas (texel grain: it deflates slowly) is written by
/// [`write_texture_png`] at a fast setting rather than by [`Model::save_obj`](crate::model::Model::save_obj)'s
/// default one (1.4 s per atlas on the 2-core VM, 7% of `synth --size small`): `save_obj` writes
/// the OBJ and MTL with a 1×1 stand-in texture, which the atlas then replaces.
fn write_model(dir: &Path, model: &mut crate::model::Model) -> Result<()> {
    let texture = model.texture.replace(crate::image::ColorImage::filled(1, 1, [128, 128, 128, 255]));
    let saved = model.save_obj(dir);
    model.texture = texture;
    saved?;
    if let Some(t) = &model.texture {
        write_texture_png(&dir.join("mesh.refined_0.png"), t)?;
    }
    model.save_labels_ply(&dir.join("labels.ply"), true)
}

/// Writes an RGB PNG of `img` (alpha dropped: the atlas is opaque) with the Sub filter and deflate
/// level 1, atomically.
fn write_texture_png(path: &Path, img: &crate::image::ColorImage) -> Result<()> {
    let mut encoded = Vec::new();
    let mut enc = png::Encoder::new(&mut encoded, img.width, img.height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_deflate_compression(png::DeflateCompression::Level(1));
    enc.set_filter(png::Filter::Sub);
    let to_err = |e: png::EncodingError| match e {
        png::EncodingError::IoError(io) => Error::output(path, io),
        other => Error::invalid(path.display().to_string(), other.to_string()),
    };
    let mut writer = enc.write_header().map_err(to_err)?;
    let rgb: Vec<u8> = img.data.iter().flat_map(|p| [p[0], p[1], p[2]]).collect();
    writer.write_image_data(&rgb).map_err(to_err)?;
    writer.finish().map_err(to_err)?;
    crate::output::write_atomic_bytes(path, &encoded)
}
