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
//!
//! Frames go in chunks of [`CHUNK`]: a GPU stage in order (renders, change measures, and the GPU
//! σ/η on a real GPU), then a CPU stage in parallel over the chunk (σ of the colour file and η on
//! CPU adapters, ν always). On lavapipe that halves the wall time (small val split, 128 frames:
//! 46 → 24 s).

use std::path::Path;

use rayon::prelude::*;
use relocbench::analysis::{self, StatsRow};
use relocbench::eval::Progress;
use relocbench::measures::{
    context_volume, cpu, Change, DepthSource, PoseNovelty, ReduceStrategy, VarianceOfLaplacian,
};
use relocbench::{ColorImage, Gpu, GpuOptions, Renderer, Targets};

use super::common::{input, runtime, CliResult, Failure, Ui};

/// Pixel stride of the context volume (strides 2 and 4 stay within 1%, measured in the measures tests).
const CONTEXT_STRIDE: usize = 2;

/// Frames per GPU stage; the CPU stage then runs them in parallel.
const CHUNK: usize = 16;

pub fn run(ui: &Ui, data: &Path, split: &[String], out: &Path, approx: bool) -> CliResult {
    let selection = super::selection(split)?;
    let data = super::open_dataset(ui, data)?;
    let seqs = input(selection.sequences(&data))?;
    let gpu = runtime(Gpu::new(&GpuOptions::default()))?;
    let renderer = Renderer::new(&gpu, Default::default());
    let change = Change::new(&gpu);
    let vol = VarianceOfLaplacian::new(&gpu);
    let novelty = PoseNovelty::new(&gpu, ReduceStrategy::Auto);
    // On a CPU adapter (lavapipe) the CPU measures are faster and run in parallel over frames:
    // σ on the colour file (the f64 reference; agrees with the GPU's exact integer sums to ~1e-11
    // relative) and exact η with the vectorized kernel.
    let cpu_adapter = gpu.is_cpu();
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
        let frames: Vec<(&String, &relocbench::Pose)> = gt.poses.iter().collect();
        for chunk in frames.chunks(CHUNK) {
            // GPU stage, in order: the two renders and the change measures; the depth (file or
            // render); σ and η on the GPU only where the adapter is a real GPU.
            let mut staged = Vec::with_capacity(chunk.len());
            for &(id, pose) in chunk {
                let entry = data.frame(id).map(|(_, f)| f);
                let a = runtime(renderer.render(&m, pose, &k, Targets::ALL))?;
                let b = runtime(renderer.render(&m_ref, pose, &k, Targets::ALL))?;
                let c = runtime(change.from_frames(&a, &b))?;
                let color = entry.and_then(|f| f.color.clone());
                let sigma = match &color {
                    Some(_) if cpu_adapter => None, // from the file, on the CPU stage
                    Some(path) => Some(runtime(vol.of_image(&input(ColorImage::load(path))?))?),
                    None => Some(runtime(vol.of_texture(a.color_texture().expect("colour rendered")))?),
                };
                let depth = match entry.and_then(|f| f.depth.as_ref()) {
                    Some(path) => input(relocbench::dataset::png16::read_depth_png(path))?,
                    None => runtime(renderer.read(&a))?.depth.expect("depth rendered"),
                };
                let eta = if approx || cpu_adapter {
                    None
                } else {
                    Some(runtime(novelty.exact(DepthSource::Image(&depth), &k, pose, &train))?)
                };
                staged.push((id, pose, c, color, sigma, depth, eta));
            }
            // CPU stage, in parallel over the chunk's frames: σ from the colour file, ν, and η
            // (exact with the vectorized kernel on CPU adapters, or approximated).
            let done: Vec<CliResult<StatsRow>> = staged
                .into_par_iter()
                .map(|(id, pose, c, color, sigma, depth, eta)| {
                    let sigma = match (sigma, color) {
                        (Some(s), _) => s,
                        (None, Some(path)) => cpu::variance_of_laplacian(&input(ColorImage::load(&path))?),
                        (None, None) => unreachable!("σ is computed on the GPU when there is no colour file"),
                    };
                    let nu = context_volume(&depth, &k, CONTEXT_STRIDE);
                    let eta = match eta {
                        Some(e) => e,
                        None if approx => {
                            cpu::pose_novelty_approx(&depth, &k, pose, &train, &cpu::ApproxOptions::default())
                        }
                        None => cpu::pose_novelty_f32(&depth, &k, pose, &train),
                    };
                    Ok(StatsRow {
                        frame: id.clone(),
                        nssd: c.zeta_v,
                        nccoeff: c.rho_v,
                        semantic_change: c.zeta_s.unwrap_or(f64::NAN),
                        geometric_change: c.zeta_g_mm.unwrap_or(f64::NAN),
                        vol: sigma,
                        context: nu,
                        pose_novelty: if eta.is_finite() { eta } else { f64::NAN },
                    })
                })
                .collect();
            for row in done {
                rows.push(row?);
            }
            ui.advance(chunk.len() as u64);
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
