//! `relocbench eval`: parses the arguments, calls [`relocbench::eval`], prints.

use std::path::PathBuf;

use relocbench::dataset::{ParseOptions, Predictions};
use relocbench::eval::{DepthMode, EvalOptions, Evaluation, HtmlOptions, ProtocolRuns, Report};

use super::common::{eprint_line, eval_threads, gpu_options, lib, CliResult, Failure, Ui};
use super::outputs::Claims;
use super::protocols::{
    check_conventions, resolve_format, score_dataset, write_dataset_tables, ProtocolArgs,
};
use super::text::shown;

/// Arguments of `eval`.
#[derive(Debug, Clone)]
pub(crate) struct EvalArgs {
    pub(crate) data: PathBuf,
    pub(crate) predictions: Vec<PathBuf>,
    pub(crate) split: Vec<String>,
    pub(crate) out: PathBuf,
    pub(crate) depth: DepthMode,
    pub(crate) lenient: bool,
    pub(crate) strict_dcre: bool,
    pub(crate) stats: Option<PathBuf>,
    pub(crate) scan_ids: Option<PathBuf>,
    /// `--report`: write `report.html` with this many worst frames per method (`--report-worst`).
    pub(crate) report: Option<usize>,
    /// `--format`, `--protocol` and the protocols' options.
    pub(crate) protocol: ProtocolArgs,
    /// `--force`: empty a non-empty `--out` no relocbench run wrote.
    pub(crate) force: bool,
}

/// Reads one prediction file per method: in `format`, or detected, else RIO10's pose lines
/// ([`Predictions::read`]); the method names (file stems) must be distinct, since they name the
/// methods' outputs: the second file whose stem repeats an earlier one is an input error naming
/// it. Returns the predictions and the files as read (for the convention check).
fn read_predictions(
    paths: &[PathBuf],
    format: Option<relocbench::formats::PoseFormat>,
    options: ParseOptions,
) -> CliResult<(Vec<Predictions>, Vec<relocbench::formats::PoseFile>)> {
    use relocbench::formats::{PoseFile, PoseFormat};
    let mut out: Vec<Predictions> = Vec::with_capacity(paths.len());
    let mut files = Vec::with_capacity(paths.len());
    for path in paths {
        // Today's reader (and its messages) for RIO10 files and unreadable ones.
        let format = if path.is_file() {
            resolve_format(path, format, Some(PoseFormat::Rio10), "--format")?
        } else {
            PoseFormat::Rio10
        };
        let (p, file) = if format == PoseFormat::Rio10 {
            let p = lib(Predictions::read(path, options))?;
            let file = PoseFile::from_predictions(&p);
            (p, file)
        } else {
            let file = lib(PoseFile::read(path, format, options))?;
            let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            (lib(file.to_predictions(&stem))?, file)
        };
        if out.iter().any(|q| q.method == p.method) {
            return lib(Err(relocbench::Error::Invalid {
                what: path.display().to_string(),
                message: format!(
                    "method name `{}` (the file stem) is used by two prediction files; rename one",
                    p.method
                ),
            }));
        }
        out.push(p);
        files.push(file);
    }
    Ok((out, files))
}

