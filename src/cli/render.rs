//! `relocbench render`: a model rendered at the poses of a sequence.

use std::path::Path;

use relocbench::eval::Progress;
use relocbench::image::preview;
use relocbench::{Gpu, GpuOptions, Renderer, Targets};

use super::common::{input, runtime, CliResult, Failure, Ui};

/// `0,10,20` → indices; `all` → `None`.
pub fn parse_frames(spec: &str) -> CliResult<Option<Vec<u32>>> {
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

pub fn run(ui: &Ui, data: &Path, seq: &str, model: Option<&str>, frames: &str, out: &Path) -> CliResult {
    let wanted = parse_frames(frames)?;
    let data = super::open_dataset(ui, data)?;
    let sequence = data
        .sequence(seq)
        .ok_or_else(|| Failure::Input(format!("--seq: no sequence `{seq}` in the dataset")))?;
    let model_seq = match model {
        Some(m) => data
            .sequence(m)
            .ok_or_else(|| Failure::Input(format!("--model: no sequence `{m}` in the dataset")))?,
        None => sequence,
    };
    let entries: Vec<_> = match &wanted {
        None => sequence.frames.iter().collect(),
        Some(idx) => idx
            .iter()
            .map(|&i| {
                sequence.frame(i).ok_or_else(|| Failure::Input(format!("--frames: {seq} has no frame {i}")))
            })
            .collect::<CliResult<_>>()?,
    };
    let gt = input(data.ground_truth(&[sequence]))?;
    let mut poses = Vec::new();
    for f in &entries {
        match gt.poses.get(&f.id) {
            Some(p) => poses.push((f, *p)),
            None => ui.warn(format!("{}: no ground-truth pose, skipped", f.id)),
        }
    }
    if poses.is_empty() {
        return Err(Failure::Input(format!("{seq}: no frame with a pose to render")));
    }
    let m = input(model_seq.load_model())?;
    let gpu = runtime(Gpu::new(&GpuOptions::default()))?;
    ui.note(format!("rendering {} on {}", m.name, gpu.describe()));
    let renderer = Renderer::new(&gpu, Default::default());
    let gm = runtime(renderer.upload(&m))?;
    std::fs::create_dir_all(out).map_err(|e| Failure::Runtime(format!("{}: {e}", out.display())))?;
    ui.start("rendering", poses.len() as u64);
    for (f, pose) in &poses {
        let img = runtime(renderer.render_images(&gm, pose, &sequence.intrinsics, Targets::ALL))?;
        let stem = out.join(format!("frame-{:06}", f.index));
        let path = |suffix: &str| stem.with_file_name(format!("frame-{:06}.{suffix}", f.index));
        let (color, depth, ids) =
            (img.color.expect("colour"), img.depth.expect("depth"), img.ids.expect("ids"));
        runtime(color.save_png(path("color.png")))?;
        runtime(depth.save_png_mm(path("rendered.depth.png")))?;
        runtime(ids.save_png16(path("instances.png")))?;
        runtime(preview::depth(&depth).save_png(path("depth.preview.png")))?;
        runtime(preview::ids(&ids).save_png(path("instances.preview.png")))?;
        ui.advance(1);
    }
    ui.finish();
    ui.note(format!("wrote {} frame(s) to {}", poses.len(), out.display()));
    Ok(())
}
