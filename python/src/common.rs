//! What every stage of the bindings shares: the imports, the error mapping, the GIL and panic
//! guards and the checked conversions of numpy inputs.

#![allow(unused_imports)]

pub(crate) use std::panic::{catch_unwind, AssertUnwindSafe};
pub(crate) use std::path::PathBuf;
pub(crate) use std::sync::{Arc, Mutex, OnceLock};

pub(crate) use numpy::ndarray::{Array2, Array3};
pub(crate) use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
pub(crate) use pyo3::create_exception;
pub(crate) use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
pub(crate) use pyo3::prelude::*;

pub(crate) use relocbench::dataset::Selection;
pub(crate) use relocbench::dataset::{Dataset, ParseOptions, Predictions, Split};
pub(crate) use relocbench::eval::{DepthMode, EvalOptions, Evaluation, Report};
pub(crate) use relocbench::glam::{DMat4, Vec2, Vec3};
pub(crate) use relocbench::measures::{
    self, Change, DcreBackend, DcreMapper, DcreOptions, DcreScorer, DepthSource, PoseNovelty, ReduceStrategy,
    VarianceOfLaplacian,
};
pub(crate) use relocbench::progress::Progress;
pub(crate) use relocbench::stats::{Statistics, StatsOptions, StatsRow};
pub(crate) use relocbench::synth::{SimKind, SynthConfig, SynthSize};
pub(crate) use relocbench::{
    ColorImage, DepthImage, Error, Gpu, GpuModel, GpuOptions, Image, Intrinsics, Model, Pose, RenderOptions,
    Renderer, Targets,
};

create_exception!(
    _relocbench,
    RelocbenchError,
    PyRuntimeError,
    "A failure of the machine or the device (no GPU adapter, a GPU error, a request beyond a device limit), or an internal error."
);

/// The crate's error as the Python exception a user expects, with the crate's message (path, line).
pub(crate) fn to_py(e: Error) -> PyErr {
    let msg = e.to_string();
    match &e {
        Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(msg)
        }
        Error::Io { .. } | Error::Output { .. } => PyOSError::new_err(msg),
        Error::Parse { .. } | Error::Invalid { .. } => PyValueError::new_err(msg),
        _ => RelocbenchError::new_err(msg),
    }
}

/// Runs `f` without the GIL and with panics caught.
pub(crate) fn run<T: Send, F: FnOnce() -> relocbench::Result<T> + Send>(py: Python<'_>, f: F) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f))).map_err(panic_err)?.map_err(to_py)
}

/// Runs `f` with panics caught (short work that keeps the GIL).
pub(crate) fn guard<T, F: FnOnce() -> PyResult<T>>(f: F) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(panic_err)?
}

pub(crate) fn panic_err(p: Box<dyn std::any::Any + Send>) -> PyErr {
    let what = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    RelocbenchError::new_err(format!("internal error in relocbench (please report): {what}"))
}

pub(crate) fn value_err(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// `(fx, fy, cx, cy, width, height)` → checked intrinsics.
pub(crate) type KTuple = (f64, f64, f64, f64, u32, u32);

pub(crate) fn intrinsics(k: KTuple) -> PyResult<Intrinsics> {
    Intrinsics::new(k.0, k.1, k.2, k.3, k.4, k.5).checked().map_err(|m| value_err(format!("intrinsics: {m}")))
}

/// Row-major 4×4 → pose; the Python side has checked finiteness and the last row.
pub(crate) fn pose_of(rows: &[f64]) -> PyResult<Pose> {
    if rows.len() != 16 || rows.iter().any(|v| !v.is_finite()) {
        return Err(value_err("pose: expected 16 finite numbers"));
    }
    let m: [f64; 16] = rows.try_into().expect("16");
    let p = Pose::new(DMat4::from_cols_array(&m).transpose());
    if !p.is_valid() {
        return Err(value_err("pose: the matrix is not invertible"));
    }
    Ok(p)
}

pub(crate) fn poses_of(a: &PyReadonlyArray3<f64>) -> PyResult<Vec<Pose>> {
    let shape = a.shape();
    if shape[1] != 4 || shape[2] != 4 {
        return Err(value_err(format!("poses: expected shape (N, 4, 4), got {shape:?}")));
    }
    let s = a.as_slice().map_err(|_| value_err("poses: array must be C-contiguous"))?;
    s.chunks_exact(16)
        .enumerate()
        .map(|(i, c)| pose_of(c).map_err(|e| value_err(format!("pose {i}: {e}"))))
        .collect()
}

pub(crate) fn pose1(a: &PyReadonlyArray2<f64>) -> PyResult<Pose> {
    if a.shape() != [4, 4] {
        return Err(value_err(format!("pose: expected shape (4, 4), got {:?}", a.shape())));
    }
    pose_of(a.as_slice().map_err(|_| value_err("pose: array must be C-contiguous"))?)
}

pub(crate) fn depth_of(a: &PyReadonlyArray2<f32>) -> PyResult<DepthImage> {
    let (h, w) = (a.shape()[0], a.shape()[1]);
    let data = a.as_slice().map_err(|_| value_err("depth: array must be C-contiguous"))?.to_vec();
    if data.iter().any(|v| !v.is_finite()) {
        return Err(value_err("depth: contains non-finite values (use 0 for no depth)"));
    }
    Ok(Image::from_vec(w as u32, h as u32, data))
}

pub(crate) fn check_depth_size(d: &DepthImage, k: &Intrinsics) -> PyResult<()> {
    if (d.width, d.height) != (k.width, k.height) {
        return Err(value_err(format!(
            "depth is {}×{} (W×H) but the intrinsics are for {}×{}",
            d.width, d.height, k.width, k.height
        )));
    }
    Ok(())
}

pub(crate) fn color_of(a: &PyReadonlyArray3<u8>) -> PyResult<ColorImage> {
    let s = a.shape();
    if s[2] != 4 {
        return Err(value_err(format!("colour: expected shape (H, W, 4) uint8, got {s:?}")));
    }
    let data = a.as_slice().map_err(|_| value_err("colour: array must be C-contiguous"))?;
    Ok(Image::from_vec(
        s[1] as u32,
        s[0] as u32,
        data.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect(),
    ))
}

pub(crate) fn backend_of(name: &str, gpu: Option<&Gpu>) -> PyResult<DcreBackend> {
    Ok(match name {
        "auto" => gpu.map_or(DcreBackend::Fast, DcreBackend::auto),
        "reference" => DcreBackend::Reference,
        "fast" => DcreBackend::Fast,
        "gpu" => DcreBackend::Gpu,
        other => {
            return Err(value_err(format!(
                "backend {other:?}: expected 'auto', 'reference', 'fast' or 'gpu'"
            )))
        }
    })
}
