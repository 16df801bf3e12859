//! Shared CLI pieces: exit codes, failure classes, the warning logger, progress bars, dataset
//! problems, output checks.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use relocbench::dataset::Dataset;

/// Why a command failed, and so which exit code it returns.
#[derive(Debug)]
pub(crate) enum Failure {
    /// Bad arguments or unusable input files: exit code 2.
    Input(String),
    /// An output that cannot be written, the machine or the GPU: exit code 1.
    Runtime(String),
}

impl Failure {
    pub(crate) fn code(&self) -> u8 {
        match self {
            Failure::Input(_) => 2,
            Failure::Runtime(_) => 1,
        }
    }
    pub(crate) fn message(&self) -> &str {
        match self {
            Failure::Input(m) | Failure::Runtime(m) => m,
        }
    }
}

pub(crate) type CliResult<T = ()> = Result<T, Failure>;

/// A library result as a CLI result, classified by who is at fault
/// ([`relocbench::Error::is_input`]): the input files (exit 2), or the outputs, the machine or the
/// GPU (exit 1).
pub(crate) fn lib<T>(r: relocbench::Result<T>) -> CliResult<T> {
    r.map_err(|e| if e.is_input() { Failure::Input(e.to_string()) } else { Failure::Runtime(e.to_string()) })
}

/// A library call that only writes outputs (nothing it reads is the user's input): every failure,
/// an [`relocbench::Error::Io`] from a writer included, exits 1.
pub(crate) fn writing<T>(r: relocbench::Result<T>) -> CliResult<T> {
    r.map_err(|e| Failure::Runtime(e.to_string()))
}

