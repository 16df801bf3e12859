//! The scoring of each protocol (pgt, ace, hloc, ltvl, map-free) over the paired scenes, with
//! each protocol's thresholds.

use super::errors::{
    centre_distance_m, errors, fraction, median_all, np_median, quat_sin_angle_deg, rodrigues_angle_deg,
    trace_angle_deg, upper_median, vcre_px,
};
use super::{pgt_dcre, read_depth_mm, PgtError, ProtocolOptions, SceneFrames};

/// The long-term visual localization benchmark's three threshold pairs `(metres, degrees)`.
pub const LTVL_THRESHOLDS: [(f64, f64); 3] = [(0.25, 2.0), (0.5, 5.0), (5.0, 10.0)];
/// hloc's ladder: translation thresholds, metres.
pub const HLOC_THRESHOLDS_M: [f64; 7] = [0.01, 0.02, 0.03, 0.05, 0.25, 0.5, 5.0];
/// hloc's ladder: rotation thresholds, degrees.
pub const HLOC_THRESHOLDS_DEG: [f64; 7] = [1.0, 2.0, 3.0, 5.0, 2.0, 5.0, 10.0];
/// ACE's four accuracies: `(centimetres, degrees)`.
pub const ACE_THRESHOLDS: [(f64, f64); 4] = [(10.0, 5.0), (5.0, 5.0), (2.0, 2.0), (1.0, 1.0)];
/// map-free's pose threshold: 0.25 m, 5° (`benchmark/config.py`).
pub const MAPFREE_POSE_THRESHOLD: (f64, f64) = (0.25, 5.0);
/// map-free's VCRE threshold: 90 px.
pub const MAPFREE_VCRE_THRESHOLD_PX: f64 = 90.0;

/// The pgt protocol of one scene.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PgtScene {
    /// Scene name.
    pub scene: String,
    /// Ground-truth frames.
    pub frames: usize,
    /// Frames without an estimate (error ∞).
    pub missing: usize,
    /// Fraction of frames with an error below the threshold.
    pub recall: f64,
    /// DCRE only: estimated frames without a usable depth file or focal length (error ∞).
    pub no_depth: usize,
    /// With [`ProtocolOptions::median_all`]: median of `max(rotation °, translation cm)` over all
    /// frames, missing = ∞.
    pub median_all_error: Option<f64>,
}

/// The pgt protocol (`evaluate_estimates.py`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PgtScores {
    /// The error counted.
    pub error: PgtError,
    /// The threshold (° and cm, or pixels).
    pub threshold: f64,
    /// Per scene.
    pub scenes: Vec<PgtScene>,
    /// The mean of the scene recalls (the script's "Average").
    pub mean_recall: f64,
}

/// The pgt error of each frame of `s` (∞ when missing, or without a usable depth file or focal
/// length for the DCRE) and the count of estimated frames without depth.
pub(super) fn pgt_frame_errors(s: &SceneFrames, options: &ProtocolOptions) -> (Vec<f64>, usize) {
    let mut no_depth = 0;
    let e = match options.pgt_error {
        PgtError::Pose => errors(s, rodrigues_angle_deg)
            .into_iter()
            .map(|e| e.map_or(f64::INFINITY, |(t, r)| r.max(t * 100.0)))
            .collect(),
        kind => s
            .frames
            .iter()
            .map(|f| {
                let Some(est) = &f.estimate else { return f64::INFINITY };
                let dcre = f.depth.as_ref().zip(f.focal.or(options.pgt_focal)).and_then(|(path, focal)| {
                    let (d, w, h) = read_depth_mm(path).ok()?;
                    pgt_dcre(&d, w, h, &f.ground_truth, est, focal, options.pgt_rgb_width)
                });
                match dcre {
                    Some(d) if kind == PgtError::DcreMax => d.max_px,
                    Some(d) => d.mean_px,
                    None => {
                        no_depth += 1;
                        f64::INFINITY
                    }
                }
            })
            .collect(),
    };
    (e, no_depth)
}

