//! The `relocbench` binary: exit codes, error messages naming file and line, the printed table.

use relocbench_test_support::eval_data;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use eval_data::*;

fn relocbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_relocbench")).args(args).output().expect("binary runs")
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

struct Setup {
    dir: PathBuf,
    tiny: Tiny,
}

fn setup(name: &str) -> Setup {
    let dir = scratch(&format!("cli-{name}"));
    let tiny = write_tiny(&dir.join("data"), 6);
    Setup { dir, tiny }
}

impl Setup {
    fn good_lines(&self) -> String {
        self.tiny
            .val
            .iter()
            .map(|(id, p)| {
                let (q, t) = (p.quat(), p.center());
                format!("{id} {} {} {} {} {} {} {}\n", q.w, q.x, q.y, q.z, t.x, t.y, t.z)
            })
            .collect()
    }
    fn file(&self, name: &str, content: &str) -> PathBuf {
        let p = self.dir.join(name);
        std::fs::write(&p, content).unwrap();
        p
    }
    fn eval(&self, preds: &[&Path], extra: &[&str]) -> Output {
        let data = self.tiny.root.to_str().unwrap().to_string();
        let out = self.dir.join("out").to_str().unwrap().to_string();
        let mut args =
            vec!["eval", "--quiet", "--data", &data, "--out", &out, "--depth", "png", "--predictions"];
        let ps: Vec<String> = preds.iter().map(|p| p.to_str().unwrap().to_string()).collect();
        args.extend(ps.iter().map(|s| s.as_str()));
        args.extend_from_slice(extra);
        relocbench(&args)
    }
}

impl Drop for Setup {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.dir).ok();
    }
}

