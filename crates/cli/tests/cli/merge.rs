//! Sharding: `stats` and `eval` run once per sequence, then `relocbench merge` joins the
//! per-sequence outputs — the same bytes as one run over the whole split (`stats.txt`, and each
//! method's `errors.txt`). Negative controls: inputs merged in the wrong order without `--data`
//! differ, and a missing sequence differs.

use std::path::Path;
use std::process::{Command, Output};

use relocbench::dataset::{Dataset, Split};

fn relocbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_relocbench"))
        .arg("--quiet")
        .args(args)
        .env("RELOCBENCH_ADAPTER", "cpu")
        .output()
        .expect("binary runs")
}

fn run(args: &[&str]) {
    let out = relocbench(args);
    assert!(
        out.status.success(),
        "relocbench {args:?} failed ({:?}):\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn per_sequence_runs_merge_into_the_bytes_of_one_run() {
    let root = std::env::temp_dir().join(format!("relocbench-merge-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let data = root.join("data");
    run(&["synth", "--out", s(&data), "--size", "small", "--frames", "3", "--seed", "11"]);
    let dataset = Dataset::open(&data).unwrap();
    let val: Vec<String> = dataset.split(Split::Val).iter().map(|q| q.name.clone()).collect();
    assert!(val.len() >= 2, "the small split has several val sequences: {val:?}");

    // stats: one run, and one per sequence.
    let whole = root.join("stats.txt");
    run(&["stats", "--data", s(&data), "--split", "val", "--out", s(&whole)]);
    let parts: Vec<_> = val.iter().map(|q| root.join(format!("stats-{q}.txt"))).collect();
    for (q, p) in val.iter().zip(&parts) {
        run(&["stats", "--data", s(&data), "--split", q, "--out", s(p)]);
    }
    let merged = root.join("merged-stats.txt");
    // Inputs in reverse: `--data --split` restores the run's order.
    // (`--split` takes several values: the inputs come before it.)
    let mut args = vec!["merge", "--kind", "stats", "--out", s(&merged)];
    args.extend(parts.iter().rev().map(|p| s(p)));
    args.extend(["--data", s(&data), "--split", "val"]);
    run(&args);
    let whole_bytes = std::fs::read(&whole).unwrap();
    assert_eq!(std::fs::read(&merged).unwrap(), whole_bytes, "merged stats.txt differs from one run");
    // In input order (no --data) the reversed inputs give other bytes; the right order, the same.
    let mut args = vec!["merge", "--kind", "stats", "--out", s(&merged)];
    args.extend(parts.iter().rev().map(|p| s(p)));
    run(&args);
    assert_ne!(std::fs::read(&merged).unwrap(), whole_bytes, "negative control: order matters");
    let mut args = vec!["merge", "--kind", "stats", "--out", s(&merged)];
    args.extend(parts.iter().map(|p| s(p)));
    run(&args);
    assert_eq!(std::fs::read(&merged).unwrap(), whole_bytes);
    // The same sequence twice is refused.
    let out = relocbench(&["merge", "--kind", "stats", "--out", s(&merged), s(&parts[0]), s(&parts[0])]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));

    // eval: the ground truth and a shifted copy as two methods.
    let gt = std::fs::read_to_string(data.join("GT_RIO10.txt")).unwrap();
    let perfect = root.join("perfect.txt");
    std::fs::write(&perfect, &gt).unwrap();
    let off: String = gt
        .lines()
        .map(|l| {
            let mut f: Vec<String> = l.split_whitespace().map(str::to_string).collect();
            if f.len() == 8 && !l.starts_with('#') {
                f[5] = format!("{}", f[5].parse::<f64>().unwrap() + 0.07);
            }
            f.join(" ") + "\n"
        })
        .collect();
    let offp = root.join("off.txt");
    std::fs::write(&offp, off).unwrap();
    let preds = [s(&perfect), s(&offp)];
    let eval_whole = root.join("eval");
    run(&["eval", "--data", s(&data), "--predictions", preds[0], preds[1], "--out", s(&eval_whole)]);
    let eval_parts: Vec<_> = val.iter().map(|q| root.join(format!("eval-{q}"))).collect();
    for (q, p) in val.iter().zip(&eval_parts) {
        run(&["eval", "--data", s(&data), "--predictions", preds[0], preds[1], "--split", q, "--out", s(p)]);
    }
    for method in ["perfect", "off"] {
        let merged = root.join(format!("merged-{method}-errors.txt"));
        let inputs: Vec<_> = eval_parts.iter().rev().map(|p| p.join(method).join("errors.txt")).collect();
        let mut args = vec!["merge", "--kind", "errors", "--out", s(&merged)];
        args.extend(inputs.iter().map(|p| s(p)));
        run(&args);
        let expected = std::fs::read(eval_whole.join(method).join("errors.txt")).unwrap();
        assert!(!expected.is_empty());
        assert_eq!(std::fs::read(&merged).unwrap(), expected, "{method}: merged errors.txt differs");
        // Negative control: one sequence short.
        let mut args = vec!["merge", "--kind", "errors", "--out", s(&merged)];
        args.extend(inputs[1..].iter().map(|p| s(p)));
        run(&args);
        assert_ne!(std::fs::read(&merged).unwrap(), expected);
    }
    std::fs::remove_dir_all(&root).unwrap();
}
