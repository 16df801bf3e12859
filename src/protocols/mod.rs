//! Each benchmark's own scoring protocol (docs/protocols.md), from one evaluation core: per scene,
//! the ground-truth frames in file order, each with its estimate or none.
//!
//! | protocol | public evaluator it follows | headline numbers |
//! |---|---|---|
//! | [`Protocol::Pgt`] | tsattler/visloc_pseudo_gt_limitations `evaluate_estimates.py`, `evaluation_util.py` | recall of max(rot °, trans cm) < 5, per scene and the mean of the scene recalls |
//! | [`Protocol::Ace`] | nianticlabs/ace `test_ace.py` (DSAC* `test.py`) | 10 cm/5°, 5 cm/5°, 2 cm/2°, 1 cm/1° accuracy, median errors `sorted[n // 2]` |
//! | [`Protocol::Hloc`] | cvg/Hierarchical-Localization `pipelines/Cambridge/utils.py` `evaluate` | median errors (`np.median`), recall at the 1/2/3/5/25/50/500 cm ladder |
//! | [`Protocol::Mapfree`] | nianticlabs/map-free-reloc `benchmark/mapfree.py`, `benchmark/utils.py` | average median errors and VCRE, precision and AUC at 25 cm/5° and VCRE < 90 px, fraction estimated |
//! | [`Protocol::Ltvl`] | visuallocalization.net's (0.25 m, 2°), (0.5 m, 5°), (5 m, 10°) | percentage localized per threshold pair |
//! | [`Protocol::Rio10`] | the RIO10 evaluation (`crate::eval`) | Table 3 |
//!
//! The per-frame errors are the public definitions, in f64: [`centre_distance_m`],
//! [`rodrigues_angle_deg`] (pgt, ace), [`trace_angle_deg`] (hloc, ltvl), [`quat_sin_angle_deg`]
//! (map-free), [`vcre_px`]. A missing estimate follows each protocol's own policy.

mod manifest;
mod pgt_dcre;
mod table;

use std::collections::HashMap;

use glam::{DMat3, DMat4, DVec3};

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::formats::{frame_key, PoseFile};

pub use manifest::{read_mapfree_intrinsics, Manifest, ManifestScene};
pub use pgt_dcre::{depth_file_of, pgt_dcre, read_depth_mm, PgtDcre, PGT_DEPTH_RANGE_M};
pub use table::{tables, write_tables, Table, Written};

/// A benchmark protocol.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Protocol {
    /// RIO10 (Table 3; scored by [`crate::eval`]).
    Rio10,
    /// The pseudo-ground-truth study's recall.
    Pgt,
    /// ACE / DSAC* accuracies and medians.
    Ace,
    /// hloc's medians and recall ladder.
    Hloc,
    /// The map-free benchmark.
    Mapfree,
    /// The long-term visual localization benchmark's threshold triplets.
    Ltvl,
}

impl Protocol {
    /// Every protocol.
    pub const ALL: [Protocol; 6] =
        [Protocol::Rio10, Protocol::Pgt, Protocol::Ace, Protocol::Hloc, Protocol::Mapfree, Protocol::Ltvl];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Rio10 => "rio10",
            Protocol::Pgt => "pgt",
            Protocol::Ace => "ace",
            Protocol::Hloc => "hloc",
            Protocol::Mapfree => "mapfree",
            Protocol::Ltvl => "ltvl",
        }
    }

    /// The protocol called `name` (`dsac` is accepted for ace).
    pub fn from_name(name: &str) -> Option<Protocol> {
        if name == "dsac" {
            return Some(Protocol::Ace);
        }
        Protocol::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// One ground-truth frame and its estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct ProtocolFrame {
    /// The frame's name (for messages and per-frame outputs).
    pub name: String,
    /// Ground truth, camera-to-world.
    pub ground_truth: Pose,
    /// The estimate, camera-to-world; `None` = missing (each protocol's policy applies).
    pub estimate: Option<Pose>,
    /// The estimate's confidence (map-free's AUC), when the file gives one.
    pub confidence: Option<f64>,
    /// The frame's intrinsics (map-free's VCRE), when known.
    pub intrinsics: Option<Intrinsics>,
    /// The frame's depth file (16-bit millimetres) for the pgt DCRE, when known.
    pub depth: Option<std::path::PathBuf>,
    /// The ground truth's RGB focal length in pixels (the pgt files' ninth field), when known.
    pub focal: Option<f64>,
}

