//! RIO10 dataset reading on hand-written tiny datasets: listing, intrinsics, poses, ground truth,
//! 3RScan metadata, and the errors of malformed files (file + line + what is wrong); and a
//! generated dataset rearranged into each accepted layout of RIO10's three per-scene archives.

use relocbench_test_support as common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use relocbench::dataset::{
    landscape_from_portrait_camera, portrait_from_landscape, read_info_txt, write_predictions, Dataset,
    ParseOptions, Predictions, Split,
};
use relocbench::glam::{DMat4, DQuat, DVec3};
use relocbench::synth::{self, SynthConfig, SynthSize};
use relocbench::{DepthImage, Error, Image, Intrinsics, Pose};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("relocbench-ds-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

const POSE: &str = "1 0 0 0.5\n0 1 0 -0.25\n0 0 1 1.5\n0 0 0 1\n";

/// seq01_01 (train, 2 frames), seq01_02 (val, 2 frames, the second without pose), seq01_03 (test).
fn tiny(root: &Path) {
    write(&root.join("metadata.json"), r#"[{"train": "seq01_01", "val": "seq01_02", "test": ["seq01_03"]}]"#);
    write(
        &root.join("intrinsics.txt"),
        "seq01_01 756.0 756.8 270.4 492.9\nseq01_02 750 751 270 490\nseq01_03 760 761 271 493\n",
    );
    for (seq, n) in [("seq01_01", 2), ("seq01_02", 2), ("seq01_03", 1)] {
        let dir = root.join("seq01").join(seq);
        for i in 0..n {
            let stem = dir.join(format!("frame-{i:06}"));
            write(&stem.with_extension("color.jpg"), "not decoded");
            if seq != "seq01_03" && !(seq == "seq01_02" && i == 1) {
                write(&stem.with_extension("pose.txt"), POSE);
            }
            write(&stem.with_extension("rendered.depth.png"), "not decoded either");
        }
    }
}

#[test]
fn lists_without_decoding() {
    let root = tmp("list");
    tiny(&root);
    let ds = Dataset::open(&root).unwrap();
    assert_eq!(ds.scenes.len(), 1);
    assert_eq!(ds.scenes[0].name, "seq01");
    assert_eq!(ds.scenes[0].val.as_deref(), Some("seq01_02"));
    assert_eq!(ds.sequences().len(), 3);
    let val = ds.sequence("seq01_02").unwrap();
    assert_eq!(val.split, Split::Val);
    assert_eq!(val.scene, "seq01");
    assert_eq!(val.intrinsics, Intrinsics::new(750.0, 751.0, 270.0, 490.0, 540, 960));
    assert_eq!(val.frames.len(), 2);
    assert_eq!(val.frames[1].id, "seq01_02/frame-000001");
    assert_eq!(val.frames[1].index, 1);
    assert!(val.frames[1].pose.is_none() && val.frames[1].color.is_some());
    assert_eq!(ds.split(Split::Test).len(), 1);
    assert_eq!(ds.reference_of("seq01_03").unwrap().name, "seq01_01");
    assert_eq!(ds.reference_of("seq01_02").unwrap().name, "seq01_01");
    // The missing pose is reported; test sequences have no poses and are not reported.
    let (frame, sequence): (Vec<&String>, Vec<&String>) =
        ds.problems().iter().map(|p| &p.message).partition(|p| p.contains("/frame-0"));
    assert_eq!(frame, ["seq01_02/frame-000001: pose.txt missing"]);
    // No models anywhere (every sequence), no instance images (train and val only).
    let no_model =
        sequence.iter().filter(|p| p.contains(": no model (mesh.obj or mesh.refined.v2.obj)")).count();
    let no_ids = sequence.iter().filter(|p| p.contains(": no instance images")).count();
    assert_eq!((no_model, no_ids, sequence.len()), (3, 2, 5), "{sequence:?}");
    // The "images" are garbage: listing never decoded them, loading them fails with the path.
    let err = val.load_depth(&val.frames[0]).unwrap_err().to_string();
    assert!(err.contains("frame-000000.rendered.depth.png"), "{err}");
    let gt = ds.ground_truth(&[val]).unwrap();
    assert_eq!(gt.missing, ["seq01_02/frame-000001"]);
    let p = gt.poses["seq01_02/frame-000000"];
    assert_eq!(p.center(), DVec3::new(0.5, -0.25, 1.5));
}

#[test]
fn gt_file_wins_and_camera_yaml_sets_size() {
    let root = tmp("gt");
    tiny(&root);
    let q = Pose::from_quat_translation(DQuat::from_xyzw(0.1, -0.3, 0.2, 0.9), DVec3::new(1.0, 2.0, 3.0));
    write_predictions(
        root.join("GT_RIO10.txt"),
        &[("seq01_02/frame-000001".into(), Some(q)), ("seq01_02/frame-000005".into(), Some(q))],
    )
    .unwrap();
    write(
        &root.join("seq01/seq01_02/camera.yaml"),
        "camera_intrinsics:\n  width: 270\n  height: 480\n  model: [750, 751, 270, 490]\n",
    );
    let ds = Dataset::open(&root).unwrap();
    let val = ds.sequence("seq01_02").unwrap();
    assert_eq!((val.intrinsics.width, val.intrinsics.height), (270, 480));
    let gt = ds.ground_truth(&[val]).unwrap();
    assert!(gt.missing.is_empty());
    assert_eq!(gt.poses.len(), 3, "listed frames plus the unlisted GT entry");
    let d = gt.poses["seq01_02/frame-000001"].world_from_camera - q.world_from_camera;
    assert!(d.to_cols_array().iter().all(|v| v.abs() < 1e-12));
}

fn open_err(root: &Path) -> String {
    match Dataset::open(root) {
        Ok(_) => panic!("expected an error for {}", root.display()),
        Err(e) => e.to_string(),
    }
}

/// A `pose.txt` read through the dataset: `text` becomes frame 0 of seq01_01 in a tiny dataset
/// (`name` keeps the datasets of different tests apart); returns the file and what
/// `Sequence::load_pose` made of it.
fn pose_txt(name: &str, text: &str) -> (PathBuf, relocbench::Result<Pose>) {
    let root = tmp(name);
    tiny(&root);
    let path = root.join("seq01/seq01_01/frame-000000.pose.txt");
    write(&path, text);
    let ds = Dataset::open(&root).unwrap();
    let seq = ds.sequence("seq01_01").unwrap();
    let got = seq.load_pose(&seq.frames[0]);
    (path, got)
}

/// A `camera.yaml` read through the dataset: every sequence of a tiny dataset without
/// `intrinsics.txt` gets `text`; returns the file and the intrinsics `Dataset::open` took from it.
fn camera_yaml(name: &str, text: &str) -> (PathBuf, relocbench::Result<Intrinsics>) {
    let root = tmp(name);
    tiny(&root);
    std::fs::remove_file(root.join("intrinsics.txt")).unwrap();
    for seq in ["seq01_03", "seq01_02", "seq01_01"] {
        write(&root.join("seq01").join(seq).join("camera.yaml"), text);
    }
    let got = Dataset::open(&root).map(|ds| ds.sequence("seq01_01").unwrap().intrinsics);
    (root.join("seq01/seq01_01/camera.yaml"), got)
}

/// A `GT_RIO10.txt` read through the dataset (`Dataset::ground_truth` of the val split).
fn gt_file(name: &str, text: &str) -> relocbench::Result<relocbench::dataset::GroundTruth> {
    let root = tmp(name);
    tiny(&root);
    write(&root.join("GT_RIO10.txt"), text);
    let ds = Dataset::open(&root).unwrap();
    ds.ground_truth(&ds.split(Split::Val))
}

/// A `3RScan.json` read through the dataset (`Dataset::object_motions` of sequence `seq`).
fn rscan_json(
    root: &Path,
    text: &str,
    seq: &str,
) -> relocbench::Result<Vec<relocbench::dataset::ObjectMotion>> {
    write(&root.join("3RScan.json"), text);
    Dataset::open(root).unwrap().object_motions(seq)
}

/// A 16-bit grayscale PNG of `w × h` millimetre values `v`, written with the crate's writer.
fn png16(path: &Path, w: u32, h: u32, v: f32) {
    Image::from_vec(w, h, vec![v; (w * h) as usize]).save_png_mm(path).unwrap();
}

#[test]
fn malformed_files_name_file_and_line() {
    // A bad intrinsics line.
    let root = tmp("bad-intr");
    tiny(&root);
    write(&root.join("intrinsics.txt"), "seq01_01 756.0 756.8 270.4 492.9\nseq01_02 750 751 abc 490\n");
    let e = open_err(&root);
    assert!(e.contains("intrinsics.txt:2") && e.contains("`abc` is not a number"), "{e}");
    write(&root.join("intrinsics.txt"), "seq01_01 756.0 756.8 270.4\n");
    let e = open_err(&root);
    assert!(e.contains("intrinsics.txt:1") && e.contains("found 4 fields"), "{e}");
    // A sequence in the metadata without intrinsics.
    write(&root.join("intrinsics.txt"), "seq01_01 756.0 756.8 270.4 492.9\nseq01_02 750 751 270 490\n");
    let e = open_err(&root);
    assert!(e.contains("no intrinsics for sequence seq01_03"), "{e}");
    // An intrinsics line for a sequence the metadata does not know: reported, not fatal.
    write(
        &root.join("intrinsics.txt"),
        "seq01_01 756.0 756.8 270.4 492.9\nseq01_02 750 751 270 490\nseq01_03 1 1 1 1\nseq07_01 1 1 1 1\n",
    );
    let ds = Dataset::open(&root).unwrap();
    assert!(ds
        .problems()
        .iter()
        .any(|p| p.message.contains("intrinsics.txt:4") && p.sequence.as_deref() == Some("seq07_01")));

    // Bad metadata.json: invalid JSON with its line, a bad name, a foreign scene.
    write(&root.join("metadata.json"), "[\n{\"train\": \"seq01_01\",\n \"val\": }\n]");
    let e = open_err(&root);
    assert!(e.contains("metadata.json:3") && e.contains("invalid JSON"), "{e}");
    write(&root.join("metadata.json"), "[\n{\"train\": \"seq01_01\",\n \"val\": \"seq02_02\"}\n]");
    let e = open_err(&root);
    assert!(e.contains("metadata.json:3") && e.contains("not of scene seq01"), "{e}");
    write(&root.join("metadata.json"), "[{\"val\": \"seq01_02\"}]");
    let e = open_err(&root);
    assert!(e.contains("no \"train\""), "{e}");
    write(&root.join("metadata.json"), "[{\"train\": \"seq01 01\"}]");
    let e = open_err(&root);
    assert!(e.contains("not a sequence name"), "{e}");
    let e = open_err(&tmp("empty"));
    assert!(e.contains("metadata.json"), "{e}");

    // A pose.txt with 3 rows, and one with a bad number.
    let (p, got) = pose_txt("bad-pose", "1 0 0 0\n0 1 0 0\n0 0 1 0\n");
    let e = got.unwrap_err();
    assert!(matches!(e, Error::Parse { line: Some(4), .. }), "{e}");
    assert!(e.to_string().contains("found 3 rows"), "{e}");
    let (_, got) = pose_txt("bad-pose", "1 0 0 0\n0 1 0 0\n0 0 1 x\n0 0 0 1\n");
    let e = got.unwrap_err().to_string();
    assert!(e.contains(&format!("{}:3", p.display())) && e.contains("`x`"), "{e}");
    let (_, got) = pose_txt("bad-pose", "1 0 0 0\n0 1 0\n");
    let e = got.unwrap_err().to_string();
    assert!(e.contains(&format!("{}:2", p.display())) && e.contains("3 numbers"), "{e}");

    // A malformed GT_RIO10.txt line.
    write(&root.join("metadata.json"), r#"[{"train": "seq01_01", "val": "seq01_02", "test": ["seq01_03"]}]"#);
    write(&root.join("GT_RIO10.txt"), "# header\nseq01_02/frame-000000 1 0 0 0 1 2\n");
    let ds = Dataset::open(&root).unwrap();
    let e = ds.ground_truth(&ds.split(Split::Val)).unwrap_err().to_string();
    assert!(e.contains("GT_RIO10.txt:2") && e.contains("found 7"), "{e}");
}

#[test]
fn missing_sequence_directory_is_reported() {
    let root = tmp("nodir");
    tiny(&root);
    std::fs::remove_dir_all(root.join("seq01/seq01_03")).unwrap();
    let ds = Dataset::open(&root).unwrap();
    assert!(ds.sequence("seq01_03").unwrap().frames.is_empty());
    assert!(
        ds.problems().iter().any(|p| p.message.starts_with("seq01_03: sequence directory")
            && p.sequence.as_deref() == Some("seq01_03")),
        "{:?}",
        ds.problems()
    );
}

#[test]
fn pose_and_prediction_round_trip() {
    let root = tmp("rt");
    let p = Pose::from_quat_translation(DQuat::from_xyzw(-0.5, 0.1, 0.8, 0.3), DVec3::new(-1.25, 0.125, 2.0));
    let r = p.world_from_camera.transpose().to_cols_array();
    let rows: String = r.chunks(4).map(|w| format!("{} {} {} {}\n", w[0], w[1], w[2], w[3])).collect();
    assert_eq!(pose_txt("rt-pose", &rows).1.unwrap(), p);
    let preds =
        vec![("seq01_02/frame-000003".to_string(), Some(p)), ("seq01_02/frame-000004".to_string(), None)];
    write_predictions(root.join("pred.txt"), &preds).unwrap();
    let text = std::fs::read_to_string(root.join("pred.txt")).unwrap();
    assert!(text.starts_with('#'));
    assert!(text.contains("seq01_02/frame-000004 NaN NaN NaN NaN NaN NaN NaN"));
    let back = gt_file("rt-gt", &text).unwrap();
    let d = back.poses["seq01_02/frame-000003"].world_from_camera - p.world_from_camera;
    assert!(d.to_cols_array().iter().all(|v| v.abs() < 1e-12));
    assert!(!back.poses.contains_key("seq01_02/frame-000004"));
    assert!(back.missing.iter().any(|m| m == "seq01_02/frame-000004"), "the NaN line is a missing pose");
    // Depth PNG values round trip through the dataset loader.
    let d = Image::from_vec(2, 1, vec![1.234f32, 0.0]);
    d.save_png_mm(root.join("d.png")).unwrap();
    assert_eq!(DepthImage::load_png_mm(root.join("d.png")).unwrap().data, vec![1.234, 0.0]);
}

#[test]
fn rscan_json_units_and_motions() {
    let root = tmp("rscan");
    tiny(&root);
    // Column-major: translation is entries 12..15. The first motion is in metres, the second in mm.
    write(
        &root.join("3RScan.json"),
        r#"[{"reference": "seq01_01", "type": "train", "scans": [
            {"reference": "seq01_02", "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],
             "rigid": [{"instance_reference": 7, "instance_rescan": 7,
                        "transform": [0,1,0,0, -1,0,0,0, 0,0,1,0, 0.5,-0.2,0,1]},
                       {"instance_reference": 9, "instance_rescan": 9,
                        "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 250,0,-1000,1]}],
             "nonrigid": [3], "removed": [{"instance_reference": 4}]}]}]"#,
    );
    let ds = Dataset::open(&root).unwrap();
    let m = ds.object_motions("seq01_02").unwrap();
    assert_eq!(m.len(), 2);
    assert_eq!(m[0].instance, 7);
    let x = m[0].reference_to_rescan.transform_point3(DVec3::X);
    assert!((x - DVec3::new(0.5, 0.8, 0.0)).length() < 1e-12, "column-major rotation + translation: {x}");
    assert_eq!(m[1].reference_to_rescan.w_axis.truncate(), DVec3::new(0.25, 0.0, -1.0), "mm → m");
    assert!(ds.object_motions("seq01_01").unwrap().is_empty());
    // Malformed: 15 numbers.
    write(
        &root.join("3RScan.json"),
        r#"[{"reference": "a", "scans": [{"reference": "b", "transform": [1,2,3,4,5,6,7,8,9,10,11,12,13,14,15]}]}]"#,
    );
    let e = ds.object_motions("b").unwrap_err().to_string();
    assert!(e.contains("3RScan.json") && e.contains("15 numbers"), "{e}");
}

/// 3RScan names scans by hash ids: `scan_ids.txt` (or `with_scan_ids`) maps sequences to them.
#[test]
fn scan_ids_map_sequences_to_3rscan_hashes() {
    let root = tmp("scanids");
    tiny(&root);
    let hash = "0cac7578-8d6f-2d13-8c2d-bfa7a04f8af3";
    write(
        &root.join("3RScan.json"),
        &format!(
            r#"[{{"reference": "ffffffff-aaaa", "type": "train", "scans": [
            {{"reference": "{hash}", "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],
             "rigid": [{{"instance_reference": 7, "instance_rescan": 7,
                        "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0.5,0,0,1]}}]}}]}}]"#
        ),
    );
    // Without a map the hash ids match no sequence: no motions.
    assert!(Dataset::open(&root).unwrap().object_motions("seq01_02").unwrap().is_empty());
    write(
        &root.join("scan_ids.txt"),
        &format!(
            "# RIO10 → 3RScan
seq01_01 ffffffff-aaaa
seq01_02 {hash}
"
        ),
    );
    let ds = Dataset::open(&root).unwrap();
    let m = ds.object_motions("seq01_02").unwrap();
    assert_eq!((m.len(), m[0].instance), (1, 7));
    assert!(ds.object_motions("seq01_01").unwrap().is_empty(), "the reference has no motions");
    // A map given explicitly replaces the dataset's; an id 3RScan.json lacks is an error.
    let other = root.join("other_ids.txt");
    write(&other, "seq01_02 not-a-scan\n");
    let e = Dataset::open(&root).unwrap().with_scan_ids(&other).unwrap().object_motions("seq01_02");
    let e = e.unwrap_err().to_string();
    assert!(e.contains("3RScan.json") && e.contains("not-a-scan") && e.contains("seq01_02"), "{e}");
    // Malformed map lines name the file and line.
    write(&other, "seq01_02 a\nseq01_03\n");
    let e = Dataset::open(&root).unwrap().with_scan_ids(&other).unwrap_err().to_string();
    assert!(e.contains("other_ids.txt") && e.contains(":2") && e.contains("1 field"), "{e}");
    write(&other, "seq01_02 a\nseq01_02 b\n");
    let e = Dataset::open(&root).unwrap().with_scan_ids(&other).unwrap_err().to_string();
    assert!(e.contains(":2") && e.contains("already mapped on line 1"), "{e}");
    write(&root.join("scan_ids.txt"), "seq01_02 a b\n");
    let e = Dataset::open(&root).unwrap_err().to_string();
    assert!(e.contains("scan_ids.txt") && e.contains("3 field"), "{e}");
}

#[test]
fn info_txt_and_portrait_conversion() {
    let root = tmp("info");
    write(
        &root.join("_info.txt"),
        "m_versionNumber = 4\nm_colorWidth = 960\nm_colorHeight = 540\n\
         m_calibrationColorIntrinsic = 756.8 0 492.9 0 0 756.0 268.6 0 0 0 1 0 0 0 0 1\n",
    );
    let k = read_info_txt(&root.join("_info.txt")).unwrap();
    assert_eq!(k, Intrinsics::new(756.8, 756.0, 492.9, 268.6, 960, 540));
    let p = portrait_from_landscape(&k);
    assert_eq!((p.width, p.height), (540, 960));
    assert!((p.cx - 270.4).abs() < 1e-9 && (p.cy - 492.9).abs() < 1e-12 && p.fx == 756.0);
    // A landscape point and its portrait counterpart project to rotated pixels.
    let m = landscape_from_portrait_camera();
    let x_land = DVec3::new(0.3, -0.2, 2.0);
    let x_port = m.inverse().transform_point3(x_land);
    let (c, r) = k.project(x_land);
    let (c2, r2) = p.project(x_port);
    assert!((c2 - (539.0 - r)).abs() < 1e-9 && (r2 - c).abs() < 1e-9);
    assert_eq!(m.determinant(), 1.0);
    let _ = DMat4::IDENTITY;
    write(&root.join("_info.txt"), "m_colorWidth = 960\nm_colorHeight = x\n");
    let e = read_info_txt(&root.join("_info.txt")).unwrap_err().to_string();
    assert!(e.contains("_info.txt:2"), "{e}");
}

#[test]
fn instances_txt_is_read_and_its_errors_name_file_and_line() {
    let root = tmp("instances");
    tiny(&root);
    let p = root.join("semantics01/seq01_02/instances.txt");
    write(&p, "# id label\n1 wall\n\n7\tkitchen cabinet  \n42 chair\n");
    let ds = Dataset::open(&root).unwrap();
    let want: BTreeMap<u32, String> = [(1, "wall"), (7, "kitchen cabinet"), (42, "chair")]
        .into_iter()
        .map(|(i, l)| (i, l.to_string()))
        .collect();
    assert_eq!(ds.sequence("seq01_02").unwrap().instances(), Some(&want));
    for (text, line, needle) in [
        ("1 wall\nx chair\n", 2, "`x` is not an instance id"),
        ("1 wall\n-3 chair\n", 2, "`-3` is not an instance id"),
        ("# c\n5\n", 2, "instance 5 has no label"),
        ("1 wall\n2 floor\n1 door\n", 3, "already listed on line 1"),
        ("3 lamp\nlamp 3\n", 2, "`lamp`"),
    ] {
        write(&p, text);
        let e = Dataset::open(&root).unwrap_err();
        assert!(matches!(e, Error::Parse { line: Some(l), .. } if l == line), "{e}");
        let e = e.to_string();
        assert!(e.contains("semantics01/seq01_02/instances.txt") && e.contains(needle), "{e}");
    }
}

/// The files of one sequence folder, by the archive that ships them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Archive {
    Frames,
    Models,
    Semantics,
}

fn archive_of(file: &str) -> Archive {
    if file == "instances.txt" || file.ends_with(".instances.png") {
        Archive::Semantics
    } else if ["mesh.obj", "mesh.refined.mtl", "mesh.refined_0.png", "labels.ply"].contains(&file) {
        Archive::Models
    } else {
        Archive::Frames
    }
}

/// How the three archives of a scene were unpacked under `<data>` (docs/rio10-layout.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layout {
    /// All three with `-d data/seqXX`: what the public evaluation reads.
    Merged,
    /// `seqXX.zip -d data/seqXX`, `modelsXX.zip -d data/modelsXX`, `semanticsXX.zip -d data/semanticsXX`.
    Beside,
    /// Frames with `-d data/seqXX`, models and semantics unzipped in `data/` without `-d`.
    ModelsFlat,
    /// All three unzipped in `data/` without `-d`.
    AllFlat,
}

impl Layout {
    /// The folder, relative to the root, that holds `archive`'s files of `seq` (scene `scene`).
    fn folder(self, archive: Archive, scene: &str, seq: &str) -> PathBuf {
        let number = scene.strip_prefix("seq").unwrap();
        let merged = Path::new(scene).join(seq);
        match (self, archive) {
            (Layout::Merged, _) => merged,
            (Layout::Beside, Archive::Frames) | (Layout::ModelsFlat, Archive::Frames) => merged,
            (Layout::Beside, Archive::Models) => Path::new(&format!("models{number}")).join(seq),
            (Layout::Beside, Archive::Semantics) => Path::new(&format!("semantics{number}")).join(seq),
            (Layout::ModelsFlat, _) | (Layout::AllFlat, _) => PathBuf::from(seq),
        }
    }
}

/// A generated dataset (1 scene, 4 sequences, 2 frames of 90×160 each) in the merged layout, with
/// an `instances.txt` written per train/val sequence from its model's object ids. Once per binary.
fn generated() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tmp("synth");
        let config = SynthConfig {
            seed: 11,
            size: SynthSize::Small,
            frames_per_sequence: Some(2),
            scenes: Some(1),
            image_size: Some((90, 160)),
            splits: None,
            frame_stride: None,
        };
        synth::generate_on(common::gpu(), &config, &dir, &mut |_, _| {}).unwrap();
        let ds = Dataset::open(&dir).unwrap();
        assert!(ds.problems().is_empty(), "{:?}", ds.problems());
        for seq in ds.sequences().iter().filter(|s| s.split != Split::Test) {
            let ids: BTreeSet<u32> = seq.load_model().unwrap().instance_ids.unwrap().into_iter().collect();
            let list: String = ids.into_iter().map(|id| format!("{id} object {id}\n")).collect();
            write(&seq.dir.join("instances.txt"), &format!("# instance id, label\n{list}"));
        }
        dir
    })
}

/// A copy of [`generated`] rearranged into `layout`.
fn arranged(layout: Layout) -> PathBuf {
    let src = generated();
    let dst = tmp(&format!("layout-{layout:?}"));
    for e in std::fs::read_dir(src).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_str().unwrap().to_string();
        if p.is_file() {
            std::fs::copy(&p, dst.join(&name)).unwrap();
            continue;
        }
        for seq in std::fs::read_dir(&p).unwrap() {
            let seq = seq.unwrap().path();
            let seq_name = seq.file_name().unwrap().to_str().unwrap().to_string();
            for f in std::fs::read_dir(&seq).unwrap() {
                let f = f.unwrap().path();
                let file = f.file_name().unwrap().to_str().unwrap();
                let to = dst.join(layout.folder(archive_of(file), &name, &seq_name)).join(file);
                std::fs::create_dir_all(to.parent().unwrap()).unwrap();
                std::fs::copy(&f, &to).unwrap();
            }
        }
    }
    dst
}

fn bytes(p: &Option<PathBuf>) -> Option<Vec<u8>> {
    p.as_ref().map(|p| std::fs::read(p).unwrap())
}

/// Every layout gives the reader the same frames (same files, byte for byte), the same model,
/// instance images and instance lists, found in the layout's folders, with no problems.
#[test]
fn every_layout_reads_the_same_dataset() {
    let reference = Dataset::open(generated()).unwrap();
    let mut checked = 0;
    for layout in [Layout::Merged, Layout::Beside, Layout::ModelsFlat, Layout::AllFlat] {
        let root = arranged(layout);
        let ds = Dataset::open(&root).unwrap();
        assert!(ds.problems().is_empty(), "{layout:?}: {:?}", ds.problems());
        assert_eq!(ds.sequences().len(), reference.sequences().len());
        for (seq, want) in ds.sequences().iter().zip(reference.sequences()) {
            let at = |a: Archive| root.join(layout.folder(a, &seq.scene, &seq.name));
            assert_eq!((&seq.name, seq.split, seq.intrinsics), (&want.name, want.split, want.intrinsics));
            assert_eq!(seq.dir, at(Archive::Frames), "{layout:?}");
            assert_eq!(seq.frames.len(), 2);
            for (f, w) in seq.frames.iter().zip(&want.frames) {
                assert_eq!((&f.id, f.index), (&w.id, w.index));
                for (got, exp) in [(&f.color, &w.color), (&f.pose, &w.pose), (&f.depth, &w.depth)] {
                    assert_eq!(
                        got.as_ref().map(|p| p.parent().unwrap()),
                        Some(at(Archive::Frames).as_path())
                    );
                    assert_eq!(bytes(got), bytes(exp), "{layout:?} {}", f.id);
                }
                assert_eq!(bytes(&f.instances), bytes(&w.instances), "{layout:?} {}", f.id);
                if seq.split != Split::Test {
                    assert_eq!(
                        f.instances.as_ref().unwrap().parent(),
                        Some(at(Archive::Semantics).as_path())
                    );
                    assert_eq!(seq.load_instances(f).unwrap().data, want.load_instances(w).unwrap().data);
                }
            }
            assert_eq!(seq.model_path(), Some(at(Archive::Models).join("mesh.obj")), "{layout:?}");
            let (m, w) = (seq.load_model().unwrap(), want.load_model().unwrap());
            assert_eq!(
                (&m.positions, &m.triangles, &m.instance_ids),
                (&w.positions, &w.triangles, &w.instance_ids)
            );
            assert!(
                m.texture.is_some() && m.instance_ids.is_some(),
                "texture and labels.ply found beside the mesh"
            );
            assert_eq!(seq.instances(), want.instances(), "{layout:?} {}", seq.name);
            if seq.split == Split::Test {
                assert!(seq.instances().is_none());
            } else {
                assert!(seq
                    .instances()
                    .is_some_and(|l| l.len() >= 3 && l.values().all(|v| v.starts_with("object "))));
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 4 * 4);
}

/// A merged folder without models defers to `modelsXX/`; where neither has one, the problem and
/// the load error name every folder looked in (likewise for instance images and labels).
#[test]
fn missing_files_name_every_place_looked_in() {
    let root = arranged(Layout::Beside);
    std::fs::remove_dir_all(root.join("models01/seq01_02")).unwrap();
    std::fs::remove_dir_all(root.join("semantics01/seq01_02")).unwrap();
    std::fs::remove_file(root.join("models01/seq01_01/labels.ply")).unwrap();
    std::fs::remove_dir_all(root.join("seq01/seq01_03")).unwrap();
    let ds = Dataset::open(&root).unwrap();
    let problems = ds.problems();
    let r = |p: &str| root.join(p).display().to_string();
    let model_places = [r("seq01/seq01_02"), r("models01/seq01_02"), r("seq01_02")];
    let id_places = [r("seq01/seq01_02"), r("semantics01/seq01_02"), r("seq01_02")];

    let no_model = problems
        .iter()
        .map(|p| p.message.as_str())
        .find(|p| p.starts_with("seq01_02: no model"))
        .expect("no-model problem");
    assert!(model_places.iter().all(|p| no_model.contains(p.as_str())), "{no_model}");
    let seq = ds.sequence("seq01_02").unwrap();
    assert_eq!(seq.model_path(), None);
    let e = seq.load_model().unwrap_err().to_string();
    assert!(e.contains("seq01_02") && model_places.iter().all(|p| e.contains(p.as_str())), "{e}");

    let no_ids = problems
        .iter()
        .map(|p| p.message.as_str())
        .find(|p| p.starts_with("seq01_02: no instance images"))
        .expect("problem");
    assert!(id_places.iter().all(|p| no_ids.contains(p.as_str())), "{no_ids}");
    assert!(seq.instances().is_none());
    let e = seq.load_instances(&seq.frames[0]).unwrap_err().to_string();
    assert!(
        e.contains("frame-000000.instances.png") && id_places.iter().all(|p| e.contains(p.as_str())),
        "{e}"
    );

    let no_labels = problems
        .iter()
        .map(|p| p.message.as_str())
        .find(|p| p.starts_with("seq01_01: no instance labels"))
        .expect("problem");
    assert!(
        no_labels.contains(&r("models01/seq01_01/mesh.obj")) && no_labels.contains("labels.ply"),
        "{no_labels}"
    );
    assert!(ds.sequence("seq01_01").unwrap().load_model().unwrap().instance_ids.is_none());

    let no_dir = problems
        .iter()
        .map(|p| p.message.as_str())
        .find(|p| p.starts_with("seq01_03: sequence directory is missing"))
        .expect("problem");
    assert!(no_dir.contains(&r("seq01/seq01_03")) && no_dir.contains(&r("seq01_03")), "{no_dir}");
    // Exactly these four: the sequence without frames reports nothing else.
    assert_eq!(problems.len(), 4, "{problems:?}");

    // A model in both the merged folder and modelsXX/: the merged one is read.
    let merged = root.join("seq01/seq01_01/mesh.obj");
    std::fs::copy(root.join("models01/seq01_01/mesh.obj"), &merged).unwrap();
    let ds = Dataset::open(&root).unwrap();
    assert_eq!(ds.sequence("seq01_01").unwrap().model_path(), Some(merged));
}

// ---------------------------------------------------------------------------------------------
// Hostile input (RELIABILITY.md): every malformed or implausible file is refused with file and line.
// ---------------------------------------------------------------------------------------------

#[test]
fn intrinsics_are_validated_from_every_source() {
    // In memory.
    assert!(Intrinsics::RIO10.checked().is_ok());
    for (k, needle) in [
        (Intrinsics { fx: 0.0, ..Intrinsics::RIO10 }, "fx = 0"),
        (Intrinsics { fy: f64::NAN, ..Intrinsics::RIO10 }, "fy = NaN"),
        (Intrinsics { fx: 1e-300, ..Intrinsics::RIO10 }, "fx"),
        (Intrinsics { fx: 2e7, ..Intrinsics::RIO10 }, "fx"),
        (Intrinsics { cx: f64::INFINITY, ..Intrinsics::RIO10 }, "cx"),
        (Intrinsics { width: 0, ..Intrinsics::RIO10 }, "width = 0"),
        (Intrinsics { height: 16385, ..Intrinsics::RIO10 }, "height = 16385"),
    ] {
        let e = k.checked().unwrap_err();
        assert!(e.contains(needle), "{e} should contain {needle}");
    }
    assert!(Intrinsics { width: 16384, height: 16384, ..Intrinsics::RIO10 }.checked().is_ok());
    // intrinsics.txt: file and line.
    let root = tmp("checked-intr");
    tiny(&root);
    write(&root.join("intrinsics.txt"), "seq01_01 756.0 756.8 270.4 492.9\nseq01_02 1e-300 751 270 490\n");
    let e = open_err(&root);
    assert!(e.contains("intrinsics.txt:2") && e.contains("fx"), "{e}");
    // camera.yaml.
    for (text, line, needle) in [
        ("camera_intrinsics:\n  width: 1e10\n  height: 960\n  model: [1, 1, 1, 1]\n", 2, "width"),
        ("camera_intrinsics:\n  width: 20000\n  height: 20000\n  model: [1, 1, 1, 1]\n", 2, "20000"),
        ("camera_intrinsics:\n  width: 540\n  height: 960\n  model: [0, 1, 1, 1]\n", 4, "fx"),
        ("camera_intrinsics:\n  width: 540\n  height: 960\n  model: [NaN, 1, 1, 1]\n", 4, "fx"),
        ("camera_intrinsics:\n  width: 540\n  height: 960\n  model: [1, 1, 1]\n", 4, "3 numbers"),
    ] {
        let (y, got) = camera_yaml("checked-yaml", text);
        let e = got.unwrap_err();
        assert!(matches!(e, Error::Parse { line: Some(l), .. } if l == line), "{text}: {e}");
        assert!(e.to_string().contains(needle), "{e} should contain {needle}");
        assert!(e.to_string().contains(&y.display().to_string()), "{e} should name {}", y.display());
    }
    // _info.txt.
    write(
        &root.join("_info.txt"),
        "m_colorWidth = 960\nm_colorHeight = 540\n\
         m_calibrationColorIntrinsic = 0 0 492.9 0 0 756.0 268.6 0 0 0 1 0 0 0 0 1\n",
    );
    let e = read_info_txt(&root.join("_info.txt")).unwrap_err().to_string();
    assert!(e.contains("_info.txt:3") && e.contains("fx"), "{e}");
}

#[test]
fn camera_yaml_grammar_is_strict_and_ignores_comments() {
    let good = Intrinsics::new(750.0, 751.0, 270.0, 490.0, 540, 960);
    for text in [
        "camera_intrinsics:\n  # width: 7\n  width: 540 # portrait\n  height: 960\n  model: [750, 751, 270, 490]\n",
        "# a comment\ncamera_intrinsics: {width: 540, height: 960, model: [750, 751, 270, 490]}  # flow\n",
        "\u{feff}camera_intrinsics:\n  model: [750,751,270,490]\n  height: 960\n\n  width: 540\n",
    ] {
        assert_eq!(camera_yaml("yaml", text).1.unwrap(), good, "{text}");
    }
    for (text, line, needle) in [
        (
            "camera_intrinsics:\n  width: 540\n  width: 541\n  height: 960\n  model: [1, 1, 1, 1]\n",
            3,
            "duplicate key `width` (first on line 2)",
        ),
        ("camera_intrinsics:\n  width 540\n", 2, "expected `key: value`"),
        ("camera_intrinsics: {width: 540, height: 960\n", 1, "close"),
    ] {
        let e = camera_yaml("yaml", text).1.unwrap_err();
        assert!(matches!(e, Error::Parse { line: Some(l), .. } if l == line), "{text}: {e}");
        assert!(e.to_string().contains(needle), "{e} should contain {needle}");
    }
    let e = camera_yaml("yaml", "camera_intrinsics:\n  # width: 540\n  height: 960\n  model: [1, 1, 1, 1]\n");
    assert!(e.1.unwrap_err().to_string().contains("no `width:`"));
}

#[test]
fn pose_txt_must_be_finite_and_rigid() {
    // f32-printed rotation (orthonormal to ~1e-7) is accepted.
    let text = "0.70710677 -0.70710677 0 1\n0.70710677 0.70710677 0 2\n0 0 1 3\n0 0 0 1\n";
    assert!(pose_txt("rigid", text).1.is_ok());
    for (text, line, needle) in [
        ("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 2\n", 4, "bottom row"),
        ("1.2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", 1, "not orthonormal"),
        ("-1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", 1, "determinant"),
        ("1 0 0 0\nNaN 1 0 0\n0 0 1 0\n0 0 0 1\n", 2, "not a finite number"),
        ("1 0 0 0\n0 1 0 inf\n0 0 1 0\n0 0 0 1\n", 2, "not a finite number"),
    ] {
        let e = pose_txt("rigid", text).1.unwrap_err();
        assert!(matches!(e, Error::Parse { line: Some(l), .. } if l == line), "{text}: {e}");
        assert!(e.to_string().contains(needle), "{e} should contain {needle}");
    }
    // The ground truth does not drop a bad pose.txt silently: the error reaches the caller.
    let root = tmp("rigid-gt");
    tiny(&root);
    let bad = root.join("seq01/seq01_02/frame-000000.pose.txt");
    write(&bad, "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 2\n");
    let ds = Dataset::open(&root).unwrap();
    let e = ds.ground_truth(&ds.split(Split::Val)).unwrap_err().to_string();
    assert!(e.contains(&format!("{}:4", bad.display())), "{e}");
}

#[test]
fn gt_file_is_strict_and_predictions_stay_lenient() {
    let text = "# gt\nseq01_02/frame-000000 1 0 0 0 0 0 0\nseq01_02/frame-000001 1 0 0 0 1 0 0\nseq01_02/frame-000000 1 0 0 0 5 0 0\n";
    let e = gt_file("gt-strict", text).unwrap_err().to_string();
    assert!(
        e.contains("GT_RIO10.txt:4") && e.contains("seq01_02/frame-000000") && e.contains("lines 2 and 4"),
        "{e}"
    );
    let text = "seq01_02/frame-000000 1 0 0 0 0 0 0\nseq01_02/frame-000001 2 0 0 0 0 0 0\n";
    let e = gt_file("gt-strict", text).unwrap_err().to_string();
    assert!(e.contains("GT_RIO10.txt:2") && e.contains("quaternion norm"), "{e}");
    // The same lines as predictions: normalised, recorded, the later duplicate wins.
    let text = "seq01_02/frame-000000 1 0 0 0 0 0 0\nseq01_02/frame-000000 2 0 0 0 5 0 0\n";
    let p = Predictions::parse(text, "p.txt", "p", ParseOptions::default()).unwrap();
    assert_eq!(p.poses["seq01_02/frame-000000"].unwrap().center().x, 5.0);
}

#[test]
fn bom_header_count_and_invisible_characters() {
    let opts = ParseOptions::default();
    // A BOM before the first line: the line (or comment) is kept as it is.
    for text in [
        "\u{feff}seq01_02/frame-000000 1 0 0 0 0 0 0\n",
        "\u{feff}# c\nseq01_02/frame-000000 1 0 0 0 0 0 0\n",
    ] {
        let p = Predictions::parse(text, "p.txt", "p", opts).unwrap();
        assert_eq!(p.poses.keys().collect::<Vec<_>>(), ["seq01_02/frame-000000"], "{text:?}");
    }
    // Any other invisible character in a frame id is refused and shown escaped.
    let e = Predictions::parse(
        "seq01_02/frame-000000 1 0 0 0 0 0 0\nseq01_\u{200b}02/frame-000001 1 0 0 0 0 0 0\n",
        "p.txt",
        "p",
        opts,
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("p.txt:2") && e.contains("\\u{200b}") && !e.contains('\u{200b}'), "{e}");
    // write_predictions states the frame count; a truncated file is refused.
    let root = tmp("header");
    let f = root.join("m.txt");
    let poses: Vec<(String, Option<Pose>)> =
        (0..3).map(|i| (format!("seq01_02/frame-{i:06}"), Some(Pose::IDENTITY))).collect();
    write_predictions(&f, &poses).unwrap();
    let text = std::fs::read_to_string(&f).unwrap();
    assert!(text.lines().any(|l| l == "# frames: 3"), "{text}");
    assert_eq!(Predictions::read(&f, opts).unwrap().poses.len(), 3);
    let cut: String = text.lines().take(text.lines().count() - 1).map(|l| format!("{l}\n")).collect();
    write(&f, &cut);
    let e = Predictions::read(&f, opts).unwrap_err().to_string();
    assert!(e.contains("m.txt:2") && e.contains("says 3 frames") && e.contains("2 pose lines"), "{e}");
    assert!(gt_file("header-gt", &cut).is_err());
}

#[test]
fn rscan_json_wrong_types_are_located_errors() {
    let root = tmp("rscan-types");
    tiny(&root);
    let scan = |extra: &str| {
        format!(r#"[{{"reference": "a", "scans": [{{"reference": "b"}}, {{"reference": "c", {extra}}}]}}]"#)
    };
    for (extra, needle) in [
        (r#""rigid": 5"#, "[0].scans[1].rigid: must be an array"),
        (r#""rigid": {"instance_reference": 10}"#, "[0].scans[1].rigid: must be an array"),
        (r#""removed": "22""#, "[0].scans[1].removed: must be an array"),
        (r#""nonrigid": [1.5]"#, "[0].scans[1].nonrigid[0]"),
        (
            r#""rigid": [{"instance_reference": 3, "transform": [0,0,0,0, 0,0,0,0, 0,0,0,0, 0,0,0,0]}]"#,
            "[0].scans[1].rigid[0].transform: is not an invertible matrix",
        ),
        (
            r#""rigid": [{"instance_reference": 3, "transform": [2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}]"#,
            "[0].scans[1].rigid[0].transform: is not a rigid motion",
        ),
    ] {
        let e = rscan_json(&root, &scan(extra), "c").unwrap_err();
        assert!(matches!(e, Error::Parse { .. }), "{e}");
        let e = e.to_string();
        assert!(e.contains("3RScan.json") && e.contains(needle), "{e} should contain {needle}");
    }
}

#[test]
fn png_headers_claiming_too_many_pixels_are_refused() {
    let root = tmp("png-bound");
    let p = root.join("wide.png");
    png16(&p, 16385, 1, 0.0);
    let e = DepthImage::load_png_mm(&p).unwrap_err().to_string();
    assert!(e.contains("wide.png") && e.contains("16385×1") && e.contains("16384"), "{e}");
    let c = root.join("wide-rgba.png");
    Image::from_vec(16385, 1, vec![[0u8, 0, 0, 255]; 16385]).save_png(&c).unwrap();
    let e = relocbench::ColorImage::load(&c).unwrap_err().to_string();
    assert!(e.contains("wide-rgba.png") && e.contains("16385×1"), "{e}");
    // A depth PNG of another size than its sequence's intrinsics: refused by load_depth.
    let data = tmp("png-size");
    tiny(&data);
    let d = data.join("seq01/seq01_02/frame-000000.rendered.depth.png");
    png16(&d, 2, 1, 1.0);
    let ds = Dataset::open(&data).unwrap();
    let seq = ds.sequence("seq01_02").unwrap();
    let e = seq.load_depth(&seq.frames[0]).unwrap_err().to_string();
    assert!(
        e.contains("frame-000000.rendered.depth.png") && e.contains("2×1") && e.contains("540×960"),
        "{e}"
    );
    // At the limit it reads.
    png16(&p, 16384, 1, 0.007);
    assert_eq!(DepthImage::load_png_mm(&p).unwrap().width, 16384);
}
