//! The native half of the `relocbench` Python package (`relocbench._relocbench`).
//!
//! Thin bindings over the crate's public API. The Python half (`python/relocbench/*.py`) checks
//! shapes, dtypes and finiteness and converts to the exact dtypes these functions take; every
//! function here checks again what it relies on, so no input reaches a panic. Work that can take
//! long runs with the GIL released (`Python::detach`) and inside `catch_unwind`, so a panic left in
//! the library becomes a `RelocbenchError`, never a `PanicException`.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};

use numpy::ndarray::{Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use relocbench::dataset::Selection;
use relocbench::dataset::{Dataset, ParseOptions, Predictions, Split};
use relocbench::eval::{DepthMode, EvalOptions, Evaluation, Report};
use relocbench::glam::{DMat4, Vec2, Vec3};
use relocbench::measures::{
    self, Change, DcreBackend, DcreMapper, DcreOptions, DcreScorer, DepthSource, PoseNovelty, ReduceStrategy,
    VarianceOfLaplacian,
};
use relocbench::progress::Progress;
use relocbench::stats::{Statistics, StatsOptions, StatsRow};
use relocbench::synth::{SimKind, SynthConfig, SynthSize};
use relocbench::{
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
fn to_py(e: Error) -> PyErr {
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
fn run<T: Send, F: FnOnce() -> relocbench::Result<T> + Send>(py: Python<'_>, f: F) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f))).map_err(panic_err)?.map_err(to_py)
}

/// Runs `f` with panics caught (short work that keeps the GIL).
fn guard<T, F: FnOnce() -> PyResult<T>>(f: F) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(panic_err)?
}

fn panic_err(p: Box<dyn std::any::Any + Send>) -> PyErr {
    let what = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    RelocbenchError::new_err(format!("internal error in relocbench (please report): {what}"))
}

fn value_err(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// `(fx, fy, cx, cy, width, height)` → checked intrinsics.
type KTuple = (f64, f64, f64, f64, u32, u32);

fn intrinsics(k: KTuple) -> PyResult<Intrinsics> {
    Intrinsics::new(k.0, k.1, k.2, k.3, k.4, k.5).checked().map_err(|m| value_err(format!("intrinsics: {m}")))
}

/// Row-major 4×4 → pose; the Python side has checked finiteness and the last row.
fn pose_of(rows: &[f64]) -> PyResult<Pose> {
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

fn poses_of(a: &PyReadonlyArray3<f64>) -> PyResult<Vec<Pose>> {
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

fn pose1(a: &PyReadonlyArray2<f64>) -> PyResult<Pose> {
    if a.shape() != [4, 4] {
        return Err(value_err(format!("pose: expected shape (4, 4), got {:?}", a.shape())));
    }
    pose_of(a.as_slice().map_err(|_| value_err("pose: array must be C-contiguous"))?)
}

fn depth_of(a: &PyReadonlyArray2<f32>) -> PyResult<DepthImage> {
    let (h, w) = (a.shape()[0], a.shape()[1]);
    let data = a.as_slice().map_err(|_| value_err("depth: array must be C-contiguous"))?.to_vec();
    if data.iter().any(|v| !v.is_finite()) {
        return Err(value_err("depth: contains non-finite values (use 0 for no depth)"));
    }
    Ok(Image::from_vec(w as u32, h as u32, data))
}

fn check_depth_size(d: &DepthImage, k: &Intrinsics) -> PyResult<()> {
    if (d.width, d.height) != (k.width, k.height) {
        return Err(value_err(format!(
            "depth is {}×{} (W×H) but the intrinsics are for {}×{}",
            d.width, d.height, k.width, k.height
        )));
    }
    Ok(())
}

fn color_of(a: &PyReadonlyArray3<u8>) -> PyResult<ColorImage> {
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

fn backend_of(name: &str, gpu: Option<&Gpu>) -> PyResult<DcreBackend> {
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

// ---------------------------------------------------------------------------------------------
// Gpu

/// A GPU device (or lavapipe, the software Vulkan driver).
#[pyclass(name = "Gpu", module = "relocbench._relocbench", frozen)]
struct PyGpu {
    gpu: Gpu,
}

/// The GPU options of `adapter="auto"`: the defaults with the preference `RELOCBENCH_ADAPTER`
/// names, parsed as the CLI parses it (the library never reads the environment; this package,
/// a program like the CLI, does).
fn env_gpu_options() -> GpuOptions {
    let preference =
        std::env::var("RELOCBENCH_ADAPTER").ok().and_then(|v| v.parse().ok()).unwrap_or_default();
    GpuOptions { preference, ..Default::default() }
}

#[pymethods]
impl PyGpu {
    #[new]
    #[pyo3(signature = (adapter = "auto"))]
    fn new(py: Python<'_>, adapter: &str) -> PyResult<Self> {
        let options = match adapter {
            "auto" => env_gpu_options(),
            "gpu" => GpuOptions::default(),
            "cpu" => GpuOptions::cpu(),
            other => return Err(value_err(format!("adapter {other:?}: expected 'auto', 'gpu' or 'cpu'"))),
        };
        Ok(PyGpu { gpu: run(py, || Gpu::new(&options))? })
    }

    #[getter]
    fn name(&self) -> String {
        self.gpu.info.name.clone()
    }

    #[getter]
    fn kind(&self) -> &'static str {
        use relocbench::wgpu::DeviceType::*;
        match self.gpu.info.device_type {
            DiscreteGpu => "discrete-gpu",
            IntegratedGpu => "integrated-gpu",
            VirtualGpu => "virtual-gpu",
            Cpu => "cpu",
            Other => "other",
        }
    }

    #[getter]
    fn backend(&self) -> String {
        format!("{:?}", self.gpu.info.backend).to_lowercase()
    }

    #[getter]
    fn driver(&self) -> String {
        format!("{} {}", self.gpu.info.driver, self.gpu.info.driver_info).trim().to_string()
    }

    #[getter]
    fn is_cpu(&self) -> bool {
        self.gpu.is_cpu()
    }

    fn __repr__(&self) -> String {
        format!("Gpu({:?}, kind={:?}, backend={:?})", self.name(), self.kind(), self.backend())
    }
}

// ---------------------------------------------------------------------------------------------
// Model

/// A triangle mesh on the CPU.
#[pyclass(name = "Model", module = "relocbench._relocbench", frozen)]
struct PyModel {
    model: Arc<Model>,
}

#[pymethods]
impl PyModel {
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<(Self, Vec<String>)> {
        let (model, warnings) = run(py, || Model::load_with_report(&path))?;
        Ok((PyModel { model: Arc::new(model) }, warnings.iter().map(|w| w.to_string()).collect()))
    }

    #[staticmethod]
    #[pyo3(signature = (vertices, faces, uv=None, texture=None, colors=None, instance_ids=None, name="arrays".to_string()))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        vertices: PyReadonlyArray2<f32>,
        faces: PyReadonlyArray2<u32>,
        uv: Option<PyReadonlyArray2<f32>>,
        texture: Option<PyReadonlyArray3<u8>>,
        colors: Option<PyReadonlyArray2<u8>>,
        instance_ids: Option<PyReadonlyArray1<u32>>,
        name: String,
    ) -> PyResult<Self> {
        guard(|| {
            let contig = |what: &str| value_err(format!("{what}: array must be C-contiguous"));
            if vertices.shape()[1] != 3 || faces.shape()[1] != 3 {
                return Err(value_err("vertices and faces must have shape (N, 3) and (M, 3)"));
            }
            let v = vertices.as_slice().map_err(|_| contig("vertices"))?;
            let f = faces.as_slice().map_err(|_| contig("faces"))?;
            let mut m = Model { name, ..Default::default() };
            m.positions = v.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
            m.triangles = f.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
            if let Some(uv) = &uv {
                if uv.shape()[1] != 2 {
                    return Err(value_err("uv must have shape (N, 2)"));
                }
                m.uvs = Some(
                    uv.as_slice()
                        .map_err(|_| contig("uv"))?
                        .chunks_exact(2)
                        .map(|c| Vec2::new(c[0], c[1]))
                        .collect(),
                );
            }
            if let Some(t) = &texture {
                m.texture = Some(color_of(t)?);
            }
            if let Some(c) = &colors {
                if c.shape()[1] != 4 {
                    return Err(value_err("colors must have shape (N, 4) uint8"));
                }
                m.colors = Some(
                    c.as_slice()
                        .map_err(|_| contig("colors"))?
                        .chunks_exact(4)
                        .map(|c| [c[0], c[1], c[2], c[3]])
                        .collect(),
                );
            }
            if let Some(ids) = &instance_ids {
                m.instance_ids = Some(ids.as_slice().map_err(|_| contig("instance_ids"))?.to_vec());
            }
            if m.uvs.is_some() != m.texture.is_some() {
                return Err(value_err("uv and texture go together: give both or neither"));
            }
            m.validate().map_err(to_py)?;
            Ok(PyModel { model: Arc::new(m) })
        })
    }

    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }

    #[getter]
    fn vertex_count(&self) -> usize {
        self.model.positions.len()
    }

    #[getter]
    fn triangle_count(&self) -> usize {
        self.model.triangles.len()
    }

    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let n = self.model.positions.len();
        let flat: Vec<f32> = self.model.positions.iter().flat_map(|p| p.to_array()).collect();
        Array2::from_shape_vec((n, 3), flat).expect("n×3").into_pyarray(py)
    }

    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<u32>> {
        let n = self.model.triangles.len();
        let flat: Vec<u32> = self.model.triangles.iter().flatten().copied().collect();
        Array2::from_shape_vec((n, 3), flat).expect("n×3").into_pyarray(py)
    }

    #[getter]
    fn uv<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f32>>> {
        self.model.uvs.as_ref().map(|u| {
            let flat: Vec<f32> = u.iter().flat_map(|p| p.to_array()).collect();
            Array2::from_shape_vec((u.len(), 2), flat).expect("n×2").into_pyarray(py)
        })
    }

    #[getter]
    fn texture<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray3<u8>>> {
        self.model.texture.as_ref().map(|t| color_array(py, t))
    }

    #[getter]
    fn colors<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<u8>>> {
        self.model.colors.as_ref().map(|c| {
            let flat: Vec<u8> = c.iter().flatten().copied().collect();
            Array2::from_shape_vec((c.len(), 4), flat).expect("n×4").into_pyarray(py)
        })
    }

    #[getter]
    fn instance_ids<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<u32>>> {
        self.model.instance_ids.as_ref().map(|ids| PyArray1::from_slice(py, ids))
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({:?}, {} vertices, {} triangles, textured={}, instance_ids={})",
            self.model.name,
            self.model.positions.len(),
            self.model.triangles.len(),
            self.model.texture.is_some(),
            self.model.instance_ids.is_some()
        )
    }
}

fn color_array<'py>(py: Python<'py>, t: &ColorImage) -> Bound<'py, PyArray3<u8>> {
    let flat: Vec<u8> = t.data.iter().flatten().copied().collect();
    Array3::from_shape_vec((t.height as usize, t.width as usize, 4), flat).expect("h×w×4").into_pyarray(py)
}

