//! `relocbench`: the RIO10 re-localization benchmark on the command line.
//!
//! Exit codes, the same for every command (eval, stats, sequence, synth, render, demo): 0 =
//! success; 2 = usage or input error: bad arguments (clap's own usage errors are 2 as well), a
//! malformed or unreadable input file (prediction file, dataset, statistics file), i.e. every
//! library error for which `relocbench::Error::is_input` holds (`Parse`, `Invalid`, `Io`); 1 = an
//! output that cannot be written (`Output`; every `--out` is checked before the work starts, so
//! this comes first), an output another run is writing, a non-empty `--out` folder no relocbench
//! run wrote or another command wrote (without `--force`), an output inside another run's output
//! folder, or the GPU (`NoAdapter`, `Gpu`, `TooLarge`). An `--out` that is
//! an input of the run, or overlaps `--data`, is a usage error (2). Output ownership:
//! `src/cli/outputs.rs`.
//!
//! Every warning the library raises (`log::warn!`) is printed on stderr as `warning: …`, with or
//! without `--quiet` (which hides progress bars and status lines only).

mod cli;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use cli::common::Ui;

/// RIO10 camera re-localization benchmark (Wald et al., ECCV 2020) on headless wgpu.
#[derive(Debug, Parser)]
#[command(name = "relocbench", version, about, after_help = EXIT_CODES)]
struct Cli {
    /// No progress bars or status lines (warnings and errors still go to stderr).
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

const EXIT_CODES: &str = "Exit codes: 0 ok, 1 runtime error (GPU, writing outputs), 2 usage or input error \
                          (arguments, input files). Every output is checked before the work starts.\n\
                          Warnings go to stderr as `warning: …`, also with --quiet.";

/// Where depth for DCRE comes from.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum DepthArg {
    /// The dataset's depth PNGs when they exist, else rendered.
    Auto,
    /// Only the dataset's depth PNGs (a missing file is an error for that frame).
    Png,
    /// Render depth from each sequence's model.
    Render,
}

/// Dataset size preset for `synth`.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum SizeArg {
    /// A few scenes, short sequences (seconds).
    Small,
    /// More scenes and frames.
    Medium,
    /// The full RIO10 shape (10 scenes).
    Full,
}

