//! Evaluation, statistics, synthetic data

use crate::common::*;
use crate::gpu::*;
use crate::model::*;

/// Progress to stderr (one line per finished stage), or nothing.
pub(crate) struct StderrProgress {
    pub(crate) on: bool,
    pub(crate) stage: Mutex<(String, u64)>,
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

/// `"train"`, `"val"` or `"test"` → the split; anything else is a `ValueError`.
pub(crate) fn split_of(name: &str) -> PyResult<Split> {
    match name {
        "train" => Ok(Split::Train),
        "val" => Ok(Split::Val),
        "test" => Ok(Split::Test),
        other => Err(value_err(format!("split {other:?}: expected 'train', 'val' or 'test'"))),
    }
}

pub(crate) fn selection(split: Option<String>, sequences: Option<Vec<String>>) -> PyResult<Selection> {
    match (split, sequences) {
        (_, Some(seqs)) => Ok(Selection::Sequences(seqs)),
        (Some(s), None) => Ok(Selection::Split(split_of(&s)?)),
        (None, None) => Err(value_err("give a split or sequences")),
    }
}

/// One method's predictions: a file, or `(frame ids, poses (N,4,4))` (NaN = no prediction).
pub(crate) type PredSpec<'py> =
    (String, Option<PathBuf>, Option<Vec<String>>, Option<PyReadonlyArray3<'py, f64>>);

/// An evaluation's report (`Report` of the crate).
#[pyclass(name = "Report", module = "relocbench._relocbench", frozen)]
pub(crate) struct PyReport {
    pub(crate) report: Report,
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
pub(crate) fn evaluate(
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

pub(crate) type Columns = (Vec<String>, [Vec<f64>; 7]);

pub(crate) fn columns(rows: &[StatsRow]) -> Columns {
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
pub(crate) fn statistics(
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
pub(crate) fn read_stats(py: Python<'_>, path: PathBuf) -> PyResult<Columns> {
    run(py, move || Ok(columns(&relocbench::stats::read_stats(&path)?)))
}

/// Generates a synthetic dataset; returns the summary as a dict.
#[pyfunction]
#[pyo3(signature = (out, size="small", seed=1, frames=None, scenes=None, image_size=None, splits=None, gpu=None, progress=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn synth_generate(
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
    let splits = splits.map(|v| v.iter().map(|s| split_of(s)).collect::<PyResult<Vec<_>>>()).transpose()?;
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
pub(crate) fn synth_room_model(py: Python<'_>, seed: u64) -> PyResult<PyModel> {
    run(py, move || Ok(PyModel { model: Arc::new(relocbench::synth::room_model(seed)) }))
}

/// A simulated re-localizer's predictions on a dataset selection: `(frames, poses (N,4,4), NaN = none)`.
#[pyfunction]
#[pyo3(signature = (data, kind, split=None, sequences=None, seed=1))]
pub(crate) fn synth_simulate<'py>(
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

/// The random-ferns + ICP baseline (`relocbench-ferns`, docs/baseline.md) on a split of `data`:
/// writes `out/ferns.txt` and `out/ferns_icp.txt` (RIO10 prediction files) and returns
/// `(files, frames, predicted per method, report)`, the report being the ms per frame of each
/// stage as `relocbench relocalize` prints it.
#[pyfunction]
#[pyo3(signature = (data, out, split="val", gpu=None))]
pub(crate) fn relocalize(
    py: Python<'_>,
    data: PathBuf,
    out: PathBuf,
    split: &str,
    gpu: Option<&PyGpu>,
) -> PyResult<(Vec<String>, usize, Vec<usize>, String)> {
    let split = split_of(split)?;
    let gpu = gpu.map(|g| g.gpu.clone());
    let run_ = run(py, move || {
        let gpu = match gpu {
            Some(g) => g,
            None => Gpu::new(&env_gpu_options())?,
        };
        let data = Dataset::open(&data)?;
        let options = relocbench_ferns::FernsOptions::default();
        relocbench_ferns::run_split(&gpu, &data, split, &out, &options, &mut |_, _| {})
    })?;
    let files = run_.files.iter().map(|f| f.display().to_string()).collect();
    Ok((files, run_.frames, run_.predicted.to_vec(), run_.report()))
}
