//! `relocbench demo`: the embedded default run (README's first command).
//!
//! 1. generates the small synthetic dataset (fixed seed) into `OUT/data` and its contact sheet
//!    `OUT/contact_sheet.png` (reference vs rescan colour, same poses),
//! 2. runs every simulated re-localizer on the val split → `OUT/predictions/<kind>.txt`, and the
//!    random-ferns + ICP baseline (docs/baseline.md) → `OUT/predictions/ferns{,_icp}.txt`,
//! 3. computes the per-frame statistics → `OUT/stats.txt`,
//! 4. evaluates all methods single-frame → `OUT/eval/` (tables, errors, plots, filter table,
//!    `report.html`),
//! 5. builds sequence-based predictions (window 10) and evaluates them → `OUT/eval-seq10/`,
//! 6. exports the dataset in the 7-Scenes and map-free layouts → `OUT/layouts/{7scenes,mapfree}`,
//!    keys the single-frame predictions to their frame names → `OUT/layouts/predictions-*/`, and
//!    scores them with pgt, ace, hloc, ltvl (7-Scenes) and mapfree (map-free), with their
//!    reports → `OUT/eval-7scenes/`, `OUT/eval-mapfree/`.

use std::path::Path;

use relocbench::analysis::dataset_sequence_predictions;
use relocbench::dataset::{write_predictions, ParseOptions, Predictions, Split};
use relocbench::eval::DepthMode;
use relocbench::synth::{simulate, SimKind};
use relocbench::synth::{SynthConfig, SynthSize};

use super::common::{check_out_dir, lib, writing, CliResult, Ui};
use super::eval::EvalArgs;
use super::outputs::Claims;
use super::protocols::ProtocolArgs;
use relocbench::protocols::Protocol;

/// The demo's fixed seed.
const DEMO_SEED: u64 = 2020;

/// `--out` is checked first (exit 1 before any work).
pub(crate) fn run(ui: &Ui, out: &Path, force: bool) -> CliResult {
    let mut claims = Claims::new("demo", &[], None);
    claims.folder(out, force, &[])?;
    let data_dir = out.join("data");
    let config = SynthConfig { seed: DEMO_SEED, size: SynthSize::Small, ..Default::default() };
    let (_, gpu) = super::synth::generate(ui, &data_dir, &config)?;
    let data = super::open_dataset(&data_dir)?;
    lib(relocbench::synth::write_contact_sheet(&gpu, &data, &out.join("contact_sheet.png")))?;
    // The demo's dataset is whole; its problems (none expected) are shown by the stats step.
    let seqs = data.split(Split::Val);
    let pred_dir = out.join("predictions");
    check_out_dir(&pred_dir)?;
    let mut files = Vec::new();
    for kind in SimKind::ALL {
        let lines = lib(simulate(&data, kind, &seqs, DEMO_SEED))?;
        let path = pred_dir.join(format!("{}.txt", kind.name()));
        writing(write_predictions(&path, &lines))?;
        files.push(path);
    }
    ui.note(format!("simulated {} methods on {} val sequence(s)", files.len(), seqs.len()));
    files.extend(super::relocalize::relocalize(ui, &gpu, &data, Split::Val, &pred_dir)?);
    let stats = out.join("stats.txt");
    super::stats::run(ui, &data_dir, &["val".to_string()], &stats, false)?;
    let args = EvalArgs {
        data: data_dir.clone(),
        predictions: files.clone(),
        split: vec!["val".into()],
        out: out.join("eval"),
        depth: DepthMode::Auto,
        lenient: false,
        strict_dcre: false,
        stats: Some(stats.clone()),
        scan_ids: None,
        report: Some(5),
        protocol: Default::default(),
        force: false,
    };
    println!("\nSingle-frame re-localization (val split):");
    super::eval::run(ui, &args)?;
    let mut seq_files = Vec::new();
    for f in &files {
        let preds = lib(Predictions::read(f, ParseOptions::default()))?;
        let lines = lib(dataset_sequence_predictions(&data, &preds, 10))?;
        let path = pred_dir.join(format!("{}_seq10.txt", preds.method));
        writing(write_predictions(&path, &lines))?;
        seq_files.push(path);
    }
    println!("\nSequence-based re-localization (window 10, docs/measures.md#sequence (§10)):");
    super::eval::run(
        ui,
        &EvalArgs { predictions: seq_files, out: out.join("eval-seq10"), report: None, ..args },
    )?;
    println!("\nThe other benchmarks' protocols on the dataset exported in their layouts:");
    layouts(ui, &data, &files, out)?;
    ui.note(format!("demo outputs in {}", out.display()));
    claims.finish()
}

