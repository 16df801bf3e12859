//! The field's pose files and each benchmark's protocol ([`relocbench::formats`],
//! [`relocbench::protocols`]).

use std::collections::HashMap;

use relocbench::formats::{detect_format, PoseFile, PoseFormat};
use relocbench::protocols::{score, Protocol, ProtocolFrame, ProtocolOptions, SceneFrames};

use crate::common::*;

/// What `read_poses` returns: `(format, convention, names, poses (N, 4, 4) camera-to-world with
/// NaN where the file says "no pose", confidences, focal lengths)`.
type PoseFileTuple<'py> =
    (String, String, Vec<String>, Bound<'py, PyArray3<f64>>, Vec<Option<f64>>, Vec<Option<f64>>, Vec<usize>);

/// Reads a pose file of any supported format (`format=None`: detected where unambiguous).
#[pyfunction]
#[pyo3(signature = (path, format=None, lenient=false))]
pub(crate) fn read_poses<'py>(
    py: Python<'py>,
    path: PathBuf,
    format: Option<String>,
    lenient: bool,
) -> PyResult<PoseFileTuple<'py>> {
    let format = match format.as_deref() {
        Some(name) => Some(PoseFormat::from_name(name).ok_or_else(|| {
            value_err(format!(
                "format {name:?}: expected one of rio10, hloc, pgt, ace, kapture, mapfree, cambridge, colmap"
            ))
        })?),
        None => None,
    };
    let file = run(py, move || {
        let format = match format {
            Some(f) => f,
            None => {
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| relocbench::Error::Io { path: path.clone(), source: e })?;
                detect_format(&text).ok_or_else(|| relocbench::Error::Invalid {
                    what: path.display().to_string(),
                    message: "cannot tell its format (hloc, pgt and map-free lines look alike); pass format="
                        .into(),
                })?
            }
        };
        PoseFile::read(&path, format, ParseOptions { lenient })
    })?;
    let n = file.entries.len();
    let mut poses = Vec::with_capacity(16 * n);
    for e in &file.entries {
        match e.pose {
            Some(p) => poses.extend(p.world_from_camera.transpose().to_cols_array()),
            None => poses.extend([f64::NAN; 16]),
        }
    }
    let poses = Array3::from_shape_vec((n, 4, 4), poses).expect("n×4×4").into_pyarray(py);
    Ok((
        file.format.name().to_string(),
        file.format.convention().name().to_string(),
        file.entries.iter().map(|e| e.name.clone()).collect(),
        poses,
        file.entries.iter().map(|e| e.confidence).collect(),
        file.entries.iter().map(|e| e.focal).collect(),
        file.entries.iter().map(|e| e.line).collect(),
    ))
}

/// The options of [`score_protocols`], as the Python half passes them.
#[derive(FromPyObject)]
pub(crate) struct Options {
    pgt_threshold: f64,
    hloc_only_localized: bool,
    ltvl_thresholds: Vec<(f64, f64)>,
    mapfree_subsample: usize,
    median_all: bool,
}

/// Scores one method with `protocols`: frame `i` has ground truth `ground_truth[i]` (camera-to-world),
/// estimate `estimates[i]` (camera-to-world; a non-finite entry means no estimate), scene
/// `scenes[i]` (frames of a scene in array order), optional confidence and intrinsics
/// `(fx, fy, cx, cy, W, H)` (map-free's VCRE). Returns the JSON of `MethodScores` (∞ and NaN as
/// null), which the Python half decodes.
#[pyfunction]
#[pyo3(signature = (method, protocols, ground_truth, estimates, scenes, confidence, intrinsics, options))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn score_protocols(
    method: String,
    protocols: Vec<String>,
    ground_truth: PyReadonlyArray3<f64>,
    estimates: PyReadonlyArray3<f64>,
    scenes: Vec<String>,
    confidence: Option<Vec<f64>>,
    intrinsics: Option<Vec<KTuple>>,
    options: Options,
) -> PyResult<String> {
    let protocols: Vec<Protocol> = protocols
        .iter()
        .map(|p| match Protocol::from_name(p) {
            Some(Protocol::Rio10) => {
                Err(value_err("protocol 'rio10' needs a RIO10 dataset: use relocbench.evaluate"))
            }
            Some(p) => Ok(p),
            None => Err(value_err(format!("protocol {p:?}: expected pgt, ace, hloc, mapfree or ltvl"))),
        })
        .collect::<PyResult<_>>()?;
    let gt = poses_of(&ground_truth).map_err(|e| value_err(format!("ground_truth: {e}")))?;
    let shape = estimates.shape();
    if shape != [gt.len(), 4, 4] {
        return Err(value_err(format!("estimates: expected shape ({}, 4, 4), got {shape:?}", gt.len())));
    }
    let est_rows = estimates.as_slice().map_err(|_| value_err("estimates: array must be C-contiguous"))?;
    let mut est = Vec::with_capacity(gt.len());
    for (i, rows) in est_rows.chunks_exact(16).enumerate() {
        est.push(if rows.iter().all(|v| v.is_finite()) {
            Some(pose_of(rows).map_err(|e| value_err(format!("estimate {i}: {e}")))?)
        } else {
            None
        });
    }
    let check_len = |what: &str, n: usize| {
        if n == gt.len() {
            Ok(())
        } else {
            Err(value_err(format!("{what}: {n} values for {} frames", gt.len())))
        }
    };
    check_len("scenes", scenes.len())?;
    if let Some(c) = &confidence {
        check_len("confidence", c.len())?;
    }
    let intrinsics: Option<Vec<Intrinsics>> = match intrinsics {
        Some(k) => {
            check_len("intrinsics", k.len())?;
            Some(k.into_iter().map(crate::common::intrinsics).collect::<PyResult<_>>()?)
        }
        None => None,
    };
    if options.mapfree_subsample == 0 {
        return Err(value_err("mapfree_subsample: at least 1"));
    }
    let mut by_scene: Vec<SceneFrames> = Vec::new();
    let mut index: HashMap<&str, usize> = HashMap::new();
    for (i, name) in scenes.iter().enumerate() {
        let s = *index.entry(name).or_insert_with(|| {
            by_scene.push(SceneFrames { scene: name.clone(), ..SceneFrames::default() });
            by_scene.len() - 1
        });
        by_scene[s].frames.push(ProtocolFrame {
            name: format!("{i}"),
            ground_truth: gt[i],
            estimate: est[i],
            confidence: confidence.as_ref().map(|c| c[i]).filter(|c| c.is_finite()),
            intrinsics: intrinsics.as_ref().map(|k| k[i]),
            depth: None,
            focal: None,
        });
    }
    let options = ProtocolOptions {
        pgt_threshold: options.pgt_threshold,
        hloc_only_localized: options.hloc_only_localized,
        ltvl_thresholds: options.ltvl_thresholds,
        mapfree_subsample: options.mapfree_subsample,
        median_all: options.median_all,
        ..ProtocolOptions::default()
    };
    let scores = score(&method, &by_scene, &protocols, &options);
    serde_json::to_string(&scores).map_err(|e| value_err(format!("scores: {e}")))
}
