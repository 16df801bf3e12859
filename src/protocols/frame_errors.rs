//! Each protocol's per-frame errors of one scene, as its scorer computes them: the report's
//! cumulative curves are drawn from these.

use super::errors::errors;
use super::scores::{mapfree_frames, pgt_frame_errors};
use super::{
    rodrigues_angle_deg, trace_angle_deg, PgtError, Protocol, ProtocolOptions, SceneFrames, ACE_THRESHOLDS,
    HLOC_THRESHOLDS_DEG, HLOC_THRESHOLDS_M, MAPFREE_POSE_THRESHOLD, MAPFREE_VCRE_THRESHOLD_PX,
};

/// One error of a protocol over the frames it scores.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorSeries {
    /// What the error is, with its unit (`max(rotation °, translation cm)`, `translation (m)`, …).
    pub label: String,
    /// The protocol's thresholds on this error.
    pub thresholds: Vec<f64>,
    /// Per scored frame: `None` without an estimate, `∞` for an estimate the error cannot be
    /// computed for (the pgt DCRE without a depth file).
    pub values: Vec<Option<f64>>,
}

/// The per-frame errors one protocol scores a scene with.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameErrors {
    /// The protocol.
    pub protocol: Protocol,
    /// The scored frames: indices into [`SceneFrames::frames`] (map-free: every n-th; hloc with
    /// `only_localized`: the estimated ones; else all).
    pub frames: Vec<usize>,
    /// Each error of the protocol, over [`FrameErrors::frames`].
    pub series: Vec<ErrorSeries>,
    /// The estimates' confidences over [`FrameErrors::frames`] (map-free), when given.
    pub confidences: Vec<Option<f64>>,
}

fn unique(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The per-frame errors `protocol` scores `scene` with, with the same definitions, frame
/// selection and missing-estimate policy as its scorer ([`super::pgt`], [`super::ace`],
/// [`super::hloc`], [`super::mapfree`], [`super::ltvl`]): pgt its error (max(rotation °,
/// translation cm) or the DCRE in pixels); ace translation (cm) and rotation (°, Rodrigues);
/// hloc and ltvl translation (m) and rotation (°, trace); map-free translation (m), rotation (°,
/// quaternion) and, with intrinsics for every estimated frame, VCRE (px). `None` for
/// [`Protocol::Rio10`] (scored by [`crate::eval`]).
pub fn frame_errors(
    scene: &SceneFrames,
    protocol: Protocol,
    options: &ProtocolOptions,
) -> Option<FrameErrors> {
    let all: Vec<usize> = (0..scene.frames.len()).collect();
    let estimated = |i: usize| scene.frames[i].estimate.is_some();
    let confidences = |frames: &[usize]| -> Vec<Option<f64>> {
        frames.iter().map(|&i| scene.frames[i].estimate.and(scene.frames[i].confidence)).collect()
    };
    let pair = |angle: fn(&crate::camera::Pose, &crate::camera::Pose) -> f64, t_scale: f64| {
        let e = errors(scene, angle);
        (
            e.iter().map(|e| e.map(|e| e.0 * t_scale)).collect::<Vec<_>>(),
            e.iter().map(|e| e.map(|e| e.1)).collect::<Vec<_>>(),
        )
    };
    let out = match protocol {
        Protocol::Rio10 => return None,
        Protocol::Pgt => {
            let (e, _) = pgt_frame_errors(scene, options);
            let label = match options.pgt_error {
                PgtError::Pose => "max(rotation °, translation cm)",
                PgtError::DcreMax => "DCRE max (px)",
                PgtError::DcreMean => "DCRE mean (px)",
            };
            let values = e.iter().zip(&all).map(|(v, &i)| estimated(i).then_some(*v)).collect();
            FrameErrors {
                protocol,
                series: vec![ErrorSeries {
                    label: label.into(),
                    thresholds: vec![options.pgt_threshold],
                    values,
                }],
                confidences: confidences(&all),
                frames: all,
            }
        }
        Protocol::Ace => {
            let (t, r) = pair(rodrigues_angle_deg, 100.0);
            FrameErrors {
                protocol,
                series: vec![
                    ErrorSeries {
                        label: "translation (cm)".into(),
                        thresholds: unique(ACE_THRESHOLDS.iter().map(|t| t.0).collect()),
                        values: t,
                    },
                    ErrorSeries {
                        label: "rotation (°)".into(),
                        thresholds: unique(ACE_THRESHOLDS.iter().map(|t| t.1).collect()),
                        values: r,
                    },
                ],
                confidences: confidences(&all),
                frames: all,
            }
        }
        Protocol::Hloc | Protocol::Ltvl => {
            let (mut t, mut r) = pair(trace_angle_deg, 1.0);
            let mut frames = all;
            if protocol == Protocol::Hloc && options.hloc_only_localized {
                frames.retain(|&i| estimated(i));
                t.retain(Option::is_some);
                r.retain(Option::is_some);
            }
            let (tt, tr) = if protocol == Protocol::Hloc {
                (HLOC_THRESHOLDS_M.to_vec(), HLOC_THRESHOLDS_DEG.to_vec())
            } else {
                (
                    options.ltvl_thresholds.iter().map(|t| t.0).collect(),
                    options.ltvl_thresholds.iter().map(|t| t.1).collect(),
                )
            };
            FrameErrors {
                protocol,
                series: vec![
                    ErrorSeries { label: "translation (m)".into(), thresholds: unique(tt), values: t },
                    ErrorSeries { label: "rotation (°)".into(), thresholds: unique(tr), values: r },
                ],
                confidences: confidences(&frames),
                frames,
            }
        }
        Protocol::Mapfree => {
            let scored = mapfree_frames(scene, options.mapfree_subsample);
            let frames: Vec<usize> = scored.iter().map(|f| f.index).collect();
            let vcre_known = scored.iter().all(|f| f.errors.is_none_or(|e| e.2.is_some()));
            let mut series = vec![
                ErrorSeries {
                    label: "translation (m)".into(),
                    thresholds: vec![MAPFREE_POSE_THRESHOLD.0],
                    values: scored.iter().map(|f| f.errors.map(|e| e.0)).collect(),
                },
                ErrorSeries {
                    label: "rotation (°)".into(),
                    thresholds: vec![MAPFREE_POSE_THRESHOLD.1],
                    values: scored.iter().map(|f| f.errors.map(|e| e.1)).collect(),
                },
            ];
            if vcre_known {
                series.push(ErrorSeries {
                    label: "VCRE (px)".into(),
                    thresholds: vec![MAPFREE_VCRE_THRESHOLD_PX],
                    values: scored.iter().map(|f| f.errors.and_then(|e| e.2)).collect(),
                });
            }
            FrameErrors {
                protocol,
                series,
                confidences: scored.iter().map(|f| f.confidence).collect(),
                frames,
            }
        }
    };
    Some(out)
}
