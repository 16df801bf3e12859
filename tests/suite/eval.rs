//! End-to-end evaluation on a tiny dataset written by the test (PNG depth, no GPU needed).

use relocbench_test_support::eval_data;

use eval_data::*;
use relocbench::dataset::Selection;
use relocbench::dataset::{Dataset, Split};
use relocbench::dataset::{ParseOptions, Predictions};
use relocbench::eval::{DepthMode, EvalOptions, Evaluation, ProblemCounts};
use relocbench::glam::{DMat4, DQuat, DVec3};
use relocbench::measures::pose_error;
use relocbench::{DepthImage, Pose};

const N: u32 = 12;

/// Independent f64 DCRE straight from docs/measures.md#dcre (§4).
fn dcre_reference(depth: &DepthImage, gt: &Pose, pred: &Pose) -> Option<f64> {
    let m = pred.world_from_camera.inverse() * gt.world_from_camera;
    let (mut s, mut n) = (0.0, 0usize);
    for r in 0..depth.height {
        for c in 0..depth.width {
            let z = *depth.get(c, r) as f64;
            if z > 0.0 {
                let (u, v) = K.project(m.transform_point3(K.back_project(c as f64, r as f64, z)));
                let e = ((u - c as f64).hypot(v - r as f64) / K.diagonal()).min(1.0);
                s += if e.is_finite() { e } else { 1.0 };
                n += 1;
            }
        }
    }
    (n > 0).then(|| s / n as f64)
}

fn noisy(p: &Pose, i: usize) -> Pose {
    let a = (i as f64 * 1.7).sin();
    let q = DQuat::from_rotation_y(0.02 * a) * DQuat::from_rotation_x(0.015 * (i as f64).cos());
    p.transformed(DMat4::from_rotation_translation(q, DVec3::new(0.03 * a, -0.02, 0.01 * i as f64)))
}

fn preds(name: &str, lines: Vec<(String, Option<Pose>)>, dir: &std::path::Path) -> Predictions {
    let path = dir.join(format!("{name}.txt"));
    write_preds(&path, &lines);
    Predictions::read(&path, ParseOptions::default()).unwrap()
}

