use super::errors::{np_median, upper_median};
use super::*;
use crate::dataset::ParseOptions;
use crate::formats::PoseFormat;
use glam::{DQuat, DVec3};

/// A small deterministic generator (splitmix64), so the random cases need no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn unit(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
            if v.length() > 0.1 && v.length() < 1.0 {
                return v.normalize();
            }
        }
    }
}

/// Reference rotation error, degrees: `2·atan2(‖v‖, |w|)` of the relative quaternion, a formula
/// none of the protocols uses.
fn ref_angle_deg(gt: &Pose, est: &Pose) -> f64 {
    let q = est.quat() * gt.quat().conjugate();
    2.0 * q.xyz().length().atan2(q.w.abs()) * 180.0 / std::f64::consts::PI
}

/// Reference centre distance from the 4×4 entries, in plain f64.
fn ref_distance(gt: &Pose, est: &Pose) -> f64 {
    let a = gt.world_from_camera.to_cols_array();
    let b = est.world_from_camera.to_cols_array();
    ((a[12] - b[12]).powi(2) + (a[13] - b[13]).powi(2) + (a[14] - b[14]).powi(2)).sqrt()
}

fn gt_pose(i: usize) -> Pose {
    let a = i as f64 * 0.37;
    Pose::look_at(DVec3::new(a.cos() * 2.0, 1.4, a.sin() * 2.0), DVec3::new(0.0, 1.0, 0.3), DVec3::Y).unwrap()
}

/// `gt` moved by `t` (world frame) and rotated by `deg` about `axis` (camera frame).
fn offset(gt: &Pose, t: DVec3, axis: DVec3, deg: f64) -> Pose {
    let q = gt.quat() * DQuat::from_axis_angle(axis.normalize(), deg.to_radians());
    Pose::from_quat_translation(q, gt.center() + t)
}

fn frame(i: usize, est: Option<Pose>) -> ProtocolFrame {
    ProtocolFrame {
        name: format!("f{i}"),
        ground_truth: gt_pose(i),
        estimate: est,
        confidence: None,
        intrinsics: None,
        depth: None,
        focal: None,
    }
}

fn scene(name: &str, frames: Vec<ProtocolFrame>) -> SceneFrames {
    SceneFrames { scene: name.into(), frames, unmatched_estimates: 0 }
}

#[test]
fn angles_and_distance_equal_the_reference_on_random_poses() {
    let mut rng = Rng(7);
    for i in 0..500 {
        let gt = gt_pose(i);
        let est = offset(&gt, rng.unit() * rng.range(0.0, 2.0), rng.unit(), rng.range(0.5, 179.0));
        let r = ref_angle_deg(&gt, &est);
        for (name, f) in [
            ("rodrigues", rodrigues_angle_deg as fn(&Pose, &Pose) -> f64),
            ("trace", trace_angle_deg),
            ("quat sin", quat_sin_angle_deg),
        ] {
            let a = f(&gt, &est);
            assert!((a - r).abs() < 1e-6, "{name}: {a} vs {r}");
        }
        assert!((centre_distance_m(&gt, &est) - ref_distance(&gt, &est)).abs() < 1e-12);
    }
}

#[test]
fn negative_control_the_angle_comparison_can_fail() {
    let gt = gt_pose(1);
    let est = offset(&gt, DVec3::ZERO, DVec3::X, 10.0);
    let other = offset(&gt, DVec3::ZERO, DVec3::X, 10.01);
    assert!((rodrigues_angle_deg(&gt, &other) - ref_angle_deg(&gt, &est)).abs() > 1e-6 * 5.0);
}

#[test]
fn rodrigues_small_angle_branch_is_opencvs() {
    let gt = gt_pose(2);
    // 1e-4° ≈ 1.7e-6 rad: s < 1e-5 and c > 0, so OpenCV reports 0.
    let tiny = offset(&gt, DVec3::ZERO, DVec3::Z, 1e-4);
    assert_eq!(rodrigues_angle_deg(&gt, &tiny), 0.0);
    assert!(trace_angle_deg(&gt, &tiny) < 1e-3);
    let small = offset(&gt, DVec3::ZERO, DVec3::Z, 0.01);
    assert!((rodrigues_angle_deg(&gt, &small) - 0.01).abs() < 1e-6);
    let flipped = offset(&gt, DVec3::ZERO, DVec3::Y, 180.0);
    assert!((rodrigues_angle_deg(&gt, &flipped) - 180.0).abs() < 1e-6);
}

