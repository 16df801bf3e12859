//! Exports a RIO10-layout dataset (the generated one) in the 7-Scenes and map-free layouts, so
//! that the readers of [`crate::layouts`] and the protocols run end to end on it.
//!
//! * 7-Scenes: `<out>/<scene>/seq-01/` the training scan, `seq-02/` the validation rescan,
//!   `frame-NNNNNN.{color.png, depth.png, pose.txt}` (colour re-encoded as PNG; depth in
//!   millimetres with 65535 for "no depth", as the Kinect files mark it; the camera-to-world
//!   `pose.txt` unchanged), `TrainSplit.txt` (`sequence1`), `TestSplit.txt` (`sequence2`), and the
//!   validation rescan's mesh as `mesh.obj` (with its material and texture).
//! * map-free: `<out>/<scene>/seq0/frame_00000.jpg` the reference (the training scan's first
//!   frame), `seq1/frame_NNNNN.jpg` the validation frames, `poses.txt` (world-to-camera, in the
//!   reference camera's frame, as map-free's ground truth is) and `intrinsics.txt`
//!   (`frame fx fy cx cy W H`).
//!
//! Test scans are not exported (their ground truth is hidden in RIO10's layout).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::camera::Pose;
use crate::dataset::{Dataset, Sequence, Split};
use crate::error::{Error, Result};
use crate::formats::{write_pose_file, PoseEntry, PoseFormat};

/// The layouts [`export_layout`] writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportLayout {
    /// 7-Scenes.
    SevenScenes,
    /// map-free.
    Mapfree,
}

/// Writes `data`'s training and validation scans in `layout` under `out`; returns the scene
/// folders written.
pub fn export_layout(data: &Dataset, layout: ExportLayout, out: &Path) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for val in data.split(Split::Val) {
        let Some(train) = data.reference_of(&val.name) else { continue };
        let dir = out.join(&val.scene);
        std::fs::create_dir_all(&dir).map_err(|e| Error::output(&dir, e))?;
        match layout {
            ExportLayout::SevenScenes => {
                for (seq, s) in [("seq-01", train), ("seq-02", val)] {
                    seven_scenes_sequence(s, &dir.join(seq))?;
                }
                crate::atomic_write::write_atomic_bytes(&dir.join("TrainSplit.txt"), b"sequence1\n")?;
                crate::atomic_write::write_atomic_bytes(&dir.join("TestSplit.txt"), b"sequence2\n")?;
                copy_mesh(val, &dir)?;
            }
            ExportLayout::Mapfree => mapfree_scene(train, val, &dir)?,
        }
        written.push(dir);
    }
    Ok(written)
}

/// Copies the mesh of `s` (`mesh.obj` with its material and textures: every `mesh*` file of the
/// sequence folder) into `dir`, the scene's mesh for `eval --depth render` and the report's view
/// from above.
fn copy_mesh(s: &Sequence, dir: &Path) -> Result<()> {
    let listing = std::fs::read_dir(&s.dir).map_err(|e| Error::io(&s.dir, e))?;
    for entry in listing {
        let entry = entry.map_err(|e| Error::io(&s.dir, e))?;
        let name = entry.file_name();
        if name.to_string_lossy().starts_with("mesh") && entry.path().is_file() {
            let bytes = std::fs::read(entry.path()).map_err(|e| Error::io(entry.path(), e))?;
            crate::atomic_write::write_atomic_bytes(&dir.join(&name), &bytes)?;
        }
    }
    Ok(())
}

fn pose_of(s: &Sequence, f: &crate::dataset::FrameEntry) -> Result<Pose> {
    s.load_pose(f)
}

fn colour(src: &Path, dst: &Path) -> Result<()> {
    let img = image::open(src).map_err(|e| Error::parse(src, None, format!("cannot decode: {e}")))?;
    // JPEG has no alpha channel: both outputs get the RGB channels.
    image::DynamicImage::ImageRgb8(img.to_rgb8())
        .save(dst)
        .map_err(|e| Error::output(dst, std::io::Error::other(e.to_string())))
}

fn seven_scenes_sequence(s: &Sequence, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::output(dir, e))?;
    for f in &s.frames {
        let stem = format!("frame-{:06}", f.index);
        if let Some(c) = &f.color {
            colour(c, &dir.join(format!("{stem}.color.png")))?;
        }
        if let Some(d) = &f.depth {
            let (mm, width, height) = crate::protocols::read_depth_mm(d)?;
            // The 16-bit writer of instance ids writes any value up to 65535 as it is.
            let data = mm.iter().map(|&v| if v == 0 { u16::MAX as u32 } else { v as u32 }).collect();
            let raw = crate::image::Image { width, height, data };
            crate::image::png16::write_ids_png(&dir.join(format!("{stem}.depth.png")), &raw)?;
        }
        crate::dataset::rio10::write_pose_txt(&dir.join(format!("{stem}.pose.txt")), &pose_of(s, f)?)?;
    }
    Ok(())
}

fn mapfree_scene(train: &Sequence, val: &Sequence, dir: &Path) -> Result<()> {
    let Some(reference) = train.frames.first() else {
        return Err(Error::invalid(train.name.clone(), "the training scan has no frame"));
    };
    let origin = pose_of(train, reference)?.world_from_camera.inverse();
    let mut entries = Vec::new();
    let mut k = String::new();
    let mut add = |s: &Sequence, f: &crate::dataset::FrameEntry, name: String| -> Result<()> {
        let seq_dir = dir.join(name.split('/').next().expect("seq"));
        std::fs::create_dir_all(&seq_dir).map_err(|e| Error::output(&seq_dir, e))?;
        if let Some(c) = &f.color {
            colour(c, &dir.join(&name))?;
        }
        let i = &s.intrinsics;
        writeln!(k, "{name} {} {} {} {} {} {}", i.fx, i.fy, i.cx, i.cy, i.width, i.height).expect("string");
        entries.push(PoseEntry::new(name, Some(Pose::new(origin * pose_of(s, f)?.world_from_camera))));
        Ok(())
    };
    add(train, reference, "seq0/frame_00000.jpg".into())?;
    for (n, f) in val.frames.iter().enumerate() {
        add(val, f, format!("seq1/frame_{n:05}.jpg"))?;
    }
    write_pose_file(dir.join("poses.txt"), PoseFormat::Mapfree, &entries)?;
    crate::atomic_write::write_atomic_bytes(&dir.join("intrinsics.txt"), k.as_bytes())
}
