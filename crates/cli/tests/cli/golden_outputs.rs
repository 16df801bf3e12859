//! Byte-identity of the commands' outputs across refactors: a small generated dataset (every file
//! it writes), `stats.txt`, every text output of `eval` (the per-frame `errors.txt` of two methods,
//! `summary.{md,csv,json}`, `filters.*`), a `sequence` output, a `render` output folder and the
//! `merge` of per-sequence `stats` and `eval` shards, each hashed (FNV-1a 64) and compared with
//! `crates/cli/tests/golden/outputs.txt`. Plots and the report are left out: their pixels depend on the
//! plotting code, not on the numbers.
//!
//! A change that alters an output on purpose (the generator's realism, a formula fix) regenerates
//! the file with `UPDATE_GOLDEN=1 cargo test --release -p relocbench-cli --test cli golden_outputs::` and says why in its
//! commit. Any other difference is a regression: the test lists every file that changed.
//!
//! Bounded by: lavapipe (the renders that make the dataset and the statistics are lavapipe's; a
//! real GPU's rasterizer may differ in the last bit, so this test is for the CPU adapter only).

use relocbench_test_support as common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn run(args: &[&str]) {
    common::run_cli(env!("CARGO_BIN_EXE_relocbench"), args, &[("RELOCBENCH_ADAPTER", "cpu")]);
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

fn files_under(root: &Path, dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files_under(root, &p, out);
        } else if !p.file_name().is_some_and(|n| n == ".relocbench-manifest" || n == ".relocbench.lock") {
            // The folder's ownership files (src/cli/outputs.rs) are not outputs.
            out.push(p.strip_prefix(root).unwrap().to_path_buf());
        }
    }
}

/// Every line of a prediction file with each pose's x translation moved by `dx` metres.
fn shifted(gt: &str, dx: f64, every: usize) -> String {
    gt.lines()
        .enumerate()
        .map(|(i, l)| {
            let mut f: Vec<String> = l.split_whitespace().map(str::to_string).collect();
            if f.len() == 8 && !l.starts_with('#') && i % every == 0 {
                f[5] = format!("{}", f[5].parse::<f64>().unwrap() + dx);
            }
            f.join(" ") + "\n"
        })
        .collect()
}