// ---------------------------------------------------------------------------------------------
// Renderer and uploaded scenes

/// Renders uploaded models.
#[pyclass(name = "Renderer", module = "relocbench._relocbench", frozen)]
struct PyRenderer {
    inner: Arc<RendererInner>,
}

struct RendererInner {
    gpu: Gpu,
    renderer: Renderer,
    change: OnceLock<Change>,
}

/// A model uploaded to the GPU of a renderer.
#[pyclass(name = "Scene", module = "relocbench._relocbench", frozen)]
struct PyScene {
    inner: Arc<RendererInner>,
    model: Arc<GpuModel>,
}

#[pymethods]
impl PyRenderer {
    #[new]
    #[pyo3(signature = (gpu, near = 0.05, far = 100.0))]
    fn new(py: Python<'_>, gpu: &PyGpu, near: f32, far: f32) -> PyResult<Self> {
        if !(near.is_finite() && far.is_finite() && near > 0.0 && far > near) {
            return Err(value_err(format!("near/far: need 0 < near < far, finite (got {near}, {far})")));
        }
        let gpu = gpu.gpu.clone();
        let renderer =
            run(py, || Ok(Renderer::new(&gpu, RenderOptions { near, far, ..Default::default() })))?;
        Ok(PyRenderer { inner: Arc::new(RendererInner { gpu, renderer, change: OnceLock::new() }) })
    }

