use std::collections::HashMap;

use glam::{DMat3, DQuat, DVec3};

use super::*;
use crate::dataset::ParseOptions;
use crate::error::Result;

/// Rotation matrix of the unit quaternion `(w, x, y, z)`, written out from its definition (the
/// reference the conversions are checked against; glam is not used).
fn rotation_of(w: f64, x: f64, y: f64, z: f64) -> [[f64; 3]; 3] {
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

/// The camera centre `−Rᵀ·t` of a world-to-camera `(R, t)`, in plain f64.
fn centre_of_w2c(r: [[f64; 3]; 3], t: [f64; 3]) -> [f64; 3] {
    let mut c = [0.0; 3];
    for (i, ci) in c.iter_mut().enumerate() {
        *ci = -(0..3).map(|k| r[k][i] * t[k]).sum::<f64>();
    }
    c
}

fn parse(text: &str, format: PoseFormat) -> Result<PoseFile> {
    PoseFile::parse(text, "p.txt", format, ParseOptions::default())
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relocbench-formats-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const Q: [f64; 4] = [0.8, 0.2, -0.4, 0.4]; // unit: 0.64 + 0.04 + 0.16 + 0.16
const T: [f64; 3] = [0.5, -1.25, 2.0];

#[test]
fn world_to_camera_lines_become_camera_to_world_poses() {
    let line = format!("img.png {} {} {} {} {} {} {}", Q[0], Q[1], Q[2], Q[3], T[0], T[1], T[2]);
    let r = rotation_of(Q[0], Q[1], Q[2], Q[3]);
    let c = centre_of_w2c(r, T);
    for (format, extra) in [
        (PoseFormat::Hloc, ""),
        (PoseFormat::Pgt, " 525.5"),
        (PoseFormat::Ace, " 0.3 0.01 4213"),
        (PoseFormat::Mapfree, " 812"),
    ] {
        let f = parse(&format!("{line}{extra}\n"), format).unwrap();
        let e = &f.entries[0];
        let p = e.pose.unwrap();
        assert!((p.center() - DVec3::from_array(c)).length() < 1e-12, "{format:?}");
        // The camera-to-world rotation is Rᵀ: column j of the pose is row j of R.
        let m = DMat3::from_mat4(p.world_from_camera);
        for (i, row) in r.iter().enumerate() {
            for (j, &rij) in row.iter().enumerate() {
                assert!((m.col(i)[j] - rij).abs() < 1e-12, "{format:?} R[{i}][{j}]");
            }
        }
        assert_eq!(e.line, 1);
        match format {
            PoseFormat::Pgt => assert_eq!(e.focal, Some(525.5)),
            PoseFormat::Mapfree => assert_eq!(e.confidence, Some(812.0)),
            _ => assert_eq!((e.focal, e.confidence), (None, None)),
        }
    }
}

#[test]
fn negative_control_a_camera_to_world_reading_gives_another_centre() {
    // Reading the same line as RIO10 (camera-to-world) must not give the centre above: the
    // comparison of the previous test can fail.
    let line = format!("s_01/frame-000000 {} {} {} {} {} {} {}\n", Q[0], Q[1], Q[2], Q[3], T[0], T[1], T[2]);
    let p = parse(&line, PoseFormat::Rio10).unwrap().entries[0].pose.unwrap();
    let c = centre_of_w2c(rotation_of(Q[0], Q[1], Q[2], Q[3]), T);
    assert!((p.center() - DVec3::from_array(c)).length() > 0.1);
}

#[test]
fn kapture_with_and_without_records() {
    let dir = tmp("kapture");
    let traj = dir.join("trajectories.txt");
    std::fs::write(
        &traj,
        format!(
            "# kapture format: 1.1\n# timestamp, device_id, qw, qx, qy, qz, tx, ty, tz\n7, cam0, {}, {}, {}, {}, {}, {}, {}\n",
            Q[0], Q[1], Q[2], Q[3], T[0], T[1], T[2]
        ),
    )
    .unwrap();
    let f = PoseFile::read(&traj, PoseFormat::Kapture, ParseOptions::default()).unwrap();
    assert_eq!(f.entries[0].name, "7/cam0");
    std::fs::write(
        dir.join("records_camera.txt"),
        "# timestamp, device_id, image_path\n7, cam0, query/img7.jpg\n",
    )
    .unwrap();
    let f = PoseFile::read(&traj, PoseFormat::Kapture, ParseOptions::default()).unwrap();
    assert_eq!(f.entries[0].name, "query/img7.jpg");
    let c = centre_of_w2c(rotation_of(Q[0], Q[1], Q[2], Q[3]), T);
    assert!((f.entries[0].pose.unwrap().center() - DVec3::from_array(c)).length() < 1e-12);
    std::fs::write(dir.join("records_camera.txt"), "8, cam0, other.jpg\n").unwrap();
    let e = PoseFile::read(&traj, PoseFormat::Kapture, ParseOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("trajectories.txt:3: ") && e.to_string().contains("records_camera"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_lines_name_file_and_line() {
    let cases = [
        (PoseFormat::Hloc, "a.jpg 1 0 0 0 0 0\n", "expected 8 fields"),
        (PoseFormat::Hloc, "a.jpg 1 0 0 0 0 0 0 5\n", "expected 8 fields"),
        (PoseFormat::Pgt, "a.jpg 1 0 0 0 0 0 0 5 6\n", "expected 8 or 9"),
        (PoseFormat::Pgt, "a.jpg 1 0 0 0 0 0 0 -5\n", "focal length"),
        (PoseFormat::Ace, "a.jpg 1 0 0 0 0 0\n", "at least 8"),
        (PoseFormat::Mapfree, "a.jpg 1 0 0 x 0 0 0 1\n", "field qz is not a number"),
        (PoseFormat::Kapture, "0, cam, 1, 0, 0, 0, 0, 0\n", "expected 9 comma-separated"),
        (PoseFormat::Rio10, "s_01/frame-000001 1 0 0 0 0 0\n", "expected 8 fields"),
    ];
    for (format, bad, needle) in cases {
        let ok = match format {
            PoseFormat::Kapture => "0, cam, 1, 0, 0, 0, 0, 0, 0\n",
            PoseFormat::Rio10 => "s_01/frame-000000 1 0 0 0 0 0 0\n",
            _ => "b.jpg 1 0 0 0 0 0 0\n",
        };
        let e = parse(&format!("# c\n{ok}{bad}"), format).unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("p.txt:3: ") && msg.contains(needle), "{format:?}: {msg}");
        let lenient =
            PoseFile::parse(&format!("{ok}{bad}"), "p.txt", format, ParseOptions { lenient: true }).unwrap();
        assert_eq!((lenient.entries.len(), lenient.skipped_lines()), (1, 1), "{format:?}");
    }
}

#[test]
fn nan_and_zero_quaternion_are_no_pose_and_duplicates_replace() {
    let f = parse(
        "a.jpg NaN NaN NaN NaN NaN NaN NaN\nb.jpg 0 0 0 0 1 2 3\nc.jpg 2 0 0 0 1 2 3\nc.jpg 1 0 0 0 4 5 6\n",
        PoseFormat::Hloc,
    )
    .unwrap();
    assert_eq!(f.entries.iter().map(|e| e.name.as_str()).collect::<Vec<_>>(), ["a.jpg", "b.jpg", "c.jpg"]);
    assert_eq!((f.entries[0].pose, f.entries[1].pose), (None, None));
    assert_eq!(f.no_pose_lines(), 2);
    assert_eq!(f.issues.duplicates.len(), 1);
    assert_eq!(f.issues.non_unit_quaternions.len(), 1);
    // The later c.jpg line (line 4) wins, in the place of the first.
    assert_eq!((f.entries[2].line, f.entries[2].pose.unwrap().center()), (4, DVec3::new(-4.0, -5.0, -6.0)));
    assert_eq!(f.valid_count(), 1);
}

#[test]
fn every_format_round_trips() {
    let dir = tmp("roundtrip");
    let pose = Pose::from_quat_translation(DQuat::from_xyzw(0.1, -0.3, 0.2, 0.9), DVec3::new(1.0, 2.0, 3.0));
    for format in PoseFormat::ALL {
        let mut a = PoseEntry::new("s_01/frame-000001.color.jpg", Some(pose));
        a.confidence = Some(17.5);
        a.focal = Some(585.0);
        let b = PoseEntry::new("s_01/frame-000002.color.jpg", None);
        let path = dir.join(format!("{}.txt", format.name()));
        write_pose_file(&path, format, &[a, b]).unwrap();
        let f = PoseFile::read(&path, format, ParseOptions::default()).unwrap();
        assert_eq!(f.entries.len(), 2, "{format:?}");
        let back = f.entries[0].pose.unwrap();
        assert!(back.world_from_camera.abs_diff_eq(pose.world_from_camera, 1e-12), "{format:?}");
        assert_eq!(f.entries[1].pose, None, "{format:?}");
        assert_eq!(f.entries[0].confidence, (format == PoseFormat::Mapfree).then_some(17.5));
        assert_eq!(f.entries[0].focal, (format == PoseFormat::Pgt).then_some(585.0));
        let expected =
            if format == PoseFormat::Rio10 { "s_01/frame-000001" } else { "s_01/frame-000001.color.jpg" };
        assert_eq!(f.entries[0].name, expected, "{format:?}");
    }
    let e = write_pose_file(dir.join("x.txt"), PoseFormat::Rio10, &[PoseEntry::new("img.jpg", None)])
        .unwrap_err();
    assert!(e.to_string().contains("not a RIO10 frame id"), "{e}");
    let e =
        write_pose_file(dir.join("x.txt"), PoseFormat::Hloc, &[PoseEntry::new("a b.jpg", None)]).unwrap_err();
    assert!(e.to_string().contains("whitespace"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A pose whose world-to-camera numbers overflow is refused, never written as the `NaN` fields
/// that mean "no pose"; a far but representable pose is written. RIO10 (camera-to-world, as read)
/// takes both.
#[test]
fn a_pose_that_overflows_in_the_format_is_refused() {
    let dir = tmp("overflow");
    let q = DQuat::from_rotation_z(0.3) * DQuat::from_rotation_x(1.2);
    let far = |t: f64| {
        PoseEntry::new(
            "s_01/frame-000001.color.jpg",
            Some(Pose::from_quat_translation(q, DVec3::new(t, t, -t))),
        )
    };
    for format in PoseFormat::ALL {
        let path = dir.join(format!("{}.txt", format.name()));
        let r = write_pose_file(&path, format, &[far(1.7e308)]);
        if format == PoseFormat::Rio10 {
            r.unwrap();
            continue;
        }
        let e = r.unwrap_err().to_string();
        assert!(e.contains("cannot be written") && e.contains("s_01/frame-000001"), "{format:?}: {e}");
        // Control: 1e200 m is far, and finite in every convention.
        write_pose_file(&path, format, &[far(1e200)]).unwrap();
        let back = PoseFile::read(&path, format, ParseOptions::default()).unwrap();
        assert!(back.entries[0].pose.is_some(), "{format:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn to_predictions_maps_names_to_frame_ids() {
    let f = parse("s_01/frame-000003.color.jpg 1 0 0 0 1 0 0\n", PoseFormat::Hloc).unwrap();
    let p = f.to_predictions("m").unwrap();
    assert_eq!(p.poses["s_01/frame-000003"].unwrap().center(), DVec3::new(-1.0, 0.0, 0.0));
    let f = parse("img3.jpg 1 0 0 0 1 0 0\n", PoseFormat::Hloc).unwrap();
    let e = f.to_predictions("m").unwrap_err();
    assert!(e.to_string().starts_with("p.txt:1: "), "{e}");
}

#[test]
fn detection_only_where_unambiguous() {
    assert_eq!(detect_format("s_01/frame-000000 1 0 0 0 0 0 0\n"), Some(PoseFormat::Rio10));
    assert_eq!(
        detect_format("# kapture format: 1.1\n0, cam, 1, 0, 0, 0, 0, 0, 0\n"),
        Some(PoseFormat::Kapture)
    );
    assert_eq!(detect_format("a.png 1 0 0 0 0 0 0 0.1 0.2 300\n"), Some(PoseFormat::Ace));
    assert_eq!(detect_format("a.png 1 0 0 0 0 0 0\n"), None);
    assert_eq!(detect_format("a.png 1 0 0 0 0 0 0 5\n"), None);
    assert_eq!(detect_format("# only a comment\n"), None);
    assert_eq!(detect_format("0, cam, 1, 0, 0, 0, 0, 0, 0\n"), Some(PoseFormat::Kapture));
    // RIO10 frame ids with extra fields stay RIO10's (malformed) lines, not ACE's.
    assert_eq!(detect_format("s_01/frame-000000 1 0 0 0 0 0 0 1 2 3\n"), None);
}

fn trajectory(n: usize) -> Vec<(String, Pose)> {
    (0..n)
        .map(|i| {
            let a = i as f64 * 0.4;
            let eye = DVec3::new(2.0 + a.cos() * 3.0, 1.5, 1.0 + a.sin() * 3.0);
            let pose = Pose::look_at(eye, DVec3::new(0.5, 1.0, 0.0), DVec3::Y).unwrap();
            (format!("s_01/frame-{i:06}"), pose)
        })
        .collect()
}

#[test]
fn swapped_convention_is_flagged_and_the_right_one_is_not() {
    let gt = trajectory(12);
    let gt_map: HashMap<String, Pose> = gt.iter().cloned().collect();
    // Predictions 2 cm off, written world-to-camera (hloc) ...
    let entries: Vec<PoseEntry> = gt
        .iter()
        .map(|(n, p)| {
            let moved =
                Pose::new(glam::DMat4::from_translation(DVec3::new(0.02, 0.0, 0.0)) * p.world_from_camera);
            PoseEntry::new(format!("{n}.color.jpg"), Some(moved))
        })
        .collect();
    let dir = tmp("swap");
    let path = dir.join("p.txt");
    write_pose_file(&path, PoseFormat::Hloc, &entries).unwrap();
    // ... read as hloc: right.
    let right = PoseFile::read(&path, PoseFormat::Hloc, ParseOptions::default()).unwrap();
    let check = convention_warning(&right, &gt_map).unwrap();
    assert!(!check.looks_swapped(), "{check:?}");
    assert!((check.median_as_read_m - 0.02).abs() < 1e-9);
    // ... the same lines read as camera-to-world (RIO10): swapped.
    let text = std::fs::read_to_string(&path).unwrap().replace(".color.jpg", "");
    let wrong = parse(&text, PoseFormat::Rio10).unwrap();
    let check = convention_warning(&wrong, &gt_map).unwrap();
    assert!(check.looks_swapped(), "{check:?}");
    assert!(check.median_inverted_m < 0.021 && check.median_as_read_m > 1.0, "{check:?}");
    // Two frames are too few to say anything.
    let few: HashMap<String, Pose> = gt.iter().take(2).cloned().collect();
    assert!(!convention_check(
        &few,
        wrong.entries.iter().filter_map(|e| e.pose.as_ref().map(|p| (e.name.as_str(), p)))
    )
    .unwrap()
    .looks_swapped());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn format_names() {
    for f in PoseFormat::ALL {
        assert_eq!(PoseFormat::from_name(f.name()), Some(f));
    }
    assert_eq!(PoseFormat::from_name("ltvl"), Some(PoseFormat::Hloc));
    assert_eq!(PoseFormat::from_name("dsac"), Some(PoseFormat::Ace));
    assert_eq!(PoseFormat::from_name("nvm"), None);
    assert_eq!(PoseFormat::Cambridge.convention(), Convention::CameraToWorld);
    assert_eq!(PoseFormat::Colmap.convention(), Convention::WorldToCamera);
    assert_eq!(PoseFormat::Rio10.convention(), Convention::CameraToWorld);
    assert_eq!(PoseFormat::Kapture.convention().other(), Convention::CameraToWorld);
}

#[test]
fn cambridge_is_a_centre_and_a_world_to_camera_rotation() {
    let text = format!(
        "Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\nseq13/frame00158.png 1 2 3 {} {} {} {}\n",
        Q[0], Q[1], Q[2], Q[3]
    );
    assert_eq!(detect_format(&text), Some(PoseFormat::Cambridge));
    let f = parse(&text, PoseFormat::Cambridge).unwrap();
    let p = f.entries[0].pose.unwrap();
    assert_eq!((f.entries[0].name.as_str(), f.entries[0].line), ("seq13/frame00158.png", 4));
    assert!((p.center() - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-12);
    // The world-to-camera rotation R(q): the camera-to-world columns are R's rows.
    let r = rotation_of(Q[0], Q[1], Q[2], Q[3]);
    let m = DMat3::from_mat4(p.world_from_camera);
    for (i, row) in r.iter().enumerate() {
        for (j, &rij) in row.iter().enumerate() {
            assert!((m.col(i)[j] - rij).abs() < 1e-12);
        }
    }
    let e = parse("h1\nh2\n\nseq13/frame00158.png 1 2 3 1 0 0\n", PoseFormat::Cambridge).unwrap_err();
    assert!(e.to_string().starts_with("p.txt:4: expected 8 fields (image X Y Z W P Q R)"), "{e}");
}

#[test]
fn colmap_images_txt_skips_each_points_line() {
    let text = format!(
        "# Image list with two lines of data per image:\n#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n\
         3 {} {} {} {} {} {} {} 1 seq1/a.png\n10.5 20.5 -1 11.0 12.0 7\n\
         4 1 0 0 0 -5 0 0 1 seq1/b.png\n\n",
        Q[0], Q[1], Q[2], Q[3], T[0], T[1], T[2]
    );
    assert_eq!(detect_format(&text), Some(PoseFormat::Colmap));
    let f = parse(&text, PoseFormat::Colmap).unwrap();
    assert_eq!(f.entries.iter().map(|e| e.name.as_str()).collect::<Vec<_>>(), ["seq1/a.png", "seq1/b.png"]);
    let c = centre_of_w2c(rotation_of(Q[0], Q[1], Q[2], Q[3]), T);
    assert!((f.entries[0].pose.unwrap().center() - DVec3::from_array(c)).length() < 1e-12);
    assert_eq!(f.entries[1].pose.unwrap().center(), DVec3::new(5.0, 0.0, 0.0));
    let e = parse("3 1 0 0 0 0 0 0 seq1/a.png\n\n", PoseFormat::Colmap).unwrap_err();
    assert!(e.to_string().starts_with("p.txt:1: expected 10 fields"), "{e}");
}