#[test]
fn outputs_are_byte_identical_to_the_golden_hashes() {
    let root = std::env::temp_dir().join(format!("relocbench-golden-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let data = root.join("data");
    let d = data.to_str().unwrap();
    run(&["synth", "--out", d, "--size", "small", "--frames", "6", "--seed", "5"]);

    let gt = std::fs::read_to_string(data.join("GT_RIO10.txt")).unwrap();
    let a = root.join("near.txt");
    let b = root.join("far.txt");
    std::fs::write(&a, shifted(&gt, 0.02, 2)).unwrap();
    std::fs::write(&b, shifted(&gt, 0.4, 1)).unwrap();
    let stats = root.join("stats.txt");
    run(&["stats", "--data", d, "--split", "val", "--out", stats.to_str().unwrap()]);
    let eval = root.join("eval");
    run(&[
        "eval",
        "--data",
        d,
        "--predictions",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
        "--out",
        eval.to_str().unwrap(),
    ]);
    let seq = root.join("near_seq10.txt");
    run(&[
        "sequence",
        "--data",
        d,
        "--predictions",
        a.to_str().unwrap(),
        "--window",
        "10",
        "--out",
        seq.to_str().unwrap(),
    ]);

    // The val sequences, in the order of the ground truth file.
    let mut seqs: Vec<String> = Vec::new();
    for l in gt.lines().filter(|l| !l.starts_with('#')) {
        if let Some((s, _)) = l.split_once('/') {
            if !seqs.iter().any(|x| x == s) {
                seqs.push(s.to_string());
            }
        }
    }
    assert!(seqs.len() >= 2, "the small preset has several val sequences: {seqs:?}");
    let render = root.join("render");
    run(&["render", "--data", d, "--seq", &seqs[0], "--frames", "0,3", "--out", render.to_str().unwrap()]);
    // Per-sequence shards, merged back.
    let mut stats_parts = Vec::new();
    let mut error_parts = Vec::new();
    for s in &seqs {
        let part = root.join(format!("stats-{s}.txt"));
        run(&["stats", "--data", d, "--split", s, "--out", part.to_str().unwrap()]);
        stats_parts.push(part.to_str().unwrap().to_string());
        let out = root.join(format!("eval-{s}"));
        run(&[
            "eval",
            "--data",
            d,
            "--split",
            s,
            "--predictions",
            a.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        error_parts.push(out.join("near/errors.txt").to_str().unwrap().to_string());
    }
    let merged_stats = root.join("merged-stats.txt");
    let mut args = vec!["merge", "--kind", "stats"];
    args.extend(stats_parts.iter().map(String::as_str));
    args.extend(["--out", merged_stats.to_str().unwrap(), "--data", d, "--split", "val"]);
    run(&args);
    let merged_errors = root.join("merged-errors.txt");
    let mut args = vec!["merge", "--kind", "errors"];
    args.extend(error_parts.iter().map(String::as_str));
    args.extend(["--out", merged_errors.to_str().unwrap()]);
    run(&args);

    let mut hashes = BTreeMap::new();
    let mut files = Vec::new();
    files_under(&data, &data, &mut files);
    for f in files {
        let bytes = std::fs::read(data.join(&f)).unwrap();
        hashes.insert(format!("data/{}", f.display()), fnv1a(&bytes));
    }
    for (name, path) in [
        ("stats.txt", stats.clone()),
        ("eval/near/errors.txt", eval.join("near/errors.txt")),
        ("eval/far/errors.txt", eval.join("far/errors.txt")),
        ("near_seq10.txt", seq.clone()),
        ("merged-stats.txt", merged_stats.clone()),
        ("merged-errors.txt", merged_errors.clone()),
    ] {
        hashes.insert(name.to_string(), fnv1a(&std::fs::read(&path).unwrap()));
    }
    // Every text output of eval at the top of its folder (summary.*, filters.*).
    let mut names: Vec<_> = std::fs::read_dir(&eval).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    for p in names.iter().filter(|p| p.is_file()) {
        let n = p.file_name().unwrap().to_str().unwrap();
        // Plots, the report and the run's own bookkeeping (manifest, lock) are not outputs here.
        if n.ends_with(".png") || n.ends_with(".svg") || n.ends_with(".html") || n.starts_with('.') {
            continue;
        }
        hashes.insert(format!("eval/{n}"), fnv1a(&std::fs::read(p).unwrap()));
    }
    let mut files = Vec::new();
    files_under(&render, &render, &mut files);
    for f in files {
        hashes.insert(format!("render/{}", f.display()), fnv1a(&std::fs::read(render.join(&f)).unwrap()));
    }
    let text: String = hashes.iter().map(|(k, v)| format!("{v:016x} {k}\n")).collect();
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/outputs.txt");
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        std::fs::write(&golden, &text).unwrap();
    }
    let expected = std::fs::read_to_string(&golden)
        .expect("crates/cli/tests/golden/outputs.txt (UPDATE_GOLDEN=1 writes it)");
    let parse = |t: &str| -> BTreeMap<String, String> {
        t.lines().filter_map(|l| l.split_once(' ')).map(|(h, p)| (p.to_string(), h.to_string())).collect()
    };
    let (want, got) = (parse(&expected), parse(&text));
    let mut diffs = Vec::new();
    for (p, h) in &want {
        match got.get(p) {
            None => diffs.push(format!("missing: {p}")),
            Some(g) if g != h => diffs.push(format!("changed: {p}")),
            _ => {}
        }
    }
    for p in got.keys().filter(|p| !want.contains_key(*p)) {
        diffs.push(format!("new: {p}"));
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(
        diffs.is_empty(),
        "{} output file(s) differ from the golden hashes:\n{}",
        diffs.len(),
        diffs.join("\n")
    );
}