    fn upload(&self, py: Python<'_>, model: &PyModel) -> PyResult<PyScene> {
        let m = model.model.clone();
        let inner = self.inner.clone();
        let gm = run(py, move || inner.renderer.upload(&m))?;
        Ok(PyScene { inner: self.inner.clone(), model: Arc::new(gm) })
    }
}

type Rendered<'py> = (
    Option<Bound<'py, numpy::PyArrayDyn<u8>>>,
    Option<Bound<'py, numpy::PyArrayDyn<f32>>>,
    Option<Bound<'py, numpy::PyArrayDyn<u32>>>,
);

/// Frames rendered per submission in `render_many` (bounds the GPU memory held at once).
const BATCH: usize = 8;

#[pymethods]
impl PyScene {
    #[getter]
    fn triangle_count(&self) -> usize {
        self.model.triangle_count()
    }

    /// Renders N poses; arrays have a leading N axis when `batched`.
    #[pyo3(signature = (poses, k, color, depth, ids, batched))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray3<f64>,
        k: KTuple,
        color: bool,
        depth: bool,
        ids: bool,
        batched: bool,
    ) -> PyResult<Rendered<'py>> {
        let k = intrinsics(k)?;
        let poses = poses_of(&poses)?;
        if !batched && poses.len() != 1 {
            return Err(value_err("render takes one pose"));
        }
        let targets = Targets { color, depth, ids };
        if !(color || depth || ids) {
            return Err(value_err("targets: request at least one of 'color', 'depth', 'ids'"));
        }
        let inner = self.inner.clone();
        let model = self.model.clone();
        let n = poses.len();
        let (cbuf, dbuf, ibuf) = run(py, move || {
            let px = k.width as usize * k.height as usize;
            let mut c: Vec<u8> = Vec::with_capacity(if color { n * px * 4 } else { 0 });
            let mut d: Vec<f32> = Vec::with_capacity(if depth { n * px } else { 0 });
            let mut i: Vec<u32> = Vec::with_capacity(if ids { n * px } else { 0 });
            let r = &inner.renderer;
            if n == 1 {
                let img = r.render_images(&model, &poses[0], &k, targets)?;
                push_images(img, &mut c, &mut d, &mut i);
            } else {
                for chunk in poses.chunks(BATCH) {
                    let frames = r.render_batch(&model, chunk, &k, targets)?;
                    for img in r.read_batch(&frames)? {
                        push_images(img, &mut c, &mut d, &mut i);
                    }
                }
            }
            Ok((c, d, i))
        })?;
        let (h, w) = (k.height as usize, k.width as usize);
        let shape = |extra: Option<usize>| -> Vec<usize> {
            let mut s = if batched { vec![n, h, w] } else { vec![h, w] };
            s.extend(extra);
            s
        };
        let dyn_arr = |v, s: Vec<usize>| numpy::ndarray::ArrayD::from_shape_vec(s, v).expect("size");
        Ok((
            color.then(|| dyn_arr(cbuf, shape(Some(4))).into_pyarray(py)),
            depth.then(|| {
                numpy::ndarray::ArrayD::from_shape_vec(shape(None), dbuf).expect("size").into_pyarray(py)
            }),
            ids.then(|| {
                numpy::ndarray::ArrayD::from_shape_vec(shape(None), ibuf).expect("size").into_pyarray(py)
            }),
        ))
    }

    fn __repr__(&self) -> String {
        format!("Scene({} triangles on {})", self.model.triangle_count(), self.inner.gpu.info.name)
    }
}

