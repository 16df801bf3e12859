//! The CLI end to end on a generated synthetic dataset: `synth` → `eval` (ground truth and a
//! perturbed copy as predictions) → `stats` → `eval --stats` → `sequence` → `render`.

use relocbench_test_support as common;

use std::path::Path;
use std::process::Output;

use relocbench::dataset::{Dataset, Split};

fn run(args: &[&str]) -> Output {
    common::run_cli(env!("CARGO_BIN_EXE_relocbench"), args, &[])
}

fn summary_value(dir: &Path, method: &str, field: &str) -> f64 {
    let text = std::fs::read_to_string(dir.join(method).join("summary.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["summary"][field].as_f64().unwrap_or_else(|| panic!("{field} in {text}"))
}

#[test]
fn synth_eval_stats_sequence_render() {
    let root = std::env::temp_dir().join(format!("relocbench-pipeline-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let data = root.join("data");
    let d = data.to_str().unwrap();
    run(&["synth", "--out", d, "--size", "small", "--frames", "3", "--seed", "7"]);
    let dataset = Dataset::open(&data).unwrap();
    let val = dataset.split(Split::Val);
    let val_frames: usize = val.iter().map(|s| s.frames.len()).sum();
    assert!(val_frames >= 2 && dataset.problems().is_empty(), "{:?}", dataset.problems());

    // The ground truth itself as a method: a perfect score. A copy with every pose 30 cm off: a
    // clearly worse one (DCRE computed from the written depth PNGs).
    let gt_text = std::fs::read_to_string(data.join("GT_RIO10.txt")).unwrap();
    let perfect = root.join("perfect.txt");
    std::fs::write(&perfect, &gt_text).unwrap();
    let shifted: String = gt_text
        .lines()
        .map(|l| {
            let mut f: Vec<String> = l.split_whitespace().map(str::to_string).collect();
            if f.len() == 8 && !l.starts_with('#') {
                f[5] = format!("{}", f[5].parse::<f64>().unwrap() + 0.3);
            }
            f.join(" ") + "\n"
        })
        .collect();
    let off = root.join("off.txt");
    std::fs::write(&off, shifted).unwrap();
    let out = root.join("eval");
    let o = out.to_str().unwrap();
    let printed = run(&[
        "eval",
        "--data",
        d,
        "--predictions",
        perfect.to_str().unwrap(),
        off.to_str().unwrap(),
        "--out",
        o,
    ]);
    let table = String::from_utf8_lossy(&printed.stdout);
    assert!(table.contains("perfect") && table.contains("off"), "{table}");
    assert_eq!(summary_value(&out, "perfect", "e_f_015"), 1.0);
    assert_eq!(summary_value(&out, "perfect", "na"), 0.0);
    assert!(summary_value(&out, "off", "e_a") == 0.0, "30 cm off is never a 5 cm inlier");
    let errors = std::fs::read_to_string(out.join("perfect/errors.txt")).unwrap();
    assert_eq!(errors.lines().filter(|l| !l.starts_with('#')).count(), val_frames);
    for f in ["cumulative.png", "cumulative.svg", "summary.md", "summary.csv"] {
        assert!(out.join(f).exists(), "{f} missing");
    }

    // Depth rendered from the sequences' models instead of read from the PNGs: the same scores, and
    // per-frame DCRE equal up to the PNGs' millimetre quantisation.
    let out_r = root.join("eval-render");
    run(&[
        "eval",
        "--data",
        d,
        "--predictions",
        off.to_str().unwrap(),
        "--depth",
        "render",
        "--out",
        out_r.to_str().unwrap(),
    ]);
    let dcre_of = |dir: &Path| -> Vec<f64> {
        std::fs::read_to_string(dir.join("off/errors.txt"))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.split_whitespace().nth(3).unwrap().parse().unwrap())
            .collect()
    };
    let (png, rendered) = (dcre_of(&out), dcre_of(&out_r));
    assert_eq!(png.len(), rendered.len());
    for (a, b) in png.iter().zip(&rendered) {
        assert!((a - b).abs() < 2e-3, "PNG depth DCRE {a} vs rendered {b}");
    }

    // Simulated re-localizers score as they were built: the accurate one ≈ 1 on E_f(0.15), the
    // failing one gets exactly the N/A of the predictions it withheld (None or NaN poses).
    use relocbench::dataset::write_predictions;
    use relocbench::synth::{simulate, SimKind};
    let accurate = simulate(&dataset, SimKind::Accurate, &val, 11).unwrap();
    let failing = simulate(&dataset, SimKind::Failing, &val, 11).unwrap();
    let withheld = failing.iter().filter(|(_, p)| !p.is_some_and(|p| p.is_valid())).count();
    assert!(withheld > 0 && withheld < val_frames, "seed 11 withholds some but not all: {withheld}");
    let (acc_path, fail_path) = (root.join("accurate.txt"), root.join("failing.txt"));
    write_predictions(&acc_path, &accurate).unwrap();
    write_predictions(&fail_path, &failing).unwrap();
    let out_sim = root.join("eval-sim");
    run(&[
        "eval",
        "--data",
        d,
        "--predictions",
        acc_path.to_str().unwrap(),
        fail_path.to_str().unwrap(),
        "--out",
        out_sim.to_str().unwrap(),
    ]);
    assert!(summary_value(&out_sim, "accurate", "e_f_015") >= 0.99);
    assert!(summary_value(&out_sim, "accurate", "e_a") >= 0.5);
    let na = summary_value(&out_sim, "failing", "na");
    assert!(
        (na - withheld as f64 / val_frames as f64).abs() < 1e-12,
        "N/A {na}, withheld {withheld}/{val_frames}"
    );

    // Per-frame statistics of the validation frames, then the filter table from them.
    let stats = root.join("stats.txt");
    run(&["stats", "--data", d, "--split", "val", "--out", stats.to_str().unwrap()]);
    let rows = relocbench::stats::read_stats(&stats).unwrap();
    assert_eq!(rows.len(), val_frames);
    for r in &rows {
        assert!((0.0..=1.0).contains(&r.nssd) && (-1.0..=1.0).contains(&r.nccoeff), "{r:?}");
        assert!(r.vol > 0.0 && r.context > 0.0 && r.pose_novelty >= 0.0, "{r:?}");
    }
    let out2 = root.join("eval-stats");
    let printed = run(&[
        "eval",
        "--data",
        d,
        "--predictions",
        perfect.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&printed.stdout).contains("no filter"));

    // Sequence-based predictions of the ground truth are the ground truth.
    let seq = root.join("seq.txt");
    run(&[
        "sequence",
        "--data",
        d,
        "--predictions",
        perfect.to_str().unwrap(),
        "--window",
        "10",
        "--out",
        seq.to_str().unwrap(),
    ]);
    let seq_lines = std::fs::read_to_string(&seq).unwrap();
    assert_eq!(seq_lines.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty()).count(), val_frames);
    let out3 = root.join("eval-seq");
    run(&["eval", "--data", d, "--predictions", seq.to_str().unwrap(), "--out", out3.to_str().unwrap()]);
    assert_eq!(summary_value(&out3, "seq", "e_f_015"), 1.0);

    // The reference model rendered at a rescan's poses.
    let train = dataset.split(Split::Train)[0].name.clone();
    let rescan = val[0].name.clone();
    let views = root.join("views");
    run(&[
        "render",
        "--data",
        d,
        "--seq",
        &rescan,
        "--model",
        &train,
        "--frames",
        "0",
        "--out",
        views.to_str().unwrap(),
    ]);
    let written: Vec<String> =
        std::fs::read_dir(&views).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert!(written.iter().any(|f| f.ends_with(".png")), "{written:?}");
    std::fs::remove_dir_all(&root).ok();
}
