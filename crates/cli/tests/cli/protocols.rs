//! `relocbench eval --protocol …` and `relocbench convert` on the hand-written files of
//! `crates/cli/tests/protocols_data/` (their README says what each holds) and on a tiny RIO10 dataset.

use relocbench_test_support::eval_data;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use eval_data::*;
use relocbench::formats::{write_pose_file, PoseEntry, PoseFormat};

fn relocbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_relocbench")).args(args).output().expect("binary runs")
}

fn data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/protocols_data").join(name).display().to_string()
}

fn ok(out: &Output) -> String {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn dir(name: &str) -> PathBuf {
    let d = scratch(&format!("protocols-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn hloc_files_score_as_hloc_pgt_and_ltvl_print_them() {
    let out = dir("hloc");
    let o = out.display().to_string();
    let gt = data("cambridge_gt.txt");
    let est = data("cambridge_hloc.txt");
    let args = ["eval", "--gt", &gt, "--gt-format", "hloc", "--predictions", &est, "--format", "hloc"];
    let run = relocbench(&[&args[..], &["--protocol", "hloc,pgt,ltvl", "--out", &o]].concat());
    let md = ok(&run);
    // t = [0.025, 0, ∞, ∞] m, R = [0, 8, 180, 180]°: np.median → ∞ and 94°; the ladder by hand.
    assert!(
        md.contains("| cambridge_hloc | cambridge_gt | inf | 94.000 | 0.00 | 0.00 | 25.00 | 25.00 | 25.00 | 25.00 | 50.00 | 2 | 4 |"),
        "{md}"
    );
    // max(°, cm) = [2.5, 8, ∞, ∞]: one of four below 5.
    assert!(md.contains("| cambridge_hloc | cambridge_gt | 4 | 2 | 25.0 |"), "{md}");
    assert!(md.contains("| cambridge_hloc | Average | n/a | n/a | 25.0 |"), "{md}");
    // (0.25 m, 2°): the 2.5 cm frame; (0.5 m, 5°) the same; (5 m, 10°) both.
    assert!(md.contains("| cambridge_hloc | all | 25.0 | 25.0 | 50.0 | 4 |"), "{md}");
    assert!(stderr(&run).contains("1 estimates name no ground-truth frame"), "{}", stderr(&run));
    for f in ["summary.md", "summary.csv", "summary.json"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert!(!out.join("summary.tex").exists());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["methods"][0]["hloc"]["scenes"][0]["localized"], 2);

    // only_localized: t = [0.025, 0] → 0.0125 (printed 0.012), R = [0, 8] → 4°.
    let run = relocbench(
        &[&args[..], &["--protocol", "hloc", "--only-localized", "--latex", "--out", &o]].concat(),
    );
    let md = ok(&run);
    assert!(md.contains("| cambridge_hloc | cambridge_gt | 0.012 | 4.000 | 0.00 | 0.00 | 50.00 | 50.00 | 50.00 | 50.00 | 100.00 | 2 | 4 |"), "{md}");
    let tex = std::fs::read_to_string(out.join("summary.tex")).unwrap();
    assert!(tex.contains("cambridge\\_hloc & cambridge\\_gt & 0.012 & 4.000"), "{tex}");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn kapture_reads_the_same_estimates_as_hloc() {
    let out = dir("kapture");
    let (a, b) = (out.join("a"), out.join("b"));
    let gt = data("cambridge_gt.txt");
    let base = [
        "eval",
        "--gt",
        &gt,
        "--gt-format",
        "hloc",
        "--protocol",
        "hloc,pgt,ace,ltvl,mapfree",
        "--median-all",
    ];
    let hloc = data("cambridge_hloc.txt");
    ok(&relocbench(
        &[&base[..], &["--predictions", &hloc, "--format", "hloc", "--out", &a.display().to_string()]]
            .concat(),
    ));
    // The kapture header is detected: no --format.
    let kapture = data("kapture/trajectories.txt");
    ok(&relocbench(&[&base[..], &["--predictions", &kapture, "--out", &b.display().to_string()]].concat()));
    let csv_a = std::fs::read_to_string(a.join("summary.csv")).unwrap();
    let csv_b = std::fs::read_to_string(b.join("summary.csv")).unwrap();
    assert_eq!(csv_a.replace("cambridge_hloc", "M"), csv_b.replace("trajectories", "M"));
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn the_pgt_config_is_a_manifest() {
    let out = dir("manifest");
    let run = relocbench(&[
        "eval",
        "--manifest",
        &data("config.json"),
        "--gt-format",
        "pgt",
        "--protocol",
        "pgt,ace",
        "--out",
        &out.display().to_string(),
    ]);
    let md = ok(&run);
    // Kitchen: max(°, cm) = [1, 4] → 100 %; Living: [10, 0] → 50 %; the mean of the scenes 75 %.
    assert!(md.contains("| ACE | Kitchen | 2 | 0 | 100.0 |"), "{md}");
    assert!(md.contains("| ACE | Living | 2 | 0 | 50.0 |"), "{md}");
    assert!(md.contains("| ACE | Average | n/a | n/a | 75.0 |"), "{md}");
    // Kitchen: 1 cm is not < 1 cm; sorted cm [1, 4][2 // 2] = 4.
    assert!(md.contains("| ACE | Kitchen | 100.0 | 100.0 | 50.0 | 0.0 | 0.0 | 4.0 | 0 |"), "{md}");
    assert!(md.contains("| ACE | Living | 50.0 | 50.0 | 50.0 | 50.0 | 10.0 | 0.0 | 0 |"), "{md}");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn convert_round_trips_and_refuses_what_a_format_cannot_hold() {
    let out = dir("convert");
    std::fs::create_dir_all(&out).unwrap();
    let k = out.join("k/trajectories.txt");
    let h = out.join("h.txt");
    ok(&relocbench(&[
        "convert",
        "--from",
        "hloc",
        "--to",
        "kapture",
        &data("cambridge_hloc.txt"),
        &k.display().to_string(),
    ]));
    assert!(out.join("k/records_camera.txt").is_file());
    ok(&relocbench(&["convert", "--to", "hloc", &k.display().to_string(), &h.display().to_string()]));
    let text = std::fs::read_to_string(&h).unwrap();
    let first: Vec<f64> =
        text.lines().next().unwrap().split_whitespace().skip(1).map(|t| t.parse().unwrap()).collect();
    for (a, b) in first.iter().zip([1.0, 0.0, 0.0, 0.0, -1.025, -2.0, -3.0]) {
        assert!((a - b).abs() < 1e-12, "{text}");
    }
    assert!(text.contains("seq1/frame00004.png NaN"), "{text}");
    // Cambridge names are not RIO10 frame ids.
    let run = relocbench(&[
        "convert",
        "--from",
        "hloc",
        "--to",
        "rio10",
        &h.display().to_string(),
        &out.join("r.txt").display().to_string(),
    ]);
    assert_eq!(run.status.code(), Some(2));
    assert!(stderr(&run).contains("not a RIO10 frame id"), "{}", stderr(&run));
    assert!(!out.join("r.txt").exists(), "nothing is written");
    // An undetectable input asks for --from.
    let run = relocbench(&[
        "convert",
        "--to",
        "rio10",
        &h.display().to_string(),
        &out.join("r.txt").display().to_string(),
    ]);
    assert_eq!(run.status.code(), Some(2));
    assert!(stderr(&run).contains("pass --from"), "{}", stderr(&run));
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn bad_lines_name_the_file_and_line() {
    let out = dir("bad");
    std::fs::create_dir_all(&out).unwrap();
    let bad = out.join("bad.txt");
    std::fs::write(&bad, "seq1/frame00001.png 1 0 0 0 -1 -2 -3\nseq1/frame00002.png 1 0 0 0 0 0\n").unwrap();
    let run = relocbench(&[
        "eval",
        "--gt",
        &data("cambridge_gt.txt"),
        "--gt-format",
        "hloc",
        "--predictions",
        &bad.display().to_string(),
        "--format",
        "hloc",
        "--protocol",
        "hloc",
        "--out",
        &out.join("o").display().to_string(),
    ]);
    assert_eq!(run.status.code(), Some(2));
    assert!(stderr(&run).contains("bad.txt:2: expected 8 fields"), "{}", stderr(&run));
    // With --lenient the line is skipped, and said so on stderr with its line (no silent loss).
    let run = relocbench(&[
        "eval",
        "--gt",
        &data("cambridge_gt.txt"),
        "--gt-format",
        "hloc",
        "--predictions",
        &bad.display().to_string(),
        "--format",
        "hloc",
        "--protocol",
        "hloc",
        "--lenient",
        "--out",
        &out.join("o").display().to_string(),
    ]);
    ok(&run);
    let err = stderr(&run);
    assert!(err.contains("warning:") && err.contains("1 malformed line(s) skipped"), "{err}");
    assert!(err.contains("line 2: expected 8 fields"), "{err}");
    // rio10 needs a dataset.
    let run = relocbench(&[
        "eval",
        "--gt",
        &data("cambridge_gt.txt"),
        "--gt-format",
        "hloc",
        "--predictions",
        &data("cambridge_hloc.txt"),
        "--format",
        "hloc",
        "--out",
        &out.join("o").display().to_string(),
    ]);
    assert_eq!(run.status.code(), Some(2));
    assert!(stderr(&run).contains("rio10 needs --data"), "{}", stderr(&run));
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_rio10_dataset_scores_other_formats_and_flags_a_swapped_convention() {
    let root = dir("tiny");
    let tiny = write_tiny(&root.join("data"), 6);
    let entries: Vec<PoseEntry> =
        tiny.val.iter().map(|(id, p)| PoseEntry::new(format!("{id}.color.jpg"), Some(*p))).collect();
    let hloc = root.join("exact.txt");
    write_pose_file(&hloc, PoseFormat::Hloc, &entries).unwrap();
    let data_dir = tiny.root.display().to_string();
    let o = root.join("o").display().to_string();
    let h = hloc.display().to_string();
    let run = relocbench(&[
        "eval",
        "--data",
        &data_dir,
        "--predictions",
        &h,
        "--format",
        "hloc",
        "--protocol",
        "pgt,mapfree",
        "--out",
        &o,
    ]);
    let md = ok(&run);
    assert!(md.contains("| exact | seq01_02 | 6 | 0 | 100.0 |"), "{md}");
    // map-free: frames 0 and 5 of the six, exact: precision 1, VCRE from the dataset's intrinsics.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("o/summary.json")).unwrap()).unwrap();
    let m = &json["methods"][0]["mapfree"];
    assert_eq!((m["frames"].as_u64(), m["failures"].as_u64()), (Some(2), Some(0)), "{m}");
    assert_eq!((m["precision_pose"].as_f64(), m["precision_vcre"].as_f64()), (Some(1.0), Some(1.0)), "{m}");
    assert!(m["avg_median_vcre_px"].as_f64().unwrap() < 1e-6 && m["auc_pose"].is_null(), "{m}");
    assert!(!stderr(&run).contains("look"), "{}", stderr(&run));
    // The same file read as RIO10's camera-to-world lines: the warning says which convention fits.
    let swapped = root.join("swapped.txt");
    let text = std::fs::read_to_string(&hloc).unwrap().replace(".color.jpg", "");
    std::fs::write(&swapped, text).unwrap();
    let s = swapped.display().to_string();
    let run =
        relocbench(&["eval", "--data", &data_dir, "--predictions", &s, "--protocol", "pgt", "--out", &o]);
    let md = ok(&run);
    assert!(md.contains("| swapped | seq01_02 | 6 | 0 | 0.0 |"), "{md}");
    let err = stderr(&run);
    assert!(
        err.contains("warning:") && err.contains("look world-to-camera but were read as camera-to-world"),
        "{err}"
    );
    std::fs::remove_dir_all(&root).ok();
}

fn pose_txt(p: &relocbench::Pose) -> String {
    let m = p.world_from_camera.transpose().to_cols_array();
    (0..4).map(|r| format!("{}\t{}\t{}\t{}\n", m[4 * r], m[4 * r + 1], m[4 * r + 2], m[4 * r + 3])).collect()
}

#[test]
fn seven_scenes_layout_with_a_folder_of_per_scene_estimates() {
    let root = dir("7scenes");
    let data_dir = root.join("7scenes");
    let mut chess = Vec::new();
    for scene in ["chess", "fire"] {
        let seq = data_dir.join(scene).join("seq-02");
        std::fs::create_dir_all(&seq).unwrap();
        std::fs::write(data_dir.join(scene).join("TestSplit.txt"), "sequence2\n").unwrap();
        std::fs::write(data_dir.join(scene).join("TrainSplit.txt"), "sequence1\n").unwrap();
        for i in 0..4 {
            let p = pose(i);
            std::fs::write(seq.join(format!("frame-{i:06}.pose.txt")), pose_txt(&p)).unwrap();
            if scene == "chess" {
                chess.push(PoseEntry::new(format!("seq-02/frame-{i:06}.color.png"), Some(p)));
            }
        }
    }
    let method = root.join("mymethod");
    std::fs::create_dir_all(&method).unwrap();
    write_pose_file(method.join("chess.txt"), PoseFormat::Pgt, &chess).unwrap();
    let run = relocbench(&[
        "eval",
        "--layout",
        "7scenes",
        "--data",
        &data_dir.display().to_string(),
        "--split",
        "test",
        "--predictions",
        &method.display().to_string(),
        "--format",
        "pgt",
        "--protocol",
        "pgt",
        "--out",
        &root.join("o").display().to_string(),
    ]);
    let md = ok(&run);
    assert!(md.contains("| mymethod | chess | 4 | 0 | 100.0 |"), "{md}");
    assert!(md.contains("| mymethod | fire | 4 | 4 | 0.0 |"), "{md}");
    assert!(md.contains("| mymethod | Average | n/a | n/a | 50.0 |"), "{md}");
    assert!(stderr(&run).contains("no estimates for scene fire"), "{}", stderr(&run));
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn mapfree_layout_with_a_submission_folder_or_archive() {
    let root = dir("mapfree");
    let scene = root.join("val/s00001");
    std::fs::create_dir_all(&scene).unwrap();
    let gt: Vec<PoseEntry> =
        (0..10).map(|i| PoseEntry::new(format!("seq1/frame_{i:05}.jpg"), Some(pose(i)))).collect();
    write_pose_file(scene.join("poses.txt"), PoseFormat::Mapfree, &gt).unwrap();
    let k: String = (0..10).map(|i| format!("seq1/frame_{i:05}.jpg 590 590 270 360 540 720\n")).collect();
    std::fs::write(scene.join("intrinsics.txt"), k).unwrap();
    let sub = root.join("submission");
    std::fs::create_dir_all(&sub).unwrap();
    let est: Vec<PoseEntry> = gt
        .iter()
        .enumerate()
        .map(|(i, e)| PoseEntry { confidence: Some(100.0 - i as f64), ..e.clone() })
        .collect();
    write_pose_file(sub.join("pose_s00001.txt"), PoseFormat::Mapfree, &est).unwrap();
    let out = root.join("o");
    ok(&relocbench(&[
        "eval",
        "--layout",
        "mapfree",
        "--data",
        &root.join("val").display().to_string(),
        "--predictions",
        &sub.display().to_string(),
        "--format",
        "mapfree",
        "--protocol",
        "mapfree",
        "--out",
        &out.display().to_string(),
    ]));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let m = &json["methods"][0]["mapfree"];
    assert_eq!((m["frames"].as_u64(), m["failures"].as_u64()), (Some(2), Some(0)), "{m}");
    for key in ["precision_pose", "precision_vcre", "estimated_fraction"] {
        assert_eq!(m[key].as_f64(), Some(1.0), "{key}: {m}");
    }
    // Two estimates, both accepted, distinct confidences: precision 1 at recall 1/2 and 1.
    assert!((m["auc_pose"].as_f64().unwrap() - 1.0).abs() < 1e-7, "{m}");
    assert!(m["avg_median_vcre_px"].as_f64().unwrap() < 1e-6, "{m}");

    // The same estimates as a submission archive (deflated, as Python's zipfile writes it), with
    // a scene outside the dataset: the same scores, and a warning.
    use std::io::Write as _;
    let zip_path = root.join("submission.zip");
    let mut w = zip::ZipWriter::new(std::fs::File::create(&zip_path).unwrap());
    let deflated =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in [
        ("pose_s00001.txt", std::fs::read(sub.join("pose_s00001.txt")).unwrap()),
        ("pose_s99999.txt", b"seq1/frame_00000.jpg 1 0 0 0 0 0 0 1\n".to_vec()),
    ] {
        w.start_file(name, deflated).unwrap();
        w.write_all(&bytes).unwrap();
    }
    w.finish().unwrap();
    let out_zip = root.join("o-zip");
    let run = relocbench(&[
        "eval",
        "--layout",
        "mapfree",
        "--data",
        &root.join("val").display().to_string(),
        "--predictions",
        &zip_path.display().to_string(),
        "--protocol",
        "mapfree",
        "--out",
        &out_zip.display().to_string(),
    ]);
    ok(&run);
    assert!(
        stderr(&run).contains("estimates for 1 scene(s) outside the dataset (s99999)"),
        "{}",
        stderr(&run)
    );
    let zipped: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_zip.join("summary.json")).unwrap()).unwrap();
    assert_eq!(zipped["methods"][0]["mapfree"], json["methods"][0]["mapfree"]);
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn pgt_dcre_from_the_seven_scenes_depth_files() {
    use relocbench::glam::DVec3;
    let root = dir("dcre");
    let chess = root.join("chess");
    let seq = chess.join("seq-01");
    std::fs::create_dir_all(&seq).unwrap();
    std::fs::write(chess.join("TestSplit.txt"), "sequence1\n").unwrap();
    let mut est = Vec::new();
    for i in 0..2u32 {
        let p = pose(i);
        std::fs::write(seq.join(format!("frame-{i:06}.pose.txt")), pose_txt(&p)).unwrap();
        // A wall 2 m ahead with an invalid band: 0 and 65535 (65.5 m) are out of range.
        let mut d = relocbench::Image::filled(640, 480, 2.0f32);
        for c in 0..640 {
            *d.get_mut(c, 0) = 0.0;
        }
        d.save_png_mm(seq.join(format!("frame-{i:06}.depth.png"))).unwrap();
        // Frame 0 exact; frame 1 moved 4 cm to the camera's right: f·0.04/2 = 10.5 px everywhere.
        let x = p.world_from_camera.x_axis.truncate();
        let moved = relocbench::Pose::from_quat_translation(
            p.quat(),
            p.center() + x * (0.04 * i as f64) + DVec3::ZERO,
        );
        est.push(PoseEntry::new(format!("seq-01/frame-{i:06}.color.png"), Some(moved)));
    }
    write_pose_file(root.join("m.txt"), PoseFormat::Pgt, &est).unwrap();
    let base = [
        "eval",
        "--layout",
        "7scenes",
        "--data",
        &chess.display().to_string(),
        "--split",
        "test",
        "--format",
        "pgt",
        "--protocol",
        "pgt",
        "--focal",
        "525",
        "--median-all",
    ];
    let m = root.join("m.txt").display().to_string();
    let o = root.join("o").display().to_string();
    let md = ok(&relocbench(
        &[&base[..], &["--predictions", &m, "--pgt-error", "dcre_max", "--out", &o]].concat(),
    ));
    // Errors [0, 10.5] px: one below 5; median of the two 5.25.
    assert!(md.contains("| m | chess | 2 | 0 | 50.0 | 0 | 5.25 |"), "{md}");
    let md = ok(&relocbench(
        &[
            &base[..],
            &["--predictions", &m, "--pgt-error", "dcre_mean", "--pgt-threshold", "11", "--out", &o],
        ]
        .concat(),
    ));
    assert!(md.contains("| m | chess | 2 | 0 | 100.0 | 0 | 5.25 |"), "{md}");
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn pgt_dcre_from_depth_rendered_from_the_scene_mesh() {
    use relocbench::glam::{DQuat, DVec3};
    let root = dir("dcre-render");
    let chess = root.join("chess");
    let seq = chess.join("seq-01");
    std::fs::create_dir_all(&seq).unwrap();
    std::fs::write(chess.join("TestSplit.txt"), "sequence1\n").unwrap();
    // No depth files: a wall z = 2 m in the world, as the scene's mesh.
    std::fs::write(
        chess.join("wall.obj"),
        "v -20 -20 2\nv 20 -20 2\nv 20 20 2\nv -20 20 2\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    let mut est = Vec::new();
    for i in 0..2u32 {
        let p =
            relocbench::Pose::from_quat_translation(DQuat::IDENTITY, DVec3::new(0.1 * i as f64, 0.0, 0.0));
        std::fs::write(seq.join(format!("frame-{i:06}.pose.txt")), pose_txt(&p)).unwrap();
        // Frame 0 exact; frame 1 moved 4 cm to the camera's right: f·0.04/2 = 10.5 px everywhere.
        let moved =
            relocbench::Pose::from_quat_translation(p.quat(), p.center() + DVec3::X * (0.04 * i as f64));
        est.push(PoseEntry::new(format!("seq-01/frame-{i:06}.color.png"), Some(moved)));
    }
    write_pose_file(root.join("m.txt"), PoseFormat::Pgt, &est).unwrap();
    let o = root.join("o").display().to_string();
    let m = root.join("m.txt").display().to_string();
    let args = |mesh: &[&str]| -> Vec<String> {
        let base = [
            "eval",
            "--layout",
            "7scenes",
            "--data",
            &chess.display().to_string(),
            "--format",
            "pgt",
            "--protocol",
            "pgt",
            "--focal",
            "525",
            "--pgt-error",
            "dcre_max",
            "--depth",
            "render",
            "--predictions",
            &m,
            "--out",
            &o,
        ];
        base.iter().chain(mesh).map(|s| s.to_string()).collect()
    };
    let run = |a: Vec<String>| relocbench(&a.iter().map(String::as_str).collect::<Vec<_>>());
    // Without a mesh: an input error that says how to give one.
    let e = run(args(&[]));
    assert_eq!(e.status.code(), Some(2), "{}", stderr(&e));
    assert!(stderr(&e).contains("no mesh for scene chess (pass --mesh chess=PATH"), "{}", stderr(&e));
    let wall = format!("chess={}", chess.join("wall.obj").display());
    let out = run(args(&["--mesh", &wall]));
    let md = ok(&out);
    assert!(md.contains("| m | chess | 2 | 0 | 50.0 | 0 |"), "{md}");
    assert!(stderr(&out).contains("chess: depth of 2 frames rendered from"), "{}", stderr(&out));
    let (mm, w, h) =
        relocbench::protocols::read_depth_mm(root.join("o/depth/chess/seq-01/frame-000001.depth.png"))
            .unwrap();
    assert_eq!((w, h), (640, 480));
    assert!(mm.iter().all(|&d| d == 2000));
    // The scene folder's mesh.obj is the default; a rerun into the same --out replaces its files.
    std::fs::rename(chess.join("wall.obj"), chess.join("mesh.obj")).unwrap();
    assert!(ok(&run(args(&[]))).contains("| m | chess | 2 | 0 | 50.0 | 0 |"));
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn a_generated_dataset_exported_as_7scenes_and_mapfree_reads_back() {
    use relocbench::layouts::{open_layout, Layout, LayoutSplit};
    use relocbench::synth::{export_layout, ExportLayout};
    let root = dir("export");
    let tiny = write_tiny(&root.join("data"), 6);
    let data = relocbench::dataset::Dataset::open(&tiny.root).unwrap();
    export_layout(&data, ExportLayout::SevenScenes, &root.join("7scenes")).unwrap();
    let scenes = open_layout(Layout::SevenScenes, root.join("7scenes"), LayoutSplit::Test).unwrap();
    assert_eq!(scenes.len(), 1);
    let s = &scenes[0];
    assert_eq!(s.ground_truth.entries.len(), tiny.val.len());
    for (e, (id, p)) in s.ground_truth.entries.iter().zip(&tiny.val) {
        assert_eq!(e.name, format!("seq-02/{}.color.png", id.split('/').nth(1).unwrap()));
        assert!(e.pose.unwrap().world_from_camera.abs_diff_eq(p.world_from_camera, 1e-12), "{id}");
    }
    // Depth in millimetres, "no depth" written 65535 as the Kinect files mark it.
    let (mm, w, h) = relocbench::protocols::read_depth_mm(&s.depth["seq-02/frame-000000"]).unwrap();
    assert_eq!((w, h), (K.width, K.height));
    assert!(mm.contains(&u16::MAX) && !mm.contains(&0));
    assert!(root.join("7scenes/seq01/seq-01/frame-000000.color.png").is_file());
    let train = open_layout(Layout::SevenScenes, root.join("7scenes"), LayoutSplit::Train).unwrap();
    assert_eq!(train[0].ground_truth.entries.len(), 2);

    export_layout(&data, ExportLayout::Mapfree, &root.join("mapfree")).unwrap();
    let m = &open_layout(Layout::Mapfree, root.join("mapfree"), LayoutSplit::Test).unwrap()[0];
    assert_eq!(m.ground_truth.entries.len(), 1 + tiny.val.len());
    assert_eq!(m.ground_truth.entries[0].name, "seq0/frame_00000.jpg");
    let reference = pose(0); // the training scan's first frame
    let first = m.ground_truth.entries[0].pose.unwrap();
    assert!(first.world_from_camera.abs_diff_eq(relocbench::glam::DMat4::IDENTITY, 1e-12));
    for (e, (_, p)) in m.ground_truth.entries[1..].iter().zip(&tiny.val) {
        let back = reference.world_from_camera * e.pose.unwrap().world_from_camera;
        assert!(back.abs_diff_eq(p.world_from_camera, 1e-9));
    }
    assert_eq!(m.intrinsics["seq1/frame_00003"].width, K.width);
    assert!(root.join("mapfree/seq01/seq1/frame_00005.jpg").is_file());
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn layout_reports_hold_the_tables_plots_and_views_and_escape_names() {
    use relocbench::synth::{export_layout, ExportLayout};
    let root = dir("report");
    let tiny = write_tiny(&root.join("data"), 6);
    let data = relocbench::dataset::Dataset::open(&tiny.root).unwrap();
    // map-free, with confidences: tables, cumulative curves and the precision–recall curve.
    export_layout(&data, ExportLayout::Mapfree, &root.join("mapfree")).unwrap();
    let hostile = "<img src=x onerror=alert(1)>";
    let method = root.join(hostile);
    std::fs::create_dir_all(&method).unwrap();
    let est: Vec<PoseEntry> = relocbench::layouts::open_layout(
        relocbench::layouts::Layout::Mapfree,
        root.join("mapfree"),
        relocbench::layouts::LayoutSplit::Test,
    )
    .unwrap()[0]
        .ground_truth
        .entries
        .iter()
        .enumerate()
        .map(|(i, e)| PoseEntry { confidence: Some(10.0 - i as f64), ..e.clone() })
        .collect();
    write_pose_file(method.join("pose_seq01.txt"), PoseFormat::Mapfree, &est).unwrap();
    let out = root.join("o");
    let run = |layout: &str, data: &Path, protocol: &str, format: &str, out: &Path| {
        ok(&relocbench(&[
            "eval",
            "--layout",
            layout,
            "--data",
            &data.display().to_string(),
            "--split",
            "test",
            "--predictions",
            &method.display().to_string(),
            "--format",
            format,
            "--protocol",
            protocol,
            "--report",
            "--out",
            &out.display().to_string(),
        ]))
    };
    run("mapfree", &root.join("mapfree"), "mapfree", "mapfree", &out);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<table class=\"protocol\" data-protocol=\"mapfree\">"), "the table");
    for plot in ["cumulative_mapfree", "precision_recall_mapfree"] {
        assert!(html.contains(&format!("<div class=\"plot\" id=\"{plot}\"><svg")), "{plot} inlined");
        assert!(out.join(format!("{plot}.png")).is_file() && out.join(format!("{plot}.svg")).is_file());
    }
    assert!(html.contains("No mesh: the ground-truth trajectory alone."));
    assert!(html.contains("&lt;img src=x onerror=alert(1)&gt;"), "the name is shown as text");
    assert!(!html.contains(hostile), "the name never appears as markup");
    assert!(html.contains("script-src 'sha256-") && !html.contains("<script"), "CSP, no script");
    // 7-Scenes with a mesh in the scene folder: drawn under the trajectory. The tiny cameras'
    // image-up is −y: a floor 1.5 m below them is y = 1.5 (both windings).
    export_layout(&data, ExportLayout::SevenScenes, &root.join("7scenes")).unwrap();
    let scene = std::fs::read_dir(root.join("7scenes")).unwrap().next().unwrap().unwrap().path();
    std::fs::write(
        scene.join("mesh.obj"),
        "v -3 1.5 -3\nv 3 1.5 -3\nv 3 1.5 3\nv -3 1.5 3\nf 1 2 3\nf 1 3 4\nf 3 2 1\nf 4 3 1\n",
    )
    .unwrap();
    let pgt: Vec<PoseEntry> = tiny
        .val
        .iter()
        .map(|(id, p)| {
            PoseEntry::new(format!("seq-02/{}.color.png", id.split('/').nth(1).unwrap()), Some(*p))
        })
        .collect();
    std::fs::remove_dir_all(&method).unwrap();
    std::fs::create_dir_all(&method).unwrap();
    let name = scene.file_name().unwrap().to_string_lossy().into_owned();
    write_pose_file(method.join(format!("{name}.txt")), PoseFormat::Pgt, &pgt).unwrap();
    let out7 = root.join("o7");
    run("7scenes", &root.join("7scenes"), "pgt,hloc", "pgt", &out7);
    let html = std::fs::read_to_string(out7.join("report.html")).unwrap();
    assert!(html.contains("Over a render of the scene's mesh"), "the mesh is drawn");
    assert!(html.contains("<image href=\"data:image/"));
    for p in ["pgt", "hloc"] {
        assert!(
            html.contains(&format!("data-protocol=\"{p}\""))
                && out7.join(format!("cumulative_{p}.png")).is_file()
        );
    }
    // Negative control: without --report no page is written.
    let bare = root.join("o-bare");
    ok(&relocbench(&[
        "eval",
        "--layout",
        "7scenes",
        "--data",
        &root.join("7scenes").display().to_string(),
        "--split",
        "test",
        "--predictions",
        &method.display().to_string(),
        "--format",
        "pgt",
        "--protocol",
        "pgt",
        "--out",
        &bare.display().to_string(),
    ]));
    assert!(!bare.join("report.html").exists() && bare.join("summary.md").is_file());
    std::fs::remove_dir_all(&root).ok();
}