// `Eval` carries many options; the enum is built once per process, so its size does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
enum Command {
    /// Evaluate prediction files: Table 3 summary, per-frame errors, cumulative plots; or, with
    /// --protocol, each benchmark's own protocol (docs/protocols.md).
    #[command(after_help = EXIT_CODES)]
    Eval {
        /// Dataset root (RIO10 layout, docs/formats.md (§11)); without it, --gt or --manifest
        /// give the ground truth (pose-only protocols).
        #[arg(long, required_unless_present_any = ["gt", "manifest"], conflicts_with_all = ["gt", "manifest"])]
        data: Option<PathBuf>,
        /// Prediction files, one per method (method name = file stem).
        #[arg(long, required_unless_present = "manifest", num_args = 1..)]
        predictions: Vec<PathBuf>,
        /// Format of the prediction files: rio10, hloc (= ltvl), pgt, ace (= dsac), kapture,
        /// mapfree, cambridge, colmap (default: detected where unambiguous, else rio10 with --data).
        #[arg(long, value_parser = parse_format)]
        format: Option<relocbench::formats::PoseFormat>,
        /// Protocols to score (several allowed): rio10, pgt, ace, hloc, mapfree, ltvl.
        #[arg(long, value_delimiter = ',', num_args = 1.., default_value = "rio10", value_parser = parse_protocol)]
        protocol: Vec<relocbench::protocols::Protocol>,
        /// Ground-truth pose files, one per scene (scene name = file stem), instead of --data.
        #[arg(long, num_args = 1..)]
        gt: Vec<PathBuf>,
        /// Format of the --gt files (and of the manifest's ground truth).
        #[arg(long, value_parser = parse_format)]
        gt_format: Option<relocbench::formats::PoseFormat>,
        /// A multi-scene run: the pseudo-ground-truth study's JSON config (scene → ground truth,
        /// estimates per algorithm), instead of --data/--gt and --predictions.
        #[arg(long, conflicts_with = "gt")]
        manifest: Option<PathBuf>,
        /// The layout of --data: rio10 (default), 7scenes, 12scenes, cambridge or mapfree (the
        /// others are pose-only; --split test|train picks the frames, val meaning test).
        #[arg(long, value_parser = parse_layout)]
        layout: Option<relocbench::layouts::Layout>,
        /// map-free `intrinsics.txt` (frame fx fy cx cy W H) for VCRE with --gt/--manifest.
        #[arg(long)]
        intrinsics: Option<PathBuf>,
        /// Also write the protocol tables as LaTeX (`.tex`).
        #[arg(long)]
        latex: bool,
        /// Also report each protocol's median over all ground-truth frames, missing = infinite.
        #[arg(long)]
        median_all: bool,
        /// pgt: recall threshold on max(rotation °, translation cm).
        #[arg(long, default_value_t = 5.0)]
        pgt_threshold: f64,
        /// pgt: the error the recall counts: pose (max of ° and cm), dcre_max or dcre_mean (pixels,
        /// from the depth files of --layout 7scenes|12scenes, a manifest's `folder`, or --data).
        #[arg(long, value_parser = ["pose", "dcre_max", "dcre_mean"], default_value = "pose")]
        pgt_error: String,
        /// pgt DCRE: the RGB image width in pixels (default: the manifest's `image_width`, the
        /// RIO10 sequence's width, else 640).
        #[arg(long)]
        rgb_width: Option<f64>,
        /// pgt DCRE: the RGB focal length (pixels) for ground truth without one (7-Scenes
        /// `pose.txt`: 525 as the study's D-SLAM files).
        #[arg(long)]
        focal: Option<f64>,
        /// pgt DCRE with --depth render: the mesh of a scene (`SCENE=PATH`, repeat the flag);
        /// default `mesh.{obj,ply,glb,gltf}` in the scene's folder.
        #[arg(long = "mesh", value_parser = parse_mesh, num_args = 1.., value_name = "SCENE=PATH")]
        mesh: Vec<(String, PathBuf)>,
        /// hloc: skip frames without an estimate (only_localized) instead of (∞, 180°).
        #[arg(long)]
        only_localized: bool,
        /// ltvl: threshold pairs `METRES,DEGREES` (repeat the flag; default 0.25,2 0.5,5 5,10).
        #[arg(long = "ltvl-threshold", value_parser = parse_pair, num_args = 1..)]
        ltvl_threshold: Vec<(f64, f64)>,
        /// map-free: score every N-th ground-truth frame.
        #[arg(long, default_value_t = 5, value_name = "N")]
        mapfree_subsample: usize,
        /// `train`, `val`, `test`, or sequence names (`seq01_02 …`).
        #[arg(long, num_args = 1.., default_value = "val")]
        split: Vec<String>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Depth source for DCRE.
        #[arg(long, value_enum, default_value_t = DepthArg::Auto)]
        depth: DepthArg,
        /// Skip (count and report) malformed prediction lines instead of failing.
        #[arg(long)]
        lenient: bool,
        /// Points behind the predicted camera count as error 1 (docs/measures.md#dcre (§4)).
        #[arg(long)]
        strict_dcre: bool,
        /// Per-frame statistics file (from `relocbench stats`): adds the filter table and the
        /// change-correlation plots.
        #[arg(long)]
        stats: Option<PathBuf>,
        /// Sequence → 3RScan scan id map (`seqXX_YY <id>` per line) for the object motions in
        /// `3RScan.json` (default: the dataset's `scan_ids.txt`, else the sequence names).
        #[arg(long)]
        scan_ids: Option<PathBuf>,
        /// Also write `report.html` into `--out`: one self-contained page with the tables, plots,
        /// the worst frames' renders and DCRE maps, a frame browser, the other protocols' tables
        /// and curves, and each scene seen from above (docs/report.md).
        #[arg(long)]
        report: bool,
        /// Worst frames per method shown in `report.html`.
        #[arg(long, default_value_t = 5, value_name = "N")]
        report_worst: usize,
        /// Empty a non-empty `--out` that no relocbench run wrote (without it, such a folder is
        /// refused; a folder a run wrote is cleaned of that run's files either way).
        #[arg(long)]
        force: bool,
    },
    /// Convert a pose file between formats (each with its own convention, docs/protocols.md).
    #[command(after_help = EXIT_CODES)]
    Convert {
        /// Input format (default: detected where unambiguous).
        #[arg(long, value_parser = parse_format)]
        from: Option<relocbench::formats::PoseFormat>,
        /// Output format.
        #[arg(long, value_parser = parse_format)]
        to: relocbench::formats::PoseFormat,
        /// Input pose file.
        input: PathBuf,
        /// Output pose file (kapture also writes `records_camera.txt` beside it).
        output: PathBuf,
    },
    /// Per-frame scene-change and difficulty statistics (RIO10 stats.txt) using the GPU measures.
    #[command(after_help = EXIT_CODES)]
    Stats {
        /// Dataset root.
        #[arg(long)]
        data: PathBuf,
        /// `train`, `val`, `test`, or sequence names.
        #[arg(long, num_args = 1.., default_value = "val")]
        split: Vec<String>,
        /// Output stats file.
        #[arg(long)]
        out: PathBuf,
        /// Approximate pose novelty (subsampled pixels, pruned candidates); marked in the output.
        #[arg(long)]
        approx_novelty: bool,
    },
    /// Join per-sequence `stats.txt` or `errors.txt` files into the bytes of one run (docs/scale.md).
    #[command(after_help = EXIT_CODES)]
    Merge {
        /// What the inputs are.
        #[arg(long, value_enum)]
        kind: cli::merge::MergeKind,
        /// The per-sequence files.
        #[arg(required = true, num_args = 1..)]
        inputs: Vec<PathBuf>,
        /// Output file.
        #[arg(long)]
        out: PathBuf,
        /// Dataset root: with `--split`, stats rows go in that selection's sequence order.
        #[arg(long)]
        data: Option<PathBuf>,
        /// `train`, `val`, `test`, or sequence names (with `--data`; takes several values, so
        /// the inputs go before it).
        #[arg(long, num_args = 1..)]
        split: Vec<String>,
    },
    /// Sequence-based predictions (docs/measures.md#sequence (§10)) from per-frame predictions.
    #[command(after_help = EXIT_CODES)]
    Sequence {
        /// Dataset root (for the sequences' relative motion).
        #[arg(long)]
        data: PathBuf,
        /// Per-frame prediction file.
        #[arg(long)]
        predictions: PathBuf,
        /// Window size N (10, 30 or 100 in the paper).
        #[arg(long, default_value_t = 10)]
        window: usize,
        /// Output prediction file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the random-ferns + ICP baseline re-localizer on a split: `OUT/ferns.txt` (the best
    /// keyframe's pose) and `OUT/ferns_icp.txt` (refined by point-to-plane ICP), docs/baseline.md.
    #[command(after_help = EXIT_CODES)]
    Relocalize {
        /// Dataset root (RIO10 layout).
        #[arg(long)]
        data: PathBuf,
        /// `train`, `val` or `test`.
        #[arg(long, default_value = "val")]
        split: String,
        /// Output folder for the two prediction files.
        #[arg(long)]
        out: PathBuf,
        /// Empty a non-empty `--out` that no relocbench run wrote (without it, such a folder is
        /// refused; a folder a run wrote is cleaned of that run's files either way).
        #[arg(long)]
        force: bool,
    },
    /// The embedded demo: synthetic dataset, simulated methods, stats, evaluation, plots.
    #[command(after_help = EXIT_CODES)]
    Demo {
        /// Output folder.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Empty a non-empty `--out` that no relocbench run wrote (without it, such a folder is
        /// refused; a folder a run wrote is cleaned of that run's files either way).
        #[arg(long)]
        force: bool,
    },
    /// Render a model at the poses of a sequence (colour, 16-bit depth mm, 16-bit ids, previews).
    #[command(after_help = EXIT_CODES)]
    Render {
        /// Dataset root.
        #[arg(long)]
        data: PathBuf,
        /// Sequence whose poses and intrinsics are used.
        #[arg(long)]
        seq: String,
        /// Sequence whose model is rendered (default: `--seq`).
        #[arg(long)]
        model: Option<String>,
        /// Frame indices (`0,10,20`) or `all`.
        #[arg(long, default_value = "all")]
        frames: String,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Empty a non-empty `--out` that no relocbench run wrote (without it, such a folder is
        /// refused; a folder a run wrote is cleaned of that run's files either way).
        #[arg(long)]
        force: bool,
    },
    /// Generate a synthetic RIO10-layout dataset.
    #[command(after_help = EXIT_CODES)]
    Synth {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Random seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Size preset.
        #[arg(long, value_enum, default_value_t = SizeArg::Small)]
        size: SizeArg,
        /// Frames per sequence (overrides the preset).
        #[arg(long)]
        frames: Option<usize>,
        /// Write only these splits (comma-separated: train,val,test); the others are planned but
        /// not written, like a partial download.
        #[arg(long, value_delimiter = ',')]
        splits: Vec<String>,
        /// Also export the training and validation scans in these layouts (comma-separated:
        /// 7scenes, mapfree) into `<out>/7scenes/`, `<out>/mapfree/` (docs/protocols.md).
        #[arg(long, value_delimiter = ',')]
        layout: Vec<String>,
        /// Empty a non-empty `--out` that no relocbench run wrote (without it, such a folder is
        /// refused; a folder a run wrote is cleaned of that run's files either way).
        #[arg(long)]
        force: bool,
    },
}

fn parse_format(s: &str) -> Result<relocbench::formats::PoseFormat, String> {
    relocbench::formats::PoseFormat::from_name(s).ok_or_else(|| {
        format!("`{s}`: expected rio10, hloc, ltvl, pgt, ace, dsac, kapture, mapfree, cambridge or colmap")
    })
}

fn parse_protocol(s: &str) -> Result<relocbench::protocols::Protocol, String> {
    relocbench::protocols::Protocol::from_name(s)
        .ok_or_else(|| format!("`{s}`: expected rio10, pgt, ace, hloc, mapfree or ltvl"))
}

fn parse_layout(s: &str) -> Result<relocbench::layouts::Layout, String> {
    relocbench::layouts::Layout::from_name(s).ok_or_else(|| {
        format!("`{s}`: expected 7scenes, 12scenes, cambridge or mapfree (rio10: leave --layout out)")
    })
}

fn parse_mesh(s: &str) -> Result<(String, PathBuf), String> {
    match s.split_once('=') {
        Some((scene, path)) if !scene.is_empty() && !path.is_empty() => Ok((scene.to_string(), path.into())),
        _ => Err(format!("`{s}`: expected SCENE=PATH")),
    }
}

fn parse_pair(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s.split_once(',').ok_or_else(|| format!("`{s}`: expected METRES,DEGREES"))?;
    let num = |x: &str| x.trim().parse::<f64>().ok().filter(|v| v.is_finite() && *v > 0.0);
    match (num(a), num(b)) {
        (Some(a), Some(b)) => Ok((a, b)),
        _ => Err(format!("`{s}`: expected two positive numbers METRES,DEGREES")),
    }
}

fn main() -> ExitCode {
    // First, while the process has one thread (before clap, the logger or any GPU work).
    cli::common::set_runtime_dir();
    cli::common::install_logger();
    run()
}

fn run() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version print and succeed; usage errors exit 2.
            let _ = e.print();
            return ExitCode::from(e.exit_code().clamp(0, 255) as u8);
        }
    };
    let ui = Ui::new(cli.quiet);
    let result = match cli.command {
        Command::Eval {
            data,
            predictions,
            split,
            out,
            depth,
            lenient,
            strict_dcre,
            stats,
            scan_ids,
            report,
            report_worst,
            force,
            format,
            protocol,
            gt,
            gt_format,
            manifest,
            layout,
            intrinsics,
            latex,
            median_all,
            pgt_threshold,
            pgt_error,
            rgb_width,
            focal,
            mesh,
            only_localized,
            ltvl_threshold,
            mapfree_subsample,
        } => {
            let mut options = relocbench::protocols::ProtocolOptions {
                pgt_threshold,
                pgt_error: match pgt_error.as_str() {
                    "dcre_max" => relocbench::protocols::PgtError::DcreMax,
                    "dcre_mean" => relocbench::protocols::PgtError::DcreMean,
                    _ => relocbench::protocols::PgtError::Pose,
                },
                pgt_rgb_width: rgb_width.unwrap_or(640.0),
                pgt_focal: focal,
                hloc_only_localized: only_localized,
                mapfree_subsample,
                median_all,
                ..Default::default()
            };
            if !ltvl_threshold.is_empty() {
                options.ltvl_thresholds = ltvl_threshold;
            }
            let mut protocol_list = Vec::new();
            for p in protocol {
                if !protocol_list.contains(&p) {
                    protocol_list.push(p);
                }
            }
            let protocol = cli::protocols::ProtocolArgs {
                format,
                gt_format,
                protocols: protocol_list,
                options,
                latex,
                gt,
                manifest,
                intrinsics,
                rgb_width_given: rgb_width.is_some(),
                force,
                render_depth: matches!(depth, DepthArg::Render),
                meshes: mesh,
                report,
                quiet: false,
            };
            let depth = match depth {
                DepthArg::Auto => relocbench::eval::DepthMode::Auto,
                DepthArg::Png => relocbench::eval::DepthMode::Png,
                DepthArg::Render => relocbench::eval::DepthMode::Render,
            };
            match (data, layout) {
                (None, _) => cli::protocols::run_pose_only(&ui, &predictions, &out, lenient, &protocol),
                (Some(data), Some(layout)) => {
                    let split = match split.as_slice() {
                        [one] if one == "train" => relocbench::layouts::LayoutSplit::Train,
                        [one] if one == "test" || one == "val" => relocbench::layouts::LayoutSplit::Test,
                        _ => {
                            eprintln!("error: --split with --layout is test or train");
                            return ExitCode::from(2);
                        }
                    };
                    cli::protocols::run_layout(
                        &ui,
                        layout,
                        &data,
                        split,
                        &predictions,
                        &out,
                        lenient,
                        &protocol,
                    )
                }
                (Some(data), None) => cli::eval::run(
                    &ui,
                    &cli::eval::EvalArgs {
                        data,
                        predictions,
                        split,
                        out,
                        depth,
                        lenient,
                        strict_dcre,
                        stats,
                        scan_ids,
                        report: report.then_some(report_worst),
                        protocol,
                        force,
                    },
                )
                .map(|_| ()),
            }
        }
        Command::Convert { from, to, input, output } => {
            cli::protocols::convert(&ui, from, to, &input, &output)
        }
        Command::Stats { data, split, out, approx_novelty } => {
            cli::stats::run(&ui, &data, &split, &out, approx_novelty)
        }
        Command::Merge { kind, inputs, out, data, split } => {
            cli::merge::run(&ui, kind, &inputs, &out, data.as_deref(), &split)
        }
        Command::Sequence { data, predictions, window, out } => {
            cli::sequence::run(&ui, &data, &predictions, window, &out)
        }
        Command::Relocalize { data, split, out, force } => {
            cli::relocalize::run(&ui, &data, &split, &out, force)
        }
        Command::Demo { out, force } => cli::demo::run(&ui, &out, force),
        Command::Render { data, seq, model, frames, out, force } => {
            cli::render::run(&ui, &data, &seq, model.as_deref(), &frames, &out, force)
        }
        Command::Synth { out, seed, size, frames, splits, layout, force } => {
            let size = match size {
                SizeArg::Small => relocbench::synth::SynthSize::Small,
                SizeArg::Medium => relocbench::synth::SynthSize::Medium,
                SizeArg::Full => relocbench::synth::SynthSize::Full,
            };
            cli::synth::run(&ui, &out, seed, size, frames, &splits, &layout, force)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", cli::text::shown(f.message()));
            ExitCode::from(f.code())
        }
    }
}