/// The frames of one scene, in ground-truth file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneFrames {
    /// The scene's name.
    pub scene: String,
    /// Its ground-truth frames.
    pub frames: Vec<ProtocolFrame>,
    /// Estimates whose name matches no ground-truth frame (ignored, as every public evaluator
    /// does; counted so that a naming mismatch shows).
    pub unmatched_estimates: usize,
}

/// Pairs a scene's ground truth with a method's estimates by [`frame_key`] (the name without its
/// image extension): one [`ProtocolFrame`] per ground-truth entry, in file order, with the
/// estimate of the same key (or none), its confidence and the frame's intrinsics from
/// `intrinsics` (keyed by [`frame_key`] too).
///
/// Errors: a ground-truth entry without a pose (NaN, zero quaternion) is an [`Error::Invalid`]
/// naming the file and the line: ground truth is never dropped silently.
pub fn pair_scene(
    scene: &str,
    ground_truth: &PoseFile,
    estimates: &PoseFile,
    intrinsics: Option<&HashMap<String, Intrinsics>>,
) -> Result<SceneFrames> {
    let by_key: HashMap<String, usize> =
        estimates.entries.iter().enumerate().map(|(i, e)| (frame_key(&e.name), i)).collect();
    let mut frames = Vec::with_capacity(ground_truth.entries.len());
    let mut used = 0;
    for g in &ground_truth.entries {
        let Some(gt) = g.pose else {
            return Err(Error::invalid(
                format!("{}:{}", ground_truth.path.display(), g.line),
                format!("ground-truth entry `{}` has no pose", g.name),
            ));
        };
        let key = frame_key(&g.name);
        let est = by_key.get(&key).map(|&i| &estimates.entries[i]);
        used += est.is_some() as usize;
        frames.push(ProtocolFrame {
            name: g.name.clone(),
            ground_truth: gt,
            estimate: est.and_then(|e| e.pose),
            confidence: est.and_then(|e| e.confidence),
            intrinsics: intrinsics.and_then(|m| m.get(&key).copied()),
            depth: None,
            focal: g.focal,
        });
    }
    Ok(SceneFrames { scene: scene.to_string(), frames, unmatched_estimates: estimates.entries.len() - used })
}

/// Options of the protocols.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ProtocolOptions {
    /// pgt: the recall threshold on max(rotation °, translation cm), or on the DCRE in pixels;
    /// default 5.
    pub pgt_threshold: f64,
    /// pgt: which error the recall counts (`--error_type` of the study's script).
    pub pgt_error: PgtError,
    /// pgt DCRE: the RGB image width in pixels (the config's `image_width`; 640 for 7-Scenes
    /// and 12-Scenes).
    pub pgt_rgb_width: f64,
    /// pgt DCRE: the RGB focal length for frames whose ground truth gives none (7-Scenes'
    /// `pose.txt`; the study's D-SLAM files give 525).
    pub pgt_focal: Option<f64>,
    /// hloc: skip frames without an estimate (`only_localized=True`) instead of counting them as
    /// infinite translation and 180° error.
    pub hloc_only_localized: bool,
    /// ltvl: `(metres, degrees)` pairs; default (0.25, 2), (0.5, 5), (5, 10).
    pub ltvl_thresholds: Vec<(f64, f64)>,
    /// map-free: every n-th ground-truth frame is scored; default 5.
    pub mapfree_subsample: usize,
    /// Also report the median over all ground-truth frames with a missing estimate as an
    /// infinite error (`median_all_*`), beside each protocol's own median.
    pub median_all: bool,
}