/// Runs the command; returns the report. `--out` is checked first (exit 1 before any work).
pub(crate) fn run(ui: &Ui, args: &EvalArgs) -> CliResult<Option<Report>> {
    let selection = super::selection(&args.split)?;
    let mut inputs: Vec<&std::path::Path> = args.predictions.iter().map(PathBuf::as_path).collect();
    inputs.extend(args.stats.as_deref());
    inputs.extend(args.scan_ids.as_deref());
    let mut claims = Claims::new("eval", &inputs, Some(&args.data));
    // The names the run writes at the top of --out: the methods' folders (file stems) and the
    // report's files, checked (length, a kept file in the way) before any work.
    let mut names: Vec<String> = args
        .predictions
        .iter()
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    names.extend(
        ["summary.txt", "summary.md", "summary.csv", "summary.json", "problems.txt"].map(String::from),
    );
    names.extend(["cumulative.svg", "cumulative.png"].map(String::from));
    if args.protocol.wants_others() && args.protocol.wants_rio10() {
        names.extend(["protocols.md", "protocols.csv", "protocols.json"].map(String::from));
        if args.protocol.latex {
            names.push("protocols.tex".into());
        }
    }
    if args.report.is_some() {
        names.push("report.html".into());
        if args.protocol.wants_others() {
            names.extend(relocbench::eval::protocol_plot_names(&args.protocol.protocols));
        }
    }
    claims.folder(&args.out, args.force, &names)?;
    let mut data = super::open_dataset(&args.data)?;
    super::report_problems(ui, &data, &selection, false);
    if let Some(path) = &args.scan_ids {
        data = lib(data.with_scan_ids(path))?;
    }
    let (preds, files) =
        read_predictions(&args.predictions, args.protocol.format, ParseOptions { lenient: args.lenient })?;
    for (path, p) in args.predictions.iter().zip(&preds) {
        ui.note(format!("{}: {} predictions ({} valid)", path.display(), p.poses.len(), p.valid_count()));
    }
    let stats = args.stats.as_deref().map(|p| lib(relocbench::stats::read_stats(p))).transpose()?;
    let options = EvalOptions {
        depth: args.depth,
        strict_dcre: args.strict_dcre,
        gpu: None,
        gpu_options: gpu_options(),
        threads: Some(eval_threads()),
        dcre_backend: None,
    };
    let eval = lib(Evaluation::new(&data, &selection, options))?;
    if eval.frames().is_empty() {
        return Err(Failure::Input("the selection has no ground-truth frames".into()));
    }
    ui.note(format!("{} ground-truth frames in {} sequence(s)", eval.frames().len(), eval.sequences().len()));
    check_conventions(&files, &eval);
    if !args.protocol.wants_rio10() {
        let runs = score_dataset(&eval, &preds, &args.protocol);
        write_dataset_tables(ui, &runs, &args.out, &args.protocol)?;
        if args.report.is_some() {
            let started = std::time::Instant::now();
            let runs = ProtocolRuns {
                protocols: &args.protocol.protocols,
                options: &runs.options,
                scores: &runs.scores,
                scenes: &runs.scenes,
            };
            // RIO10's world is z-up (docs/conventions.md); the trajectories are drawn alone.
            let views = relocbench::eval::protocol_topdown(&runs, |_| (relocbench::glam::DVec3::Z, None));
            let (path, _) = lib(relocbench::eval::write_protocol_report(&args.out, &runs, &views, None))?;
            ui.note(format!("wrote {} in {:.2} s", path.display(), started.elapsed().as_secs_f64()));
        }
        claims.finish()?;
        return Ok(None);
    }
    let mut report = lib(eval.run(&preds, ui))?;
    ui.note(format!("DCRE scored on the {} backend", report.dcre_backend));
    print!("{}", shown(&report.table_text()));
    let problems = report.problems_text();
    if !problems.is_empty() {
        for line in problems.lines() {
            eprint_line(line);
        }
    }
    let stats = match (&args.stats, stats) {
        (Some(path), Some(rows)) => Some(evaluated_rows(ui, path, rows, &eval, &mut report)),
        _ => None,
    };
    let written = lib(report.write_to(&args.out, stats.as_deref()))?;
    ui.note(format!("wrote {}", args.out.display()));
    for f in &written.plots {
        ui.note(format!("wrote {}", f.display()));
    }
    match (&args.stats, &written.filters) {
        (Some(_), Some(table)) => print!(
            "\nE_f(0.15) per filter (supplementary Table 7, {} frames with statistics):\n{}",
            written.stats_frames,
            shown(&table.to_string())
        ),
        (Some(path), None) => {
            ui.warn(format!("{}: no statistics for the evaluated sequences; no filter table", path.display()))
        }
        (None, _) => {}
    }
    let others = args.protocol.wants_others().then(|| score_dataset(&eval, &preds, &args.protocol));
    if let Some(worst) = args.report {
        let started = std::time::Instant::now();
        let protocols = others.as_ref().map(|r| ProtocolRuns {
            protocols: &args.protocol.protocols,
            options: &r.options,
            scores: &r.scores,
            scenes: &r.scenes,
        });
        let options = HtmlOptions { worst, dataset: Some(&data), stats: stats.as_deref(), protocols };
        let path = lib(eval.write_html(&report, &preds, &written, &args.out, &options))?;
        ui.note(format!("wrote {} in {:.2} s", path.display(), started.elapsed().as_secs_f64()));
    }
    if let Some(runs) = &others {
        write_dataset_tables(ui, runs, &args.out, &args.protocol)?;
    }
    claims.finish()?;
    Ok(Some(report))
}

/// The rows of a statistics file for the frames the evaluation scores: rows of other frames (of a
/// larger dataset, another split, a frame without ground truth) are left out, and evaluated frames
/// without a row are counted; both are warned about on stderr (naming the file) and listed in the
/// report's dataset problems (`problems.txt`, `summary.json`). Table 7 and Fig. 7 are computed on
/// the kept rows only, so their fractions are of evaluated frames.
fn evaluated_rows(
    ui: &Ui,
    path: &std::path::Path,
    rows: Vec<relocbench::stats::StatsRow>,
    eval: &Evaluation<'_>,
    report: &mut Report,
) -> Vec<relocbench::stats::StatsRow> {
    let ids: std::collections::HashSet<&str> = eval.frames().iter().map(|f| f.id.as_str()).collect();
    let (kept, other): (Vec<_>, Vec<_>) = rows.into_iter().partition(|r| ids.contains(r.frame.as_str()));
    let problems = &mut report.dataset_problems;
    for r in &other {
        problems
            .stats_rows_left_out
            .push(|| format!("{}: {}", path.display(), relocbench::escaped(&r.frame)));
    }
    let with_row: std::collections::HashSet<&str> = kept.iter().map(|r| r.frame.as_str()).collect();
    for f in eval.frames().iter().filter(|f| !with_row.contains(f.id.as_str())) {
        problems.frames_without_stats.push(|| format!("{}: {}", path.display(), f.id));
    }
    if !other.is_empty() {
        let first: Vec<String> = other.iter().take(3).map(|r| relocbench::escaped(&r.frame)).collect();
        ui.warn(format!(
            "{}: {} row(s) for frames that are not evaluated ground-truth frames left out (first: {})",
            path.display(),
            other.len(),
            first.join(", ")
        ));
    }
    if kept.len() < ids.len() {
        ui.warn(format!(
            "{}: {} of the {} evaluated frames have no row; Table 7 and Fig. 7 use the {} that do",
            path.display(),
            ids.len() - kept.len(),
            ids.len(),
            kept.len()
        ));
    }
    kept
}
