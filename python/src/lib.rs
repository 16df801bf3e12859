//! The native half of the `relocbench` Python package (`relocbench._relocbench`).
//!
//! Thin bindings over the crate's public API. The Python half (`python/relocbench/*.py`) checks
//! shapes, dtypes and finiteness and converts to the exact dtypes these functions take; every
//! function here checks again what it relies on, so no input reaches a panic. Work that can take
//! long runs with the GIL released (`Python::detach`) and inside `catch_unwind`, so a panic left in
//! the library becomes a `RelocbenchError`, never a `PanicException`.

mod common;
mod gpu;
mod logging;
mod measures;
mod model;
mod pipeline;
mod protocols;
mod render;

use common::*;
use gpu::*;
use logging::*;
use measures::*;
use model::*;
use pipeline::*;
use protocols::*;
use render::*;

#[pymodule]
fn _relocbench(m: &Bound<'_, PyModule>) -> PyResult<()> {
    static LOGGER: StderrLogger = StderrLogger;
    if log::set_logger(&LOGGER).is_ok() {
        log::set_max_level(log::LevelFilter::Warn);
    }
    m.add("RelocbenchError", m.py().get_type::<RelocbenchError>())?;
    m.add_class::<PyGpu>()?;
    m.add_class::<PyModel>()?;
    m.add_class::<PyRenderer>()?;
    m.add_class::<PyScene>()?;
    m.add_class::<PyReport>()?;
    for f in [
        wrap_pyfunction!(dcre_batch, m)?,
        wrap_pyfunction!(dcre_many, m)?,
        wrap_pyfunction!(dcre_map, m)?,
        wrap_pyfunction!(pose_errors, m)?,
        wrap_pyfunction!(change_measures, m)?,
        wrap_pyfunction!(variance_of_laplacian, m)?,
        wrap_pyfunction!(context_volume, m)?,
        wrap_pyfunction!(pose_novelty, m)?,
        wrap_pyfunction!(evaluate, m)?,
        wrap_pyfunction!(statistics, m)?,
        wrap_pyfunction!(read_stats, m)?,
        wrap_pyfunction!(synth_generate, m)?,
        wrap_pyfunction!(synth_room_model, m)?,
        wrap_pyfunction!(synth_simulate, m)?,
        wrap_pyfunction!(relocalize, m)?,
        wrap_pyfunction!(read_poses, m)?,
        wrap_pyfunction!(score_protocols, m)?,
        wrap_pyfunction!(set_log_level, m)?,
    ] {
        m.add_function(f)?;
    }
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
