//! Shared CLI pieces: exit codes, failure classes, progress bars.

use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Why a command failed, and so which exit code it returns.
#[derive(Debug)]
pub enum Failure {
    /// Bad arguments or unusable input files: exit code 2.
    Input(String),
    /// The evaluation or the machine failed: exit code 1.
    Runtime(String),
}

impl Failure {
    pub fn code(&self) -> i32 {
        match self {
            Failure::Input(_) => 2,
            Failure::Runtime(_) => 1,
        }
    }
    pub fn message(&self) -> &str {
        match self {
            Failure::Input(m) | Failure::Runtime(m) => m,
        }
    }
}

pub type CliResult<T = ()> = Result<T, Failure>;

/// Classifies a library error by who is at fault ([`relocbench::Error::is_input`]): the input
/// files (exit 2), or the outputs, the machine or the GPU (exit 1).
pub fn classify(e: relocbench::Error) -> Failure {
    if e.is_input() {
        Failure::Input(e.to_string())
    } else {
        Failure::Runtime(e.to_string())
    }
}

/// The GPU options of every command: `RELOCBENCH_ADAPTER=cpu` asks for the CPU (software)
/// adapter, anything else for the default choice.
pub fn gpu_options() -> relocbench::GpuOptions {
    match std::env::var("RELOCBENCH_ADAPTER").as_deref() {
        Ok("cpu") => relocbench::GpuOptions::cpu(),
        _ => relocbench::GpuOptions::default(),
    }
}

/// Worker threads of `eval`: twice the available cores (a frame's task waits on its depth PNG
/// when the page cache is cold; the figure measured best, see BENCHMARKS.md).
pub fn eval_threads() -> usize {
    2 * std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Shorthand: an input error (exit 2).
pub fn input<T>(r: relocbench::Result<T>) -> CliResult<T> {
    r.map_err(|e| Failure::Input(e.to_string()))
}

/// Shorthand: a runtime error (exit 1), unless the library says the input is at fault.
pub fn runtime<T>(r: relocbench::Result<T>) -> CliResult<T> {
    r.map_err(classify)
}

/// Output helpers honouring `--quiet`.
#[derive(Debug)]
pub struct Ui {
    pub quiet: bool,
    bar: Mutex<Option<ProgressBar>>,
}

impl Ui {
    pub fn new(quiet: bool) -> Self {
        Ui { quiet, bar: Mutex::new(None) }
    }

    /// A status line on stderr (suppressed by `--quiet`).
    pub fn note(&self, msg: impl AsRef<str>) {
        if !self.quiet {
            match self.bar.lock().unwrap().as_ref() {
                Some(b) => b.println(msg.as_ref()),
                None => eprintln!("{}", msg.as_ref()),
            }
        }
    }

    /// A warning on stderr (always shown).
    pub fn warn(&self, msg: impl AsRef<str>) {
        eprintln!("warning: {}", msg.as_ref());
    }
}

impl Ui {
    /// Moves the current bar to `n`.
    pub fn set_position(&self, n: u64) {
        if let Some(b) = self.bar.lock().unwrap().as_ref() {
            b.set_position(n);
        }
    }
}

impl relocbench::eval::Progress for Ui {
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
        *self.bar.lock().unwrap() = Some(bar);
    }
    fn advance(&self, n: u64) {
        if let Some(b) = self.bar.lock().unwrap().as_ref() {
            b.inc(n);
        }
    }
    fn finish(&self) {
        if let Some(b) = self.bar.lock().unwrap().take() {
            b.finish_and_clear();
        }
    }
}