impl Default for ProtocolOptions {
    fn default() -> Self {
        ProtocolOptions {
            pgt_threshold: 5.0,
            pgt_error: PgtError::Pose,
            pgt_rgb_width: 640.0,
            pgt_focal: None,
            hloc_only_localized: false,
            ltvl_thresholds: LTVL_THRESHOLDS.to_vec(),
            mapfree_subsample: 5,
            median_all: false,
        }
    }
}

/// The error the pgt recall counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub enum PgtError {
    /// max(rotation °, translation cm).
    #[default]
    Pose,
    /// The largest DCRE of the frame, pixels ([`pgt_dcre`]).
    DcreMax,
    /// The mean DCRE of the frame, pixels.
    DcreMean,
}

impl PgtError {
    /// `pose`, `dcre_max`, `dcre_mean` (the study's names).
    pub fn name(self) -> &'static str {
        match self {
            PgtError::Pose => "pose",
            PgtError::DcreMax => "dcre_max",
            PgtError::DcreMean => "dcre_mean",
        }
    }
}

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

/// Distance between the camera centres, metres (every protocol's translation error).
pub fn centre_distance_m(ground_truth: &Pose, estimate: &Pose) -> f64 {
    (estimate.center() - ground_truth.center()).length()
}

fn rot(p: &Pose) -> DMat3 {
    DMat3::from_mat4(p.world_from_camera)
}

/// `trace(R_est · R_gtᵀ)`, the same for camera-to-world and world-to-camera rotations.
fn relative_trace(ground_truth: &Pose, estimate: &Pose) -> f64 {
    let (a, b) = (rot(ground_truth), rot(estimate));
    a.x_axis.dot(b.x_axis) + a.y_axis.dot(b.y_axis) + a.z_axis.dot(b.z_axis)
}

/// The rotation error of the pgt study and of ACE / DSAC*: the norm of OpenCV's `cv2.Rodrigues`
/// of `R_est · R_gtᵀ` (camera-to-world), degrees. Rodrigues' rule: `c = clip((trace − 1) / 2,
/// −1, 1)`, `s = ‖(R₂₁ − R₁₂, R₀₂ − R₂₀, R₁₀ − R₀₁)‖ / 2`; the angle is `acos(c)`, except 0 when
/// `s < 1e-5` and `c > 0` (OpenCV's small-angle branch). OpenCV first re-orthonormalises the
/// matrix with an SVD, which changes nothing measurable for rigid f64 poses.
pub fn rodrigues_angle_deg(ground_truth: &Pose, estimate: &Pose) -> f64 {
    let m = rot(estimate) * rot(ground_truth).transpose();
    let r = DVec3::new(m.y_axis.z - m.z_axis.y, m.z_axis.x - m.x_axis.z, m.x_axis.y - m.y_axis.x);
    let s = (r.length_squared() * 0.25).sqrt();
    let c = ((m.x_axis.x + m.y_axis.y + m.z_axis.z - 1.0) * 0.5).clamp(-1.0, 1.0);
    if s < 1e-5 && c > 0.0 {
        return 0.0;
    }
    c.acos() * 180.0 / std::f64::consts::PI
}

/// hloc's rotation error: `rad2deg(|arccos(clip((trace(R_gtᵀ·R) − 1) / 2, −1, 1))|)` with the
/// world-to-camera rotations (equal to the same trace of the camera-to-world ones), degrees.
pub fn trace_angle_deg(ground_truth: &Pose, estimate: &Pose) -> f64 {
    let c = ((relative_trace(ground_truth, estimate) - 1.0) / 2.0).clamp(-1.0, 1.0);
    c.acos().abs().to_degrees()
}

/// map-free's rotation error (`quat_angle_error`, variant `sin`): `arcsin(‖vec(q₁·q₂⁻¹)‖) ·
/// 114.59155902616465` with the unit camera-to-world quaternions, degrees. As in numpy, a vector
/// norm above 1 (rounding at 180°) gives NaN.
pub fn quat_sin_angle_deg(ground_truth: &Pose, estimate: &Pose) -> f64 {
    let (q1, q2) = (estimate.quat(), ground_truth.quat());
    let v = (q1 * q2.conjugate()).xyz().length();
    v.asin() * 114.59155902616465
}