fn push_images(img: relocbench::FrameImages, c: &mut Vec<u8>, d: &mut Vec<f32>, i: &mut Vec<u32>) {
    if let Some(x) = img.color {
        c.extend(x.data.iter().flatten());
    }
    if let Some(x) = img.depth {
        d.extend(&x.data);
    }
    if let Some(x) = img.ids {
        i.extend(&x.data);
    }
}

// ---------------------------------------------------------------------------------------------
// Measures

/// DCRE of each depth `depths[i]` (rendered at `gts[i]`) with `preds[i]`; NaN where undefined.
#[pyfunction]
#[pyo3(signature = (depths, k, gts, preds, backend, gpu=None, strict=false))]
#[allow(clippy::too_many_arguments)]
fn dcre_batch<'py>(
    py: Python<'py>,
    depths: PyReadonlyArray3<f32>,
    k: KTuple,
    gts: PyReadonlyArray3<f64>,
    preds: PyReadonlyArray3<f64>,
    backend: &str,
    gpu: Option<&PyGpu>,
    strict: bool,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let k = intrinsics(k)?;
    let (gts, preds) = (poses_of(&gts)?, poses_of(&preds)?);
    let s = depths.shape();
    if s[0] != gts.len() || s[0] != preds.len() {
        return Err(value_err(format!(
            "{} depths, {} ground-truth poses, {} predictions: need one each",
            s[0],
            gts.len(),
            preds.len()
        )));
    }
    if (s[2] as u32, s[1] as u32) != (k.width, k.height) {
        return Err(value_err(format!(
            "depth is {}×{} (W×H) but the intrinsics are for {}×{}",
            s[2], s[1], k.width, k.height
        )));
    }
    let data = depths.as_slice().map_err(|_| value_err("depths: array must be C-contiguous"))?;
    if data.iter().any(|v| !v.is_finite()) {
        return Err(value_err("depth: contains non-finite values (use 0 for no depth)"));
    }
    let px = s[1] * s[2];
    let images: Vec<DepthImage> =
        data.chunks_exact(px.max(1)).map(|c| Image::from_vec(k.width, k.height, c.to_vec())).collect();
    let gpu = gpu.map(|g| g.gpu.clone());
    let backend = backend_of(backend, gpu.as_ref())?;
    let out = run(py, move || {
        let scorer =
            DcreScorer::new(gpu.as_ref(), backend, DcreOptions { strict, strategy: ReduceStrategy::Auto })?;
        let mut out = Vec::with_capacity(images.len());
        for ((d, gt), pred) in images.iter().zip(&gts).zip(&preds) {
            out.push(
                scorer.score(DepthSource::Image(d), &k, gt, std::slice::from_ref(pred))?[0]
                    .unwrap_or(f64::NAN),
            );
        }
        Ok(out)
    })?;
    Ok(PyArray1::from_vec(py, out))
}

/// The checked inputs of a one-depth DCRE call: the depth, intrinsics of its size, the GPU and
/// the backend.
fn dcre_inputs(
    depth: &PyReadonlyArray2<f32>,
    k: KTuple,
    gpu: Option<&PyGpu>,
    backend: &str,
) -> PyResult<(DepthImage, Intrinsics, Option<Gpu>, DcreBackend)> {
    let k = intrinsics(k)?;
    let d = depth_of(depth)?;
    check_depth_size(&d, &k)?;
    let gpu = gpu.map(|g| g.gpu.clone());
    let backend = backend_of(backend, gpu.as_ref())?;
    Ok((d, k, gpu, backend))
}

/// DCRE of one depth (rendered at `gt`) with each of `preds`; NaN where undefined.
#[pyfunction]
#[pyo3(signature = (depth, k, gt, preds, backend, gpu=None, strict=false))]
#[allow(clippy::too_many_arguments)]
fn dcre_many<'py>(
    py: Python<'py>,
    depth: PyReadonlyArray2<f32>,
    k: KTuple,
    gt: PyReadonlyArray2<f64>,
    preds: PyReadonlyArray3<f64>,
    backend: &str,
    gpu: Option<&PyGpu>,
    strict: bool,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (d, k, gpu, backend) = dcre_inputs(&depth, k, gpu, backend)?;
    let (gt, preds) = (pose1(&gt)?, poses_of(&preds)?);
    let out = run(py, move || {
        let scorer =
            DcreScorer::new(gpu.as_ref(), backend, DcreOptions { strict, strategy: ReduceStrategy::Auto })?;
        Ok(scorer
            .score(DepthSource::Image(&d), &k, &gt, &preds)?
            .into_iter()
            .map(|v| v.unwrap_or(f64::NAN))
            .collect::<Vec<_>>())
    })?;
    Ok(PyArray1::from_vec(py, out))
}

