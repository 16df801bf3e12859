//! `relocbench stats`: per-frame scene-change and difficulty statistics (SPEC §6–§8) with the GPU
//! measures, written in the RIO10 `stats.txt` format.
//!
//! Per sequence: the rescan model `M` is the sequence's own, the reference `M'` the scene's train
//! sequence model, the training poses those of the train sequence. Per ground-truth frame:
//! `ζ_v, ρ_v, ζ_s, ζ_g` from renders of `M` and `M'` at the frame's pose, `σ` of the frame's colour
//! image (the rendered colour of `M` when the file is absent), `ν` of the frame's depth (the
//! dataset PNG, else rendered; pixel stride 2, within 1% of full resolution), `η` exact — on the
//! GPU, or with the vectorized CPU kernel when the adapter is a CPU one (lavapipe: the same f32
//! arithmetic, ≈ 10× faster there) — or approximated on the CPU with `--approx-novelty`, which is
//! then stated in a sidecar file `<out>.approx-novelty.txt`.

use std::path::Path;

use relocbench::analysis::{self, StatsRow};
use relocbench::eval::Progress;
use relocbench::measures::{
    context_volume, cpu, Change, DepthSource, PoseNovelty, ReduceStrategy, VarianceOfLaplacian,
};
use relocbench::{ColorImage, Gpu, GpuOptions, Renderer, Targets};

use super::common::{input, runtime, CliResult, Failure, Ui};

/// Pixel stride of the context volume (strides 2 and 4 stay within 1%, measured in the measures tests).
const CONTEXT_STRIDE: usize = 2;

pub fn run(ui: &Ui, data: &Path, split: &[String], out: &Path, approx: bool) -> CliResult {
    let selection = super::selection(split)?;
    let data = super::open_dataset(ui, data)?;
    let seqs = input(selection.sequences(&data))?;
    let gpu = runtime(Gpu::new(&GpuOptions::default()))?;
    let renderer = Renderer::new(&gpu, Default::default());
    let change = Change::new(&gpu);
    let vol = VarianceOfLaplacian::new(&gpu);
    let novelty = PoseNovelty::new(&gpu, ReduceStrategy::Auto);
    let mut rows = Vec::new();
    let total: usize = seqs.iter().map(|s| s.frames.len()).sum();
    ui.start("stats", total as u64);
    for seq in seqs {
        let reference = data
            .reference_of(&seq.name)
            .ok_or_else(|| Failure::Input(format!("{}: no training (reference) sequence", seq.name)))?;
        let gt = input(data.ground_truth(&[seq]))?;
        if !gt.missing.is_empty() {
            ui.warn(format!("{}: {} frame(s) without ground truth skipped", seq.name, gt.missing.len()));
        }
        let train: Vec<relocbench::Pose> =
            input(data.ground_truth(&[reference]))?.poses.values().copied().collect();
        let m = runtime(renderer.upload(&input(seq.load_model())?))?;
        let m_ref = runtime(renderer.upload(&input(reference.load_model())?))?;
        let k = seq.intrinsics;
        for (id, pose) in &gt.poses {
            let entry = data.frame(id).map(|(_, f)| f);
            let a = runtime(renderer.render(&m, pose, &k, Targets::ALL))?;
            let b = runtime(renderer.render(&m_ref, pose, &k, Targets::ALL))?;
            let c = runtime(change.from_frames(&a, &b))?;
            let sigma = match entry.and_then(|f| f.color.as_ref()) {
                Some(path) => runtime(vol.of_image(&input(ColorImage::load(path))?))?,
                None => runtime(vol.of_texture(a.color_texture().expect("colour rendered")))?,
            };
            let depth = match entry.and_then(|f| f.depth.as_ref()) {
                Some(path) => input(relocbench::eval::load_depth_png(path))?,
                None => runtime(renderer.read(&a))?.depth.expect("depth rendered"),
            };
            let nu = context_volume(&depth, &k, CONTEXT_STRIDE);
            let eta = if approx {
                cpu::pose_novelty_approx(&depth, &k, pose, &train, &cpu::ApproxOptions::default())
            } else if gpu.is_cpu() {
                cpu::pose_novelty_f32(&depth, &k, pose, &train)
            } else {
                runtime(novelty.exact(DepthSource::Image(&depth), &k, pose, &train))?
            };
            rows.push(StatsRow {
                frame: id.clone(),
                nssd: c.zeta_v,
                nccoeff: c.rho_v,
                semantic_change: c.zeta_s.unwrap_or(f64::NAN),
                geometric_change: c.zeta_g_mm.unwrap_or(f64::NAN),
                vol: sigma,
                context: nu,
                pose_novelty: if eta.is_finite() { eta } else { f64::NAN },
            });
            ui.advance(1);
        }
    }
    ui.finish();
    runtime(analysis::write_stats(out, &rows))?;
    if approx {
        let note = out.with_extension("approx-novelty.txt");
        let text = format!(
            "PoseNovelity in {} is APPROXIMATE: {:?} (relocbench::measures::cpu::pose_novelty_approx; never below the exact value)\n",
            out.display(),
            cpu::ApproxOptions::default()
        );
        std::fs::write(&note, text).map_err(|e| Failure::Runtime(format!("{}: {e}", note.display())))?;
        ui.warn(format!("PoseNovelity is approximate (see {})", note.display()));
    }
    ui.note(format!("wrote {} rows to {}", rows.len(), out.display()));
    Ok(())
}