/// Checks, before any long work, that `path` can be written as a file (exit 1 when not): it is not
/// a folder, and its folder exists (or is created) and accepts a new file. Probing where the user
/// said to write is the CLI's policy; the library's writers are atomic and report
/// [`relocbench::Error::Output`] themselves.
pub(crate) fn check_out_file(path: &Path) -> CliResult {
    if path.is_dir() {
        return Err(output_failure(path, std::io::Error::other("is a directory, not a file")));
    }
    check_out_dir(path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")))
}

/// Checks, before any long work, that `dir` is or can be made a folder that accepts files (exit 1
/// when not), with a probe file written and removed.
pub(crate) fn check_out_dir(dir: &Path) -> CliResult {
    if dir.exists() && !dir.is_dir() {
        return Err(output_failure(dir, std::io::Error::other("exists and is not a folder")));
    }
    std::fs::create_dir_all(dir).map_err(|e| output_failure(dir, e))?;
    let probe = dir.join(format!(".probe.tmp-{}", std::process::id()));
    std::fs::File::create(&probe).map_err(|e| output_failure(dir, e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// The library's wording of an output that cannot be written ([`relocbench::Error::Output`]),
/// exit 1.
fn output_failure(path: &Path, source: std::io::Error) -> Failure {
    Failure::Runtime(relocbench::Error::Output { path: path.to_path_buf(), source }.to_string())
}

/// The GPU options of every command: the library's defaults with the adapter preference
/// `RELOCBENCH_ADAPTER` names (parsed by `AdapterPreference`'s `FromStr`; unset or unknown values
/// keep the default). The CLI reads the environment; the library never does.
pub(crate) fn gpu_options() -> relocbench::GpuOptions {
    let preference =
        std::env::var("RELOCBENCH_ADAPTER").ok().and_then(|v| v.parse().ok()).unwrap_or_default();
    relocbench::GpuOptions { preference, ..Default::default() }
}

/// Worker threads of `eval`: twice the available cores (a frame's task waits on its depth PNG
/// when the page cache is cold; the figure measured best, see BENCHMARKS.md).
pub(crate) fn eval_threads() -> usize {
    2 * std::thread::available_parallelism().map_or(1, |n| n.get())
}

// ---------------------------------------------------------------------------------------------
// stderr: one place that prints, around the progress bar

/// The progress bar being drawn, if any: every line printed on stderr goes through
/// [`eprint_line`], which hides the bar while it prints.
static BAR: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// Prints one line on stderr without tearing the progress bar, made safe for a terminal
/// ([`super::text::shown`]).
pub(crate) fn eprint_line(line: &str) {
    let line = &super::text::shown(line);
    let bar = BAR.lock().unwrap_or_else(|e| e.into_inner()).clone();
    match bar {
        Some(b) => b.suspend(|| eprintln!("{line}")),
        None => eprintln!("{line}"),
    }
}

/// The `log` logger of the binary: every warning and error the library raises
/// (`log::warn!`/`log::error!` with a `relocbench` target) is printed on stderr as
/// `warning: …`, always (`--quiet` hides progress, never warnings). Messages of the
/// dependencies (wgpu, naga, …) are left out.
struct WarningLogger;

impl log::Log for WarningLogger {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::Level::Warn && metadata.target().starts_with("relocbench")
    }
    fn log(&self, record: &log::Record) {
        if self.enabled(record.metadata()) {
            eprint_line(&format!("warning: {}", record.args()));
        }
    }
    fn flush(&self) {}
}

/// Installs [`WarningLogger`] (once, at the start of `main`).
pub(crate) fn install_logger() {
    static LOGGER: WarningLogger = WarningLogger;
    if log::set_logger(&LOGGER).is_ok() {
        log::set_max_level(log::LevelFilter::Warn);
    }
}

/// Output helpers honouring `--quiet`.
#[derive(Debug)]
pub(crate) struct Ui {
    quiet: bool,
}

impl Ui {
    pub(crate) fn new(quiet: bool) -> Self {
        Ui { quiet }
    }

    /// A status line on stderr (suppressed by `--quiet`).
    pub(crate) fn note(&self, msg: impl AsRef<str>) {
        if !self.quiet {
            eprint_line(msg.as_ref());
        }
    }

    /// A warning on stderr (always shown).
    pub(crate) fn warn(&self, msg: impl AsRef<str>) {
        eprint_line(&format!("warning: {}", msg.as_ref()));
    }

    /// Moves the current bar to `n`.
    pub(crate) fn set_position(&self, n: u64) {
        if let Some(b) = BAR.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
            b.set_position(n);
        }
    }

    /// Warns about the problems of `data` that concern the sequences a command needs (`needed`)
    /// or no sequence in particular, and summarises the problems of the other sequences in one
    /// line (case 15: a partial download must not drown the run in warnings about sequences it
    /// never reads).
    pub(crate) fn dataset_problems(&self, data: &Dataset, needed: &[&str]) {
        let needed: BTreeSet<&str> = needed.iter().copied().collect();
        let mut others = 0usize;
        let mut other_seqs = BTreeSet::new();
        for p in data.problems() {
            match p.sequence.as_deref() {
                Some(seq) if !needed.contains(seq) => {
                    others += 1;
                    other_seqs.insert(seq);
                }
                _ => self.warn(format!("dataset: {p}")),
            }
        }
        if others > 0 {
            let names: Vec<&str> = other_seqs.into_iter().collect();
            let list = if names.len() <= 3 {
                names.join(", ")
            } else {
                format!("{}, … {} sequences in all", names[..2].join(", "), names.len())
            };
            self.warn(format!("dataset: {others} problem(s) in sequences this run does not use ({list})"));
        }
    }
}

impl relocbench::progress::Progress for Ui {
    fn start(&self, stage: &str, total: u64) {
        let bar = if self.quiet {
            ProgressBar::hidden()
        } else {
            let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} ({per_sec}, eta {eta})")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            b.set_message(stage.to_string());
            b
        };
        *BAR.lock().unwrap_or_else(|e| e.into_inner()) = Some(bar);
    }
    fn advance(&self, n: u64) {
        if let Some(b) = BAR.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
            b.inc(n);
        }
    }
    fn finish(&self) {
        let bar = BAR.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(b) = bar {
            b.finish_and_clear();
        }
    }
}

/// Points `XDG_RUNTIME_DIR` at the system's temporary folder when it is unset or not absolute,
/// so that the Vulkan loader's window-system probe (libwayland, through Mesa's device-select
/// layer) does not print `XDG_RUNTIME_DIR is invalid or not set` on every GPU start: it only
/// needs an absolute path and finds no display socket there. No folder is made, so nothing is left
/// behind, whatever ends the process (SIGKILL included). The library changes nothing
/// process-wide. Must run first in `main`, while the process has one thread.
pub(crate) fn set_runtime_dir() {
    let set = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|v| std::path::Path::new(&v).is_absolute());
    if !set {
        // Single-threaded here: no other thread reads the environment.
        std::env::set_var("XDG_RUNTIME_DIR", std::env::temp_dir());
    }
}

/// The split called `name` for the flag `flag` (`--split`, `--splits`): `train`, `val` or `test`,
/// else an input error naming the flag and the value.
pub(crate) fn split_named(flag: &str, name: &str) -> CliResult<relocbench::dataset::Split> {
    use relocbench::dataset::Split;
    match name {
        "train" => Ok(Split::Train),
        "val" => Ok(Split::Val),
        "test" => Ok(Split::Test),
        other => Err(Failure::Input(format!("{flag}: unknown split {other:?} (train, val, test)"))),
    }
}