#[test]
fn golden_table_has_the_papers_columns_in_order() {
    let s = setup("golden");
    let a = s.file("accurate.txt", &s.good_lines());
    let o = s.eval(&[&a], &[]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let header: Vec<&str> =
        out.lines().next().unwrap().split("  ").map(str::trim).filter(|c| !c.is_empty()).collect();
    assert_eq!(
        header,
        [
            "method",
            "E_a(0.05m,5°)",
            "(Δt̃, Δθ̃)",
            "E_f(0.05)",
            "E_f(0.15)",
            "N/A",
            "Ē_a(0.5m,25°)",
            "Ē_f(0.5)",
            "Obj."
        ]
    );
    let row = out.lines().nth(2).unwrap();
    // 6 frames, 2 without usable depth: E_f = 4/6; every pose exact: E_a = 1.
    assert!(row.starts_with("accurate"), "{out}");
    assert!(row.contains("1.0000") && row.contains("0.667"), "{out}");
    // Missing depth is reported, never a success.
    assert!(err.contains("2 missing depth"), "{err}");
    for f in ["summary.md", "summary.csv", "summary.json", "accurate/errors.txt", "problems.txt"] {
        assert!(s.dir.join("out").join(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(s.dir.join("out/summary.csv")).unwrap();
    assert!(csv.starts_with("method,E_a(0.05m;5deg),median_dt_m,median_dtheta_deg,E_f(0.05),E_f(0.15),N/A,"));
}

#[test]
fn malformed_lines_fail_with_file_and_line() {
    let s = setup("malformed");
    let cases = [
        ("seq01_02/frame-000000 1 0 0 0 0 0\n", "expected 8 fields"),
        ("seq01_02/frame-000000 1 0 0 0 0 0 0 0\n", "expected 8 fields"),
        ("seq01_02/frame-000000 1 0 0 abc 0 0 0\n", "not a number"),
        ("garbage 1 0 0 0 0 0 0\n", "expected a frame id"),
    ];
    for (i, (bad, needle)) in cases.iter().enumerate() {
        let content = format!("# comment\n{}{bad}", s.good_lines());
        let p = s.file(&format!("bad{i}.txt"), &content);
        let o = s.eval(&[&p], &[]);
        let (_, err) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        let line = 2 + s.tiny.val.len();
        let want = format!("{}:{line}:", p.display());
        assert!(err.contains(&want) && err.contains(needle), "{err} should contain {want} and {needle}");
        // Lenient: skipped, counted, listed, exit 0.
        let o = s.eval(&[&p], &["--lenient"]);
        let (_, err) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{err}");
        assert!(err.contains("1 skipped lines") && err.contains(&want), "{err}");
    }
}

#[test]
fn accepted_problems_are_reported_and_counted() {
    let s = setup("problems");
    let mut content = s.good_lines();
    content.push_str("seq77_02/frame-000001 1 0 0 0 0 0 0\n"); // unknown frame
    content.push_str(&s.good_lines().lines().next().unwrap().replace("frame-000000", "frame-000001"));
    content.push('\n'); // duplicate of frame 1
    content.push_str("seq01_02/frame-000002 NaN NaN NaN NaN NaN NaN NaN\n"); // NaN, replaces frame 2
    content.push_str("seq01_02/frame-000005 2 0 0 0 0 0 0\n"); // non-unit quaternion
    let p = s.file("messy.txt", &content);
    let o = s.eval(&[&p], &[]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    for needle in [
        "messy: 1 unknown frames",
        "seq77_02/frame-000001",
        "messy: 3 duplicates", // frames 1, 2 and 5 repeat earlier lines
        "messy: 1 nan predictions",
        "messy: 1 non unit quaternions",
        "messy: 2 missing depth",
    ] {
        assert!(err.contains(needle), "stderr should contain `{needle}`:\n{err}");
    }
    // N/A = 1/6 (frame 2's NaN line replaced its prediction).
    assert!(out.lines().nth(2).unwrap().contains("0.167"), "{out}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.dir.join("out/messy/summary.json")).unwrap())
            .unwrap();
    let p = &json["summary"]["problems"];
    assert_eq!((p["unknown_frames"].as_u64(), p["duplicates"].as_u64()), (Some(1), Some(3)));
    assert_eq!((p["nan_predictions"].as_u64(), p["non_unit_quaternions"].as_u64()), (Some(1), Some(1)));
}

#[test]
fn usage_and_input_errors_exit_2() {
    let s = setup("usage");
    let a = s.file("a.txt", &s.good_lines());
    // clap usage errors.
    assert_eq!(relocbench(&["eval"]).status.code(), Some(2));
    assert_eq!(relocbench(&["frobnicate"]).status.code(), Some(2));
    assert_eq!(s.eval(&[&a], &["--depth", "laser"]).status.code(), Some(2));
    // Missing prediction file: named.
    let missing = s.dir.join("nope.txt");
    let o = s.eval(&[&missing], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("nope.txt"));
    // Two files with the same method name.
    std::fs::create_dir_all(s.dir.join("x")).unwrap();
    let b = s.dir.join("x/a.txt");
    std::fs::write(&b, s.good_lines()).unwrap();
    let o = s.eval(&[&a, &b], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("method name `a`"), "{}", text(&o).1);
    // Unknown sequence in --split; not a dataset.
    let o = s.eval(&[&a], &["--split", "seq42_01"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("seq42_01"));
    let out = s.dir.join("o2");
    let not_a_dataset = s.dir.join("not-a-dataset");
    std::fs::create_dir_all(&not_a_dataset).unwrap();
    let o = relocbench(&[
        "eval",
        "--quiet",
        "--data",
        not_a_dataset.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--predictions",
        a.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("metadata.json"), "{}", text(&o).1);
    // Help documents the exit codes.
    let (help, _) = text(&relocbench(&["eval", "--help"]));
    assert!(help.contains("Exit codes: 0 ok, 1 runtime error (GPU, writing outputs), 2 usage or input error"));
}

#[test]
fn unwritable_output_exits_1_and_names_it() {
    let s = setup("output");
    let a = s.file("a.txt", &s.good_lines());
    // The output folder would have to be created inside a regular file.
    let blocker = s.file("blocker", "not a folder");
    let out = blocker.join("out");
    let o = relocbench(&[
        "eval",
        "--quiet",
        "--data",
        s.tiny.root.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--depth",
        "png",
        "--predictions",
        a.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cannot write") && stderr.contains("blocker"), "{stderr}");
    // `--out` is checked before the work (hostile-input case 13): no evaluation ran, no table printed.
    assert!(!stdout.contains("E_f(0.15)"), "{stdout}");
}
