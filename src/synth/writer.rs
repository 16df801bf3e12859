//! Writing a planned dataset: root files, then per sequence the model files and the frames,
//! rendered in batches on the GPU while the CPU applies the camera effects and encodes the
//! previous batch.

use std::path::Path;

use rayon::prelude::*;

use crate::camera::{Intrinsics, Pose};
use crate::dataset::rio10::{
    frame_stem, write_camera_yaml, write_intrinsics, write_metadata, write_pose_txt,
};
use crate::dataset::rscan::write_rscan_json;
use crate::dataset::write_predictions;
use crate::dataset::Split;
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::image::png16;
use crate::render::{FrameImages, Renderer, Targets};
use crate::synth::plan::{plan, Job, Plan};
use crate::synth::{effects, trajectory, SynthConfig, SynthSummary};
use relocbench_rng::{self as rng, Rng};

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
    // Three stages run at once, each on its own thread: one prepares the sequences (model built
    // and written, trajectory) in order; one uploads each prepared model and renders its frames
    // in batches, straight on from one sequence to the next; this one applies the camera effects
    // and encodes each rendered batch on the caller's rayon pool while the next renders (on
    // lavapipe both are CPU work; overlapping them fills the idle gaps, sequence boundaries
    // included). Each sequence and each frame depends only on its own random streams, so the
    // order of the work does not change the output.
    std::thread::scope(|outer| -> Result<()> {
        let (ptx, prx) = std::sync::mpsc::sync_channel::<Result<Prepared>>(0);
        let (btx, brx) = std::sync::mpsc::sync_channel::<Result<Rendered>>(1);
        let (scenes, jobs, renderer) = (&scenes, &jobs, &renderer);
        outer.spawn(move || {
            for job in jobs.iter().filter(|j| wanted(j)) {
                // A closed channel means the writer failed: stop preparing.
                if ptx.send(prepare(config, scenes, jobs, job, out)).is_err() {
                    break;
                }
            }
        });
        outer.spawn(move || {
            for (job, prepared) in jobs.iter().filter(|j| wanted(j)).zip(prx) {
                // A closed channel means the writer failed: stop rendering.
                if render_sequence(renderer, job, stride, prepared, &btx).is_err() {
                    break;
                }
            }
        });
        for msg in brx {
            let Rendered { seq, start, images } = msg?;
            let job = seq.job;
            if start == 0 && job.split == Split::Val {
                gt.extend(
                    seq.poses
                        .iter()
                        .enumerate()
                        .map(|(i, p)| (format!("{}/{}", job.state.name, frame_stem(i as u32)), Some(*p))),
                );
            }
            let n = images.len();
            // On the caller's rayon pool: the library builds no pool of its own.
            images
                .into_par_iter()
                .enumerate()
                .map(|(j, img)| {
                    let i = start + j;
                    let at30 = i * stride;
                    let ctx = FrameCtx {
                        dir: &seq.dir,
                        index: i,
                        k: &job.intrinsics,
                        poses30: &seq.poses30,
                        at30,
                        gain: seq.exposure[i],
                        // Drawn per 30 Hz frame, so a subsampled frame is the full-rate
                        // sequence's frame byte for byte.
                        seed: rng::derive(config.seed, &format!("noise/{}/{at30}", job.state.name)),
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

/// What the render thread hands the writer for one sequence: its job, directory, written poses
/// and exposure gains, and its 30 Hz trajectory (for the motion blur).
struct Sequence<'a> {
    job: &'a Job,
    dir: std::path::PathBuf,
    poses: Vec<Pose>,
    exposure: Vec<f32>,
    poses30: Vec<Pose>,
}

/// A rendered batch: frames `start..start + images.len()` of `seq`.
struct Rendered<'a> {
    seq: std::sync::Arc<Sequence<'a>>,
    start: usize,
    images: Vec<FrameImages>,
}

/// Uploads a prepared sequence's model and renders its frames in batches of [`BATCH`], sending
/// each batch (or the first error) to `tx`. `Err(())` when the writer has hung up or after an
/// error: the render thread then stops.
fn render_sequence<'a>(
    renderer: &Renderer,
    job: &'a Job,
    stride: usize,
    prepared: Result<Prepared>,
    tx: &std::sync::mpsc::SyncSender<Result<Rendered<'a>>>,
) -> std::result::Result<(), ()> {
    let send = |m: Result<Rendered<'a>>| tx.send(m).map_err(|_| ());
    let Prepared { dir, model, poses30, exposure30 } = match prepared {
        Ok(p) => p,
        Err(e) => return send(Err(e)).and(Err(())),
    };
    let gpu_model = match renderer.upload(&model) {
        Ok(m) => m,
        Err(e) => return send(Err(e)).and(Err(())),
    };
    drop(model);
    let frames = job.frames;
    let poses: Vec<Pose> = (0..frames).map(|i| poses30[i * stride]).collect();
    let exposure: Vec<f32> = (0..frames).map(|i| exposure30[i * stride]).collect();
    let seq = std::sync::Arc::new(Sequence { job, dir, poses, exposure, poses30 });
    for start in (0..frames).step_by(BATCH) {
        let end = (start + BATCH).min(frames);
        let images =
            renderer.render_read_batch(&gpu_model, &seq.poses[start..end], &job.intrinsics, Targets::ALL);
        let failed = images.is_err();
        send(images.map(|images| Rendered { seq: seq.clone(), start, images }))?;
        if failed {
            return Err(());
        }
    }
    Ok(())
}

/// A sequence ready for rendering: its directory (model files and `camera.yaml` written), its
/// model, and its 30 Hz trajectory and exposure gains.
struct Prepared {
    dir: std::path::PathBuf,
    model: crate::model::Model,
    poses30: Vec<Pose>,
    exposure30: Vec<f32>,
}

/// Builds `job`'s model, writes its model files and `camera.yaml` under `out`, and generates its
/// trajectory.
fn prepare(
    config: &SynthConfig,
    scenes: &[crate::synth::scene::Scene],
    jobs: &[Job],
    job: &Job,
    out: &Path,
) -> Result<Prepared> {
    let dir = out.join(format!("seq{:02}", job.scene + 1)).join(&job.state.name);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut model = scenes[job.scene].build_model(&job.state);
    write_model(&dir, &mut model)?;
    write_camera_yaml(&dir.join("camera.yaml"), &job.intrinsics)?;
    let (poses30, exposure30) = job_trajectory(config, scenes, jobs, job);
    Ok(Prepared { dir, model, poses30, exposure30 })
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
    /// Seeds the frame's optics and sensor-noise draws.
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
    // The worker thread's frame buffers, reused from frame to frame.
    thread_local! {
        static BUFFERS: std::cell::RefCell<(effects::Buffers, Vec<[u8; 4]>, Vec<u8>)> =
            std::cell::RefCell::new(Default::default());
    }
    BUFFERS.with(|b| -> Result<()> {
        let (buf, shot, jpeg) = &mut *b.borrow_mut();
        effects::motion_blur(&color, &depth, ctx.k, &pose, &prev, &next, buf);
        let mut rng = Rng::new(ctx.seed);
        // Focus and processing vary from frame to frame (log-normal around OPTICS_SIGMA).
        let sigma = effects::OPTICS_SIGMA * (effects::OPTICS_SPREAD * rng.normal()).exp() as f32;
        effects::optics(buf, color.width as usize, color.height as usize, sigma * ctx.k.width as f32 / 540.0);
        effects::expose(buf, color.width, color.height, ctx.gain, &mut rng, shot);
        write_jpeg(&stem.with_extension("color.jpg"), shot, color.width, color.height, jpeg)
    })?;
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
    crate::atomic_write::write_atomic_bytes(path, s.as_bytes())
}

/// Writes the colour frame (`w × h` RGBA pixels) as a quality-92, 4:2:0 JPEG with `jpeg-encoder`
/// (SIMD; 15 ms per 540×960 frame at 4:4:4 on the 2-core VM against 29 ms with the `image`
/// crate's encoder), encoded into `buf` (reused).
fn write_jpeg(path: &Path, img: &[[u8; 4]], w: u32, h: u32, buf: &mut Vec<u8>) -> Result<()> {
    let (Ok(w), Ok(h)) = (u16::try_from(w), u16::try_from(h)) else {
        return Err(Error::invalid(path.display().to_string(), "image too large for JPEG (> 65535 px)"));
    };
    buf.clear();
    let mut enc = jpeg_encoder::Encoder::new(&mut *buf, 92);
    // 4:2:0 chroma, as phone cameras write (the encoder's default at quality ≥ 90 is 4:4:4,
    // twice the blocks to transform and code).
    enc.set_sampling_factor(jpeg_encoder::SamplingFactor::F_2_2);
    enc.encode(bytemuck::cast_slice(img), w, h, jpeg_encoder::ColorType::Rgba).map_err(|e| match e {
        jpeg_encoder::EncodingError::IoError(io) => Error::output(path, io),
        other => Error::invalid(path.display().to_string(), other.to_string()),
    })?;
    // Written directly, not through the atomic writer (its fsync per frame left the cores
    // idle); a failed write leaves a partial frame that the next run overwrites.
    std::fs::write(path, &buf[..]).map_err(|e| Error::output(path, e))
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
/// level [`ATLAS_LEVEL`], atomically.
fn write_texture_png(path: &Path, img: &crate::image::ColorImage) -> Result<()> {
    write_texture_png_with(path, img, ATLAS_LEVEL)
}

/// The zlib level of the atlas PNG: 2 of zlib-rs (level 1 is its static-Huffman mode, 20 % larger
/// than miniz_oxide's level 1; level 2 is 10 % smaller than that, BENCHMARKS.md "16-bit PNG
/// encoder settings").
const ATLAS_LEVEL: u8 = 2;

/// [`write_texture_png`] at zlib level `level`.
fn write_texture_png_with(path: &Path, img: &crate::image::ColorImage, level: u8) -> Result<()> {
    let mut encoded = Vec::new();
    let mut enc = png::Encoder::new(&mut encoded, img.width, img.height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_deflate_compression(png::DeflateCompression::Level(level));
    enc.set_filter(png::Filter::Sub);
    let to_err = |e: png::EncodingError| match e {
        png::EncodingError::IoError(io) => Error::output(path, io),
        other => Error::invalid(path.display().to_string(), other.to_string()),
    };
    let mut writer = enc.write_header().map_err(to_err)?;
    let rgb: Vec<u8> = img.data.iter().flat_map(|p| [p[0], p[1], p[2]]).collect();
    writer.write_image_data(&rgb).map_err(to_err)?;
    writer.finish().map_err(to_err)?;
    crate::atomic_write::write_atomic_bytes(path, &encoded)
}

/// A timing harness (Linux: it reads the thread CPU clock).
#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;
    use crate::synth::SynthSize;

    /// This thread's CPU time, ns (`CLOCK_THREAD_CPUTIME_ID`: timings that a shared machine's
    /// other processes do not inflate much).
    fn cpu_ns() -> u64 {
        extern "C" {
            fn clock_gettime(clock: i32, ts: *mut [i64; 2]) -> i32;
        }
        let mut ts = [0i64; 2];
        // SAFETY: `ts` is a valid `struct timespec` (two 64-bit fields on Linux x86-64/aarch64);
        // clock 3 is CLOCK_THREAD_CPUTIME_ID.
        let ok = unsafe { clock_gettime(3, &mut ts) } == 0;
        if ok {
            ts[0] as u64 * 1_000_000_000 + ts[1] as u64
        } else {
            0
        }
    }

    /// Median thread-CPU milliseconds of `f` over 9 runs.
    fn median_ms(f: impl FnMut()) -> f64 {
        median_ms_of(9, f)
    }

    /// The median thread-CPU time of `runs` calls of `f`, ms.
    fn median_ms_of(runs: usize, mut f: impl FnMut()) -> f64 {
        let mut t: Vec<f64> = (0..runs)
            .map(|_| {
                let s = cpu_ns();
                f();
                (cpu_ns() - s) as f64 * 1e-6
            })
            .collect();
        t.sort_by(f64::total_cmp);
        t[runs / 2]
    }

    /// Per-stage timings of one frame of a generated `small` dataset (seed 1) at
    /// `RELOCBENCH_STAGE_DIR`; `cargo test --release --lib stage_timings -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn stage_timings() {
        let Ok(root) = std::env::var("RELOCBENCH_STAGE_DIR") else { return };
        let root = Path::new(&root);
        let config = SynthConfig { seed: 1, size: SynthSize::Small, ..Default::default() };
        let p = plan(&config).unwrap();
        let job = p.jobs.iter().find(|j| j.state.name == "seq01_02").unwrap();
        let (poses30, exposure30) = job_trajectory(&config, &p.scenes, &p.jobs, job);
        let dir = root.join("seq01/seq01_02");
        let tmp = std::env::temp_dir().join(format!("relocbench-stage-{}", std::process::id()));
        std::fs::create_dir_all(&tmp).unwrap();
        let atlas = dir.join("mesh.refined_0.png");
        let texture = crate::image::ColorImage::load(&atlas).unwrap();
        println!("atlas as in the dataset: {} KB", std::fs::metadata(&atlas).unwrap().len() / 1000);
        for level in [1u8, 2, 3] {
            let t = median_ms_of(3, || write_texture_png_with(&tmp.join("t.png"), &texture, level).unwrap());
            let size = std::fs::metadata(tmp.join("t.png")).unwrap().len();
            println!("  atlas zlib {level}: {} KB, encode {t:.0} ms (median of 3)", size / 1000);
        }
        for i in [5usize, 20, 40] {
            let stem = dir.join(frame_stem(i as u32));
            let color = crate::image::ColorImage::load(stem.with_extension("color.jpg")).unwrap();
            let depth =
                crate::image::DepthImage::load_png_mm(stem.with_extension("rendered.depth.png")).unwrap();
            let ids = crate::image::IdImage::load_png16(stem.with_extension("instances.png")).unwrap();
            let j = i * p.stride;
            let (pose, prev, next) =
                (poses30[j], poses30[j.saturating_sub(1)], poses30[(j + 1).min(poses30.len() - 1)]);
            let k = &job.intrinsics;
            let (w, h) = (color.width, color.height);
            let mut buf = effects::Buffers::default();
            let len = effects::motion_blur(&color, &depth, k, &pose, &prev, &next, &mut buf);
            let t_blur = median_ms(|| {
                effects::motion_blur(&color, &depth, k, &pose, &prev, &next, &mut buf);
            });
            let blurred = buf.linear.clone();
            let t_optics = median_ms(|| {
                buf.linear.copy_from_slice(&blurred);
                effects::optics(&mut buf, w as usize, h as usize, 0.55);
            });
            let t_copy = median_ms(|| buf.linear.copy_from_slice(&blurred));
            let mut shot = Vec::new();
            let t_expose =
                median_ms(|| effects::expose(&mut buf, w, h, exposure30[j], &mut Rng::new(3), &mut shot));
            let mut jbuf = Vec::new();
            let t_jpeg = median_ms(|| write_jpeg(&tmp.join("a.jpg"), &shot, w, h, &mut jbuf).unwrap());
            let t_depth = median_ms(|| png16::write_depth_png(&tmp.join("d.png"), &depth).unwrap());
            let t_ids = median_ms(|| png16::write_ids_png(&tmp.join("i.png"), &ids).unwrap());
            let t_dec = median_ms(|| {
                std::hint::black_box(crate::image::DepthImage::load_png_mm(tmp.join("d.png")).unwrap());
            });
            let size = std::fs::metadata(tmp.join("d.png")).unwrap().len();
            // The dataset's own file: as written by the binary that generated it.
            let own = stem.with_extension("rendered.depth.png");
            let t_own = median_ms(|| {
                std::hint::black_box(crate::image::DepthImage::load_png_mm(&own).unwrap());
            });
            println!(
                "  depth as in the dataset: {} KB, decode {t_own:.2} ms",
                std::fs::metadata(&own).unwrap().len() / 1000
            );
            let mm: Vec<u16> = depth.data.iter().map(|&z| crate::image::depth_to_mm(z)).collect();
            for level in [1u8, 2, 3, 4, 5, 6] {
                let t_enc =
                    median_ms(|| png16::write_png16_with(&tmp.join("l.png"), w, h, &mm, level).unwrap());
                let t_dec = median_ms(|| {
                    std::hint::black_box(crate::image::DepthImage::load_png_mm(tmp.join("l.png")).unwrap());
                });
                let size = std::fs::metadata(tmp.join("l.png")).unwrap().len();
                println!(
                    "  depth zlib {level}: {} KB, encode {t_enc:.1} ms, decode {t_dec:.2} ms",
                    size / 1000
                );
            }
            println!(
                "frame {i}: blur {len:.2} px {t_blur:.1} ms, optics {:.1} ms, expose {t_expose:.1} ms, jpeg {t_jpeg:.1} ms, \
                 depth png {t_depth:.1} ms ({} KB, decode {t_dec:.2} ms), ids png {t_ids:.1} ms",
                t_optics - t_copy,
                size / 1000
            );
        }
        std::fs::remove_dir_all(&tmp).ok();
    }
}
