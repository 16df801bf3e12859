//! `relocbench eval`.

use std::collections::BTreeSet;
use std::path::PathBuf;

use relocbench::eval::{DepthMode, EvalOptions, Evaluation, ParseOptions, Predictions, Report};

use super::common::{input, runtime, CliResult, Failure, Ui};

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

/// Reads every prediction file; method names (file stems) must be distinct.
pub fn read_predictions(ui: &Ui, paths: &[PathBuf], lenient: bool) -> CliResult<Vec<Predictions>> {
    let mut out = Vec::new();
    let mut names = BTreeSet::new();
    for path in paths {
        let p = input(Predictions::read(path, ParseOptions { lenient }))?;
        if !names.insert(p.method.clone()) {
            return Err(Failure::Input(format!(
                "{}: method name `{}` (the file stem) is used by two prediction files; rename one",
                path.display(),
                p.method
            )));
        }
        ui.note(format!("{}: {} predictions ({} valid)", path.display(), p.poses.len(), p.valid_count()));
        out.push(p);
    }
    Ok(out)
}

/// Prints the report's table (stdout) and problems (stderr), writes all outputs.
pub fn emit(ui: &Ui, report: &Report, out: &std::path::Path) -> CliResult {
    print!("{}", report.table_text());
    let problems = report.problems_text();
    if !problems.is_empty() {
        eprint!("{problems}");
    }
    runtime(report.write(out))?;
    ui.note(format!("wrote {}", out.display()));
    Ok(())
}

/// Runs the command; returns the report.
pub fn run(ui: &Ui, args: &EvalArgs) -> CliResult<Report> {
    let selection = super::selection(&args.split)?;
    let mut data = super::open_dataset(ui, &args.data)?;
    if let Some(path) = &args.scan_ids {
        data = input(data.with_scan_ids(path))?;
    }
    let preds = read_predictions(ui, &args.predictions, args.lenient)?;
    let options = EvalOptions { depth: args.depth, strict_dcre: args.strict_dcre, gpu: None };
    let eval = input(Evaluation::new(&data, &selection, options))?;
    if eval.frames().is_empty() {
        return Err(Failure::Input("the selection has no ground-truth frames".into()));
    }
    ui.note(format!("{} ground-truth frames in {} sequence(s)", eval.frames().len(), eval.sequences().len()));
    let report = runtime(eval.run(&preds, ui))?;
    emit(ui, &report, &args.out)?;
    super::eval_plots::write(ui, &report, args.stats.as_deref(), &args.out)?;
    Ok(report)
}