/// Scores the pgt protocol: per frame `max(r_err, 100·t_err)` with [`rodrigues_angle_deg`] and
/// [`centre_distance_m`] (or with [`PgtError::DcreMax`] / [`PgtError::DcreMean`] the frame's
/// [`pgt_dcre`] from its depth file), ∞ when missing; recall `mean(errors < threshold)` per
/// scene; the mean of the scene recalls. A depth file that cannot be read is ∞ and counted in
/// `no_depth`.
pub fn pgt(scenes: &[SceneFrames], options: &ProtocolOptions) -> PgtScores {
    let mut out = Vec::with_capacity(scenes.len());
    for s in scenes {
        let (mut e, no_depth) = pgt_frame_errors(s, options);
        let hits = e.iter().filter(|&&x| x < options.pgt_threshold).count();
        out.push(PgtScene {
            scene: s.scene.clone(),
            frames: e.len(),
            missing: s.frames.iter().filter(|f| f.estimate.is_none()).count(),
            recall: fraction(hits, e.len()),
            no_depth,
            median_all_error: options.median_all.then(|| np_median(&mut e)),
        });
    }
    let mean_recall = out.iter().map(|s| s.recall).sum::<f64>() / out.len() as f64;
    PgtScores { error: options.pgt_error, threshold: options.pgt_threshold, scenes: out, mean_recall }
}

/// The ACE / DSAC* protocol of one scene (or the mean over scenes).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AceScene {
    /// Scene name (`mean` for the mean over scenes).
    pub scene: String,
    /// Ground-truth frames.
    pub frames: usize,
    /// Frames without an estimate (counted as infinite errors: never accurate, sorted last).
    pub missing: usize,
    /// Percentages at [`ACE_THRESHOLDS`] (10 cm/5°, 5 cm/5°, 2 cm/2°, 1 cm/1°).
    pub accuracy: [f64; 4],
    /// `sorted(rotation errors)[n // 2]`, degrees.
    pub median_rotation_deg: f64,
    /// `sorted(translation errors)[n // 2]`, centimetres.
    pub median_translation_cm: f64,
    /// With [`ProtocolOptions::median_all`]: numpy medians over all frames, missing = ∞
    /// (rotation °, translation cm).
    pub median_all: Option<(f64, f64)>,
}

/// The ACE / DSAC* protocol.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AceScores {
    /// Per scene.
    pub scenes: Vec<AceScene>,
    /// The mean over scenes of each number (`scene` = `mean`).
    pub mean: AceScene,
}

/// Scores ACE's `test_ace.py`: [`rodrigues_angle_deg`], [`centre_distance_m`] in cm; accuracy
/// `r < θ and t < τ` (strict) over all frames in percent; medians `sorted[n // 2]`.
pub fn ace(scenes: &[SceneFrames], options: &ProtocolOptions) -> AceScores {
    let mut out = Vec::with_capacity(scenes.len());
    for s in scenes {
        let errs = errors(s, rodrigues_angle_deg);
        let n = errs.len();
        let mut accuracy = [0.0; 4];
        for (k, (t_cm, r_deg)) in ACE_THRESHOLDS.iter().enumerate() {
            let hits = errs.iter().flatten().filter(|(t, r)| *r < *r_deg && *t < t_cm / 100.0).count();
            accuracy[k] = hits as f64 / n as f64 * 100.0;
        }
        let mut t: Vec<f64> = errs.iter().map(|e| e.map_or(f64::INFINITY, |e| e.0 * 100.0)).collect();
        let mut r: Vec<f64> = errs.iter().map(|e| e.map_or(f64::INFINITY, |e| e.1)).collect();
        let median_all = options.median_all.then(|| {
            let (t, r) = median_all(&errs);
            (r, t * 100.0)
        });
        out.push(AceScene {
            scene: s.scene.clone(),
            frames: n,
            missing: errs.iter().filter(|e| e.is_none()).count(),
            accuracy,
            median_rotation_deg: upper_median(&mut r),
            median_translation_cm: upper_median(&mut t),
            median_all,
        });
    }
    let k = out.len() as f64;
    let mean_of = |f: &dyn Fn(&AceScene) -> f64| out.iter().map(f).sum::<f64>() / k;
    let mean = AceScene {
        scene: "mean".into(),
        frames: out.iter().map(|s| s.frames).sum(),
        missing: out.iter().map(|s| s.missing).sum(),
        accuracy: [0, 1, 2, 3].map(|i| mean_of(&|s| s.accuracy[i])),
        median_rotation_deg: mean_of(&|s| s.median_rotation_deg),
        median_translation_cm: mean_of(&|s| s.median_translation_cm),
        median_all: options.median_all.then(|| {
            (
                mean_of(&|s| s.median_all.map_or(f64::NAN, |m| m.0)),
                mean_of(&|s| s.median_all.map_or(f64::NAN, |m| m.1)),
            )
        }),
    };
    AceScores { scenes: out, mean }
}