/// Three frames: 4 cm and 3° off; 1 cm and 0.5° off; missing.
fn hand_scene() -> SceneFrames {
    let f0 = offset(&gt_pose(0), DVec3::new(0.0, 0.04, 0.0), DVec3::X, 3.0);
    let f1 = offset(&gt_pose(1), DVec3::new(0.01, 0.0, 0.0), DVec3::Y, 0.5);
    scene("s", vec![frame(0, Some(f0)), frame(1, Some(f1)), frame(2, None)])
}

#[test]
fn pgt_hand_case() {
    let o = ProtocolOptions { median_all: true, ..ProtocolOptions::default() };
    let p = pgt(&[hand_scene()], &o);
    // max(3°, 4 cm) = 4 < 5; max(0.5°, 1 cm) = 1 < 5; missing = ∞.
    assert_eq!(p.scenes[0].missing, 1);
    assert!((p.scenes[0].recall - 2.0 / 3.0).abs() < 1e-15);
    assert!((p.scenes[0].median_all_error.unwrap() - 4.0).abs() < 1e-9);
    // Strict: an error of exactly the threshold is not a hit.
    let at = ProtocolOptions { pgt_threshold: 1.0, ..ProtocolOptions::default() };
    let exact = offset(&gt_pose(3), DVec3::ZERO, DVec3::X, 1.0);
    assert!((rodrigues_angle_deg(&gt_pose(3), &exact) - 1.0).abs() < 1e-9);
    let two = pgt(&[hand_scene(), scene("t", vec![frame(3, Some(gt_pose(3)))])], &at);
    assert!((two.scenes[0].recall - 0.0).abs() < 1e-15, "1 cm is not < 1");
    assert_eq!(two.scenes[1].recall, 1.0);
    assert_eq!(two.mean_recall, 0.5, "the mean of the scene recalls, not of the frames");
}

#[test]
fn ace_hand_case_and_upper_median() {
    let a = ace(&[hand_scene()], &ProtocolOptions::default());
    let s = &a.scenes[0];
    // 10/5: both; 5/5: both; 2/2: the 1 cm one; 1/1: none (1 cm is not < 1 cm).
    let third = 100.0 / 3.0;
    assert!((s.accuracy[0] - 2.0 * third).abs() < 1e-12 && (s.accuracy[1] - 2.0 * third).abs() < 1e-12);
    assert!((s.accuracy[2] - third).abs() < 1e-12);
    assert_eq!(s.accuracy[3], 0.0);
    // sorted [0.5, 3, ∞][3 // 2] = 3°; [1, 4, ∞] cm → 4.
    assert!((s.median_rotation_deg - 3.0).abs() < 1e-9);
    assert!((s.median_translation_cm - 4.0).abs() < 1e-9);
    let mut even = [4.0, 1.0, 3.0, 2.0];
    assert_eq!(upper_median(&mut even), 3.0);
    let mut even = [4.0, 1.0, 3.0, 2.0];
    assert_eq!(np_median(&mut even), 2.5);
    let mut with_inf = [1.0, f64::INFINITY];
    assert_eq!(np_median(&mut with_inf), f64::INFINITY);
    assert_eq!(a.mean.accuracy, s.accuracy);
}

