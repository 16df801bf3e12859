//! Logging: the crate's warnings reach the user on stderr.

use crate::common::*;

pub(crate) struct StderrLogger;

impl log::Log for StderrLogger {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.target().starts_with("relocbench") && m.level() <= log::max_level()
    }
    fn log(&self, r: &log::Record) {
        if self.enabled(r.metadata()) {
            eprintln!("relocbench: {}: {}", r.level().as_str().to_lowercase(), r.args());
        }
    }
    fn flush(&self) {}
}

/// Sets which crate messages reach stderr: "off", "error", "warn" (default), "info", "debug".
#[pyfunction]
pub(crate) fn set_log_level(level: &str) -> PyResult<()> {
    let l = match level {
        "off" => log::LevelFilter::Off,
        "error" => log::LevelFilter::Error,
        "warn" => log::LevelFilter::Warn,
        "info" => log::LevelFilter::Info,
        "debug" => log::LevelFilter::Debug,
        o => return Err(value_err(format!("level {o:?}: expected off, error, warn, info or debug"))),
    };
    log::set_max_level(l);
    Ok(())
}
