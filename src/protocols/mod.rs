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

mod errors;
mod frame_errors;
mod manifest;
mod pgt_dcre;
mod render_depth;
mod scores;
mod table;

use std::collections::HashMap;

use crate::camera::{Intrinsics, Pose};
use crate::error::{escaped, Error, Result};
use crate::formats::{frame_key, PoseEntry, PoseFile};

pub use errors::{
    centre_distance_m, quat_sin_angle_deg, rodrigues_angle_deg, trace_angle_deg, vcre_grid, vcre_px,
};
pub use frame_errors::{frame_errors, ErrorSeries, FrameErrors};
pub use manifest::{read_mapfree_intrinsics, Manifest, ManifestScene};
pub use pgt_dcre::{depth_file_of, pgt_dcre, read_depth_mm, PgtDcre, PGT_DEPTH_RANGE_M};
pub use render_depth::{render_pgt_depth, DepthCamera};
pub use scores::{
    ace, hloc, ltvl, mapfree, mapfree_precision_recall, pgt, precision_recall_auc, precision_recall_curve,
    AceScene, AceScores, HlocScene, HlocScores, LtvlScene, LtvlScores, MapfreeCurves, MapfreeScores,
    PgtScene, PgtScores, ACE_THRESHOLDS, HLOC_THRESHOLDS_DEG, HLOC_THRESHOLDS_M, LTVL_THRESHOLDS,
    MAPFREE_POSE_THRESHOLD, MAPFREE_VCRE_THRESHOLD_PX,
};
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
///
/// A map-free ground truth ([`PoseFormat::Mapfree`](crate::formats::PoseFormat::Mapfree)) is keyed
/// as `benchmark/mapfree.py` keys it: by [`mapfree_frame_number`], both files read into a dict, so a
/// later line with the same number replaces an earlier one in its place (`seq1/frame_00000.jpg`
/// takes the place of the reference `seq0/frame_00000.jpg`), and an estimate whose name has no
/// frame number is unmatched.
pub fn pair_scene(
    scene: &str,
    ground_truth: &PoseFile,
    estimates: &PoseFile,
    intrinsics: Option<&HashMap<String, Intrinsics>>,
) -> Result<SceneFrames> {
    if ground_truth.format == crate::formats::PoseFormat::Mapfree {
        return pair_by_frame_number(scene, ground_truth, estimates, intrinsics);
    }
    let by_key: HashMap<String, usize> =
        estimates.entries.iter().enumerate().map(|(i, e)| (frame_key(&e.name), i)).collect();
    let mut frames = Vec::with_capacity(ground_truth.entries.len());
    let mut used = 0;
    for g in &ground_truth.entries {
        let gt = truth_pose(ground_truth, g)?;
        let est = by_key.get(&frame_key(&g.name)).map(|&i| &estimates.entries[i]);
        used += est.is_some() as usize;
        frames.push(frame_of(g, gt, est, intrinsics));
    }
    Ok(SceneFrames { scene: scene.to_string(), frames, unmatched_estimates: estimates.entries.len() - used })
}

/// The pose of ground-truth entry `g` of `file`, or an error naming the file and the line.
fn truth_pose(file: &PoseFile, g: &PoseEntry) -> Result<Pose> {
    g.pose.ok_or_else(|| {
        Error::invalid(
            format!("{}:{}", file.path.display(), g.line),
            format!("ground-truth entry `{}` has no pose", escaped(&g.name)),
        )
    })
}

/// The frame of ground-truth entry `g` (its pose `gt`) with the estimate `est`, and the
/// intrinsics of its [`frame_key`].
fn frame_of(
    g: &PoseEntry,
    gt: Pose,
    est: Option<&PoseEntry>,
    intrinsics: Option<&HashMap<String, Intrinsics>>,
) -> ProtocolFrame {
    ProtocolFrame {
        name: g.name.clone(),
        ground_truth: gt,
        estimate: est.and_then(|e| e.pose),
        confidence: est.and_then(|e| e.confidence),
        intrinsics: intrinsics.and_then(|m| m.get(&frame_key(&g.name)).copied()),
        depth: None,
        focal: g.focal,
    }
}

/// The frame number map-free's evaluator reads from an image name: `int(name[-9:-4])` (the five
/// characters before a four-character extension, `seq1/frame_00042.jpg` → 42), with Python's
/// slicing and `int` rules (surrounding whitespace, a sign, `_` between digits); `None` where
/// `int` raises.
pub fn mapfree_frame_number(name: &str) -> Option<i64> {
    let chars: Vec<char> = name.chars().collect();
    let n = chars.len();
    let (start, end) = (n.saturating_sub(9), n.saturating_sub(4));
    let slice: String = if start < end { chars[start..end].iter().collect() } else { String::new() };
    let t = slice.trim();
    let (sign, digits) = match t.strip_prefix('-') {
        Some(d) => (-1, d),
        None => (1, t.strip_prefix('+').unwrap_or(t)),
    };
    let ok = !digits.is_empty()
        && !digits.starts_with('_')
        && !digits.ends_with('_')
        && !digits.contains("__")
        && digits.chars().all(|c| c.is_ascii_digit() || c == '_');
    if !ok {
        return None;
    }
    digits.replace('_', "").parse::<i64>().ok().map(|v| sign * v)
}

/// [`pair_scene`] of a map-free ground truth: frames keyed by [`mapfree_frame_number`].
fn pair_by_frame_number(
    scene: &str,
    ground_truth: &PoseFile,
    estimates: &PoseFile,
    intrinsics: Option<&HashMap<String, Intrinsics>>,
) -> Result<SceneFrames> {
    let mut order: Vec<i64> = Vec::new();
    let mut truth: HashMap<i64, (&PoseEntry, Pose)> = HashMap::new();
    for g in &ground_truth.entries {
        let number = mapfree_frame_number(&g.name).ok_or_else(|| {
            Error::invalid(
                format!("{}:{}", ground_truth.path.display(), g.line),
                format!("ground-truth entry `{}` has no frame number (`…frame_NNNNN.jpg`)", escaped(&g.name)),
            )
        })?;
        let gt = truth_pose(ground_truth, g)?;
        if truth.insert(number, (g, gt)).is_none() {
            order.push(number);
        }
    }
    let mut by_number: HashMap<i64, &PoseEntry> = HashMap::new();
    let mut unnumbered = 0;
    for e in &estimates.entries {
        // The script skips a line without a pose (NaN, a zero quaternion) before it keys it: such
        // a line replaces no earlier estimate.
        match mapfree_frame_number(&e.name) {
            Some(n) if e.pose.is_some() || !by_number.contains_key(&n) => {
                by_number.insert(n, e);
            }
            Some(_) => {}
            None => unnumbered += 1,
        }
    }
    let used = by_number.keys().filter(|n| truth.contains_key(n)).count();
    let frames = order
        .iter()
        .map(|n| {
            let (g, gt) = truth[n];
            frame_of(g, gt, by_number.get(n).copied(), intrinsics)
        })
        .collect();
    Ok(SceneFrames {
        scene: scene.to_string(),
        frames,
        unmatched_estimates: unnumbered + by_number.len() - used,
    })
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
