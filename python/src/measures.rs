//! Measures

use crate::common::*;
use crate::gpu::*;
use crate::render::*;

/// DCRE of each depth `depths[i]` (rendered at `gts[i]`) with `preds[i]`; NaN where undefined.
#[pyfunction]
#[pyo3(signature = (depths, k, gts, preds, backend, gpu=None, strict=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn dcre_batch<'py>(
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
pub(crate) fn dcre_inputs(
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
pub(crate) fn dcre_many<'py>(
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
pub(crate) fn dcre_map<'py>(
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
pub(crate) type Pair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// `(Δt metres, Δθ degrees)` of each prediction against its ground truth.
#[pyfunction]
pub(crate) fn pose_errors<'py>(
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
pub(crate) fn change_measures(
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
pub(crate) fn variance_of_laplacian(
    py: Python<'_>,
    image: PyReadonlyArray3<u8>,
    gpu: Option<&PyGpu>,
) -> PyResult<f64> {
    let img = color_of(&image)?;
    let gpu = gpu.map(|g| g.gpu.clone());
    run(py, move || match gpu {
        Some(g) => VarianceOfLaplacian::new(&g).of_image(&img),
        None => Ok(measures::variance_of_laplacian(&img)),
    })
}

/// ν: convex-hull volume (m³) of the back-projected depth (every `stride`-th pixel) and the centre.
#[pyfunction]
pub(crate) fn context_volume(
    py: Python<'_>,
    depth: PyReadonlyArray2<f32>,
    k: KTuple,
    stride: usize,
) -> PyResult<f64> {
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
pub(crate) fn pose_novelty(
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