/// The virtual 3D points of map-free's VCRE (`get_grid_multipleheight`), camera coordinates:
/// x in 7 steps of 0.3 m centred on 0, y in 4 steps centred on 0, z from 1.8 m in 7 steps of
/// 0.3 m (196 points).
pub fn vcre_grid() -> Vec<DVec3> {
    let mut out = Vec::with_capacity(196);
    for y in 0..4 {
        for x in 0..7 {
            for z in 0..7 {
                out.push(DVec3::new((x as f64 - 3.0) * 0.3, (y as f64 - 1.5) * 0.3, z as f64 * 0.3 + 1.8));
            }
        }
    }
    out
}

/// map-free's virtual correspondence reprojection error, pixels: the grid points of
/// [`vcre_grid`] in front of the ground-truth camera, projected by the ground-truth camera and by
/// the estimate (`inv(P_est) · P_gt`), each projection clipped to `[0, W] × [0, H]`; the mean of
/// the distances. The intrinsics are rounded to f32 first, as `load_K` stores them.
pub fn vcre_px(ground_truth: &Pose, estimate: &Pose, k: &Intrinsics) -> f64 {
    let f = |v: f64| v as f32 as f64;
    let (fx, fy, cx, cy) = (f(k.fx), f(k.fy), f(k.cx), f(k.cy));
    let (w, h) = (k.width as f64, k.height as f64);
    let project = |p: DVec3| {
        let (u, v) = ((fx * p.x + cx * p.z) / p.z, (fy * p.y + cy * p.z) / p.z);
        (u.clamp(0.0, w), v.clamp(0.0, h))
    };
    let residual: DMat4 = estimate.world_from_camera.inverse() * ground_truth.world_from_camera;
    let grid = vcre_grid();
    let mut sum = 0.0;
    for p in &grid {
        let (u0, v0) = project(*p);
        let (u1, v1) = project(residual.transform_point3(*p));
        sum += ((u0 - u1).powi(2) + (v0 - v1).powi(2)).sqrt();
    }
    sum / grid.len() as f64
}

/// numpy's `np.median`: the middle value, the mean of the two middle values for an even count
/// (∞ + finite = ∞). NaN when `v` is empty. Reorders `v`.
pub(crate) fn np_median(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    let (_, hi, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    let hi = *hi;
    if n % 2 == 1 {
        return hi;
    }
    let lo = v[..n / 2].iter().copied().max_by(f64::total_cmp).expect("n ≥ 2");
    (lo + hi) / 2.0
}

/// ACE's and DSAC*'s median: `sorted(v)[len(v) // 2]` (the upper middle for an even count).
pub(crate) fn upper_median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let n = v.len();
    *v.select_nth_unstable_by(n / 2, f64::total_cmp).1
}

/// Fraction of `pred` over `n` (NaN for `n = 0`).
fn fraction(count: usize, n: usize) -> f64 {
    count as f64 / n as f64
}

/// Per-frame errors of one protocol: `(translation m, rotation °)`, `None` when missing.
fn errors(scene: &SceneFrames, angle: fn(&Pose, &Pose) -> f64) -> Vec<Option<(f64, f64)>> {
    scene
        .frames
        .iter()
        .map(|f| {
            f.estimate.as_ref().map(|e| (centre_distance_m(&f.ground_truth, e), angle(&f.ground_truth, e)))
        })
        .collect()
}

/// The medians over all ground-truth frames, a missing estimate counted as infinite (numpy's
/// median).
fn median_all(errs: &[Option<(f64, f64)>]) -> (f64, f64) {
    let mut t: Vec<f64> = errs.iter().map(|e| e.map_or(f64::INFINITY, |e| e.0)).collect();
    let mut r: Vec<f64> = errs.iter().map(|e| e.map_or(f64::INFINITY, |e| e.1)).collect();
    (np_median(&mut t), np_median(&mut r))
}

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