/// The per-pixel DCRE map of one prediction (docs/report.md): `(H, W)` float32, each pixel's
/// normalised reprojection error (the summand of DCRE), NaN where the depth is 0. Its mean over the
/// non-NaN pixels is the DCRE.
#[pyfunction]
#[pyo3(signature = (depth, k, gt, pred, backend, gpu=None, strict=false))]
#[allow(clippy::too_many_arguments)]
fn dcre_map<'py>(
    py: Python<'py>,
    depth: PyReadonlyArray2<f32>,
    k: KTuple,
    gt: PyReadonlyArray2<f64>,
    pred: PyReadonlyArray2<f64>,
    backend: &str,
    gpu: Option<&PyGpu>,
    strict: bool,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let (d, k, gpu, backend) = dcre_inputs(&depth, k, gpu, backend)?;
    let (gt, pred) = (pose1(&gt)?, pose1(&pred)?);
    let map = run(py, move || {
        let mapper =
            DcreMapper::new(gpu.as_ref(), backend, DcreOptions { strict, strategy: ReduceStrategy::Auto })?;
        mapper.map(&d, &k, &gt, &pred)
    })?;
    let (w, h) = (map.image.width as usize, map.image.height as usize);
    Ok(Array2::from_shape_vec((h, w), map.image.data).expect("h×w").into_pyarray(py))
}

/// Two f64 vectors.
type Pair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// `(Δt metres, Δθ degrees)` of each prediction against its ground truth.
#[pyfunction]
fn pose_errors<'py>(
    py: Python<'py>,
    gts: PyReadonlyArray3<f64>,
    preds: PyReadonlyArray3<f64>,
) -> PyResult<Pair<'py>> {
    guard(|| {
        let (gts, preds) = (poses_of(&gts)?, poses_of(&preds)?);
        if gts.len() != preds.len() {
            return Err(value_err(format!(
                "{} ground-truth poses but {} predictions",
                gts.len(),
                preds.len()
            )));
        }
        let (t, r): (Vec<f64>, Vec<f64>) = gts
            .iter()
            .zip(&preds)
            .map(|(g, p)| {
                let e = measures::pose_error(g, p);
                (e.translation_m, e.rotation_deg)
            })
            .unzip();
        Ok((PyArray1::from_vec(py, t), PyArray1::from_vec(py, r)))
    })
}

/// The change measures of two uploaded scenes at one pose: `(ρ_v, ζ_v, ζ_s | None, ζ_g mm | None)`.
#[pyfunction]
fn change_measures(
    py: Python<'_>,
    rescan: &PyScene,
    reference: &PyScene,
    pose: PyReadonlyArray2<f64>,
    k: KTuple,
) -> PyResult<(f64, f64, Option<f64>, Option<f64>)> {
    if !Arc::ptr_eq(&rescan.inner, &reference.inner) {
        return Err(value_err("rescan and reference must be uploaded with the same Renderer"));
    }
    let k = intrinsics(k)?;
    let pose = pose1(&pose)?;
    let inner = rescan.inner.clone();
    let (a, b) = (rescan.model.clone(), reference.model.clone());
    let m = run(py, move || {
        let change = inner.change.get_or_init(|| Change::new(&inner.gpu));
        change.measure(&inner.renderer, &a, &b, &pose, &k)
    })?;
    Ok((m.rho_v, m.zeta_v, m.zeta_s, m.zeta_g_mm))
}

/// σ of an RGBA8 image (grayscale from RGB), on the GPU when one is given, else the f64 CPU reference.
#[pyfunction]
#[pyo3(signature = (image, gpu=None))]
fn variance_of_laplacian(py: Python<'_>, image: PyReadonlyArray3<u8>, gpu: Option<&PyGpu>) -> PyResult<f64> {
    let img = color_of(&image)?;
    let gpu = gpu.map(|g| g.gpu.clone());
    run(py, move || match gpu {
        Some(g) => VarianceOfLaplacian::new(&g).of_image(&img),
        None => Ok(measures::variance_of_laplacian(&img)),
    })
}

/// ν: convex-hull volume (m³) of the back-projected depth (every `stride`-th pixel) and the centre.
#[pyfunction]
fn context_volume(py: Python<'_>, depth: PyReadonlyArray2<f32>, k: KTuple, stride: usize) -> PyResult<f64> {
    if stride == 0 {
        return Err(value_err("stride must be at least 1"));
    }
    let k = intrinsics(k)?;
    let d = depth_of(&depth)?;
    check_depth_size(&d, &k)?;
    run(py, move || Ok(measures::context_volume(&d, &k, stride)))
}

