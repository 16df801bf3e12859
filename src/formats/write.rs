//! Writing pose files: [`write_pose_file`] in each format's own convention.

use std::fmt::Write as _;
use std::path::Path;

use glam::DQuat;

use super::{frame_key, PoseEntry, PoseFormat};
use crate::camera::Pose;
use crate::error::{escaped, Error, Result};

/// Writes `entries` (camera-to-world) to `path` in `format`, atomically. Entries without a pose
/// are written as `NaN` fields (RIO10's "no prediction"; every reader here reads them as no pose);
/// map-free entries without a confidence get none (8 fields). Kapture writes `trajectories.txt`
/// to `path` and `records_camera.txt` beside it (timestamps are the entry indices, the device is
/// `camera`). RIO10 names are mapped with [`frame_key`] and must be frame ids.
///
/// Errors: [`Error::Invalid`] for a name the format cannot hold (whitespace, a comma in kapture,
/// not a frame id in RIO10), [`Error::Output`] when a file cannot be written.
pub fn write_pose_file(path: impl AsRef<Path>, format: PoseFormat, entries: &[PoseEntry]) -> Result<()> {
    let path = path.as_ref();
    for e in entries {
        if e.name.is_empty() || e.name.chars().any(char::is_whitespace) {
            return Err(Error::invalid(
                path.display().to_string(),
                format!(
                    "name `{}` is empty or holds whitespace; a pose line cannot hold it",
                    escaped(&e.name)
                ),
            ));
        }
    }
    if format == PoseFormat::Rio10 {
        let mut preds = Vec::with_capacity(entries.len());
        for e in entries {
            let key = frame_key(&e.name);
            if !crate::dataset::is_frame_id(&key) {
                return Err(Error::invalid(
                    path.display().to_string(),
                    format!("name `{}` is not a RIO10 frame id (`seqXX_YY/frame-NNNNNN`)", escaped(&e.name)),
                ));
            }
            preds.push((key, e.pose));
        }
        return crate::dataset::write_predictions(path, &preds);
    }
    let w2c = |p: &Option<Pose>| -> Option<[f64; 7]> {
        let p = p.as_ref().filter(|p| p.is_valid())?;
        let m = p.camera_from_world();
        let q = DQuat::from_mat4(&m).normalize();
        let t = m.w_axis.truncate();
        Some([q.w, q.x, q.y, q.z, t.x, t.y, t.z])
    };
    // A pose is written as numbers or refused: `NaN` fields mean "no pose" to every reader.
    for e in entries {
        let Some(p) = &e.pose else { continue };
        let finite = p.is_valid()
            && match format {
                PoseFormat::Cambridge => p.center().is_finite() && p.quat().is_finite(),
                _ => w2c(&e.pose).is_some_and(|v| v.iter().all(|x| x.is_finite())),
            };
        if !finite {
            return Err(Error::invalid(
                path.display().to_string(),
                format!(
                    "the pose of `{}` cannot be written in {}'s convention: its numbers overflow (a \
                     translation near ±1.8e308 or a matrix that is not invertible)",
                    escaped(&e.name),
                    format.name()
                ),
            ));
        }
    }
    let nan7 = "NaN NaN NaN NaN NaN NaN NaN";
    let mut s = String::new();
    match format {
        PoseFormat::Kapture => {
            let mut records = String::from("# kapture format: 1.1\n# timestamp, device_id, image_path\n");
            s.push_str("# kapture format: 1.1\n# timestamp, device_id, qw, qx, qy, qz, tx, ty, tz\n");
            for (i, e) in entries.iter().enumerate() {
                if e.name.contains(',') {
                    return Err(Error::invalid(
                        path.display().to_string(),
                        format!("name `{}` holds a comma; kapture records cannot hold it", escaped(&e.name)),
                    ));
                }
                match w2c(&e.pose) {
                    Some(v) => writeln!(
                        s,
                        "{i}, camera, {}, {}, {}, {}, {}, {}, {}",
                        v[0], v[1], v[2], v[3], v[4], v[5], v[6]
                    ),
                    None => writeln!(s, "{i}, camera, NaN, NaN, NaN, NaN, NaN, NaN, NaN"),
                }
                .expect("string");
                writeln!(records, "{i}, camera, {}", e.name).expect("string");
            }
            crate::atomic_write::write_atomic_bytes(
                &path.with_file_name("records_camera.txt"),
                records.as_bytes(),
            )?;
        }
        PoseFormat::Cambridge => {
            s.push_str("Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\n");
            for e in entries {
                match e.pose.as_ref().filter(|p| p.is_valid()) {
                    Some(p) => {
                        let c = p.center();
                        let q = p.quat().conjugate();
                        writeln!(s, "{} {} {} {} {} {} {} {}", e.name, c.x, c.y, c.z, q.w, q.x, q.y, q.z)
                    }
                    None => writeln!(s, "{} {nan7}", e.name),
                }
                .expect("string");
            }
        }
        PoseFormat::Colmap => {
            s.push_str("# Image list with two lines of data per image:\n");
            s.push_str("#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n");
            for (i, e) in entries.iter().enumerate() {
                match w2c(&e.pose) {
                    Some(v) => writeln!(
                        s,
                        "{} {} {} {} {} {} {} {} 1 {}\n",
                        i + 1,
                        v[0],
                        v[1],
                        v[2],
                        v[3],
                        v[4],
                        v[5],
                        v[6],
                        e.name
                    ),
                    None => writeln!(s, "{} {nan7} 1 {}\n", i + 1, e.name),
                }
                .expect("string");
            }
        }
        _ => {
            for e in entries {
                match w2c(&e.pose) {
                    Some(v) => {
                        write!(s, "{} {} {} {} {} {} {} {}", e.name, v[0], v[1], v[2], v[3], v[4], v[5], v[6])
                    }
                    None => write!(s, "{} {nan7}", e.name),
                }
                .expect("string");
                match (format, e.confidence, e.focal) {
                    (PoseFormat::Mapfree, Some(c), _) => write!(s, " {c}").expect("string"),
                    (PoseFormat::Pgt, _, Some(f)) => write!(s, " {f}").expect("string"),
                    _ => {}
                }
                s.push('\n');
            }
        }
    }
    crate::atomic_write::write_atomic_bytes(path, s.as_bytes())
}
