//! Tests of the front doors of `relocbench::analysis` and of the `stats.txt` format
//! (`relocbench::stats`): statistics file and sequence-based re-localization
//! (docs/measures.md#sequence (§10)). The filters, Table 7, change correlation and the Fig. 6 and
//! Fig. 7 plots are tested inside the crate (`src/analysis/tests.rs`), the dual-quaternion blend's
//! departures from the public script in `src/analysis/departures.rs`.

use std::path::PathBuf;

use relocbench::analysis::*;
use relocbench::glam::{DQuat, DVec3};
use relocbench::stats::{read_stats, write_stats, StatsRow};
use relocbench::Pose;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("relocbench-analysis-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A frame every filter with the "default" column constraints keeps, with easy changes.
fn base_row(frame: &str) -> StatsRow {
    StatsRow {
        frame: frame.to_string(),
        nssd: 0.2,
        nccoeff: 0.9,
        semantic_change: 0.05,
        geometric_change: 10.0,
        vol: 20.0,
        context: 1.0,
        pose_novelty: 300.0,
    }
}

// ---------------------------------------------------------------------------------------------
// Statistics file

#[test]
fn stats_round_trip_bit_exact() {
    let dir = tmp_dir("roundtrip");
    let path = dir.join("stats.txt");
    let mut a = base_row("seq09_02/frame-000000");
    a.nssd = 0.1 + 0.2; // not exactly representable in short decimal
    a.geometric_change = 296.868;
    a.context = 1e-300;
    let mut b = base_row("seq09_02/frame-000001");
    b.semantic_change = f64::NAN;
    b.geometric_change = 1e15;
    b.nccoeff = -0.0;
    b.pose_novelty = -1e15;
    write_stats(&path, &[a.clone(), b.clone()]).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    // RIO10's one header line first, no comment line.
    assert!(text
        .starts_with("frame\tNSSD\tNCCOEFF\tSemanticChange\tGeometricChange\tVoL\tContext\tPoseNovelity\n"));
    assert!(!text.contains('#'), "{text}");
    assert!(text.lines().nth(2).unwrap().contains("\tnan\t1000000000000000\t"), "{text}");
    let back = read_stats(&path).unwrap();
    assert_eq!(back.len(), 2);
    assert_eq!(back[0], a);
    assert_eq!(back[0].nssd.to_bits(), a.nssd.to_bits());
    assert!(back[1].semantic_change.is_nan());
    assert_eq!(back[1].geometric_change, 1e15);
    assert_eq!(back[1].pose_novelty, -1e15);
    assert_eq!(back[1].nccoeff.to_bits(), (-0.0f64).to_bits());
    assert_eq!(back[1].frame, b.frame);
}

#[test]
fn stats_reordered_columns_and_undefined_spellings() {
    let dir = tmp_dir("reorder");
    let path = dir.join("stats.txt");
    std::fs::write(
        &path,
        "PoseNovelity\tVoL\tframe\tContext\tGeometricChange\tSemanticChange\tNCCOEFF\tNSSD\r\n\
         316.253\t72.369\tseq09_02/frame-000000\t1.58\t296.868\t0.312\t0.531\t0.571\r\n\
         \n\
         NaN\t-nan\tseq09_02/frame-000001\t1e15\tnan\tNone\t-1e15\t1e-3\n",
    )
    .unwrap();
    let rows = read_stats(&path).unwrap();
    assert_eq!(rows.len(), 2);
    let r = &rows[0];
    assert_eq!(r.frame, "seq09_02/frame-000000");
    assert_eq!(
        [r.nssd, r.nccoeff, r.semantic_change, r.geometric_change, r.vol, r.context, r.pose_novelty],
        [0.571, 0.531, 0.312, 296.868, 72.369, 1.58, 316.253]
    );
    let r = &rows[1];
    assert!(r.pose_novelty.is_nan() && r.vol.is_nan() && r.geometric_change.is_nan());
    assert!(r.semantic_change.is_nan());
    assert_eq!(r.context, 1e15);
    assert_eq!(r.nccoeff, -1e15);
    assert_eq!(r.nssd, 1e-3);
}

#[track_caller]
fn expect_error(name: &str, text: &str, line: Option<usize>, what: &str) {
    let dir = tmp_dir("malformed");
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let msg = read_stats(&path).unwrap_err().to_string();
    let place = match line {
        Some(l) => format!("{}:{l}:", path.display()),
        None => format!("{}:", path.display()),
    };
    assert!(msg.starts_with(&place), "{msg:?} should start with {place:?}");
    assert!(msg.contains(what), "{msg:?} should mention {what:?}");
}

const HEADER: &str = "frame\tNSSD\tNCCOEFF\tSemanticChange\tGeometricChange\tVoL\tContext\tPoseNovelity\n";

#[test]
fn stats_malformed_files_name_file_and_line() {
    let good = "seq01_02/frame-000000\t0.5\t0.5\t0.1\t10\t20\t1\t300\n";
    expect_error(
        "columns.txt",
        &format!("{HEADER}{good}seq01_02/frame-000001\t0.5\t0.5\n"),
        Some(3),
        "expected 8 fields, found 3",
    );
    expect_error(
        "number.txt",
        &format!("{HEADER}seq01_02/frame-000000\t0.5\tabc\t0.1\t10\t20\t1\t300\n"),
        Some(2),
        "column NCCOEFF: `abc` is not a number",
    );
    expect_error(
        "empty_field.txt",
        &format!("{HEADER}seq01_02/frame-000000\t0.5\t\t0.1\t10\t20\t1\t300\n"),
        Some(2),
        "column NCCOEFF",
    );
    expect_error(
        "missing.txt",
        "frame\tNSSD\tNCCOEFF\tSemanticChange\tGeometricChange\tVoL\tContext\nx\t1\t1\t1\t1\t1\t1\n",
        Some(1),
        "missing the column(s) PoseNovelity",
    );
    expect_error(
        "unknown.txt",
        "frame\tNSSD\tNCCOEFF\tSemanticChange\tGeometricChange\tVoL\tContext\tPoseNovelity\tExtra\n",
        Some(1),
        "unknown header column `Extra`",
    );
    expect_error("no_header.txt", good, Some(1), "unknown header column `seq01_02/frame-000000`");
    expect_error("duplicate.txt", &format!("{HEADER}{good}{good}"), Some(3), "already appeared on line 2");
    expect_error("empty.txt", "\n\n", None, "no header line");
    // A missing file is an I/O error naming the path.
    let missing = tmp_dir("malformed").join("does-not-exist.txt");
    let msg = read_stats(&missing).unwrap_err().to_string();
    assert!(msg.contains("does-not-exist.txt"), "{msg}");
}

// ---------------------------------------------------------------------------------------------
// Sequence-based re-localization

fn pose(rx: f64, ry: f64, rz: f64, t: [f64; 3]) -> Pose {
    Pose::from_quat_translation(
        DQuat::from_rotation_z(rz) * DQuat::from_rotation_y(ry) * DQuat::from_rotation_x(rx),
        DVec3::from_array(t),
    )
}

#[track_caller]
fn assert_pose_near(a: &Pose, b: &Pose, tol: f64) {
    let d = (a.world_from_camera - b.world_from_camera).abs().to_cols_array().into_iter().fold(0.0, f64::max);
    assert!(d < tol, "poses differ by {d}:\n{a:?}\n{b:?}");
}

#[test]
fn blend_identical_and_symmetric() {
    let p = pose(0.3, -1.2, 2.9, [1.0, 2.0, -3.0]);
    assert_pose_near(&blend_poses(&[p, p, p]).unwrap(), &p, 1e-12);
    assert!(blend_poses(&[]).is_none());
    // Two poses symmetric about a mean: rotations mean·R(±a) about one axis, translations ±d.
    let mean_q = DQuat::from_rotation_y(0.7) * DQuat::from_rotation_x(-0.4);
    let mean_t = DVec3::new(0.5, -1.0, 2.0);
    let d = DVec3::new(0.03, -0.01, 0.02);
    let axis = DVec3::new(1.0, 2.0, -0.5).normalize();
    let p1 = Pose::from_quat_translation(mean_q * DQuat::from_axis_angle(axis, 0.05), mean_t + d);
    let p2 = Pose::from_quat_translation(mean_q * DQuat::from_axis_angle(axis, -0.05), mean_t - d);
    let blended = blend_poses(&[p1, p2]).unwrap();
    assert!((blended.quat().dot(mean_q).abs() - 1.0).abs() < 1e-12);
    // Rotation is exactly the mean. The DLB translation of the pair is the vector part of
    // t + d·tan(a/2)·u (a = 0.05 rad, u the rotated axis, products of pure quaternions), so it
    // deviates from the arithmetic mean by |d × u|·tan(a/2) ≤ |d|·tan(0.025) (screw interpolation).
    let dev = (blended.center() - mean_t).length();
    let bound = (mean_q * axis).cross(d).length() * 0.025f64.tan();
    assert!((dev - bound).abs() < 1e-12, "deviation {dev} vs {bound}");
    // Pure translations blend to the exact mean.
    let a = Pose::from_quat_translation(mean_q, mean_t + d);
    let b = Pose::from_quat_translation(mean_q, mean_t - d);
    assert!((blend_poses(&[a, b]).unwrap().center() - mean_t).length() < 1e-12);
}

/// A straight, slowly turning ground-truth trajectory of `n` frames.
fn trajectory(n: usize) -> Vec<Pose> {
    (0..n).map(|i| pose(0.01 * i as f64, 0.2, 0.03 * i as f64, [0.1 * i as f64, 0.0, 1.0])).collect()
}

#[test]
fn window_one_returns_input() {
    let gt = trajectory(6);
    let mut pred: Vec<Option<Pose>> = gt
        .iter()
        .map(|p| Some(p.transformed(pose(0.0, 0.0, 0.5, [1.0, 0.0, 0.0]).world_from_camera)))
        .collect();
    pred[2] = None;
    pred[4] = Some(Pose::new(relocbench::glam::DMat4::from_cols_array(&[f64::NAN; 16])));
    let out = sequence_predictions(&gt, &pred, 1);
    assert_eq!(out.len(), 6);
    for (o, p) in out.iter().zip(&pred) {
        match (o, p) {
            (Some(o), Some(p)) if p.is_valid() => assert_pose_near(o, p, 1e-12),
            (Some(o), Some(p)) => assert_eq!(
                o.world_from_camera.to_cols_array().map(f64::to_bits),
                p.world_from_camera.to_cols_array().map(f64::to_bits)
            ),
            (None, None) => {}
            _ => panic!("{o:?} vs {p:?}"),
        }
    }
}

#[test]
fn outlier_minority_rejected() {
    let gt = trajectory(8);
    // Every prediction is the ground truth except frames 2 and 5, which are 1 m off.
    let off = pose(0.0, 0.0, 0.0, [1.0, 0.0, 0.0]).world_from_camera;
    let pred: Vec<Option<Pose>> = gt
        .iter()
        .enumerate()
        .map(|(i, p)| Some(if i == 2 || i == 5 { p.transformed(off) } else { *p }))
        .collect();
    let out = sequence_predictions(&gt, &pred, 4);
    for i in 0..8 {
        // Frame 2's window {0,1,2}: 2 inliers vs 1 outlier; frame 5's {2,3,4,5}: 2 vs 2 offsets, but
        // 2 and 5 form one cluster (same offset after moving) and 3, 4 the other: tie → earlier (2's).
        let expected = if i == 5 { gt[5].transformed(off) } else { gt[i] };
        assert_pose_near(out[i].as_ref().unwrap(), &expected, 1e-9);
    }
    // Negative control: the single-frame prediction at 2 is the outlier.
    assert!((pred[2].unwrap().center() - gt[2].center()).length() > 0.9);
}

#[test]
fn missing_predictions_filled_from_window() {
    let gt = trajectory(5);
    let pred = vec![Some(gt[0]), None, None, None, None];
    let out = sequence_predictions(&gt, &pred, 3);
    assert_pose_near(out[1].as_ref().unwrap(), &gt[1], 1e-9);
    assert_pose_near(out[2].as_ref().unwrap(), &gt[2], 1e-9);
    assert!(out[3].is_none() && out[4].is_none(), "frame 0 is outside the windows of frames 3 and 4");
}

#[test]
fn hand_computed_three_poses() {
    // Identity ground truth for all frames (no motion), so P̂_k→i = P̂_k.
    // Predictions: A = (rot_z 0°, t=(0,0,0)), B = (rot_z 4°, t=(0.04,0,0)), C = (rot_z 8°, t=(0.08,0,0)).
    // Clustering: A starts cluster 1; B is within 5°/5 cm of A → joins; C is 8° from A but 4° and
    // 4 cm from B → joins (ANY member). Blend of 3: rotation = rot_z 4° exactly (equal-weight DLB of
    // rotations about one axis symmetric around 4°). Translation: DLB of screw motions; compute by
    // hand: t = 2·q_d·q_r*, q_d = ½ Σ t_k q_k / ‖Σ q_k‖ with q_k = (cos(θ_k/2), 0, 0, sin(θ_k/2)),
    // t_k along x: t_k q_k = (0,t_k,0,0)·(c_k,0,0,s_k) = (x: t_k c_k, y: −t_k s_k, z: 0, w: 0).
    let gt = vec![Pose::IDENTITY; 3];
    let angles = [0.0f64, 4.0, 8.0].map(f64::to_radians);
    let ts = [0.0, 0.04, 0.08];
    let pred: Vec<Option<Pose>> = angles
        .iter()
        .zip(ts)
        .map(|(a, t)| Some(Pose::from_quat_translation(DQuat::from_rotation_z(*a), DVec3::new(t, 0.0, 0.0))))
        .collect();
    let out = sequence_predictions(&gt, &pred, 3);
    let got = out[2].unwrap();
    // Hand computation.
    let (c, s): (Vec<f64>, Vec<f64>) = angles.iter().map(|a| ((a / 2.0).cos(), (a / 2.0).sin())).unzip();
    let rw: f64 = c.iter().sum();
    let rz: f64 = s.iter().sum();
    let n = (rw * rw + rz * rz).sqrt();
    let (rw, rz) = (rw / n, rz / n);
    let dx: f64 = (0..3).map(|k| 0.5 * ts[k] * c[k]).sum::<f64>() / n;
    let dy: f64 = (0..3).map(|k| -0.5 * ts[k] * s[k]).sum::<f64>() / n;
    // t = 2 · (dx, dy, 0, 0) · (rw, 0, 0, −rz) → x = 2(dx·rw − dy·rz)… expand the Hamilton product:
    // (a: w=0,x=dx,y=dy,z=0)·(b: w=rw, x=0,y=0,z=−rz):
    // x = a.w b.x + a.x b.w + a.y b.z − a.z b.y = dx·rw − dy·rz
    // y = a.w b.y − a.x b.z + a.y b.w + a.z b.x = dx·rz + dy·rw
    let tx = 2.0 * (dx * rw - dy * rz);
    let ty = 2.0 * (dx * rz + dy * rw);
    assert!((rz.atan2(rw) * 2.0 - 4f64.to_radians()).abs() < 1e-12);
    let expected =
        Pose::from_quat_translation(DQuat::from_rotation_z(4f64.to_radians()), DVec3::new(tx, ty, 0.0));
    assert_pose_near(&got, &expected, 1e-12);
    assert!((tx - 0.04).abs() < 1e-3 && ty.abs() < 1e-3, "close to the arithmetic mean: {tx} {ty}");
    // Frame 1 (window {0,1,2} ∩ [0,1] = {0,1}): A and B → blend of two.
    let expected1 = blend_poses(&[pred[0].unwrap(), pred[1].unwrap()]).unwrap();
    assert_pose_near(out[1].as_ref().unwrap(), &expected1, 1e-12);
    // With C 6 cm from B, C starts its own cluster and the output is the blend of A and B.
    let mut pred2 = pred.clone();
    pred2[2] = Some(Pose::from_quat_translation(
        DQuat::from_rotation_z(angles[2]),
        // 0.05 m: the clustering threshold (docs/measures.md#sequence (§10)).
        DVec3::new(0.04 + 0.05 + 0.01, 0.0, 0.0),
    ));
    let out2 = sequence_predictions(&gt, &pred2, 3);
    assert_pose_near(out2[2].as_ref().unwrap(), &expected1, 1e-12);
}

#[test]
fn moving_to_frame_uses_relative_motion() {
    // Predictions that are the ground truth offset by a fixed world transform W stay consistent
    // when moved: P̂_k→i = W·P_k·P_k⁻¹·P_i = W·P_i.
    let gt = trajectory(10);
    let w = pose(0.02, -0.01, 0.03, [0.01, 0.02, -0.01]).world_from_camera;
    let pred: Vec<Option<Pose>> = gt.iter().map(|p| Some(p.transformed(w))).collect();
    let out = sequence_predictions(&gt, &pred, 10);
    for i in 0..10 {
        assert_pose_near(out[i].as_ref().unwrap(), &gt[i].transformed(w), 1e-9);
    }
}

// ---------------------------------------------------------------------------------------------
// Plots