/// Scores the pgt protocol: per frame `max(r_err, 100·t_err)` with [`rodrigues_angle_deg`] and
/// [`centre_distance_m`] (or with [`PgtError::DcreMax`] / [`PgtError::DcreMean`] the frame's
/// [`pgt_dcre`] from its depth file), ∞ when missing; recall `mean(errors < threshold)` per
/// scene; the mean of the scene recalls. A depth file that cannot be read is ∞ and counted in
/// `no_depth`.
pub fn pgt(scenes: &[SceneFrames], options: &ProtocolOptions) -> PgtScores {
    let mut out = Vec::with_capacity(scenes.len());
    for s in scenes {
        let mut no_depth = 0;
        let mut e: Vec<f64> = match options.pgt_error {
            PgtError::Pose => errors(s, rodrigues_angle_deg)
                .into_iter()
                .map(|e| e.map_or(f64::INFINITY, |(t, r)| r.max(t * 100.0)))
                .collect(),
            kind => s
                .frames
                .iter()
                .map(|f| {
                    let Some(est) = &f.estimate else { return f64::INFINITY };
                    let dcre =
                        f.depth.as_ref().zip(f.focal.or(options.pgt_focal)).and_then(|(path, focal)| {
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
        for f in s.frames.iter().step_by(step) {
            frames += 1;
            let Some(e) = &f.estimate else {
                failures += 1;
                all.push(None);
                continue;
            };
            let te = centre_distance_m(&f.ground_truth, e);
            let re = quat_sin_angle_deg(&f.ground_truth, e);
            let ve = match &f.intrinsics {
                Some(k) => vcre_px(&f.ground_truth, e, k),
                None => {
                    vcre_known = false;
                    f64::NAN
                }
            };
            conf_known &= f.confidence.is_some();
            all.push(Some((te, re)));
            t.push(te);
            r.push(re);
            v.push(ve);
            let pose_ok = te < MAPFREE_POSE_THRESHOLD.0 && re < MAPFREE_POSE_THRESHOLD.1;
            scored.push((f.confidence.unwrap_or(f64::NAN), pose_ok, ve < MAPFREE_VCRE_THRESHOLD_PX));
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
    let n = estimates.len();
    if n == 0 {
        return f64::NAN;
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
    let mut auc = 0.0;
    let mut previous = 0.0f32;
    for &(r, p) in &points[..keep] {
        auc += (r - previous) as f64 * p;
        previous = r;
    }
    auc.abs()
}

/// Every requested protocol's scores of one method.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MethodScores {
    /// The method.
    pub method: String,
    /// pgt.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pgt: Option<PgtScores>,
    /// ace.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ace: Option<AceScores>,
    /// hloc.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hloc: Option<HlocScores>,
    /// map-free.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mapfree: Option<MapfreeScores>,
    /// ltvl.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ltvl: Option<LtvlScores>,
    /// Estimates whose name matched no ground-truth frame, over all scenes.
    pub unmatched_estimates: usize,
}

/// Scores `method`'s frames with each of `protocols` ([`Protocol::Rio10`] is skipped: it is
/// [`crate::eval`]'s).
pub fn score(
    method: &str,
    scenes: &[SceneFrames],
    protocols: &[Protocol],
    options: &ProtocolOptions,
) -> MethodScores {
    let mut out = MethodScores {
        method: method.to_string(),
        unmatched_estimates: scenes.iter().map(|s| s.unmatched_estimates).sum(),
        ..MethodScores::default()
    };
    for p in protocols {
        match p {
            Protocol::Rio10 => {}
            Protocol::Pgt => out.pgt = Some(pgt(scenes, options)),
            Protocol::Ace => out.ace = Some(ace(scenes, options)),
            Protocol::Hloc => out.hloc = Some(hloc(scenes, options)),
            Protocol::Mapfree => out.mapfree = Some(mapfree(scenes, options)),
            Protocol::Ltvl => out.ltvl = Some(ltvl(scenes, options)),
        }
    }
    out
}

#[cfg(test)]
mod tests;
