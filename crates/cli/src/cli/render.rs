//! `relocbench render`: a model rendered at the poses of a sequence
//! ([`relocbench::render::render_views`]).

use std::path::Path;

use relocbench::dataset::FrameEntry;
use relocbench::render::render_views;
use relocbench::Gpu;

use super::common::{gpu_options, lib, CliResult, Failure, Ui};
use super::outputs::Claims;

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

/// `--out` is checked first (exit 1 before any work).
pub(crate) fn run(
    ui: &Ui,
    data: &Path,
    seq: &str,
    model: Option<&str>,
    frames: &str,
    out: &Path,
    force: bool,
) -> CliResult {
    let wanted = parse_frames(frames)?;
    let mut claims = Claims::new("render", &[], Some(data));
    claims.folder(out, force, &[])?;
    let data = super::open_dataset(data)?;
    let mut needed = vec![seq.to_string()];
    needed.extend(model.map(str::to_string));
    super::report_problems(ui, &data, &relocbench::dataset::Selection::Sequences(needed), false);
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
    lib(render_views(&gpu, &m, &sequence.intrinsics, &poses, out, ui))?;
    ui.note(format!("wrote {} frame(s) to {}", poses.len(), out.display()));
    claims.finish()
}
