//! `relocbench eval`: parses the arguments, calls [`relocbench::eval`], prints.

use std::path::PathBuf;

use relocbench::analysis;
use relocbench::dataset::{ParseOptions, Predictions};
use relocbench::eval::{DepthMode, EvalOptions, Evaluation, Report};

use super::common::{eval_threads, gpu_options, input, runtime, CliResult, Failure, Ui};

/// Arguments of `eval`.
#[derive(Debug, Clone)]
pub struct EvalArgs {
    pub data: PathBuf,
    pub predictions: Vec<PathBuf>,
    pub split: Vec<String>,
    pub out: PathBuf,
    pub depth: DepthMode,
    pub lenient: bool,
    pub strict_dcre: bool,
    pub stats: Option<PathBuf>,
    pub scan_ids: Option<PathBuf>,
}

/// Runs the command; returns the report.
pub fn run(ui: &Ui, args: &EvalArgs) -> CliResult<Report> {
    let selection = super::selection(&args.split)?;
    runtime(Report::check_out(&args.out))?;
    let mut data = super::open_dataset(ui, &args.data)?;
    if let Some(path) = &args.scan_ids {
        data = input(data.with_scan_ids(path))?;
    }
    let preds = input(Predictions::read_all(&args.predictions, ParseOptions { lenient: args.lenient }))?;
    for (path, p) in args.predictions.iter().zip(&preds) {
        ui.note(format!("{}: {} predictions ({} valid)", path.display(), p.poses.len(), p.valid_count()));
    }
    let stats = args.stats.as_deref().map(|p| input(analysis::read_stats(p))).transpose()?;
    let options = EvalOptions {
        depth: args.depth,
        strict_dcre: args.strict_dcre,
        gpu: None,
        gpu_options: gpu_options(),
        threads: Some(eval_threads()),
        dcre_backend: None,
    };
    let eval = input(Evaluation::new(&data, &selection, options))?;
    if eval.frames().is_empty() {
        return Err(Failure::Input("the selection has no ground-truth frames".into()));
    }
    ui.note(format!("{} ground-truth frames in {} sequence(s)", eval.frames().len(), eval.sequences().len()));
    let report = runtime(eval.run(&preds, ui))?;
    ui.note(format!("DCRE scored on the {} backend", report.dcre_backend));
    print!("{}", report.table_text());
    let problems = report.problems_text();
    if !problems.is_empty() {
        eprint!("{problems}");
    }
    let written = runtime(report.write_to(&args.out, stats.as_deref()))?;
    ui.note(format!("wrote {}", args.out.display()));
    for f in &written.plots {
        ui.note(format!("wrote {}", f.display()));
    }
    match (&args.stats, &written.filters) {
        (Some(_), Some(table)) => print!(
            "\nE_f(0.15) per filter (supplementary Table 7, {} frames with statistics):\n{}",
            written.stats_frames,
            table.to_markdown()
        ),
        (Some(path), None) => {
            ui.warn(format!("{}: no statistics for the evaluated sequences; no filter table", path.display()))
        }
        (None, _) => {}
    }
    Ok(report)
}