/// η: the smallest DCRE in pixels of the depth at `gt` against the training poses.
#[pyfunction]
#[pyo3(signature = (depth, k, gt, train, backend, gpu=None))]
fn pose_novelty(
    py: Python<'_>,
    depth: PyReadonlyArray2<f32>,
    k: KTuple,
    gt: PyReadonlyArray2<f64>,
    train: PyReadonlyArray3<f64>,
    backend: &str,
    gpu: Option<&PyGpu>,
) -> PyResult<f64> {
    let k = intrinsics(k)?;
    let d = depth_of(&depth)?;
    check_depth_size(&d, &k)?;
    let (gt, train) = (pose1(&gt)?, poses_of(&train)?);
    if train.is_empty() {
        return Err(value_err("train: at least one training pose is needed"));
    }
    let gpu = gpu.map(|g| g.gpu.clone());
    let backend = backend_of(backend, gpu.as_ref())?;
    run(py, move || {
        PoseNovelty::with_backend(gpu.as_ref(), backend, ReduceStrategy::Auto)?.exact(
            DepthSource::Image(&d),
            &k,
            &gt,
            &train,
        )
    })
}

// ---------------------------------------------------------------------------------------------
// Evaluation, statistics, synthetic data

/// Progress to stderr (one line per finished stage), or nothing.
struct StderrProgress {
    on: bool,
    stage: Mutex<(String, u64)>,
}

impl Progress for StderrProgress {
    fn start(&self, stage: &str, total: u64) {
        if self.on {
            *self.stage.lock().unwrap_or_else(|e| e.into_inner()) = (stage.to_string(), total);
        }
    }
    fn finish(&self) {
        if self.on {
            let s = self.stage.lock().unwrap_or_else(|e| e.into_inner());
            eprintln!("relocbench: {}: {} done", s.0, s.1);
        }
    }
}

fn selection(split: Option<String>, sequences: Option<Vec<String>>) -> PyResult<Selection> {
    match (split, sequences) {
        (_, Some(seqs)) => Ok(Selection::Sequences(seqs)),
        (Some(s), None) => Ok(Selection::Split(match s.as_str() {
            "train" => Split::Train,
            "val" => Split::Val,
            "test" => Split::Test,
            other => return Err(value_err(format!("split {other:?}: expected 'train', 'val' or 'test'"))),
        })),
        (None, None) => Err(value_err("give a split or sequences")),
    }
}

/// One method's predictions: a file, or `(frame ids, poses (N,4,4))` (NaN = no prediction).
type PredSpec<'py> = (String, Option<PathBuf>, Option<Vec<String>>, Option<PyReadonlyArray3<'py, f64>>);

/// An evaluation's report (`Report` of the crate).
#[pyclass(name = "Report", module = "relocbench._relocbench", frozen)]
struct PyReport {
    report: Report,
}

#[pymethods]
impl PyReport {
    /// The report as `summary.json` has it.
    fn json(&self) -> PyResult<String> {
        serde_json::to_string(&self.report).map_err(|e| RelocbenchError::new_err(e.to_string()))
    }
    fn table_text(&self) -> String {
        self.report.table_text()
    }
    fn problems_text(&self) -> String {
        self.report.problems_text()
    }
    #[getter]
    fn dcre_backend(&self) -> String {
        self.report.dcre_backend.to_string()
    }
    /// `(frames, Δt, Δθ, DCRE (NaN = unavailable), object relocalized)` of method `i`.
    #[allow(clippy::type_complexity)]
    fn errors<'py>(
        &self,
        py: Python<'py>,
        i: usize,
    ) -> PyResult<(
        Vec<String>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let m = self.report.methods.get(i).ok_or_else(|| value_err("no such method"))?;
        let e = &m.errors;
        Ok((
            e.iter().map(|e| e.frame.clone()).collect(),
            PyArray1::from_iter(py, e.iter().map(|e| e.translation_m)),
            PyArray1::from_iter(py, e.iter().map(|e| e.rotation_deg)),
            PyArray1::from_iter(py, e.iter().map(|e| e.dcre.unwrap_or(f64::NAN))),
            PyArray1::from_iter(py, e.iter().map(|e| e.object_relocalized)),
        ))
    }
    /// Writes every file `relocbench eval --out` writes; returns the plot files.
    #[pyo3(signature = (out, stats=None))]
    fn write_to(&self, py: Python<'_>, out: PathBuf, stats: Option<PathBuf>) -> PyResult<Vec<PathBuf>> {
        let report = self.report.clone();
        run(py, move || {
            let rows = stats.map(relocbench::stats::read_stats).transpose()?;
            Ok(report.write_to(&out, rows.as_deref())?.plots)
        })
    }
}