#[test]
fn hloc_missing_policy_and_only_localized() {
    let h = hloc(&[hand_scene()], &ProtocolOptions::default());
    let s = &h.scenes[0];
    assert_eq!((s.frames, s.localized), (3, 2));
    // [0.01, 0.04, ∞] → 0.04 m; [0.5, 3, 180] → 3°.
    assert!((s.median_translation_m - 0.04).abs() < 1e-12);
    assert!((s.median_rotation_deg - 3.0).abs() < 1e-9);
    // 5 cm, 5°: the 4 cm/3° frame and the 1 cm/0.5° one: 2 of 3. 1 cm/1°: none (strict).
    assert!((s.recall[3] - 200.0 / 3.0).abs() < 1e-12);
    assert_eq!(s.recall[0], 0.0);
    let o = ProtocolOptions { hloc_only_localized: true, ..ProtocolOptions::default() };
    let s = &hloc(&[hand_scene()], &o).scenes[0];
    assert!((s.median_translation_m - 0.025).abs() < 1e-12, "np.median of [0.01, 0.04]");
    assert_eq!(s.recall[3], 100.0);
}

#[test]
fn ltvl_default_and_custom_thresholds() {
    let l = ltvl(&[hand_scene()], &ProtocolOptions::default());
    // (0.25 m, 2°): the 0.5° one; (0.5 m, 5°) and (5 m, 10°): both.
    let third = 100.0 / 3.0;
    assert!((l.all.percent[0] - third).abs() < 1e-12);
    assert!((l.all.percent[1] - 2.0 * third).abs() < 1e-12);
    let o = ProtocolOptions { ltvl_thresholds: vec![(0.02, 1.0)], ..ProtocolOptions::default() };
    assert!((ltvl(&[hand_scene()], &o).all.percent[0] - third).abs() < 1e-12);
}

/// Reference VCRE: the grid built in another loop order, each point taken to the world by the
/// ground truth and into the estimate's camera by `Rᵀ(X − c)`, projected and clipped by hand.
fn ref_vcre(gt: &Pose, est: &Pose, k: &Intrinsics) -> f64 {
    let rg = gt.world_from_camera.to_cols_array();
    let re = est.world_from_camera.to_cols_array();
    let col = |m: &[f64; 16], j: usize| [m[4 * j], m[4 * j + 1], m[4 * j + 2]];
    let (w, h) = (k.width as f64, k.height as f64);
    let (fx, fy, cx, cy) = (k.fx as f32 as f64, k.fy as f32 as f64, k.cx as f32 as f64, k.cy as f32 as f64);
    let proj = |p: [f64; 3]| ((fx * p[0] / p[2] + cx).clamp(0.0, w), (fy * p[1] / p[2] + cy).clamp(0.0, h));
    let mut sum = 0.0;
    let mut n = 0;
    for zi in 0..7 {
        for yi in 0..4 {
            for xi in 0..7 {
                let p = [-0.9 + 0.3 * xi as f64, -0.45 + 0.3 * yi as f64, 1.8 + 0.3 * zi as f64];
                let mut x = [rg[12], rg[13], rg[14]];
                for (j, pj) in p.iter().enumerate() {
                    let c = col(&rg, j);
                    for a in 0..3 {
                        x[a] += c[a] * pj;
                    }
                }
                let d = [x[0] - re[12], x[1] - re[13], x[2] - re[14]];
                let q: [f64; 3] = std::array::from_fn(|j| {
                    let c = col(&re, j);
                    c[0] * d[0] + c[1] * d[1] + c[2] * d[2]
                });
                let (a, b) = (proj(p), proj(q));
                sum += ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
                n += 1;
            }
        }
    }
    sum / n as f64
}

#[test]
fn vcre_hand_case_and_reference() {
    let k = Intrinsics::new(500.0, 500.0, 320.0, 240.0, 640, 480);
    let gt = gt_pose(4);
    assert!(vcre_px(&gt, &gt, &k) < 1e-9);
    // The camera moved 0.1 m along its own x axis: every point shifts by fx·0.1/z (none clipped).
    let x_axis = gt.world_from_camera.x_axis.truncate();
    let moved = Pose::from_quat_translation(gt.quat(), gt.center() + x_axis * 0.1);
    let expected = (0..7).map(|k| 50.0 / (1.8 + 0.3 * k as f64)).sum::<f64>() / 7.0;
    assert!((vcre_px(&gt, &moved, &k) - expected).abs() < 1e-9, "{} vs {expected}", vcre_px(&gt, &moved, &k));
    let mut rng = Rng(11);
    for i in 0..200 {
        let gt = gt_pose(i);
        let est = offset(&gt, rng.unit() * rng.range(0.0, 3.0), rng.unit(), rng.range(0.0, 120.0));
        let (a, b) = (vcre_px(&gt, &est, &k), ref_vcre(&gt, &est, &k));
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{a} vs {b}");
    }
    assert_eq!(vcre_grid().len(), 196);
}