/// The hloc protocol of one scene.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HlocScene {
    /// Scene name.
    pub scene: String,
    /// Ground-truth frames (the test list).
    pub frames: usize,
    /// Frames with an estimate.
    pub localized: usize,
    /// `np.median` of the translation errors, metres (missing = ∞ unless `only_localized`).
    pub median_translation_m: f64,
    /// `np.median` of the rotation errors, degrees (missing = 180° unless `only_localized`).
    pub median_rotation_deg: f64,
    /// Percentages `mean((t < τ) & (r < θ)) · 100` at the ladder [`HLOC_THRESHOLDS_M`] ×
    /// [`HLOC_THRESHOLDS_DEG`].
    pub recall: [f64; 7],
    /// With [`ProtocolOptions::median_all`]: medians with missing = ∞ for both (metres, degrees).
    pub median_all: Option<(f64, f64)>,
}

/// The hloc protocol (`evaluate`), per scene.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HlocScores {
    /// `only_localized`.
    pub only_localized: bool,
    /// Per scene.
    pub scenes: Vec<HlocScene>,
}

/// Scores hloc's `evaluate`: [`centre_distance_m`], [`trace_angle_deg`]; a missing frame is
/// `(∞, 180°)`, or skipped with `only_localized`.
pub fn hloc(scenes: &[SceneFrames], options: &ProtocolOptions) -> HlocScores {
    let mut out = Vec::with_capacity(scenes.len());
    for s in scenes {
        let errs = errors(s, trace_angle_deg);
        let kept: Vec<(f64, f64)> = errs
            .iter()
            .filter_map(|e| match e {
                Some(e) => Some(*e),
                None if options.hloc_only_localized => None,
                None => Some((f64::INFINITY, 180.0)),
            })
            .collect();
        let mut recall = [0.0; 7];
        for (k, (tt, tr)) in HLOC_THRESHOLDS_M.iter().zip(HLOC_THRESHOLDS_DEG).enumerate() {
            let hits = kept.iter().filter(|(t, r)| t < tt && *r < tr).count();
            recall[k] = fraction(hits, kept.len()) * 100.0;
        }
        let mut t: Vec<f64> = kept.iter().map(|e| e.0).collect();
        let mut r: Vec<f64> = kept.iter().map(|e| e.1).collect();
        out.push(HlocScene {
            scene: s.scene.clone(),
            frames: errs.len(),
            localized: errs.iter().filter(|e| e.is_some()).count(),
            median_translation_m: np_median(&mut t),
            median_rotation_deg: np_median(&mut r),
            recall,
            median_all: options.median_all.then(|| median_all(&errs)),
        });
    }
    HlocScores { only_localized: options.hloc_only_localized, scenes: out }
}

/// The long-term visual localization protocol of one scene (or of all frames).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LtvlScene {
    /// Scene name (`all` for every frame of every scene).
    pub scene: String,
    /// Ground-truth frames.
    pub frames: usize,
    /// Percentage of frames with `t < τ` and `r < θ` per threshold pair (missing = failure).
    pub percent: Vec<f64>,
    /// With [`ProtocolOptions::median_all`]: medians with missing = ∞ (metres, degrees).
    pub median_all: Option<(f64, f64)>,
}