#[pyfunction]
#[pyo3(signature = (data, predictions, split=None, sequences=None, depth="auto", strict_dcre=false, lenient=false, gpu=None, threads=None, backend=None, progress=false, scan_ids=None))]
#[allow(clippy::too_many_arguments)]
fn evaluate(
    py: Python<'_>,
    data: PathBuf,
    predictions: Vec<PredSpec<'_>>,
    split: Option<String>,
    sequences: Option<Vec<String>>,
    depth: &str,
    strict_dcre: bool,
    lenient: bool,
    gpu: Option<&PyGpu>,
    threads: Option<usize>,
    backend: Option<&str>,
    progress: bool,
    scan_ids: Option<PathBuf>,
) -> PyResult<(PyReport, Vec<String>)> {
    let selection = selection(split, sequences)?;
    let depth = match depth {
        "auto" => DepthMode::Auto,
        "png" => DepthMode::Png,
        "render" => DepthMode::Render,
        other => return Err(value_err(format!("depth {other:?}: expected 'auto', 'png' or 'render'"))),
    };
    if threads == Some(0) {
        return Err(value_err("threads must be at least 1"));
    }
    let gpu = gpu.map(|g| g.gpu.clone());
    let backend = backend.map(|b| backend_of(b, gpu.as_ref())).transpose()?;
    // Files are read in the detached closure; in-memory poses are converted here.
    enum Spec {
        File(PathBuf),
        Memory(Predictions),
    }
    let mut specs = Vec::with_capacity(predictions.len());
    for (method, path, frames, poses) in predictions {
        specs.push(match (path, frames, poses) {
            (Some(p), _, _) => Spec::File(p),
            (None, Some(frames), Some(poses)) => {
                let s = poses.shape();
                if s[0] != frames.len() || s[1] != 4 || s[2] != 4 {
                    return Err(value_err(format!(
                        "{method}: {} frame ids but poses of shape {s:?}",
                        frames.len()
                    )));
                }
                let flat = poses.as_slice().map_err(|_| value_err("poses: array must be C-contiguous"))?;
                let entries: Vec<(String, Option<relocbench::Pose>)> = frames
                    .into_iter()
                    .zip(flat.chunks_exact(16))
                    .map(|(f, c)| {
                        let m: [f64; 16] = c.try_into().expect("16");
                        let p = Pose::new(DMat4::from_cols_array(&m).transpose());
                        // Non-finite = no prediction, counted as the NaN lines of a file are.
                        (f, Some(p))
                    })
                    .collect();
                Spec::Memory(Predictions::from_poses(&method, entries))
            }
            _ => return Err(value_err(format!("{method}: give a path or frames and poses"))),
        });
    }
    let (report, problems) = run(py, move || {
        let mut data = Dataset::open(&data)?;
        if let Some(p) = &scan_ids {
            data = data.with_scan_ids(p)?;
        }
        let problems: Vec<String> = data.problems().iter().map(|p| p.to_string()).collect();
        let mut preds = Vec::with_capacity(specs.len());
        for s in specs {
            preds.push(match s {
                Spec::File(p) => Predictions::read(&p, ParseOptions { lenient })?,
                Spec::Memory(p) => p,
            });
        }
        let options = EvalOptions {
            depth,
            strict_dcre,
            gpu,
            gpu_options: env_gpu_options(),
            threads,
            dcre_backend: backend,
        };
        let eval = Evaluation::new(&data, &selection, options)?;
        if eval.frames().is_empty() {
            return Err(Error::Invalid {
                what: "selection".into(),
                message: "the selection has no ground-truth frames".into(),
            });
        }
        let report =
            eval.run(&preds, &StderrProgress { on: progress, stage: Mutex::new((String::new(), 0)) })?;
        Ok((report, problems))
    })?;
    Ok((PyReport { report }, problems))
}

type Columns = (Vec<String>, [Vec<f64>; 7]);

fn columns(rows: &[StatsRow]) -> Columns {
    let col = |f: fn(&StatsRow) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    (
        rows.iter().map(|r| r.frame.clone()).collect(),
        [
            col(|r| r.nssd),
            col(|r| r.nccoeff),
            col(|r| r.semantic_change),
            col(|r| r.geometric_change),
            col(|r| r.vol),
            col(|r| r.context),
            col(|r| r.pose_novelty),
        ],
    )
}

/// Per-frame statistics of a dataset selection: `(problems, frames, 7 columns)`; with `out`, also
/// writes `stats.txt` there (as `relocbench stats --out`) and returns the rows as written.
#[pyfunction]
#[pyo3(signature = (data, split=None, sequences=None, out=None, approx_novelty=false, context_stride=2, chunk=16, gpu=None, progress=false))]
#[allow(clippy::too_many_arguments)]
fn statistics(
    py: Python<'_>,
    data: PathBuf,
    split: Option<String>,
    sequences: Option<Vec<String>>,
    out: Option<PathBuf>,
    approx_novelty: bool,
    context_stride: usize,
    chunk: usize,
    gpu: Option<&PyGpu>,
    progress: bool,
) -> PyResult<(Vec<String>, Columns)> {
    let selection = selection(split, sequences)?;
    let gpu = gpu.map(|g| g.gpu.clone());
    run(py, move || {
        let data = Dataset::open(&data)?;
        let gpu = match gpu {
            Some(g) => g,
            None => Gpu::new(&env_gpu_options())?,
        };
        let options = StatsOptions {
            approx_novelty: approx_novelty.then(Default::default),
            context_stride,
            chunk,
            gpu: Some(gpu),
        };
        let stats = Statistics::new(&data, &selection, options)?;
        let progress = StderrProgress { on: progress, stage: Mutex::new((String::new(), 0)) };
        let rows = match &out {
            Some(out) => {
                stats.write(out, &progress)?;
                relocbench::stats::read_stats(out)?
            }
            None => stats.rows(&progress).collect::<relocbench::Result<Vec<_>>>()?,
        };
        Ok((stats.problems().to_vec(), columns(&rows)))
    })
}

