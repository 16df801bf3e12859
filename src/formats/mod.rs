//! The pose files of the field's re-localization tools (docs/protocols.md, "Which file, which
//! convention"): read, write and convert them, with the convention of each one explicit.
//!
//! | format | line | convention |
//! |---|---|---|
//! | [`PoseFormat::Rio10`] | `seqXX_YY/frame-NNNNNN qw qx qy qz tx ty tz` | camera-to-world |
//! | [`PoseFormat::Hloc`] (hloc, long-term visual localization) | `name qw qx qy qz tx ty tz` | world-to-camera |
//! | [`PoseFormat::Pgt`] (visloc_pseudo_gt_limitations) | `rgb_file qw qx qy qz tx ty tz [f]` | world-to-camera |
//! | [`PoseFormat::Ace`] (ACE, DSAC*) | `file qw qx qy qz tx ty tz …` (extra columns ignored) | world-to-camera |
//! | [`PoseFormat::Kapture`] (`trajectories.txt`) | `timestamp, device_id, qw, qx, qy, qz, tx, ty, tz` | world-to-device |
//! | [`PoseFormat::Mapfree`] (`pose_<scene>.txt`) | `frame_path qw qx qy qz tx ty tz [confidence]` | world-to-camera |
//! | [`PoseFormat::Cambridge`] (`dataset_test.txt`) | 3 header lines, then `image X Y Z W P Q R` | camera centre + world-to-camera rotation |
//! | [`PoseFormat::Colmap`] (`images.txt`) | `IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME`, then a points line | world-to-camera |
//!
//! Every reader returns a [`PoseFile`] whose entries hold the library's [`Pose`]
//! (camera-to-world) whatever the file's convention; every writer takes camera-to-world poses and
//! writes the format's own convention. The reading rules are those of the RIO10 pose lines
//! (`dataset::Predictions`): blank lines and `#` comments are skipped; `NaN` or infinite values and
//! a zero quaternion mean "no pose" for that entry (recorded); quaternions are normalised (a norm
//! off by more than 1e-3 is recorded); a later entry for the same name replaces an earlier one
//! (recorded); a wrong field count or a token that is not a number is an [`Error::Parse`](crate::error::Error::Parse) naming
//! the file and the 1-based line, or with `lenient` a skipped line that is counted.
//!
//! [`convention_warning`] checks whether a prediction file looks written in the other convention.

mod convention;
mod read;
#[cfg(feature = "zip")]
mod submission;
mod write;

use std::path::PathBuf;

use crate::camera::Pose;
use crate::dataset::ParseIssues;

pub use convention::{convention_check, convention_warning, ConventionCheck};
pub use read::detect_format;
#[cfg(feature = "zip")]
pub use submission::{is_zip, read_mapfree_submission, SUBMISSION_ENTRY_LIMIT};
pub use write::write_pose_file;

/// Which way a file's poses map points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Convention {
    /// Camera coordinates → world coordinates: the translation is the camera centre (RIO10, the
    /// library's [`Pose`]).
    CameraToWorld,
    /// World coordinates → camera coordinates: the translation is `−R·c` (COLMAP, hloc, ACE,
    /// DSAC*, kapture, map-free).
    WorldToCamera,
}

impl Convention {
    /// The other convention.
    pub fn other(self) -> Convention {
        match self {
            Convention::CameraToWorld => Convention::WorldToCamera,
            Convention::WorldToCamera => Convention::CameraToWorld,
        }
    }

    /// `camera-to-world` or `world-to-camera`.
    pub fn name(self) -> &'static str {
        match self {
            Convention::CameraToWorld => "camera-to-world",
            Convention::WorldToCamera => "world-to-camera",
        }
    }
}

/// A pose-file format (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum PoseFormat {
    /// RIO10: `seqXX_YY/frame-NNNNNN qw qx qy qz tx ty tz`, camera-to-world.
    Rio10,
    /// hloc and the long-term visual localization benchmark: `name qw qx qy qz tx ty tz`,
    /// world-to-camera (hloc's `localize_sfm.py` writes it; the benchmark's server reads it).
    Hloc,
    /// The pseudo-ground-truth study (tsattler/visloc_pseudo_gt_limitations, `pgt/` and
    /// `estimates/`): `rgb_file qw qx qy qz tx ty tz [f]`, world-to-camera; the optional ninth
    /// field is the focal length in pixels.
    Pgt,
    /// ACE's `test_ace.py` and DSAC*'s `test.py` pose logs: `file qw qx qy qz tx ty tz` then extra
    /// columns (rotation and translation error, inlier count) that are ignored; world-to-camera.
    Ace,
    /// kapture `sensors/trajectories.txt`: `timestamp, device_id, qw, qx, qy, qz, tx, ty, tz`,
    /// world-to-device; the image names come from `records_camera.txt` beside it.
    Kapture,
    /// The map-free benchmark's `pose_<scene>.txt` (submission) and `poses.txt` (ground truth):
    /// `frame_path qw qx qy qz tx ty tz [confidence]`, world-to-camera.
    Mapfree,
    /// Cambridge Landmarks `dataset_train.txt` / `dataset_test.txt`: three header lines, then
    /// `image X Y Z W P Q R`: the camera centre and the world-to-camera rotation (as DSAC*'s
    /// `setup_cambridge.py` reads it: `t = −R(q)·c`).
    Cambridge,
    /// COLMAP `images.txt` (hloc's `read_write_model.read_images_text`, the ground truth of hloc's
    /// Cambridge and 7-Scenes pipelines): `IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME`, each
    /// followed by one line of 2D points (ignored, possibly empty); world-to-camera.
    Colmap,
}

