//! Every example runs as shipped, with no external files: each is built and run through
//! `cargo run --release --example NAME` on the CPU adapter, and its output is checked for the line
//! that shows it did its work (a number where a number belongs).
//!
//! Bounded by: lavapipe for the GPU-vs-CPU agreements the examples print; this test only checks
//! that each example succeeds and that its values are finite and in range.

use std::process::Command;

/// Runs example `name` and returns its stdout; fails with its stderr when it does not succeed.
fn run_example(name: &str) -> String {
    run_example_with(name, &[])
}

/// [`run_example`] with the example's own arguments.
fn run_example_with(name: &str, args: &[&str]) -> String {
    let out = Command::new(env!("CARGO"))
        .args(["run", "--release", "--quiet", "--example", name, "--"])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("RELOCBENCH_ADAPTER", "cpu")
        .output()
        .expect("cargo runs");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "example {name} failed ({:?}):\n{stdout}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The line of `text` that starts with `prefix` (after leading spaces).
fn line<'a>(text: &'a str, prefix: &str) -> &'a str {
    text.lines()
        .find(|l| l.trim_start().starts_with(prefix))
        .unwrap_or_else(|| panic!("no line {prefix:?} in:\n{text}"))
}

/// The numbers of a whitespace-separated line that parse as `f64`.
fn numbers(l: &str) -> Vec<f64> {
    l.split_whitespace()
        .filter_map(|t| t.trim_matches(|c| c == '(' || c == ')' || c == ',').parse().ok())
        .collect()
}

#[test]
fn quickstart() {
    let out = run_example("quickstart");
    // DCRE Some(0.0123) (GPU) vs Some(0.0123) (CPU): both defined, in [0, 1], within 1e-4
    // (GPU f32 vs f64 reference; bounded by lavapipe).
    let l = line(&out, "DCRE");
    let v: Vec<f64> =
        l.split("Some(").skip(1).map(|s| s.split(')').next().unwrap().parse().unwrap()).collect();
    assert_eq!(v.len(), 2, "{l}");
    assert!(v.iter().all(|d| (0.0..=1.0).contains(d)) && v[0] > 0.0, "{l}");
    assert!((v[0] - v[1]).abs() < 1e-4, "{l}");
}

#[test]
fn render_views() {
    let out = run_example("render_views");
    assert!(line(&out, "wrote 4 views").contains("out/render_views"), "{out}");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("out/render_views");
    for f in
        ["frame-000000.color.png", "frame-000003.rendered.depth.png", "frame-000002.instances.preview.png"]
    {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
}

#[test]
fn evaluate() {
    let out = run_example("evaluate");
    // The method's Table 3 row: its name, then its numbers.
    let row = line(&out, "in_memory");
    let v = numbers(row);
    assert!(!v.is_empty() && v.iter().all(|x| x.is_finite()), "{out}");
    // Frame 0 is 3 cm off (a success), frame 1 exact, frame 2 unpredicted: E_a = 2/3.
    let l = line(&out, "2 of 3 frames predicted");
    let e_a: f64 = l.rsplit(' ').next().unwrap().parse().unwrap();
    assert!((e_a - 2.0 / 3.0).abs() < 1e-6, "{l}");
}

#[test]
fn change_measures() {
    let out = run_example("change_measures");
    // ρ_v and ζ_v from the GPU and the f64 CPU reference agree to 1e-6 (bounded by lavapipe; the
    // GPU sums are exact integers, the normalisation f32/f64).
    for (name, range) in [("rho_v", -1.0..=1.0), ("zeta_v", 0.0..=1.0)] {
        let v = numbers(line(&out, name));
        assert_eq!(v.len(), 2, "{out}");
        assert!(range.contains(&v[0]) && (v[0] - v[1]).abs() < 1e-6, "{name}: {v:?}");
    }
    for name in ["zeta_s", "zeta_g"] {
        assert!(line(&out, name).split_whitespace().count() >= 3, "{out}");
    }
}

#[test]
fn statistics() {
    let out = run_example("statistics");
    // Three validation frames, each a row whose frame id is followed by seven values.
    let rows: Vec<&str> = out.lines().filter(|l| l.starts_with("seq01_02/frame-")).collect();
    assert_eq!(rows.len(), 3, "{out}");
    for r in rows {
        assert_eq!(numbers(r).len(), 7, "{r}");
    }
    assert!(line(&out, "3 rows written").contains("read back"), "{out}");
}

#[test]
fn pgt_depth() {
    // One scene, 8 frames per sequence: the DCRE from rendered depth within a few percent of the
    // DCRE from the depth files (docs/protocols.md gives the full-preset figure).
    let out = run_example_with("pgt_depth", &["--frames", "8", "--scenes", "1"]);
    assert_eq!(numbers(line(&out, "frames:")), [8.0], "{out}");
    for metric in ["dcre_max", "dcre_mean"] {
        let v = numbers(line(&out, metric));
        assert!(v.len() == 2 && v[0] < 0.02 && v[1] < 0.05, "{metric}: {v:?}\n{out}");
    }
}

#[test]
fn synth_realism() {
    // The trajectory table of REALISM.md on the small preset (no rendering): each motion row has
    // RIO10's three quantiles and the generated three, all finite, steps in millimetres > 0.
    let out = run_example_with("synth_realism", &["trajectories", "--size", "small", "--splits", "val"]);
    for row in
        ["| step between frames", "| rotation between frames", "| camera pitch", "| camera height range"]
    {
        let v = numbers(line(&out, row));
        assert_eq!(v.len(), 6, "{row}: {out}");
        assert!(v.iter().all(|x| x.is_finite()), "{row}: {out}");
    }
    let step = numbers(line(&out, "| step between frames"));
    assert!(step[3..].iter().all(|&mm| mm > 0.0 && mm < 100.0), "30 Hz steps: {step:?}");

    // Over seeds: a row per seed, then per figure its mean ± SD and how many seeds are out of the
    // band (at most all of them); the single-seed table's p50 step is seed 1's row's.
    let out = run_example_with(
        "synth_realism",
        &["trajectories", "--size", "small", "--splits", "val", "--seeds", "1-2"],
    );
    let seed1 = line(&out, "| 1 |");
    assert!(line(&out, "| 2 |").matches('|').count() == 6, "{out}");
    let first: f64 = seed1
        .split('|')
        .nth(2)
        .unwrap()
        .split('/')
        .nth(1)
        .unwrap()
        .trim()
        .trim_end_matches('*')
        .parse()
        .unwrap();
    assert!((first - step[4]).abs() <= 0.01 * step[4], "seed 1's step p50 {first} vs {}", step[4]);
    let summary = numbers(line(&out, "| step between frames p50 [mm]"));
    // RIO10 9, mean, SD, seeds outside (the band's "6.750–11.250" is not one number).
    assert_eq!(summary.len(), 4, "{out}");
    assert!(summary[0] == 9.0 && summary[2] >= 0.0 && summary[3] <= 2.0, "{summary:?}");
    let per_seq = run_example_with(
        "synth_realism",
        &["trajectories", "--size", "small", "--splits", "val", "--per-sequence"],
    );
    assert!(per_seq.lines().filter(|l| l.contains(" frames, step ")).count() >= 2, "{per_seq}");
}