/// Reads a `stats.txt`.
#[pyfunction]
fn read_stats(py: Python<'_>, path: PathBuf) -> PyResult<Columns> {
    run(py, move || Ok(columns(&relocbench::stats::read_stats(&path)?)))
}

/// Generates a synthetic dataset; returns the summary as a dict.
#[pyfunction]
#[pyo3(signature = (out, size="small", seed=1, frames=None, scenes=None, image_size=None, splits=None, gpu=None, progress=false))]
#[allow(clippy::too_many_arguments)]
fn synth_generate(
    py: Python<'_>,
    out: PathBuf,
    size: &str,
    seed: u64,
    frames: Option<usize>,
    scenes: Option<usize>,
    image_size: Option<(u32, u32)>,
    splits: Option<Vec<String>>,
    gpu: Option<&PyGpu>,
    progress: bool,
) -> PyResult<(PathBuf, usize, usize, usize, usize, usize)> {
    let size = match size {
        "small" => SynthSize::Small,
        "medium" => SynthSize::Medium,
        "full" => SynthSize::Full,
        other => return Err(value_err(format!("size {other:?}: expected 'small', 'medium' or 'full'"))),
    };
    if frames.is_some_and(|f| f < 2) {
        return Err(value_err("frames: at least 2 per sequence"));
    }
    if scenes == Some(0) {
        return Err(value_err("scenes: at least 1"));
    }
    if let Some((w, h)) = image_size {
        intrinsics((100.0, 100.0, 0.0, 0.0, w, h))?;
    }
    let splits = splits
        .map(|v| {
            v.iter()
                .map(|s| match s.as_str() {
                    "train" => Ok(Split::Train),
                    "val" => Ok(Split::Val),
                    "test" => Ok(Split::Test),
                    o => Err(value_err(format!("split {o:?}: expected 'train', 'val' or 'test'"))),
                })
                .collect::<PyResult<Vec<_>>>()
        })
        .transpose()?;
    let config = SynthConfig {
        seed,
        size,
        frames_per_sequence: frames,
        frame_stride: None,
        scenes,
        image_size,
        splits,
    };
    let gpu = gpu.map(|g| g.gpu.clone());
    let s = run(py, move || {
        let mut report = |done: usize, total: usize| {
            if progress {
                eprint!("\rrelocbench synth: {done}/{total} frames");
                if done == total {
                    eprintln!();
                }
            }
        };
        let gpu = match gpu {
            Some(g) => g,
            None => Gpu::new(&env_gpu_options())?,
        };
        relocbench::synth::generate_on(&gpu, &config, &out, &mut report)
    })?;
    Ok((s.root, s.scenes, s.sequences, s.frames, s.rigid_motions, s.removed))
}

/// The synthetic room `seq01_01` of seed `seed`, in memory.
#[pyfunction]
fn synth_room_model(py: Python<'_>, seed: u64) -> PyResult<PyModel> {
    run(py, move || Ok(PyModel { model: Arc::new(relocbench::synth::room_model(seed)) }))
}

/// A simulated re-localizer's predictions on a dataset selection: `(frames, poses (N,4,4), NaN = none)`.
#[pyfunction]
#[pyo3(signature = (data, kind, split=None, sequences=None, seed=1))]
fn synth_simulate<'py>(
    py: Python<'py>,
    data: PathBuf,
    kind: &str,
    split: Option<String>,
    sequences: Option<Vec<String>>,
    seed: u64,
) -> PyResult<(Vec<String>, Bound<'py, PyArray3<f64>>)> {
    let selection = selection(split, sequences)?;
    let kind = SimKind::from_name(kind).ok_or_else(|| {
        value_err(format!(
            "kind {kind:?}: expected one of {:?}",
            SimKind::ALL.iter().map(|k| k.name()).collect::<Vec<_>>()
        ))
    })?;
    let out = run(py, move || {
        let data = Dataset::open(&data)?;
        let seqs = selection.sequences(&data)?;
        relocbench::synth::simulate(&data, kind, &seqs, seed)
    })?;
    let n = out.len();
    let mut flat = Vec::with_capacity(n * 16);
    let mut frames = Vec::with_capacity(n);
    for (f, p) in out {
        frames.push(f);
        match p {
            Some(p) => flat.extend(p.world_from_camera.transpose().to_cols_array()),
            None => flat.extend([f64::NAN; 16]),
        }
    }
    Ok((frames, Array3::from_shape_vec((n, 4, 4), flat).expect("n×4×4").into_pyarray(py)))
}

// ---------------------------------------------------------------------------------------------
// Logging: the crate's warnings reach the user on stderr.

struct StderrLogger;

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
fn set_log_level(level: &str) -> PyResult<()> {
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
        wrap_pyfunction!(set_log_level, m)?,
    ] {
        m.add_function(f)?;
    }
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