/// The long-term visual localization protocol.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LtvlScores {
    /// The threshold pairs `(metres, degrees)`.
    pub thresholds: Vec<(f64, f64)>,
    /// Per scene.
    pub scenes: Vec<LtvlScene>,
    /// Over all frames.
    pub all: LtvlScene,
}

/// Scores the long-term visual localization percentages: [`centre_distance_m`],
/// [`trace_angle_deg`] (hloc's, which writes the benchmark's submissions), strict comparisons,
/// a missing frame never localized.
pub fn ltvl(scenes: &[SceneFrames], options: &ProtocolOptions) -> LtvlScores {
    let score = |name: &str, errs: &[Option<(f64, f64)>]| LtvlScene {
        scene: name.to_string(),
        frames: errs.len(),
        percent: options
            .ltvl_thresholds
            .iter()
            .map(|(tt, tr)| {
                fraction(errs.iter().flatten().filter(|(t, r)| t < tt && r < tr).count(), errs.len()) * 100.0
            })
            .collect(),
        median_all: options.median_all.then(|| median_all(errs)),
    };
    let mut all = Vec::new();
    let mut out = Vec::with_capacity(scenes.len());
    for s in scenes {
        let errs = errors(s, trace_angle_deg);
        out.push(score(&s.scene, &errs));
        all.extend(errs);
    }
    LtvlScores { thresholds: options.ltvl_thresholds.clone(), scenes: out, all: score("all", &all) }
}

/// The map-free protocol.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MapfreeScores {
    /// Scored frames: every n-th ground-truth frame of each scene.
    pub frames: usize,
    /// Of those, frames without an estimate (`failures`).
    pub failures: usize,
    /// Mean over scenes with estimates of each scene's `np.median` translation error, metres.
    pub avg_median_translation_m: f64,
    /// The same for the rotation error ([`quat_sin_angle_deg`]), degrees.
    pub avg_median_rotation_deg: f64,
    /// The same for VCRE, pixels (`None` without intrinsics for every estimated frame).
    pub avg_median_vcre_px: Option<f64>,
    /// Estimated frames with `t < 0.25 m and r < 5°` over estimated frames plus failures.
    pub precision_pose: f64,
    /// AUC of the confidence-sorted precision–recall curve for the pose threshold (`None`
    /// without a confidence for every estimated frame).
    pub auc_pose: Option<f64>,
    /// Estimated frames with VCRE < 90 px over estimated frames plus failures.
    pub precision_vcre: Option<f64>,
    /// AUC for the VCRE threshold.
    pub auc_vcre: Option<f64>,
    /// Estimated frames over estimated frames plus failures.
    pub estimated_fraction: f64,
    /// With [`ProtocolOptions::median_all`]: mean over scenes of the medians over all scored
    /// frames with missing = ∞ (metres, degrees).
    pub median_all: Option<(f64, f64)>,
}

/// One frame map-free scores: its index in the scene, `(translation m, rotation °, VCRE px)`
/// when estimated (VCRE `None` without intrinsics) and the estimate's confidence.
pub(super) struct MapfreeFrame {
    pub(super) index: usize,
    pub(super) errors: Option<(f64, f64, Option<f64>)>,
    pub(super) confidence: Option<f64>,
}

/// The frames of `s` map-free scores (every `step`-th, file order) with their errors:
/// [`centre_distance_m`], [`quat_sin_angle_deg`], [`vcre_px`].
pub(super) fn mapfree_frames(s: &SceneFrames, step: usize) -> Vec<MapfreeFrame> {
    s.frames
        .iter()
        .enumerate()
        .step_by(step.max(1))
        .map(|(index, f)| MapfreeFrame {
            index,
            errors: f.estimate.as_ref().map(|e| {
                (
                    centre_distance_m(&f.ground_truth, e),
                    quat_sin_angle_deg(&f.ground_truth, e),
                    f.intrinsics.as_ref().map(|k| vcre_px(&f.ground_truth, e, k)),
                )
            }),
            confidence: f.estimate.as_ref().and(f.confidence),
        })
        .collect()
}