#[test]
fn simulated_methods_score_as_built() {
    let dir = scratch("eval-e2e");
    let tiny = write_tiny(&dir.join("data"), N);
    let data = Dataset::open(&tiny.root).unwrap();
    let opts = EvalOptions { depth: DepthMode::Png, ..Default::default() };
    let eval = Evaluation::new(&data, &Selection::Split(Split::Val), opts).unwrap();
    assert_eq!(eval.frames().len(), N as usize);

    let accurate = preds("accurate", tiny.val.iter().map(|(id, p)| (id.clone(), Some(*p))).collect(), &dir);
    let failing = preds(
        "failing",
        tiny.val.iter().enumerate().map(|(i, (id, p))| (id.clone(), (i % 2 == 0).then_some(*p))).collect(),
        &dir,
    );
    let mut noisy_lines: Vec<_> =
        tiny.val.iter().enumerate().map(|(i, (id, p))| (id.clone(), Some(noisy(p, i)))).collect();
    noisy_lines.push(("seq09_09/frame-000001".into(), Some(Pose::IDENTITY))); // unknown frame
    let noisy_m = preds("noisy", noisy_lines, &dir);
    let object =
        preds("object", tiny.val.iter().map(|(id, p)| (id.clone(), Some(object_pose(p)))).collect(), &dir);

    let methods = [accurate, failing, noisy_m.clone(), object];
    let report = eval.run(&methods, &()).unwrap();
    assert!(report.with_objects);
    let s: Vec<_> = report.methods.iter().map(|m| &m.summary).collect();
    // Typed problems: the two frames without usable depth, each with its reason.
    let missing = &report.methods[0].problems.missing_depth;
    assert_eq!(missing.count, 2);
    assert!(missing.examples.iter().any(|e| e.ends_with("no depth PNG for this frame")), "{missing:?}");
    assert!(missing.examples.iter().any(|e| e.ends_with("depth has no valid pixel")), "{missing:?}");
    let p = &report.methods[0].problems;
    let counts = ProblemCounts {
        unknown_frames: p.unknown_frames.count,
        duplicates: p.duplicates.count,
        nan_predictions: p.nan_predictions.count,
        non_unit_quaternions: p.non_unit_quaternions.count,
        skipped_lines: p.skipped_lines.count,
        missing_depth: p.missing_depth.count,
    };
    assert_eq!(counts, s[0].problems, "the summary carries the lists' counts");
    // The pool is the caller's choice and does not change the result.
    let opts1 = EvalOptions { depth: DepthMode::Png, threads: Some(1), ..Default::default() };
    let one_thread = Evaluation::new(&data, &Selection::Split(Split::Val), opts1).unwrap();
    assert_eq!(one_thread.run(&methods, &()).unwrap(), report);
    let usable = (N - 2) as f64 / N as f64; // one frame without depth PNG, one with empty depth

    // accurate: every frame with usable depth is a DCRE success; the two others never are.
    assert!((s[0].e_f_015 - usable).abs() < 1e-12, "{}", s[0].e_f_015);
    assert!((s[0].e_f_005 - usable).abs() < 1e-12);
    assert_eq!(s[0].e_a, 1.0);
    assert_eq!(s[0].na, 0.0);
    assert_eq!(s[0].problems.missing_depth, 2);
    assert_eq!(s[0].outliers_f, 0.0);
    // failing: exactly the N/A it was built with.
    assert_eq!(s[1].na, 0.5);
    assert_eq!(s[1].problems.nan_predictions, N as usize / 2);
    assert_eq!(s[1].predicted, N as usize / 2);
    // noisy: unknown frame counted, not evaluated.
    assert_eq!(s[2].problems.unknown_frames, 1);
    assert_eq!(s[2].predicted, N as usize);
    // object: every failed frame with depth re-localized against object 5.
    assert_eq!(s[3].e_f_015, 0.0);
    assert_eq!(s[3].failed, N as usize - 2);
    assert_eq!(s[3].obj, Some(1.0), "{:?}", s[3]);
    assert_eq!(s[0].obj, None, "no failed frame: Obj. undefined");

    // Per-frame errors equal an independent f64 computation.
    let by_id: std::collections::HashMap<_, _> = tiny.val.iter().cloned().collect();
    for e in &report.methods[2].errors {
        let gt = by_id[&e.frame];
        let pred = noisy_m.poses[&e.frame].unwrap();
        let pe = pose_error(&gt, &pred);
        assert!((e.translation_m - pe.translation_m).abs() < 1e-12);
        assert!((e.rotation_deg - pe.rotation_deg).abs() < 1e-9);
        let (seq, f) = data.frame(&e.frame).unwrap();
        let expected =
            f.depth.as_ref().map(|_| seq.load_depth(f).unwrap()).and_then(|d| dcre_reference(&d, &gt, &pred));
        match (e.dcre, expected) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 1e-5, "{}: {a} vs {b}", e.frame),
            (None, None) => {}
            other => panic!("{}: {other:?}", e.frame),
        }
    }
    // Negative control: the noisy method is not scored like the accurate one.
    assert!(report.methods[2].errors.iter().filter_map(|e| e.dcre).any(|d| d > 1e-3));

    // Outputs.
    let out = dir.join("out");
    let written = report.write_to(&out, None).unwrap();
    assert!(written.filters.is_none() && written.plots.iter().any(|p| p.ends_with("cumulative.svg")));
    let errors = std::fs::read_to_string(out.join("noisy/errors.txt")).unwrap();
    assert_eq!(errors.lines().count(), N as usize);
    let missing = format!("seq01_02/frame-{NO_DEPTH_FRAME:06}");
    assert!(errors.lines().any(|l| l.starts_with(&missing) && l.ends_with(" nan")), "{errors}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["methods"][1]["summary"]["na"], 0.5);
    // Problems keep their serialised shape: `[kind, {count, examples}]` pairs in a fixed order.
    let problems = &json["methods"][0]["problems"];
    assert_eq!(problems.as_array().map(Vec::len), Some(6));
    assert_eq!(problems[5][0], "missing_depth");
    assert_eq!(problems[5][1]["count"], 2);
    assert_eq!(json["methods"][2]["problems"][0][0], "unknown_frames");
    assert_eq!(json["methods"][2]["problems"][0][1]["count"], 1);
    assert!(std::fs::read_to_string(out.join("summary.md")).unwrap().contains("| failing |"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn selection_by_sequence_and_unknown_sequence() {
    let dir = scratch("eval-sel");
    let tiny = write_tiny(&dir.join("data"), 4);
    let data = Dataset::open(&tiny.root).unwrap();
    let e = Evaluation::new(&data, &Selection::Sequences(vec!["seq01_01".into()]), EvalOptions::default())
        .unwrap();
    assert_eq!(e.frames().len(), 2);
    let err = Evaluation::new(&data, &Selection::Sequences(vec!["seq07_02".into()]), EvalOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("seq07_02"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
