//! `relocbench synth`: a synthetic RIO10-layout dataset ([`relocbench::synth`]).

use std::path::Path;

use relocbench::dataset::Split;
use relocbench::progress::Progress;
use relocbench::synth::{self, SynthConfig, SynthSize, SynthSummary};

use super::common::{check_out_dir, gpu_options, lib, writing, CliResult, Failure, Ui};
use super::outputs::Claims;

/// Checks `out`, generates the dataset with a progress bar, prints its summary line and returns
/// the summary with the device it rendered on (for more work on the same device). Every failure
/// of the generation is a write failure (exit 1).
pub(crate) fn generate(
    ui: &Ui,
    out: &Path,
    config: &SynthConfig,
) -> CliResult<(SynthSummary, relocbench::Gpu)> {
    if config.frames_per_sequence.is_some_and(|f| f < 2) {
        return Err(Failure::Input("--frames must be at least 2".into()));
    }
    check_out_dir(out)?;
    let gpu = lib(relocbench::Gpu::new(&gpu_options()))?;
    // The frames run on the caller's rayon pool: two workers per core here, so that a worker
    // waiting in a file's fsync (the atomic writer) leaves its core to another.
    let threads = 2 * std::thread::available_parallelism().map_or(1, |n| n.get());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Failure::Runtime(format!("synth worker pool: {e}")))?;
    let mut started = false;
    let summary = writing(pool.install(|| {
        synth::generate_on(&gpu, config, out, &mut |done, total| {
            if !started {
                ui.start("synth", total as u64);
                started = true;
            }
            ui.set_position(done as u64);
        })
    }))?;
    ui.finish();
    ui.note(summary.to_string());
    Ok((summary, gpu))
}

/// The root files `synth` writes at the top of its folder.
const ROOT_FILES: [&str; 5] =
    ["metadata.json", "intrinsics.txt", "3RScan.json", "README.synth.txt", "GT_RIO10.txt"];

/// The scene folders `synth` writes at the top of its folder (`seqXX` of each sequence `seqXX_YY`).
fn scene_folders(config: &SynthConfig) -> CliResult<Vec<String>> {
    let mut names: Vec<String> = Vec::new();
    for sequence in lib(synth::sequence_names(config))? {
        let scene = sequence.split('_').next().unwrap_or(&sequence).to_string();
        if !names.contains(&scene) {
            names.push(scene);
        }
    }
    Ok(names)
}

/// `relocbench synth`; `splits`: `train`, `val`, `test` names (empty = all).
#[allow(clippy::too_many_arguments)]
pub(crate) fn run(
    ui: &Ui,
    out: &Path,
    seed: u64,
    size: SynthSize,
    frames: Option<usize>,
    splits: &[String],
    layouts: &[String],
    force: bool,
) -> CliResult {
    let layouts = layouts
        .iter()
        .map(|l| match l.as_str() {
            "7scenes" => Ok(relocbench::synth::ExportLayout::SevenScenes),
            "mapfree" => Ok(relocbench::synth::ExportLayout::Mapfree),
            other => Err(Failure::Input(format!("--layout: unknown layout {other:?} (7scenes, mapfree)"))),
        })
        .collect::<CliResult<Vec<_>>>()?;
    // Each layout once, in the order given.
    let layouts: Vec<_> = layouts
        .iter()
        .enumerate()
        .filter(|(i, l)| !layouts[..*i].contains(l))
        .map(|(_, l)| {
            (*l, if *l == relocbench::synth::ExportLayout::SevenScenes { "7scenes" } else { "mapfree" })
        })
        .collect();
    let splits = if splits.is_empty() {
        None
    } else {
        Some(
            splits
                .iter()
                .map(|s| super::common::split_named("--splits", s))
                .collect::<CliResult<Vec<Split>>>()?,
        )
    };
    let config = SynthConfig { seed, size, frames_per_sequence: frames, splits, ..Default::default() };
    if config.frames_per_sequence.is_some_and(|f| f < 2) {
        return Err(Failure::Input("--frames must be at least 2".into()));
    }
    let mut claims = Claims::new("synth", &[], None);
    // Every top-level name is checked before the work: a kept file in the way of one is refused.
    let mut names: Vec<String> = ROOT_FILES.map(String::from).into();
    names.extend(layouts.iter().map(|l| l.1.to_string()));
    claims.folder_then(out, force, &names, |kept| {
        if kept.is_empty() {
            Ok(Vec::new())
        } else {
            scene_folders(&config)
        }
    })?;
    generate(ui, out, &config)?;
    for (layout, name) in layouts {
        let data = lib(relocbench::dataset::Dataset::open(out))?;
        let dir = out.join(name);
        let scenes = lib(relocbench::synth::export_layout(&data, layout, &dir))?;
        ui.note(format!("wrote {} scene(s) in the {name} layout to {}", scenes.len(), dir.display()));
    }
    claims.finish()
}