/// Reference AUC by brute force: for each distinct confidence (descending) the estimates at or
/// above it; precision and recall counted directly, in f64.
fn ref_auc(est: &[(f64, bool)], failures: usize) -> f64 {
    let mut levels: Vec<f64> = est.iter().map(|e| e.0).collect();
    levels.sort_by(|a, b| b.total_cmp(a));
    levels.dedup();
    let total = (est.len() + failures) as f64;
    let (mut auc, mut prev) = (0.0, 0.0);
    for l in levels {
        let sel: Vec<&(f64, bool)> = est.iter().filter(|e| e.0 >= l).collect();
        let p = sel.iter().filter(|e| e.1).count() as f64 / sel.len() as f64;
        let r = sel.len() as f64 / total;
        auc += (r - prev) * p;
        prev = r;
    }
    auc
}

#[test]
fn auc_hand_case_reference_and_negative_control() {
    let est = [(3.0, true), (2.0, false), (1.0, true)];
    let expected = 0.25 + 0.25 * 0.5 + 0.25 * (2.0 / 3.0);
    assert!((precision_recall_auc(&est, 1) - expected).abs() < 1e-7);
    let mut rng = Rng(3);
    for _ in 0..100 {
        let n = 1 + (rng.next() * 300.0) as usize;
        // Confidences from a few levels, so that ties occur.
        let est: Vec<(f64, bool)> = (0..n).map(|_| ((rng.next() * 20.0).floor(), rng.next() < 0.6)).collect();
        let failures = (rng.next() * 50.0) as usize;
        let (a, b) = (precision_recall_auc(&est, failures), ref_auc(&est, failures));
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    // Negative control: the comparison fails once the outcomes are flipped.
    let flipped = [(3.0, false), (2.0, true), (1.0, false)];
    assert!((precision_recall_auc(&flipped, 1) - ref_auc(&est, 1)).abs() > 0.1);
}

#[test]
fn mapfree_subsamples_counts_failures_and_aggregates() {
    let k = Intrinsics::new(500.0, 500.0, 320.0, 240.0, 640, 480);
    let mut frames = Vec::new();
    for i in 0..10 {
        let est = match i {
            0 => Some(offset(&gt_pose(0), DVec3::new(0.1, 0.0, 0.0), DVec3::X, 2.0)),
            5 => None,
            _ => Some(gt_pose(i)),
        };
        let mut f = frame(i, est);
        f.confidence = Some(i as f64);
        f.intrinsics = Some(k);
        frames.push(f);
    }
    let m = mapfree(&[scene("a", frames.clone())], &ProtocolOptions::default());
    // Frames 0 and 5 are scored: one estimate, one failure.
    assert_eq!((m.frames, m.failures), (2, 1));
    assert!((m.avg_median_translation_m - 0.1).abs() < 1e-12);
    assert!((m.avg_median_rotation_deg - 2.0).abs() < 1e-9);
    assert_eq!((m.precision_pose, m.estimated_fraction), (0.5, 0.5));
    let vcre = vcre_px(&frames[0].ground_truth, frames[0].estimate.as_ref().unwrap(), &k);
    assert!((m.avg_median_vcre_px.unwrap() - vcre).abs() < 1e-12);
    assert_eq!(m.precision_vcre, Some(if vcre < 90.0 { 0.5 } else { 0.0 }));
    assert!((m.auc_pose.unwrap() - 0.5).abs() < 1e-7, "one estimate, a hit, recall 1/2");
    // Two scenes: the average of the scene medians.
    let mut other = frames.clone();
    other[0].estimate = Some(offset(&gt_pose(0), DVec3::new(0.0, 0.3, 0.0), DVec3::X, 4.0));
    let m2 = mapfree(&[scene("a", frames.clone()), scene("b", other)], &ProtocolOptions::default());
    assert!((m2.avg_median_translation_m - 0.2).abs() < 1e-12);
    assert!((m2.avg_median_rotation_deg - 3.0).abs() < 1e-9);
    assert_eq!(m2.precision_pose, 0.25, "the 0.3 m estimate is not < 0.25 m");
    // Without confidences or intrinsics the dependent numbers are not available.
    let bare: Vec<ProtocolFrame> =
        frames.iter().map(|f| ProtocolFrame { confidence: None, intrinsics: None, ..f.clone() }).collect();
    let m3 = mapfree(&[scene("a", bare)], &ProtocolOptions::default());
    assert_eq!((m3.auc_pose, m3.avg_median_vcre_px, m3.precision_vcre), (None, None, None));
}

#[test]
fn pairing_nan_zero_quaternion_and_swapped_convention() {
    let gt_entries: Vec<crate::formats::PoseEntry> = (0..4)
        .map(|i| crate::formats::PoseEntry::new(format!("seq-01/frame-{i:06}.color.png"), Some(gt_pose(i))))
        .collect();
    let dir = std::env::temp_dir().join(format!("relocbench-protocols-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let gt_path = dir.join("gt.txt");
    crate::formats::write_pose_file(&gt_path, PoseFormat::Pgt, &gt_entries).unwrap();
    let gt = PoseFile::read(&gt_path, PoseFormat::Pgt, ParseOptions::default()).unwrap();
    // Estimates: frame 0 exact (written world-to-camera), frame 1 a NaN line, frame 2 a zero
    // quaternion, frame 3 missing, plus one name the ground truth does not have.
    let est_path = dir.join("est.txt");
    crate::formats::write_pose_file(&est_path, PoseFormat::Pgt, &gt_entries[..1]).unwrap();
    let mut text = std::fs::read_to_string(&est_path).unwrap();
    text.push_str("seq-01/frame-000001.color.png NaN 0 0 0 0 0 0\n");
    text.push_str("seq-01/frame-000002.color.png 0 0 0 0 1 2 3\n");
    text.push_str("seq-01/frame-000099.color.png 1 0 0 0 1 2 3\n");
    let est = PoseFile::parse(&text, &est_path, PoseFormat::Pgt, ParseOptions::default()).unwrap();
    let s = pair_scene("chess", &gt, &est, None).unwrap();
    assert_eq!(s.frames.len(), 4);
    assert_eq!(s.unmatched_estimates, 1);
    assert_eq!(s.frames.iter().filter(|f| f.estimate.is_none()).count(), 3);
    let p = pgt(&[s], &ProtocolOptions::default());
    assert_eq!(p.scenes[0].recall, 0.25);
    // The same estimates inverted (the other convention): frame 0 is far off.
    let ace_text: String = text.lines().map(|l| format!("{l} 0.1 0.2 100\n")).collect();
    let as_ace = PoseFile::parse(&ace_text, &est_path, PoseFormat::Ace, ParseOptions::default()).unwrap();
    let mut inverted = as_ace.clone();
    for e in &mut inverted.entries {
        e.pose = e.pose.map(|p| Pose::new(p.camera_from_world()));
    }
    let right = pgt(&[pair_scene("chess", &gt, &as_ace, None).unwrap()], &ProtocolOptions::default());
    let wrong = pgt(&[pair_scene("chess", &gt, &inverted, None).unwrap()], &ProtocolOptions::default());
    assert_eq!((right.scenes[0].recall, wrong.scenes[0].recall), (0.25, 0.0));
    // Ground truth without a pose is an error naming the file and the line.
    let bad_gt =
        PoseFile::parse("a.png NaN 0 0 0 0 0 0\n", "gt.txt", PoseFormat::Pgt, ParseOptions::default())
            .unwrap();
    let e = pair_scene("x", &bad_gt, &est, None).unwrap_err();
    assert!(e.to_string().starts_with("gt.txt:1: "), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn random_recalls_equal_a_direct_count() {
    let mut rng = Rng(5);
    let mut frames = Vec::new();
    let mut expected = 0;
    for i in 0..400 {
        let gt = gt_pose(i);
        let est = if rng.next() < 0.1 {
            None
        } else {
            Some(offset(&gt, rng.unit() * rng.range(0.0, 0.12), rng.unit(), rng.range(0.0, 8.0)))
        };
        if let Some(e) = &est {
            if ref_angle_deg(&gt, e).max(ref_distance(&gt, e) * 100.0) < 5.0 {
                expected += 1;
            }
        }
        frames.push(frame(i, est));
    }
    let p = pgt(&[scene("r", frames)], &ProtocolOptions::default());
    assert_eq!(p.scenes[0].recall, expected as f64 / 400.0);
}

#[test]
fn tables_print_the_public_digits() {
    let scores = score(
        "m",
        &[hand_scene()],
        &[Protocol::Pgt, Protocol::Ace, Protocol::Hloc, Protocol::Mapfree, Protocol::Ltvl],
        &ProtocolOptions::default(),
    );
    let t = tables(std::slice::from_ref(&scores), &ProtocolOptions::default());
    assert_eq!(t.iter().map(|t| t.protocol).collect::<Vec<_>>(), ["pgt", "ace", "hloc", "mapfree", "ltvl"]);
    let md = t[0].markdown();
    assert!(md.contains("| m | s | 3 | 1 | 66.7 |"), "{md}");
    let md = t[2].markdown();
    assert!(md.contains("| m | s | 0.040 | 3.000 |"), "{md}");
    assert!(t[1].latex().contains("\\toprule") && t[1].latex().contains("10cm/5deg (\\%)"));
    assert_eq!(Protocol::from_name("dsac"), Some(Protocol::Ace));
    for p in Protocol::ALL {
        assert_eq!(Protocol::from_name(p.name()), Some(p));
    }
}

/// A scene of 20 frames with random errors, every 7th frame missing, confidences and intrinsics.
fn random_scene(seed: u64) -> SceneFrames {
    let mut rng = Rng(seed);
    let k = Intrinsics::new(500.0, 500.0, 320.0, 240.0, 640, 480);
    let frames = (0..20)
        .map(|i| {
            let est = (i % 7 != 3).then(|| {
                let t = rng.unit() * rng.range(0.0, 0.4);
                offset(&gt_pose(i), t, rng.unit(), rng.range(0.0, 12.0))
            });
            ProtocolFrame {
                confidence: Some((rng.next() * 5.0).floor()),
                intrinsics: Some(k),
                ..frame(i, est)
            }
        })
        .collect();
    scene("r", frames)
}

#[test]
fn frame_errors_give_each_scorers_medians_and_recalls() {
    let s = random_scene(11);
    let o = ProtocolOptions::default();
    let inf = |v: &[Option<f64>], missing: f64| v.iter().map(|x| x.unwrap_or(missing)).collect::<Vec<f64>>();
    // pgt: the recall is the fraction below the threshold, missing = ∞.
    let e = frame_errors(&s, Protocol::Pgt, &o).unwrap();
    let below = e.series[0].values.iter().flatten().filter(|v| **v < o.pgt_threshold).count();
    assert_eq!(below as f64 / 20.0, pgt(std::slice::from_ref(&s), &o).scenes[0].recall);
    // ace: the upper medians, missing = ∞.
    let e = frame_errors(&s, Protocol::Ace, &o).unwrap();
    let a = &ace(std::slice::from_ref(&s), &o).scenes[0];
    assert_eq!(upper_median(&mut inf(&e.series[0].values, f64::INFINITY)), a.median_translation_cm);
    assert_eq!(upper_median(&mut inf(&e.series[1].values, f64::INFINITY)), a.median_rotation_deg);
    // hloc: numpy medians, missing = (∞, 180°); with only_localized the estimated frames only.
    let e = frame_errors(&s, Protocol::Hloc, &o).unwrap();
    let h = &hloc(std::slice::from_ref(&s), &o).scenes[0];
    assert_eq!(np_median(&mut inf(&e.series[0].values, f64::INFINITY)), h.median_translation_m);
    assert_eq!(np_median(&mut inf(&e.series[1].values, 180.0)), h.median_rotation_deg);
    let only = ProtocolOptions { hloc_only_localized: true, ..o.clone() };
    let e = frame_errors(&s, Protocol::Hloc, &only).unwrap();
    let h = &hloc(std::slice::from_ref(&s), &only).scenes[0];
    assert_eq!((e.frames.len(), h.localized), (17, 17));
    assert_eq!(np_median(&mut inf(&e.series[0].values, f64::NAN)), h.median_translation_m);
    // ltvl: the percentages are the joint counts below each pair.
    let e = frame_errors(&s, Protocol::Ltvl, &o).unwrap();
    let l = ltvl(std::slice::from_ref(&s), &o);
    for (k, (tt, tr)) in o.ltvl_thresholds.iter().enumerate() {
        let hits = (0..20)
            .filter(|&i| {
                matches!((e.series[0].values[i], e.series[1].values[i]), (Some(t), Some(r)) if t < *tt && r < *tr)
            })
            .count();
        assert_eq!(hits as f64 / 20.0 * 100.0, l.scenes[0].percent[k]);
    }
    // map-free: every 5th frame; the medians over the estimated ones.
    let e = frame_errors(&s, Protocol::Mapfree, &o).unwrap();
    let m = mapfree(std::slice::from_ref(&s), &o);
    assert_eq!(e.frames, vec![0, 5, 10, 15]);
    assert_eq!(e.series.len(), 3);
    let med = |k: usize| np_median(&mut e.series[k].values.iter().flatten().copied().collect::<Vec<_>>());
    assert_eq!(med(0), m.avg_median_translation_m);
    assert_eq!(med(1), m.avg_median_rotation_deg);
    assert_eq!(Some(med(2)), m.avg_median_vcre_px);
    assert_eq!(frame_errors(&s, Protocol::Rio10, &o), None);
    // Negative control: another protocol's angle gives another median.
    let ace_r = frame_errors(&s, Protocol::Ace, &o).unwrap().series[1].values.clone();
    let mapfree_like: Vec<Option<f64>> =
        s.frames.iter().map(|f| f.estimate.map(|est| quat_sin_angle_deg(&f.ground_truth, &est))).collect();
    assert_ne!(ace_r, mapfree_like);
}

#[test]
fn the_precision_recall_curve_integrates_to_the_auc() {
    let mut rng = Rng(5);
    for _ in 0..50 {
        let n = 1 + (rng.next() * 200.0) as usize;
        let est: Vec<(f64, bool)> = (0..n).map(|_| ((rng.next() * 15.0).floor(), rng.next() < 0.5)).collect();
        let failures = (rng.next() * 30.0) as usize;
        let curve = precision_recall_curve(&est, failures);
        // The step curve holding pᵢ over (rᵢ₋₁, rᵢ], integrated in f64.
        let (mut area, mut prev) = (0.0, 0.0);
        for &(r, p) in &curve {
            area += (r - prev) * p;
            prev = r;
        }
        assert!((area - precision_recall_auc(&est, failures)).abs() < 1e-6);
        assert!((area - ref_auc(&est, failures)).abs() < 1e-6);
        assert!(curve.windows(2).all(|w| w[0].0 < w[1].0), "increasing recall");
    }
    assert!(precision_recall_curve(&[], 3).is_empty());
    // The map-free curves come from the scored frames; a missing confidence gives none.
    let s = random_scene(2);
    let o = ProtocolOptions::default();
    let c = mapfree_precision_recall(std::slice::from_ref(&s), &o).unwrap();
    let (mut area, mut prev) = (0.0, 0.0);
    for &(r, p) in &c.pose {
        area += (r - prev) * p;
        prev = r;
    }
    assert!((area - mapfree(std::slice::from_ref(&s), &o).auc_pose.unwrap()).abs() < 1e-6);
    let mut bare = s.clone();
    bare.frames[0].confidence = None;
    assert_eq!(mapfree_precision_recall(&[bare], &o), None);
}

#[test]
fn mapfree_frame_numbers_follow_pythons_slice_and_int() {
    assert_eq!(mapfree_frame_number("seq1/frame_00042.jpg"), Some(42));
    assert_eq!(mapfree_frame_number("seq0/frame_00000.jpg"), Some(0));
    // name[-9:-4] of a short name, signs, spaces and underscores as int() takes them.
    assert_eq!(mapfree_frame_number("12.jpg"), Some(12));
    assert_eq!(mapfree_frame_number("x/f -0012.png"), Some(-12));
    assert_eq!(mapfree_frame_number("x/f_1_234.png"), Some(1234));
    assert_eq!(mapfree_frame_number("abcd  42 .png"), Some(42));
    // Negative controls: what int() refuses.
    for bad in ["seq1/frame_0004a.jpg", "x/f__1_2.png", "x/f1__23.png", "jpg", "", "x/f_+-12.png"] {
        assert_eq!(mapfree_frame_number(bad), None, "{bad}");
    }
}

#[test]
fn mapfree_ground_truth_is_keyed_by_frame_number_as_the_script_keys_it() {
    let text = "seq0/frame_00000.jpg 1 0 0 0 0 0 0\nseq1/frame_00000.jpg 1 0 0 0 1 0 0\n\
                seq1/frame_00001.jpg 1 0 0 0 2 0 0\nseq1/frame_00002.jpg 1 0 0 0 3 0 0\n";
    let gt = PoseFile::parse(text, "poses.txt", PoseFormat::Mapfree, ParseOptions::default()).unwrap();
    // Estimates named without the sequence folder still meet by number; a later NaN line for
    // frame 2 does not replace its estimate; an unnumbered name and frame 9 are unmatched.
    let est_text = "frame_00001.jpg 1 0 0 0 2 0 0 0.5\nseq1/frame_00002.jpg 1 0 0 0 3 0 0 0.7\n\
                    seq1/frame_00002.jpg nan 0 0 0 0 0 0 0.1\nseq1/frame_00009.jpg 1 0 0 0 0 0 0 0.2\n\
                    seq1/frame_x.jpg 1 0 0 0 0 0 0 0.2\n";
    let est = PoseFile::parse(est_text, "pose_s1.txt", PoseFormat::Mapfree, ParseOptions::default()).unwrap();
    let s = pair_scene("s1", &gt, &est, None).unwrap();
    let names: Vec<&str> = s.frames.iter().map(|f| f.name.as_str()).collect();
    // seq1/frame_00000 takes the reference's place (a dict updated in place).
    assert_eq!(names, ["seq1/frame_00000.jpg", "seq1/frame_00001.jpg", "seq1/frame_00002.jpg"]);
    assert_eq!(s.frames[0].ground_truth.center(), DVec3::new(-1.0, 0.0, 0.0));
    assert!(s.frames[0].estimate.is_none());
    assert_eq!(s.frames[1].confidence, Some(0.5));
    assert_eq!(s.frames[2].confidence, Some(0.7));
    assert!(s.frames[2].estimate.is_some());
    assert_eq!(s.unmatched_estimates, 2);
    // The same files keyed by name (another format's ground truth) keep the reference frame.
    let by_name = PoseFile::parse(text, "poses.txt", PoseFormat::Hloc, ParseOptions::default()).unwrap();
    assert_eq!(pair_scene("s1", &by_name, &est, None).unwrap().frames.len(), 4);
    let bad = PoseFile::parse(
        "seq1/frame.jpg 1 0 0 0 0 0 0\n",
        "poses.txt",
        PoseFormat::Mapfree,
        ParseOptions::default(),
    )
    .unwrap();
    let e = pair_scene("s1", &bad, &est, None).unwrap_err().to_string();
    assert!(e.contains("poses.txt:1") && e.contains("has no frame number"), "{e}");
}