impl PoseFormat {
    /// Every format, in the order of the module docs.
    pub const ALL: [PoseFormat; 8] = [
        PoseFormat::Rio10,
        PoseFormat::Hloc,
        PoseFormat::Pgt,
        PoseFormat::Ace,
        PoseFormat::Kapture,
        PoseFormat::Mapfree,
        PoseFormat::Cambridge,
        PoseFormat::Colmap,
    ];

    /// The name used on the command line (`rio10`, `hloc`, `pgt`, `ace`, `kapture`, `mapfree`).
    pub fn name(self) -> &'static str {
        match self {
            PoseFormat::Rio10 => "rio10",
            PoseFormat::Hloc => "hloc",
            PoseFormat::Pgt => "pgt",
            PoseFormat::Ace => "ace",
            PoseFormat::Kapture => "kapture",
            PoseFormat::Mapfree => "mapfree",
            PoseFormat::Cambridge => "cambridge",
            PoseFormat::Colmap => "colmap",
        }
    }

    /// The format called `name` ([`PoseFormat::name`]; `ltvl` and `dsac` are accepted for hloc
    /// and ace).
    pub fn from_name(name: &str) -> Option<PoseFormat> {
        match name {
            "ltvl" => Some(PoseFormat::Hloc),
            "dsac" | "dsacstar" => Some(PoseFormat::Ace),
            _ => PoseFormat::ALL.into_iter().find(|f| f.name() == name),
        }
    }

    /// The convention of the format's poses.
    /// Cambridge's translation is the camera centre (camera-to-world) while its rotation is
    /// world-to-camera; it is listed as camera-to-world, the meaning of its position.
    pub fn convention(self) -> Convention {
        match self {
            PoseFormat::Rio10 | PoseFormat::Cambridge => Convention::CameraToWorld,
            _ => Convention::WorldToCamera,
        }
    }
}

/// One entry of a pose file.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseEntry {
    /// The image (or frame) name as written in the file; for kapture the image path of
    /// `records_camera.txt`, else `timestamp/device_id`.
    pub name: String,
    /// Camera-to-world pose; `None` = the file says "no pose" (NaN, infinite, zero quaternion).
    pub pose: Option<Pose>,
    /// Map-free's per-frame confidence (ninth field), when present.
    pub confidence: Option<f64>,
    /// The pseudo-ground-truth files' focal length in pixels (ninth field), when present.
    pub focal: Option<f64>,
    /// 1-based line of the file (0 for entries made in memory).
    pub line: usize,
}

impl PoseEntry {
    /// An entry made in memory.
    pub fn new(name: impl Into<String>, pose: Option<Pose>) -> PoseEntry {
        PoseEntry { name: name.into(), pose, confidence: None, focal: None, line: 0 }
    }
}

/// A parsed pose file: its entries in file order (a name repeated later replaces the earlier
/// entry in place) and what the parser accepted or skipped.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseFile {
    /// The format it was read as.
    pub format: PoseFormat,
    /// Where it came from (for messages).
    pub path: PathBuf,
    /// The entries, first occurrence order.
    pub entries: Vec<PoseEntry>,
    pub(crate) issues: ParseIssues,
}

/// The key two pose files are matched by: the name with a trailing image extension
/// (`.color.jpg`, `.color.png`, `.jpg`, `.jpeg`, `.png`) removed, so `seq01_02/frame-000000`,
/// `seq01_02/frame-000000.color.jpg` and `seq01_02/frame-000000.png` meet.
pub fn frame_key(name: &str) -> String {
    for ext in [".color.jpg", ".color.png", ".jpg", ".jpeg", ".png", ".JPG", ".PNG"] {
        if let Some(stem) = name.strip_suffix(ext) {
            return stem.to_string();
        }
    }
    name.to_string()
}

#[cfg(test)]
mod tests;