/// Whether map-free accepts an estimate: `(t < 0.25 m and r < 5°, VCRE < 90 px)`.
pub(super) fn mapfree_accepts(t: f64, r: f64, vcre: f64) -> (bool, bool) {
    (t < MAPFREE_POSE_THRESHOLD.0 && r < MAPFREE_POSE_THRESHOLD.1, vcre < MAPFREE_VCRE_THRESHOLD_PX)
}

/// Scores `benchmark/mapfree.py`: per scene, every [`ProtocolOptions::mapfree_subsample`]-th
/// ground-truth frame (file order, `i % n == 0`); per estimated frame [`centre_distance_m`],
/// [`quat_sin_angle_deg`], [`vcre_px`]; aggregates as the module docs say.
pub fn mapfree(scenes: &[SceneFrames], options: &ProtocolOptions) -> MapfreeScores {
    let step = options.mapfree_subsample.max(1);
    let mut failures = 0;
    let mut medians_t = Vec::new();
    let mut medians_r = Vec::new();
    let mut medians_v = Vec::new();
    let mut medians_all = Vec::new();
    let mut vcre_known = true;
    let mut conf_known = true;
    // (confidence, pose accepted, VCRE accepted) of every estimated frame.
    let mut scored: Vec<(f64, bool, bool)> = Vec::new();
    let mut frames = 0;
    for s in scenes {
        let (mut t, mut r, mut v) = (Vec::new(), Vec::new(), Vec::new());
        let mut all = Vec::new();
        for f in mapfree_frames(s, step) {
            frames += 1;
            let Some((te, re, ve)) = f.errors else {
                failures += 1;
                all.push(None);
                continue;
            };
            vcre_known &= ve.is_some();
            let ve = ve.unwrap_or(f64::NAN);
            conf_known &= f.confidence.is_some();
            all.push(Some((te, re)));
            t.push(te);
            r.push(re);
            v.push(ve);
            let (pose_ok, vcre_ok) = mapfree_accepts(te, re, ve);
            scored.push((f.confidence.unwrap_or(f64::NAN), pose_ok, vcre_ok));
        }
        if !t.is_empty() {
            medians_t.push(np_median(&mut t));
            medians_r.push(np_median(&mut r));
            medians_v.push(np_median(&mut v));
            medians_all.push(median_all(&all));
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let total = scored.len() + failures;
    let accepted = |k: usize| scored.iter().filter(|s| if k == 0 { s.1 } else { s.2 }).count();
    let auc = |k: usize| {
        let pairs: Vec<(f64, bool)> = scored.iter().map(|s| (s.0, if k == 0 { s.1 } else { s.2 })).collect();
        precision_recall_auc(&pairs, failures)
    };
    MapfreeScores {
        frames,
        failures,
        avg_median_translation_m: mean(&medians_t),
        avg_median_rotation_deg: mean(&medians_r),
        avg_median_vcre_px: vcre_known.then(|| mean(&medians_v)),
        precision_pose: fraction(accepted(0), total),
        auc_pose: conf_known.then(|| auc(0)),
        precision_vcre: vcre_known.then(|| fraction(accepted(1), total)),
        auc_vcre: (vcre_known && conf_known).then(|| auc(1)),
        estimated_fraction: fraction(scored.len(), total),
        median_all: options.median_all.then(|| {
            (
                mean(&medians_all.iter().map(|m| m.0).collect::<Vec<_>>()),
                mean(&medians_all.iter().map(|m| m.1).collect::<Vec<_>>()),
            )
        }),
    }
}

/// map-free's `precision_recall` average precision: estimates sorted by confidence (descending);
/// at the last estimate of each run of equal confidences, precision = true positives so far /
/// estimates so far and recall = estimates so far / (estimates + failures), the recall in f32 as
/// numpy computes it there; AUC = `Σ (rᵢ − rᵢ₋₁) · pᵢ` from `r₋₁ = 0` (the f32 differences
/// multiplied by the f64 precisions). NaN without estimates.
pub fn precision_recall_auc(estimates: &[(f64, bool)], failures: usize) -> f64 {
    let points = precision_recall_curve(estimates, failures);
    if points.is_empty() {
        return f64::NAN;
    }
    let mut auc = 0.0;
    let mut previous = 0.0f32;
    for &(r, p) in &points {
        // The recalls are f32 values: their differences are taken in f32, as numpy does.
        let r = r as f32;
        auc += (r - previous) as f64 * p;
        previous = r;
    }
    auc.abs()
}

/// The points of [`precision_recall_auc`]'s curve, `(recall, precision)` in increasing recall
/// (each recall an f32 value, widened): one per run of equal confidences, up to the first point
/// with the last recall. The step curve that holds `pᵢ` over `(rᵢ₋₁, rᵢ]` (from `r₋₁ = 0`)
/// integrates to the AUC. Empty without estimates.
pub fn precision_recall_curve(estimates: &[(f64, bool)], failures: usize) -> Vec<(f64, f64)> {
    let n = estimates.len();
    if n == 0 {
        return Vec::new();
    }
    let mut sorted: Vec<(f64, bool)> = estimates.to_vec();
    sorted.sort_by(|a, b| b.0.total_cmp(&a.0));
    let denom = (n as f64 + failures as f64) as f32;
    let mut points: Vec<(f32, f64)> = Vec::new();
    let mut tp = 0u64;
    for (i, &(c, ok)) in sorted.iter().enumerate() {
        tp += ok as u64;
        let last_of_run = i + 1 == n || sorted[i + 1].0 != c;
        if last_of_run {
            let count = (i + 1) as f32;
            points.push((count / denom, tp as f64 / count as f64));
        }
    }
    // `rec.searchsorted(rec[-1])`: points past the first one with the last recall are dropped.
    let last = points.last().expect("n ≥ 1").0;
    let keep = points.iter().position(|p| p.0 >= last).expect("the last point") + 1;
    points.truncate(keep);
    points.into_iter().map(|(r, p)| (r as f64, p)).collect()
}

/// map-free's precision–recall curves ([`precision_recall_curve`]) of the pose and VCRE
/// thresholds over the frames [`mapfree`] scores: `None` unless every estimated frame has a
/// confidence (the VCRE curve also needs every estimated frame's intrinsics).
pub fn mapfree_precision_recall(scenes: &[SceneFrames], options: &ProtocolOptions) -> Option<MapfreeCurves> {
    let mut failures = 0;
    let mut pose = Vec::new();
    let mut vcre = Vec::new();
    let mut vcre_known = true;
    for s in scenes {
        for f in mapfree_frames(s, options.mapfree_subsample) {
            let Some((t, r, v)) = f.errors else {
                failures += 1;
                continue;
            };
            let c = f.confidence?;
            vcre_known &= v.is_some();
            let (pose_ok, vcre_ok) = mapfree_accepts(t, r, v.unwrap_or(f64::NAN));
            pose.push((c, pose_ok));
            vcre.push((c, vcre_ok));
        }
    }
    Some(MapfreeCurves {
        pose: precision_recall_curve(&pose, failures),
        vcre: vcre_known.then(|| precision_recall_curve(&vcre, failures)),
    })
}

/// map-free's precision–recall curves, `(recall, precision)` points.
#[derive(Clone, Debug, PartialEq)]
pub struct MapfreeCurves {
    /// At the pose threshold (25 cm, 5°).
    pub pose: Vec<(f64, f64)>,
    /// At VCRE < 90 px (`None` without intrinsics for every estimated frame).
    pub vcre: Option<Vec<(f64, f64)>>,
}
