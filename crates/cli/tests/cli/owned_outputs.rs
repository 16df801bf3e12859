//! Who owns an output (docs/formats.md, "Who owns an output"), through the `relocbench` binary:
//! a file inside another run's folder, a folder another command wrote, the files a command writes
//! beside its output (kapture's `records_camera.txt`, the `--approx-novelty` note), the top-level
//! names of `synth --layout` and of the protocol tables, the lock file's own errors, and the
//! escaping of everything printed on stdout. Each case has a control that succeeds.
//!
//! The dataset is generated once per test binary run (`synth --size small --frames 3`); each
//! test works in its own folder beside it.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use super::hostile::{fresh_root, relocbench, s, Run};

/// This run's scratch root, `<target>/tmp/owned-<pid>` (older runs' roots are removed).
fn root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| fresh_root("owned"))
}

/// The generated dataset (two scenes, 3 frames per sequence).
fn data() -> &'static Path {
    static DATA: OnceLock<PathBuf> = OnceLock::new();
    DATA.get_or_init(|| {
        let d = root().join("data");
        relocbench(&["synth", "--out", s(&d), "--size", "small", "--frames", "3", "--seed", "5"])
            .assert_code(0, "synth");
        d
    })
}

/// One test's folder (emptied), beside the dataset.
fn case(name: &str) -> PathBuf {
    data();
    let d = root().join(name);
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The dataset's val ground truth, as a prediction file `dir/name`.
fn perfect(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::copy(data().join("GT_RIO10.txt"), &p).unwrap();
    p
}

fn stats(out: &Path, extra: &[&str]) -> Run {
    let mut args = vec!["stats", "--data", s(data()), "--split", "seq01_02", "--out", s(out)];
    args.extend_from_slice(extra);
    relocbench(&args)
}

fn eval(preds: &[&Path], out: &Path, extra: &[&str]) -> Run {
    let mut args = vec!["eval", "--data", s(data()), "--out", s(out)];
    args.extend_from_slice(extra);
    args.push("--predictions");
    args.extend(preds.iter().map(|p| s(p)));
    relocbench(&args)
}

/// An output that would take another run's files is refused before the work (exit 1, naming the
/// folder and the command): `stats` onto a file a finished `eval` listed (a binary without this
/// check let `stats` overwrite `summary.md`, which the manifest still listed as eval's), any
/// output inside a folder whose run is running now (its lock held) or did not finish. Controls: a
/// new file inside the finished eval's folder is written and kept by eval's rerun, the same
/// `stats` beside the folder succeeds, and two concurrent `stats` writing different files of one
/// plain folder both succeed (docs/scale.md).
#[test]
fn a_file_inside_another_runs_folder_is_refused() {
    let d = case("inside");
    let p = perfect(&d, "p.txt");
    let e = d.join("z/e");
    eval(&[&p], &e, &[]).assert_code(0, "eval");
    let summary = std::fs::read(e.join("summary.md")).unwrap();
    let r = stats(&e.join("summary.md"), &[]);
    r.assert_code(1, "stats onto eval's file");
    r.assert_stderr(
        &[s(&e), "`relocbench eval`", ".relocbench-manifest", "would overwrite"],
        "names the owner",
    );
    assert_eq!(std::fs::read(e.join("summary.md")).unwrap(), summary, "eval's file changed");
    // A folder output holding eval's files is refused too.
    let r = relocbench(&[
        "render",
        "--data",
        s(data()),
        "--model",
        "seq01_01",
        "--seq",
        "seq01_02",
        "--out",
        s(&e),
    ]);
    r.assert_code(1, "render onto eval's folder");
    // Control: a new name in the finished eval's folder is allowed, and eval's rerun keeps it.
    stats(&e.join("sub/x.txt"), &[]).assert_code(0, "a new file in a finished run's folder");
    eval(&[&p], &e, &[]).assert_code(0, "eval again");
    assert!(e.join("sub/x.txt").is_file(), "eval's rerun removed another run's file");
    // A folder whose last run did not finish: its rerun would remove the new file.
    let unfinished = d.join("z/unfinished");
    std::fs::create_dir_all(&unfinished).unwrap();
    std::fs::write(
        unfinished.join(".relocbench-manifest"),
        "# relocbench: the files the last run wrote into this folder\ncommand: eval\nstate: running\n",
    )
    .unwrap();
    let r = stats(&unfinished.join("x.txt"), &[]);
    r.assert_code(1, "stats into an unfinished eval's folder");
    r.assert_stderr(&["did not finish"], "says why");
    // A folder whose run is running now: its manifest and its held lock.
    let running = d.join("z/running");
    std::fs::create_dir_all(&running).unwrap();
    std::fs::write(
        running.join(".relocbench-manifest"),
        "# relocbench: the files the last run wrote into this folder\ncommand: eval\nstate: running\n",
    )
    .unwrap();
    let lock = std::fs::File::create(running.join(".relocbench.lock")).unwrap();
    lock.try_lock().unwrap();
    let r = stats(&running.join("summary.md"), &[]);
    r.assert_code(1, "stats into a running eval's folder");
    r.assert_stderr(&["running now"], "says it runs");
    assert!(!running.join("summary.md").exists());
    drop(lock);
    // Controls: beside the folder, and two runs into one plain folder at once.
    stats(&d.join("z/other.txt"), &[]).assert_code(0, "stats beside eval's folder");
    let parts = d.join("parts");
    std::fs::create_dir_all(&parts).unwrap();
    let spawn = |seq: &str| {
        Command::new(env!("CARGO_BIN_EXE_relocbench"))
            .args(["--quiet", "stats", "--data", s(data()), "--split", seq])
            .arg("--out")
            .arg(parts.join(format!("stats-{seq}.txt")))
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let children = [spawn("seq01_02"), spawn("seq02_02")];
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert!(parts.join("stats-seq01_02.txt").is_file() && parts.join("stats-seq02_02.txt").is_file());
}

/// `eval --out` into a dataset `synth` wrote is refused (exit 1, naming `relocbench synth` and
/// `--force`) and the dataset stays whole (a binary without this check deleted it, `GT_RIO10.txt`
/// included, as files of "the last run"); a manifest without a command (an older relocbench) is
/// refused the same way. Controls: a rerun of the same command cleans and rewrites the folder,
/// and `--force` empties a folder another command wrote.
#[test]
fn a_folder_another_command_wrote_is_refused_unless_forced() {
    let d = case("command");
    let victim = d.join("victim");
    relocbench(&["synth", "--out", s(&victim), "--frames", "2"]).assert_code(0, "synth");
    let gt = std::fs::read(victim.join("GT_RIO10.txt")).unwrap();
    let p = perfect(&d, "p.txt");
    let r = eval(&[&p], &victim, &[]);
    r.assert_code(1, "eval into synth's folder");
    r.assert_stderr(&["`relocbench synth`", "--force"], "names the command and the way out");
    assert_eq!(std::fs::read(victim.join("GT_RIO10.txt")).unwrap(), gt, "the dataset changed");
    assert!(!victim.join("summary.md").exists());
    // Control: the same command reruns into it.
    relocbench(&["synth", "--out", s(&victim), "--frames", "2"]).assert_code(0, "synth again");
    assert_eq!(std::fs::read(victim.join("GT_RIO10.txt")).unwrap(), gt);
    // A manifest that names no command.
    let m = victim.join(".relocbench-manifest");
    let text = std::fs::read_to_string(&m).unwrap();
    assert!(text.contains("command: synth\n"), "{text}");
    std::fs::write(&m, text.replace("command: synth\n", "")).unwrap();
    let r = relocbench(&["synth", "--out", s(&victim), "--frames", "2"]);
    r.assert_code(1, "synth into a folder whose manifest names no command");
    r.assert_stderr(&["did not record its command", "--force"], "says so");
    // --force empties it for another command.
    eval(&[&p], &victim, &["--force"]).assert_code(0, "eval --force");
    assert!(!victim.join("GT_RIO10.txt").exists() && victim.join("summary.md").is_file());
    assert!(std::fs::read_to_string(&m).unwrap().contains("command: eval\n"));
}

/// `convert --to kapture` also writes `records_camera.txt` beside OUTPUT: an OUTPUT of that name
/// is refused as such (exit 2; a binary without this check collided with its own lock), and a kapture
/// input's own `records_camera.txt` is an input that the companion may not overwrite (exit 2,
/// the file unchanged; a binary without this check overwrote it). The messages name OUTPUT, convert's
/// positional argument, not `--out`. Control: the same conversion into another folder succeeds.
#[test]
fn convert_claims_the_kapture_companion() {
    let d = case("convert");
    let p = perfect(&d, "p.txt");
    let k = d.join("k");
    std::fs::create_dir_all(&k).unwrap();
    let r = relocbench(&[
        "convert",
        "--from",
        "rio10",
        "--to",
        "kapture",
        s(&p),
        s(&k.join("records_camera.txt")),
    ]);
    r.assert_code(2, "OUTPUT named records_camera.txt");
    r.assert_stderr(&["OUTPUT", "cannot be named records_camera.txt"], "says why");
    assert!(!r.stderr.contains("another relocbench run") && !k.join("records_camera.txt").exists());
    let t = k.join("t.txt");
    relocbench(&["convert", "--from", "rio10", "--to", "kapture", s(&p), s(&t)]).assert_code(0, "to kapture");
    let records = std::fs::read(k.join("records_camera.txt")).unwrap();
    let t2 = k.join("t2.txt");
    for from in [&["--from", "kapture"][..], &[]] {
        let mut args = vec!["convert"];
        args.extend_from_slice(from);
        args.extend(["--to", "kapture", s(&t), s(&t2)]);
        let r = relocbench(&args);
        r.assert_code(2, "the companion onto the input's records_camera.txt");
        r.assert_stderr(&["records_camera.txt", "input", "OUTPUT"], "names the input");
        assert_eq!(std::fs::read(k.join("records_camera.txt")).unwrap(), records, "the input changed");
        assert!(!t2.exists());
    }
    let r = relocbench(&["convert", "--from", "rio10", "--to", "hloc", s(&p), s(&p)]);
    r.assert_code(2, "convert onto its input");
    r.assert_stderr(&["OUTPUT"], "names OUTPUT");
    assert!(!r.stderr.contains("--out"), "{}", r.stderr);
    // Control: into another folder.
    let k2 = d.join("k2/t2.txt");
    relocbench(&["convert", "--from", "kapture", "--to", "kapture", s(&t), s(&k2)])
        .assert_code(0, "elsewhere");
    assert!(k2.is_file() && d.join("k2/records_camera.txt").is_file());
}

/// `stats --approx-novelty --out X.txt` claims `X.approx-novelty.txt` before the work: a folder
/// at that path, or a stem whose note name exceeds the name limit, is refused (exit 1) before
/// `X.txt` is written (a binary without this check wrote it, then failed). Control: a free path gets both
/// files, under the documented names.
#[test]
fn the_approx_novelty_note_is_claimed_before_the_work() {
    let d = case("approx");
    std::fs::create_dir_all(d.join("st.approx-novelty.txt")).unwrap();
    let r = stats(&d.join("st.txt"), &["--approx-novelty"]);
    r.assert_code(1, "a folder at the note's path");
    r.assert_stderr(&["st.approx-novelty.txt"], "names the note");
    assert!(!d.join("st.txt").exists(), "the main output was written");
    let long = d.join(format!("{}.txt", "w".repeat(220)));
    let r = stats(&long, &["--approx-novelty"]);
    r.assert_code(1, "a note name over the limit");
    r.assert_stderr(&["approx-novelty.txt", "bytes"], "names the note and the limit");
    assert!(!long.exists(), "the main output was written");
    // Control.
    let ok = d.join("ok/stats.txt");
    stats(&ok, &["--approx-novelty"]).assert_code(0, "stats --approx-novelty");
    assert!(ok.is_file() && d.join("ok/stats.approx-novelty.txt").is_file());
}

/// `synth --layout 7scenes --out S` into its own earlier folder with a user's file `S/7scenes` in
/// the way is refused before any work (exit 1, "in the way"), the user's file and the manifest
/// (`state: complete`) untouched; a binary without this check wrote the dataset, then failed with "Not a
/// directory" and left the manifest `running`. A user's file where a scene folder goes is
/// refused too. Control: without the file the rerun succeeds.
#[test]
fn synth_checks_its_layout_and_scene_folders_before_the_work() {
    let d = case("synth");
    let out = d.join("S");
    let synth = |extra: &[&str]| {
        let mut args = vec!["synth", "--out", s(&out), "--frames", "2"];
        args.extend_from_slice(extra);
        relocbench(&args)
    };
    synth(&["--layout", "7scenes"]).assert_code(0, "synth --layout");
    std::fs::remove_dir_all(out.join("7scenes")).unwrap();
    std::fs::write(out.join("7scenes"), "user").unwrap();
    let manifest = std::fs::read(out.join(".relocbench-manifest")).unwrap();
    let r = synth(&["--layout", "7scenes"]);
    r.assert_code(1, "a user's file 7scenes");
    r.assert_stderr(&["7scenes", "in the way"], "names it");
    assert_eq!(std::fs::read_to_string(out.join("7scenes")).unwrap(), "user");
    assert_eq!(std::fs::read(out.join(".relocbench-manifest")).unwrap(), manifest, "the manifest changed");
    assert!(String::from_utf8_lossy(&manifest).contains("state: complete"));
    assert!(out.join("GT_RIO10.txt").is_file() && out.join("seq01").is_dir(), "the dataset was removed");
    // Control: the user's file gone, the rerun writes the layout.
    std::fs::remove_file(out.join("7scenes")).unwrap();
    synth(&["--layout", "7scenes"]).assert_code(0, "synth --layout again");
    assert!(out.join("7scenes").is_dir());
    // A scene folder replaced by a user's file.
    std::fs::remove_dir_all(out.join("seq02")).unwrap();
    std::fs::write(out.join("seq02"), "user").unwrap();
    let r = synth(&[]);
    r.assert_code(1, "a user's file seq02");
    r.assert_stderr(&["seq02", "in the way"], "names it");
}

/// A method whose name is a protocol table's (`protocols.tex.txt`, `protocols.json.txt`) is
/// renamed `method-…` with a warning, and every table is written (a binary without this check failed
/// late with "cannot write O/protocols.tex: is a directory"). Control: a method `prot` keeps
/// its name.
#[test]
fn methods_named_like_the_protocol_tables_are_renamed() {
    let d = case("reserved");
    let a = perfect(&d, "protocols.tex.txt");
    let b = perfect(&d, "protocols.json.txt");
    let c = perfect(&d, "prot.txt");
    let out = d.join("O");
    let r = eval(&[&a, &b, &c], &out, &["--protocol", "rio10", "pgt", "hloc", "--latex"]);
    r.assert_code(0, "eval with protocol-table method names");
    r.assert_stderr(&["method-protocols.tex", "method-protocols.json"], "warns about the renames");
    for f in ["protocols.tex", "protocols.json", "protocols.md", "protocols.csv"] {
        assert!(out.join(f).is_file(), "{f} is not a file");
    }
    assert!(out.join("method-protocols.tex/errors.txt").is_file());
    assert!(out.join("method-protocols.json/errors.txt").is_file());
    assert!(out.join("prot/errors.txt").is_file() && !out.join("method-prot").exists());
}

/// A folder at an output's lock path is named as the lock file (exit 1); a binary without this check
/// said `cannot write …/st.txt: Is a directory`, naming the output. Control: without it, the
/// run succeeds and leaves no lock file.
#[test]
fn a_lock_file_that_cannot_be_made_is_named() {
    let d = case("lockdir");
    let lock = d.join(".st.txt.relocbench-lock");
    std::fs::create_dir_all(&lock).unwrap();
    let r = stats(&d.join("st.txt"), &[]);
    r.assert_code(1, "a folder at the lock path");
    r.assert_stderr(&["lock file", ".st.txt.relocbench-lock"], "names the lock file");
    assert!(!r.stderr.contains(&format!("cannot write {}:", d.join("st.txt").display())), "{}", r.stderr);
    std::fs::remove_dir(&lock).unwrap();
    stats(&d.join("st.txt"), &[]).assert_code(0, "stats");
    assert!(d.join("st.txt").is_file() && !lock.exists());
}

/// Number of ESC and BEL bytes.
fn controls(bytes: &[u8]) -> usize {
    bytes.iter().filter(|b| **b == 0x1b || **b == 0x07).count()
}

/// Method and scene names with a terminal escape (`ESC]0;PWNED BEL ESC[2J`) reach stdout
/// escaped (`\u{001b}`) in the protocol tables of a dataset run and of a `--gt` run (a binary
/// without this check printed them raw). Negative control: the names as given do hold the raw bytes.
#[test]
fn protocol_tables_on_stdout_are_escaped() {
    let d = case("escapes");
    let hostile = "m\u{1b}]0;PWNED\u{7}\u{1b}[2J";
    let p = perfect(&d, &format!("{hostile}.txt"));
    assert_eq!(controls(p.to_str().unwrap().as_bytes()), 3);
    for protocols in ["rio10,pgt,hloc", "pgt,ace"] {
        let r = eval(&[&p], &d.join(format!("o-{}", protocols.len())), &["--protocol", protocols]);
        r.assert_code(0, protocols);
        assert_eq!(controls(&r.raw_stdout), 0, "{protocols}: raw escapes on stdout:\n{}", r.stdout);
        assert!(r.stdout.contains("m\\u{001b}]0;PWNED\\u{0007}"), "{protocols}: {}", r.stdout);
    }
    // A scene name from a --gt file stem.
    let gt = d.join(format!("sc{hostile}.txt"));
    relocbench(&["convert", "--from", "rio10", "--to", "pgt", s(&p), s(&gt)]).assert_code(0, "to pgt");
    let est = d.join("est.txt");
    std::fs::copy(&gt, &est).unwrap();
    let r = relocbench(&[
        "eval",
        "--gt",
        s(&gt),
        "--gt-format",
        "pgt",
        "--predictions",
        s(&est),
        "--format",
        "pgt",
        "--protocol",
        "pgt,ace",
        "--out",
        s(&d.join("o-gt")),
    ]);
    r.assert_code(0, "eval --gt");
    assert_eq!(controls(&r.raw_stdout), 0, "raw escapes on stdout:\n{}", r.stdout);
    assert!(r.stdout.contains("scm\\u{001b}"), "{}", r.stdout);
}

/// A rerun refused or failing before it writes loses none of the last run's files: `eval` into
/// its own folder with a missing prediction file, or with a bad `--split`, exits 2 and the last
/// run's tables stay (a binary that cleaned the folder when claiming it left 2 of 11 files), and
/// `eval --force` into a dataset `synth` wrote, with a missing prediction file, leaves the
/// dataset whole. Control: a rerun that finishes holds only its own files (the method it no
/// longer scores is gone).
#[test]
fn a_run_that_fails_before_writing_keeps_the_last_runs_files() {
    let d = case("keep");
    let p = perfect(&d, "p.txt");
    let q = perfect(&d, "q.txt");
    let e = d.join("E");
    eval(&[&p, &q], &e, &[]).assert_code(0, "eval");
    let summary = std::fs::read(e.join("summary.md")).unwrap();
    let missing = d.join("missing.txt");
    eval(&[&missing], &e, &[]).assert_code(2, "eval with a missing prediction file");
    eval(&[&p], &e, &["--split", "seq09_09"]).assert_code(2, "eval with a bad --split");
    assert_eq!(std::fs::read(e.join("summary.md")).unwrap(), summary, "the last run's table is gone");
    assert!(e.join("q/errors.txt").is_file());
    let victim = d.join("victim");
    relocbench(&["synth", "--out", s(&victim), "--frames", "2"]).assert_code(0, "synth");
    eval(&[&missing], &victim, &["--force"]).assert_code(2, "eval --force with a missing file");
    assert!(victim.join("GT_RIO10.txt").is_file() && victim.join("seq01").is_dir(), "the dataset is gone");
    // Control: a finished rerun with one method holds that method only.
    eval(&[&p], &e, &[]).assert_code(0, "eval again");
    assert!(e.join("p/errors.txt").is_file() && !e.join("q").exists(), "q's folder stayed");
}
