//! Renderer and uploaded scenes

use crate::common::*;
use crate::gpu::*;
use crate::model::*;

/// Renders uploaded models.
#[pyclass(name = "Renderer", module = "relocbench._relocbench", frozen)]
pub(crate) struct PyRenderer {
    pub(crate) inner: Arc<RendererInner>,
}

pub(crate) struct RendererInner {
    pub(crate) gpu: Gpu,
    pub(crate) renderer: Renderer,
    pub(crate) change: OnceLock<Change>,
}

/// A model uploaded to the GPU of a renderer.
#[pyclass(name = "Scene", module = "relocbench._relocbench", frozen)]
pub(crate) struct PyScene {
    pub(crate) inner: Arc<RendererInner>,
    pub(crate) model: Arc<GpuModel>,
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

pub(crate) type Rendered<'py> = (
    Option<Bound<'py, numpy::PyArrayDyn<u8>>>,
    Option<Bound<'py, numpy::PyArrayDyn<f32>>>,
    Option<Bound<'py, numpy::PyArrayDyn<u32>>>,
);

/// Frames rendered per submission in `render_many` (bounds the GPU memory held at once).
pub(crate) const BATCH: usize = 8;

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

pub(crate) fn push_images(img: relocbench::FrameImages, c: &mut Vec<u8>, d: &mut Vec<f32>, i: &mut Vec<u32>) {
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
