//! The convention check: whether a prediction file looks written in the other convention
//! (camera-to-world read as world-to-camera or the reverse).

use std::collections::HashMap;

use super::{frame_key, PoseFile};
use crate::camera::Pose;

/// The rule that flags a prediction file written in the other convention, and its verdict.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ConventionCheck {
    /// Frames with both a ground-truth and a predicted pose.
    pub frames: usize,
    /// Median distance between predicted and ground-truth camera centres, metres, as read.
    pub median_as_read_m: f64,
    /// The same median after inverting every prediction.
    pub median_inverted_m: f64,
}

impl ConventionCheck {
    /// The factor by which the median must fall: 10.
    pub const FACTOR: f64 = 10.0;
    /// Frames needed before the check says anything: 3.
    pub const MIN_FRAMES: usize = 3;

    /// True when the predictions look inverted: at least [`ConventionCheck::MIN_FRAMES`] frames
    /// and `median_inverted_m · 10 ≤ median_as_read_m` with `median_as_read_m > 0`.
    pub fn looks_swapped(&self) -> bool {
        self.frames >= Self::MIN_FRAMES
            && self.median_as_read_m > 0.0
            && self.median_inverted_m * Self::FACTOR <= self.median_as_read_m
    }
}

/// Compares each prediction with the ground truth of the same [`frame_key`] (both camera-to-world
/// as read) and with its inverse; `None` when no frame has both.
pub fn convention_check<'a>(
    ground_truth: &HashMap<String, Pose>,
    predictions: impl IntoIterator<Item = (&'a str, &'a Pose)>,
) -> Option<ConventionCheck> {
    let mut as_read = Vec::new();
    let mut inverted = Vec::new();
    for (name, p) in predictions {
        let Some(gt) = ground_truth.get(&frame_key(name)) else { continue };
        if !p.is_valid() || !gt.is_valid() {
            continue;
        }
        as_read.push((p.center() - gt.center()).length());
        let inv = Pose::new(p.camera_from_world());
        inverted.push((inv.center() - gt.center()).length());
    }
    if as_read.is_empty() {
        return None;
    }
    Some(ConventionCheck {
        frames: as_read.len(),
        median_as_read_m: median(&mut as_read),
        median_inverted_m: median(&mut inverted),
    })
}

/// [`convention_check`] of a pose file, with a `log::warn!` naming the file, the convention it was
/// read in and the one that fits, when [`ConventionCheck::looks_swapped`]. Returns the check.
pub fn convention_warning(file: &PoseFile, ground_truth: &HashMap<String, Pose>) -> Option<ConventionCheck> {
    let check = convention_check(
        ground_truth,
        file.entries.iter().filter_map(|e| e.pose.as_ref().map(|p| (e.name.as_str(), p))),
    )?;
    if check.looks_swapped() {
        let read = file.format.convention();
        log::warn!(
            "{}: the poses look {} but were read as {} ({}): the median distance to the ground-truth camera \
             centres is {:.3} m as read and {:.3} m with every pose inverted ({} frames); check --format",
            file.path.display(),
            read.other().name(),
            read.name(),
            file.format.name(),
            check.median_as_read_m,
            check.median_inverted_m,
            check.frames
        );
    }
    Some(check)
}

/// Median of `v` (mean of the two middle values for an even count); sorts `v`.
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
