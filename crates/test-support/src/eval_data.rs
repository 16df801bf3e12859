//! A tiny RIO10-layout dataset written by the tests themselves (no GPU, no synth generator):
//! one scene, a 54×96 camera looking at the plane `z = 3` (world), analytic depth PNGs, instance
//! PNGs with object 5 on the left third, and a `3RScan.json` that moves object 5 by 2 m along x.

use std::path::{Path, PathBuf};

use relocbench::glam::{DMat3, DMat4, DVec3};
use relocbench::{DepthImage, IdImage, Image, Intrinsics, Pose};

pub const K: Intrinsics = Intrinsics { fx: 60.0, fy: 61.0, cx: 26.5, cy: 47.5, width: 54, height: 96 };
/// Object 5's motion reference → rescan.
pub fn object_motion() -> DMat4 {
    DMat4::from_translation(DVec3::new(2.0, 0.0, 0.0))
}
pub const OBJECT: u32 = 5;
/// Index of the val frame without a depth PNG.
pub const NO_DEPTH_FRAME: u32 = 3;
/// Index of the val frame whose depth PNG is all zeros.
pub const EMPTY_DEPTH_FRAME: u32 = 4;

pub struct Tiny {
    pub root: PathBuf,
    /// Val frames `(id, ground truth)`, in id order.
    pub val: Vec<(String, Pose)>,
}

pub fn pose(i: u32) -> Pose {
    let eye = DVec3::new(0.1 * i as f64, 0.05 * i as f64, 0.0);
    let target = DVec3::new(0.1 * i as f64 + 0.3 * ((i as f64) * 0.7).sin(), 0.2, 3.0);
    Pose::look_at(eye, target, DVec3::new(0.0, -1.0, 0.0)).unwrap()
}

/// Analytic depth of the plane `z = 3` seen from `p`, quantised to millimetres as the PNG stores it.
pub fn plane_depth(p: &Pose) -> DepthImage {
    let r = DMat3::from_mat4(p.world_from_camera);
    let c = p.center();
    let mut d = Image::filled(K.width, K.height, 0.0f32);
    for row in 0..K.height {
        for col in 0..K.width {
            let dir = r * DVec3::new((col as f64 - K.cx) / K.fx, (row as f64 - K.cy) / K.fy, 1.0);
            let t = (3.0 - c.z) / dir.z;
            // A hole in the top rows: depth 0 is skipped by DCRE.
            if t > 0.0 && row >= 4 {
                *d.get_mut(col, row) = t as f32;
            }
        }
    }
    d.quantized_mm()
}

fn instances() -> IdImage {
    let mut l = Image::filled(K.width, K.height, 0u32);
    for row in 0..K.height {
        for col in 0..K.width / 3 {
            *l.get_mut(col, row) = OBJECT;
        }
    }
    l
}

fn write(path: &Path, s: &str) {
    std::fs::write(path, s).unwrap();
}

fn pose_txt(p: &Pose) -> String {
    let m = p.world_from_camera.transpose().to_cols_array();
    (0..4).map(|r| format!("{} {} {} {}\n", m[4 * r], m[4 * r + 1], m[4 * r + 2], m[4 * r + 3])).collect()
}

/// Writes the dataset under `dir` (removed first) with `n` val frames and 2 train frames.
pub fn write_tiny(dir: &Path, n: u32) -> Tiny {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    write(&dir.join("metadata.json"), r#"[{"train": "seq01_01", "val": "seq01_02", "test": []}]"#);
    write(
        &dir.join("intrinsics.txt"),
        &format!(
            "seq01_01 {} {} {} {}\nseq01_02 {} {} {} {}\n",
            K.fx, K.fy, K.cx, K.cy, K.fx, K.fy, K.cx, K.cy
        ),
    );
    let m = object_motion().to_cols_array();
    let id: Vec<String> = DMat4::IDENTITY.to_cols_array().iter().map(|v| v.to_string()).collect();
    let mv: Vec<String> = m.iter().map(|v| v.to_string()).collect();
    write(
        &dir.join("3RScan.json"),
        &format!(
            r#"[{{"reference": "seq01_01", "type": "train", "scans": [{{"reference": "seq01_02", "transform": [{}], "rigid": [{{"instance_reference": {OBJECT}, "instance_rescan": {OBJECT}, "transform": [{}]}}], "nonrigid": [], "removed": []}}]}}]"#,
            id.join(","),
            mv.join(",")
        ),
    );
    let mut val = Vec::new();
    for (seq, count) in [("seq01_01", 2), ("seq01_02", n)] {
        let sdir = dir.join("seq01").join(seq);
        std::fs::create_dir_all(&sdir).unwrap();
        write(
            &sdir.join("camera.yaml"),
            &format!(
                "camera_intrinsics:\n  width: {}\n  height: {}\n  model: [{}, {}, {}, {}]\n",
                K.width, K.height, K.fx, K.fy, K.cx, K.cy
            ),
        );
        for i in 0..count {
            let p = pose(i);
            let stem = sdir.join(format!("frame-{i:06}"));
            let file = |s: &str| stem.with_file_name(format!("frame-{i:06}.{s}"));
            Image::filled(K.width, K.height, [90u8, 90, 90, 255]).save_png(file("color.png")).unwrap();
            write(&file("pose.txt"), &pose_txt(&p));
            if seq == "seq01_02" {
                if i == EMPTY_DEPTH_FRAME {
                    Image::filled(K.width, K.height, 0.0f32).save_png_mm(file("rendered.depth.png")).unwrap();
                } else if i != NO_DEPTH_FRAME {
                    plane_depth(&p).save_png_mm(file("rendered.depth.png")).unwrap();
                }
                instances().save_png16(file("instances.png")).unwrap();
                val.push((format!("{seq}/frame-{i:06}"), p));
            } else {
                plane_depth(&p).save_png_mm(file("rendered.depth.png")).unwrap();
            }
        }
    }
    Tiny { root: dir.to_path_buf(), val }
}

/// The pose a method outputs when it localizes against object 5's reference placement:
/// `P_o = T_o⁻¹ · P` (docs/measures.md#object-relocalization (§9)).
pub fn object_pose(p: &Pose) -> Pose {
    p.transformed(object_motion().inverse())
}

/// Writes a prediction file.
pub fn write_preds(path: &Path, lines: &[(String, Option<Pose>)]) {
    relocbench::dataset::write_predictions(path, lines).unwrap();
}

/// A unique scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("relocbench-{name}-{}", std::process::id()))
}
