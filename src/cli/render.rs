//! `relocbench render`: a model rendered at the poses of a sequence.
//!
//! [`render_frames`] and [`save_frame_images`] are library-shaped (they return
//! [`relocbench::Result`] and print nothing); they belong in `relocbench::render`, which this
//! binary's owner does not edit, and stay private here until it takes them.

use std::path::{Path, PathBuf};

use relocbench::dataset::FrameEntry;
use relocbench::eval::Progress;
use relocbench::image::preview;
use relocbench::{FrameImages, Gpu, Intrinsics, Model, Pose, Renderer, Targets};

use super::common::{check_out_dir, gpu_options, lib, CliResult, Failure, Ui};

/// `0,10,20` → indices; `all` → `None`.
fn parse_frames(spec: &str) -> CliResult<Option<Vec<u32>>> {
    if spec.trim() == "all" {
        return Ok(None);
    }
    spec.split(',')
        .map(|t| {
            t.trim().parse::<u32>().map_err(|_| {
                Failure::Input(format!("--frames: `{t}` is not a frame index (use e.g. 0,10,20 or all)"))
            })
        })
        .collect::<CliResult<Vec<u32>>>()
        .map(Some)
}

/// Writes the images of frame `index` into `dir` under RIO10's names: `frame-NNNNNN.color.png`,
/// `.rendered.depth.png` (16-bit millimetres), `.instances.png` (16-bit ids), plus the
/// colour-mapped `.depth.preview.png` and `.instances.preview.png`. Returns the paths written.
/// A target missing from `images` is an error ([`relocbench::Error::Invalid`]).
fn save_frame_images(images: &FrameImages, dir: &Path, index: u32) -> relocbench::Result<Vec<PathBuf>> {
    let missing =
        |what: &str| relocbench::Error::invalid(format!("frame {index}"), format!("no {what} image"));
    let color = images.color.as_ref().ok_or_else(|| missing("colour"))?;
    let depth = images.depth.as_ref().ok_or_else(|| missing("depth"))?;
    let ids = images.ids.as_ref().ok_or_else(|| missing("instance"))?;
    let path = |suffix: &str| dir.join(format!("frame-{index:06}.{suffix}"));
    let paths =
        ["color.png", "rendered.depth.png", "instances.png", "depth.preview.png", "instances.preview.png"]
            .map(path);
    color.save_png(&paths[0])?;
    depth.save_png_mm(&paths[1])?;
    ids.save_png16(&paths[2])?;
    preview::depth(depth).save_png(&paths[3])?;
    preview::ids(ids).save_png(&paths[4])?;
    Ok(paths.into())
}

/// Renders `model` with intrinsics `k` at every `(frame index, pose)` of `frames` on `gpu` and
/// writes each frame's images into `out` (created if needed) with [`save_frame_images`].
/// `progress` sees one stage `"rendering"` of one step per frame.
fn render_frames(
    gpu: &Gpu,
    model: &Model,
    k: &Intrinsics,
    frames: &[(u32, Pose)],
    out: &Path,
    progress: &dyn Progress,
) -> relocbench::Result<()> {
    let renderer = Renderer::new(gpu, Default::default());
    let gm = renderer.upload(model)?;
    std::fs::create_dir_all(out).map_err(|e| relocbench::Error::output(out, e))?;
    progress.start("rendering", frames.len() as u64);
    for (index, pose) in frames {
        let images = renderer.render_images(&gm, pose, k, Targets::ALL)?;
        save_frame_images(&images, out, *index)?;
        progress.advance(1);
    }
    progress.finish();
    Ok(())
}

/// `--out` is checked first (exit 1 before any work).
pub(crate) fn run(
    ui: &Ui,
    data: &Path,
    seq: &str,
    model: Option<&str>,
    frames: &str,
    out: &Path,
) -> CliResult {
    let wanted = parse_frames(frames)?;
    check_out_dir(out)?;
    let data = super::open_dataset(data)?;
    let mut needed = vec![seq.to_string()];
    needed.extend(model.map(str::to_string));
    super::report_problems(ui, &data, &relocbench::eval::Selection::Sequences(needed), false);
    let sequence = data
        .sequence(seq)
        .ok_or_else(|| Failure::Input(format!("--seq: no sequence `{seq}` in the dataset")))?;
    let model_seq = match model {
        Some(m) => data
            .sequence(m)
            .ok_or_else(|| Failure::Input(format!("--model: no sequence `{m}` in the dataset")))?,
        None => sequence,
    };
    let entries: Vec<&FrameEntry> = match &wanted {
        None => sequence.frames.iter().collect(),
        Some(idx) => idx
            .iter()
            .map(|&i| {
                sequence.frame(i).ok_or_else(|| Failure::Input(format!("--frames: {seq} has no frame {i}")))
            })
            .collect::<CliResult<_>>()?,
    };
    let gt = lib(data.ground_truth(&[sequence]))?;
    let mut poses = Vec::new();
    for f in &entries {
        match gt.poses.get(&f.id) {
            Some(p) => poses.push((f.index, *p)),
            None => ui.warn(format!("{}: no ground-truth pose, skipped", f.id)),
        }
    }
    if poses.is_empty() {
        return Err(Failure::Input(format!("{seq}: no frame with a pose to render")));
    }
    let m = lib(model_seq.load_model())?;
    let gpu = lib(Gpu::new(&gpu_options()))?;
    ui.note(format!("rendering {} on {}", m.name, gpu.describe()));
    lib(render_frames(&gpu, &m, &sequence.intrinsics, &poses, out, ui))?;
    ui.note(format!("wrote {} frame(s) to {}", poses.len(), out.display()));
    Ok(())
}