/// Step 6: the layouts, the predictions keyed to their frame names, and the protocol runs.
fn layouts(
    ui: &Ui,
    data: &relocbench::dataset::Dataset,
    files: &[std::path::PathBuf],
    out: &Path,
) -> CliResult {
    use relocbench::formats::{write_pose_file, PoseEntry, PoseFormat};
    use relocbench::layouts::{Layout, LayoutSplit};
    use relocbench::synth::ExportLayout;
    let root = out.join("layouts");
    let runs = [
        (ExportLayout::SevenScenes, Layout::SevenScenes, "7scenes", PoseFormat::Pgt, "pgt,ace,hloc,ltvl"),
        (ExportLayout::Mapfree, Layout::Mapfree, "mapfree", PoseFormat::Mapfree, "mapfree"),
    ];
    let preds: Vec<Predictions> =
        files.iter().map(|f| lib(Predictions::read(f, ParseOptions::default()))).collect::<CliResult<_>>()?;
    for (export, layout, name, format, protocols) in runs {
        let dir = root.join(name);
        lib(relocbench::synth::export_layout(data, export, &dir))?;
        let pred_root = root.join(format!("predictions-{name}"));
        let mut methods = Vec::new();
        for p in &preds {
            let method_dir = pred_root.join(&p.method);
            for val in data.split(Split::Val) {
                let Some(train) = data.reference_of(&val.name) else { continue };
                // The names the export gives the frames, and the frame the layout's poses are in.
                let origin = match (layout, train.frames.first()) {
                    (Layout::Mapfree, Some(f)) => lib(train.load_pose(f))?.world_from_camera.inverse(),
                    _ => relocbench::glam::DMat4::IDENTITY,
                };
                let entries: Vec<PoseEntry> = val
                    .frames
                    .iter()
                    .enumerate()
                    .filter_map(|(n, f)| {
                        let pose = p.poses.get(&f.id).copied().flatten()?;
                        let frame = match layout {
                            Layout::Mapfree => format!("seq1/frame_{n:05}.jpg"),
                            _ => format!("seq-02/frame-{:06}.color.png", f.index),
                        };
                        Some(PoseEntry::new(
                            frame,
                            Some(relocbench::Pose::new(origin * pose.world_from_camera)),
                        ))
                    })
                    .collect();
                let file = match layout {
                    Layout::Mapfree => format!("pose_{}.txt", val.scene),
                    _ => format!("{}.txt", val.scene),
                };
                writing(write_pose_file(method_dir.join(file), format, &entries))?;
            }
            methods.push(method_dir);
        }
        let started = std::time::Instant::now();
        let eval_out = out.join(format!("eval-{name}"));
        let args = ProtocolArgs {
            format: Some(format),
            protocols: protocols.split(',').filter_map(Protocol::from_name).collect(),
            report: true,
            quiet: true,
            ..ProtocolArgs::default()
        };
        super::protocols::run_layout(ui, layout, &dir, LayoutSplit::Test, &methods, &eval_out, false, &args)?;
        println!(
            "{name}: {} methods scored with {protocols} in {:.1} s → {}",
            methods.len(),
            started.elapsed().as_secs_f64(),
            super::text::shown(&eval_out.join("report.html").display().to_string())
        );
    }
    Ok(())
}
