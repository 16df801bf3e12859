//! Hostile input and faults fed through the `relocbench` binary (cases 1–15: malformed files and
//! images, then output ownership, injection, quoting, extreme values and the statistics format):
//! each test takes a tiny generated dataset (`synth --size small --frames 3`), breaks one thing,
//! and asserts the located error, the right number, or the warning reaching stderr.
//!
//! Everything goes through the command line (whose arguments are stable) and nothing through the
//! library API. The dataset is generated once per test binary run; each test works on its own
//! hard-linked copy, and replaces a file by unlinking it first, so the shared copy never changes.
//! `crates/cli/tests/hostile_data/README.md` lists each test, what it asserts, and what a binary without this check did.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// Running the binary
// ---------------------------------------------------------------------------------------------

/// A finished run: exit code (None when killed by a signal), stdout (as text and as bytes),
/// stderr. Shared with the other modules that run the binary (`owned_outputs`).
pub(super) struct Run {
    pub(super) code: Option<i32>,
    pub(super) stdout: String,
    pub(super) stderr: String,
    pub(super) raw_stdout: Vec<u8>,
}

impl Run {
    pub(super) fn from(o: Output) -> Run {
        Run {
            code: o.status.code(),
            stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
            raw_stdout: o.stdout,
        }
    }

    /// No panic (101), no abort (134 or a signal), no Rust panic message.
    pub(super) fn assert_no_crash(&self, what: &str) {
        assert!(
            matches!(self.code, Some(c) if c != 101 && c != 134) && !self.stderr.contains("panicked"),
            "{what}: crashed (exit {:?}) instead of a clear error:\n{}",
            self.code,
            tail(&self.stderr)
        );
    }

    pub(super) fn assert_code(&self, code: i32, what: &str) {
        self.assert_no_crash(what);
        assert_eq!(
            self.code,
            Some(code),
            "{what}: exit code\nstdout:\n{}\nstderr:\n{}",
            self.stdout,
            tail(&self.stderr)
        );
    }

    /// stderr contains every needle.
    pub(super) fn assert_stderr(&self, needles: &[&str], what: &str) {
        for n in needles {
            assert!(self.stderr.contains(n), "{what}: stderr should contain `{n}`:\n{}", tail(&self.stderr));
        }
    }
}

fn tail(s: &str) -> String {
    let lines: Vec<&str> = s.lines().collect();
    lines[lines.len().saturating_sub(40)..].join("\n")
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_relocbench")
}

/// `relocbench --quiet ARGS…`.
pub(super) fn relocbench(args: &[&str]) -> Run {
    Run::from(Command::new(bin()).arg("--quiet").args(args).output().expect("binary runs"))
}

/// `relocbench --quiet ARGS…` under an address-space limit of 3 GB (`prlimit --as`), the limit
/// the real-dataset runs fit in. None when `prlimit` is not available. The software
/// adapter is forced: a GPU driver may reserve more address space than the limit by itself.
fn relocbench_limited(args: &[&str]) -> Option<Run> {
    let o = Command::new("prlimit")
        .arg("--as=3000000000")
        .arg(bin())
        .arg("--quiet")
        .args(args)
        .env("RELOCBENCH_ADAPTER", "cpu")
        .output();
    match o {
        Ok(o) => Some(Run::from(o)),
        Err(e) => {
            eprintln!("note: prlimit not available ({e}); memory-limit case skipped");
            None
        }
    }
}

pub(super) fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 temp path")
}

// ---------------------------------------------------------------------------------------------
// The generated datasets and per-test copies
// ---------------------------------------------------------------------------------------------

/// A fresh scratch root `<target>/tmp/<prefix>-<pid>` for this run; older runs' roots of the
/// same prefix are removed.
pub(super) fn fresh_root(prefix: &str) -> PathBuf {
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let mine = format!("{prefix}-{}", std::process::id());
    if let Ok(rd) = std::fs::read_dir(&tmp) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(&format!("{prefix}-")) && name != mine {
                std::fs::remove_dir_all(e.path()).ok();
            }
        }
    }
    let r = tmp.join(mine);
    std::fs::create_dir_all(&r).unwrap();
    r
}

/// This run's scratch root: `<target>/tmp/hostile-<pid>` (older runs' roots are removed).
fn root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| fresh_root("hostile"))
}

fn synth(out: &Path, seed: &str, extra: &[&str]) {
    let mut args = vec!["synth", "--out", s(out), "--size", "small", "--frames", "3", "--seed", seed];
    args.extend_from_slice(extra);
    let r = relocbench(&args);
    assert_eq!(r.code, Some(0), "synth failed:\n{}", r.stderr);
}

/// The full small dataset (train, val, test sequences of two scenes; 3 frames each).
fn base() -> &'static Path {
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    BASE.get_or_init(|| {
        let d = root().join("base");
        synth(&d, "5", &[]);
        d
    })
}

/// The same generator with `--splits val`: only the validation sequences written.
fn base_val_only() -> &'static Path {
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    BASE.get_or_init(|| {
        let d = root().join("base-val");
        synth(&d, "5", &["--splits", "val"]);
        d
    })
}

fn link_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let (src, dst) = (e.path(), to.join(e.file_name()));
        if e.file_type().unwrap().is_dir() {
            link_tree(&src, &dst);
        } else if std::fs::hard_link(&src, &dst).is_err() {
            std::fs::copy(&src, &dst).unwrap();
        }
    }
}

/// One test's folder: `data/` (a hard-linked copy of a generated dataset) and room for
/// predictions and outputs. Removed when the test ends.
struct Case {
    dir: PathBuf,
}

impl Case {
    fn new(name: &str) -> Case {
        Case::from(name, base())
    }

    fn from(name: &str, dataset: &Path) -> Case {
        let dir = root().join(name);
        std::fs::remove_dir_all(&dir).ok();
        link_tree(dataset, &dir.join("data"));
        Case { dir }
    }

    fn data(&self) -> PathBuf {
        self.dir.join("data")
    }

    /// A path inside the dataset.
    fn at(&self, rel: &str) -> PathBuf {
        self.data().join(rel)
    }

    fn read(&self, rel: &str) -> Vec<u8> {
        std::fs::read(self.at(rel)).unwrap()
    }

    fn read_text(&self, rel: &str) -> String {
        String::from_utf8(self.read(rel)).unwrap()
    }

    /// Replaces a dataset file (unlinks first: the shared original stays as it is).
    fn replace(&self, rel: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
        let p = self.at(rel);
        std::fs::remove_file(&p).ok();
        std::fs::write(&p, bytes).unwrap();
        p
    }

    fn remove(&self, rel: &str) {
        std::fs::remove_file(self.at(rel)).unwrap();
    }

    /// A file beside the dataset (predictions, stats).
    fn file(&self, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
        let p = self.dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    }

    fn out(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// `eval --data data --out OUT --predictions P…` + extra arguments.
    fn eval(&self, preds: &[&Path], out: &Path, extra: &[&str]) -> Run {
        let data = self.data();
        let mut args = vec!["eval", "--data", s(&data), "--out", s(out)];
        args.extend_from_slice(extra);
        args.push("--predictions");
        args.extend(preds.iter().map(|p| s(p)));
        relocbench(&args)
    }

    /// The ground truth of the val split as a prediction file (comment header included).
    fn perfect(&self) -> PathBuf {
        let text = self.read_text("GT_RIO10.txt");
        self.file("perfect.txt", text)
    }

    /// The val ground truth with every pose moved 1 m along x: every frame a DCRE failure.
    fn shifted(&self) -> PathBuf {
        let text = self.read_text("GT_RIO10.txt");
        let lines: String = pose_lines(&text)
            .map(|f| {
                let tx: f64 = f[5].parse().unwrap();
                format!("{} {} {} {} {} {} {} {}\n", f[0], f[1], f[2], f[3], f[4], tx + 1.0, f[6], f[7])
            })
            .collect();
        self.file("shifted.txt", lines)
    }

    fn stats(&self, out: &Path, extra: &[&str]) -> Run {
        let data = self.data();
        let mut args = vec!["stats", "--data", s(&data), "--split", "val", "--out", s(out)];
        args.extend_from_slice(extra);
        relocbench(&args)
    }
}

impl Drop for Case {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.dir).ok();
    }
}

/// The pose lines (8 fields, not comments) of a pose-list text.
fn pose_lines(text: &str) -> impl Iterator<Item = Vec<&str>> {
    text.lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split_whitespace().collect::<Vec<_>>())
        .filter(|f| f.len() == 8)
}

/// A method's `summary.json` field (`OUT/METHOD/summary.json`, `summary.FIELD`).
fn summary(out: &Path, method: &str, field: &str) -> f64 {
    let text = std::fs::read_to_string(out.join(method).join("summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["summary"][field].as_f64().unwrap_or_else(|| panic!("{field} in {text}"))
}

/// Files under `dir`, relative, sorted.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<PathBuf>) {
        let Ok(rd) = std::fs::read_dir(d) else { return };
        for e in rd.flatten() {
            let p = e.path();
            if e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
                walk(base, &p, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().to_path_buf());
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, dir, &mut v);
    v.sort();
    v
}

/// `(file, line number, line)` of every text output under `dir` holding a `nan` token (a word
/// `nan`, any case: `nan_predictions` is a key, not a value).
fn nan_tokens(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    for rel in files_under(dir) {
        let ext = rel.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !["txt", "json", "csv", "md", "svg"].contains(&ext) {
            continue;
        }
        let text = std::fs::read_to_string(dir.join(&rel)).unwrap_or_default();
        for (i, line) in text.lines().enumerate() {
            if line
                .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .any(|t| t.eq_ignore_ascii_case("nan"))
            {
                found.push(format!("{}:{}: {line}", rel.display(), i + 1));
            }
        }
    }
    found
}

// ---------------------------------------------------------------------------------------------
// Crafted images
// ---------------------------------------------------------------------------------------------

/// A valid 16-bit greyscale PNG of `w × h`, every pixel `value` (millimetres for depth).
fn png16(w: u32, h: u32, value: u16) -> Vec<u8> {
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Sixteen);
        let mut wr = enc.write_header().unwrap();
        let data: Vec<u8> = (0..w as usize * h as usize).flat_map(|_| value.to_be_bytes()).collect();
        wr.write_image_data(&data).unwrap();
    }
    bytes
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let mut body = kind.to_vec();
    body.extend_from_slice(data);
    out.extend_from_slice(&body);
    out.extend_from_slice(&crc32(&body).to_be_bytes());
}

/// A PNG of a few hundred bytes whose IHDR claims `w × h` (16-bit greyscale): a valid IHDR, one
/// IDAT with a stored zlib block of 256 zero bytes (the first scan line's start), IEND.
fn png_bomb(w: u32, h: u32) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[16, 0, 0, 0, 0]); // 16-bit, greyscale, deflate, adaptive, no interlace
    chunk(&mut out, b"IHDR", &ihdr);
    let raw = [0u8; 256];
    let mut z = vec![0x78, 0x01, 0x01]; // zlib header; final stored block
    z.extend_from_slice(&(raw.len() as u16).to_le_bytes());
    z.extend_from_slice(&(!(raw.len() as u16)).to_le_bytes());
    z.extend_from_slice(&raw);
    let (mut a, mut b) = (1u32, 0u32);
    for &x in &raw {
        a = (a + x as u32) % 65521;
        b = (b + a) % 65521;
    }
    z.extend_from_slice(&((b << 16) | a).to_be_bytes());
    chunk(&mut out, b"IDAT", &z);
    chunk(&mut out, b"IEND", &[]);
    out
}

// The val sequence whose files the tests break, and its first frame.
const VAL: &str = "seq01/seq01_02";
const DEPTH0: &str = "seq01/seq01_02/frame-000000.rendered.depth.png";
const INST0: &str = "seq01/seq01_02/frame-000000.instances.png";
const YAML: &str = "seq01/seq01_02/camera.yaml";

// ---------------------------------------------------------------------------------------------
// Case 1: `stats` on a depth PNG whose size differs from the intrinsics
// ---------------------------------------------------------------------------------------------

fn case01(name: &str, w: u32, h: u32) {
    let c = Case::new(name);
    let p = c.replace(DEPTH0, png16(w, h, 2000));
    let r = c.stats(&c.out("stats.txt"), &[]);
    r.assert_code(2, &format!("stats on a {w}×{h} depth PNG (intrinsics 540×960)"));
    r.assert_stderr(
        &[s(&p), &w.to_string(), &h.to_string(), "540", "960"],
        "stats names the file and both sizes",
    );
}

#[test]
fn case01_stats_refuses_depth_png_100x100() {
    case01("c01a", 100, 100);
}

#[test]
fn case01_stats_refuses_depth_png_960x540() {
    case01("c01b", 960, 540);
}

#[test]
fn case01_stats_refuses_depth_png_1x1() {
    case01("c01c", 1, 1);
}

// ---------------------------------------------------------------------------------------------
// Case 2: an image header claiming 50000 × 50000 (a few hundred bytes of file)
// ---------------------------------------------------------------------------------------------

/// Runs `args` under the 3 GB limit on an intact copy (must succeed: the limit is fair) and on a
/// copy with `rel` replaced by a 50000×50000 bomb: a clear error naming the file, never an abort.
fn case02(name: &str, rel: &str, args: impl Fn(&Case) -> Vec<String>) {
    let c = Case::new(name);
    let a = args(&c);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let Some(control) = relocbench_limited(&a) else { return };
    assert_eq!(
        control.code,
        Some(0),
        "the intact dataset must run under the 3 GB limit:\n{}",
        tail(&control.stderr)
    );
    let p = c.replace(rel, png_bomb(50_000, 50_000));
    std::fs::remove_dir_all(c.out("out")).ok();
    std::fs::remove_file(c.out("stats.txt")).ok();
    let r = relocbench_limited(&a).unwrap();
    r.assert_no_crash(&format!("{rel} claiming 50000×50000 under a 3 GB limit"));
    assert!(matches!(r.code, Some(0) | Some(2)), "exit {:?}:\n{}", r.code, tail(&r.stderr));
    r.assert_stderr(&[s(&p)], "the error names the file");
    let lower = r.stderr.to_lowercase();
    assert!(
        r.stderr.contains("50000") || lower.contains("limit") || lower.contains("too large"),
        "the error says what is wrong (the claimed size, or the bound it exceeds):\n{}",
        tail(&r.stderr)
    );
}

#[test]
fn case02_depth_png_bomb_is_refused_before_allocating() {
    case02("c02a", DEPTH0, |c| {
        let (p, d, o) = (c.perfect(), c.data(), c.out("out"));
        ["eval", "--data", s(&d), "--depth", "png", "--out", s(&o), "--predictions", s(&p)]
            .map(String::from)
            .to_vec()
    });
}

#[test]
fn case02_depth_png_bomb_is_refused_by_stats_before_allocating() {
    case02("c02d", DEPTH0, |c| {
        let (d, o) = (c.data(), c.out("stats.txt"));
        ["stats", "--data", s(&d), "--split", "val", "--out", s(&o)].map(String::from).to_vec()
    });
}

#[test]
fn case02_instances_png_bomb_is_refused_before_allocating() {
    // Every prediction fails, so Obj. reads the instance PNGs of sequences with moved objects.
    case02("c02b", INST0, |c| {
        let (p, d, o) = (c.shifted(), c.data(), c.out("out"));
        ["eval", "--data", s(&d), "--depth", "png", "--out", s(&o), "--predictions", s(&p)]
            .map(String::from)
            .to_vec()
    });
}

#[test]
fn case02_texture_png_bomb_is_refused_before_allocating() {
    case02("c02c", "seq01/seq01_02/mesh.refined_0.png", |c| {
        let (d, o) = (c.data(), c.out("out"));
        ["render", "--data", s(&d), "--seq", "seq01_02", "--frames", "0", "--out", s(&o)]
            .map(String::from)
            .to_vec()
    });
}

// ---------------------------------------------------------------------------------------------
// Case 3: camera.yaml sizes
// ---------------------------------------------------------------------------------------------

fn with_size(yaml: &str, w: &str, h: &str) -> String {
    yaml.lines()
        .map(|l| match l.trim_start() {
            t if t.starts_with("width:") => format!("  width: {w}\n"),
            t if t.starts_with("height:") => format!("  height: {h}\n"),
            _ => format!("{l}\n"),
        })
        .collect()
}

#[test]
fn case03_camera_yaml_width_1e10_is_refused() {
    let c = Case::new("c03a");
    let y = c.replace(YAML, with_size(&c.read_text(YAML), "1e10", "960"));
    let r = relocbench(&[
        "render",
        "--data",
        s(&c.data()),
        "--seq",
        "seq01_02",
        "--frames",
        "0",
        "--out",
        s(&c.out("v")),
    ]);
    r.assert_code(2, "render with camera.yaml width 1e10");
    r.assert_stderr(&[s(&y), "width"], "names camera.yaml and the key");
}

#[test]
fn case03_camera_yaml_20000x20000_is_refused_against_device_limits() {
    let c = Case::new("c03b");
    let args = |c: &Case| {
        ["render", "--data", s(&c.data()), "--seq", "seq01_02", "--frames", "0", "--out", s(&c.out("v"))]
            .map(String::from)
            .to_vec()
    };
    let a = args(&c);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let Some(control) = relocbench_limited(&a) else { return };
    assert_eq!(control.code, Some(0), "540×960 renders under the 3 GB limit:\n{}", tail(&control.stderr));
    let y = c.replace(YAML, with_size(&c.read_text(YAML), "20000", "20000"));
    // Under the memory limit a 20000×20000 render cannot hang for minutes: today it aborts.
    let r = relocbench_limited(&a).unwrap();
    r.assert_no_crash("render with camera.yaml 20000×20000");
    assert!(matches!(r.code, Some(1) | Some(2)), "exit {:?}:\n{}", r.code, tail(&r.stderr));
    r.assert_stderr(&[s(&y), "20000"], "names camera.yaml and the size it refuses");
}

// ---------------------------------------------------------------------------------------------
// Case 4: focal lengths 0, NaN, 1e-300 (one validation for every source of intrinsics)
// ---------------------------------------------------------------------------------------------

fn with_fx(yaml: &str, fx: &str) -> String {
    yaml.lines()
        .map(|l| match l.trim_start().strip_prefix("model: [") {
            Some(rest) => {
                let tail = rest.split_once(',').expect("model: [fx, fy, cx, cy]").1;
                format!("  model: [{fx},{tail}\n")
            }
            None => format!("{l}\n"),
        })
        .collect()
}

fn case04_yaml(name: &str, fx: &str, stats: bool) {
    let c = Case::new(name);
    c.remove("intrinsics.txt"); // camera.yaml is then the only source of intrinsics
    let y = c.replace(YAML, with_fx(&c.read_text(YAML), fx));
    let r = if stats {
        c.stats(&c.out("stats.txt"), &[])
    } else {
        let p = c.perfect();
        c.eval(&[&p], &c.out("out"), &[])
    };
    r.assert_code(2, &format!("camera.yaml fx = {fx}"));
    r.assert_stderr(&[s(&y)], "names camera.yaml");
    assert!(r.stderr.contains("fx") || r.stderr.contains("focal"), "says what is wrong:\n{}", r.stderr);
}

#[test]
fn case04_camera_yaml_fx_zero_is_refused_by_eval() {
    case04_yaml("c04a", "0", false);
}

#[test]
fn case04_camera_yaml_fx_nan_is_refused_by_eval() {
    case04_yaml("c04b", "NaN", false);
}

#[test]
fn case04_camera_yaml_fx_zero_is_refused_by_stats() {
    case04_yaml("c04c", "0", true);
}

#[test]
fn case04_intrinsics_txt_fx_1e_300_is_refused() {
    let c = Case::new("c04d");
    let text = c.read_text("intrinsics.txt");
    let (n, line) =
        text.lines().enumerate().find(|(_, l)| l.starts_with("seq01_02 ")).expect("seq01_02 line");
    let mut f: Vec<&str> = line.split_whitespace().collect();
    f[1] = "1e-300";
    let bad = f.join(" ");
    let new: String =
        text.lines().map(|l| if l == line { format!("{bad}\n") } else { format!("{l}\n") }).collect();
    let k = c.replace("intrinsics.txt", new);
    let p = c.perfect();
    let r = c.eval(&[&p], &c.out("out"), &[]);
    r.assert_code(2, "intrinsics.txt fx = 1e-300");
    r.assert_stderr(&[&format!("{}:{}", k.display(), n + 1)], "names intrinsics.txt and the line");
}

// ---------------------------------------------------------------------------------------------
// Case 5: pose.txt not rigid, or malformed (test sequence seq01_03: its ground truth is pose.txt)
// ---------------------------------------------------------------------------------------------

const TEST_SEQ: &str = "seq01/seq01_03";
const POSE0: &str = "seq01/seq01_03/frame-000000.pose.txt";

/// The poses of seq01_03's pose.txt files as a prediction file (exact: a perfect method).
fn pose_txt_predictions(c: &Case) -> PathBuf {
    let mut lines = String::new();
    let mut frames: Vec<String> = std::fs::read_dir(c.at(TEST_SEQ))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".pose.txt"))
        .collect();
    frames.sort();
    for f in frames {
        let text = c.read_text(&format!("{TEST_SEQ}/{f}"));
        let v: Vec<f64> = text.split_whitespace().map(|t| t.parse().unwrap()).collect();
        assert_eq!(v.len(), 16);
        let m = glam::DMat3::from_cols_array(&[v[0], v[4], v[8], v[1], v[5], v[9], v[2], v[6], v[10]]);
        let q = glam::DQuat::from_mat3(&m).normalize();
        let id = f.trim_end_matches(".pose.txt");
        lines.push_str(&format!(
            "seq01_03/{id} {} {} {} {} {} {} {}\n",
            q.w, q.x, q.y, q.z, v[3], v[7], v[11]
        ));
    }
    c.file("from_pose_txt.txt", lines)
}

#[test]
fn case05_control_pose_txt_predictions_score_perfect() {
    let c = Case::new("c05o");
    let p = pose_txt_predictions(&c);
    let out = c.out("out");
    let r = c.eval(&[&p], &out, &["--split", "seq01_03"]);
    r.assert_code(0, "the intact test sequence");
    assert_eq!(summary(&out, "from_pose_txt", "e_f_015"), 1.0, "{}", r.stderr);
    assert_eq!(summary(&out, "from_pose_txt", "na"), 0.0);
}

fn case05(name: &str, edit: impl Fn(&str) -> String, want_line: bool) {
    let c = Case::new(name);
    let preds = pose_txt_predictions(&c);
    let bad = c.replace(POSE0, edit(&c.read_text(POSE0)));
    let out = c.out("out");
    let r = c.eval(&[&preds], &out, &["--split", "seq01_03"]);
    assert!(
        !r.stderr.contains("not a ground-truth frame"),
        "the prediction is blamed for the bad pose.txt:\n{}",
        r.stderr
    );
    r.assert_code(2, "a bad pose.txt");
    r.assert_stderr(&[s(&bad)], "names the pose.txt");
    if want_line {
        r.assert_stderr(&[&format!("{}:2", bad.display())], "names the line");
    }
}

fn edit_line(text: &str, n: usize, f: impl Fn(&str) -> String) -> String {
    text.lines().enumerate().map(|(i, l)| if i + 1 == n { f(l) + "\n" } else { format!("{l}\n") }).collect()
}

#[test]
fn case05_pose_txt_bottom_row_0002_is_refused() {
    case05("c05a", |t| edit_line(t, 4, |_| "0 0 0 2".into()), false);
}

#[test]
fn case05_pose_txt_rotation_not_orthonormal_is_refused() {
    // The first row's rotation part scaled by 1.2.
    let scale = |l: &str| {
        let v: Vec<f64> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
        format!("{} {} {} {}", v[0] * 1.2, v[1] * 1.2, v[2] * 1.2, v[3])
    };
    case05("c05b", move |t| edit_line(t, 1, scale), false);
}

#[test]
fn case05_pose_txt_with_3_rows_is_refused() {
    case05("c05c", |t| t.lines().take(3).map(|l| format!("{l}\n")).collect(), false);
}

#[test]
fn case05_pose_txt_with_nan_is_refused_with_line() {
    case05("c05d", |t| edit_line(t, 2, |l| l.replacen(l.split_whitespace().next().unwrap(), "NaN", 1)), true);
}

#[test]
fn case05_pose_txt_with_text_is_refused_with_line() {
    case05("c05e", |t| edit_line(t, 2, |l| l.replacen(l.split_whitespace().next().unwrap(), "abc", 1)), true);
}

// ---------------------------------------------------------------------------------------------
// Case 6: GT_RIO10.txt duplicates and non-unit quaternions
// ---------------------------------------------------------------------------------------------

#[test]
fn case06_gt_duplicate_frame_with_another_pose_is_refused() {
    let c = Case::new("c06a");
    let text = c.read_text("GT_RIO10.txt");
    let first = pose_lines(&text).next().unwrap()[0].to_string();
    let n = text.lines().count() + 1;
    let gt = c.replace("GT_RIO10.txt", format!("{text}{first} 1 0 0 0 0 0 0\n"));
    let p = c.file("p.txt", &text);
    let r = c.eval(&[&p], &c.out("out"), &[]);
    r.assert_code(2, "GT_RIO10.txt with a duplicate frame");
    r.assert_stderr(&[&format!("{}:{n}", gt.display()), &first], "names the file, the line and the frame");
}

#[test]
fn case06_gt_non_unit_quaternion_is_refused() {
    let c = Case::new("c06b");
    let text = c.read_text("GT_RIO10.txt");
    let (n, line) = text.lines().enumerate().find(|(_, l)| !l.starts_with('#')).unwrap();
    let f: Vec<&str> = line.split_whitespace().collect();
    let w: f64 = f[1].parse().unwrap();
    let bad = format!("{} {} {}", f[0], 2.0 * w, f[2..].join(" "));
    let gt = c.replace("GT_RIO10.txt", edit_line(&text, n + 1, |_| bad.clone()));
    let p = c.file("p.txt", &text);
    let r = c.eval(&[&p], &c.out("out"), &[]);
    r.assert_code(2, "GT_RIO10.txt with a non-unit quaternion");
    r.assert_stderr(&[&format!("{}:{}", gt.display(), n + 1)], "names the file and the line");
}

// ---------------------------------------------------------------------------------------------
// Case 7: a UTF-8 byte-order mark at the start of a prediction file
// ---------------------------------------------------------------------------------------------

fn case07(name: &str, with_comment: bool) {
    let c = Case::new(name);
    let text = c.read_text("GT_RIO10.txt");
    let body: String = if with_comment {
        text.clone()
    } else {
        text.lines().filter(|l| !l.starts_with('#')).map(|l| format!("{l}\n")).collect()
    };
    assert_eq!(body.starts_with('#'), with_comment);
    let p = c.file("bom.txt", format!("\u{feff}{body}"));
    let out = c.out("out");
    let r = c.eval(&[&p], &out, &[]);
    r.assert_code(0, "a perfect prediction file starting with a BOM");
    assert!(!r.stderr.contains('\u{feff}'), "an invisible BOM in a message:\n{}", r.stderr);
    assert_eq!(summary(&out, "bom", "na"), 0.0, "the first prediction was dropped:\n{}", r.stderr);
    assert_eq!(summary(&out, "bom", "e_f_015"), 1.0, "{}", r.stderr);
}

#[test]
fn case07_bom_before_first_prediction_keeps_it() {
    case07("c07a", false);
}

#[test]
fn case07_bom_before_comment_line_keeps_it_a_comment() {
    case07("c07b", true);
}

// ---------------------------------------------------------------------------------------------
// Case 8: labels.ply without objectId, or with another vertex count: the warning reaches stderr
// ---------------------------------------------------------------------------------------------

/// The `(x, y, z, objectId)` of a binary little-endian labels.ply as synth writes it.
fn ply_vertices(bytes: &[u8]) -> Vec<([f32; 3], u16)> {
    let end = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    assert!(header.contains("binary_little_endian"), "{header}");
    let n: usize =
        header.lines().find_map(|l| l.strip_prefix("element vertex ")).unwrap().trim().parse().unwrap();
    // The vertex properties in order, with their sizes.
    let mut props = Vec::new();
    let mut in_vertex = false;
    for l in header.lines() {
        if l.starts_with("element ") {
            in_vertex = l.starts_with("element vertex");
        } else if in_vertex && l.starts_with("property ") {
            let f: Vec<&str> = l.split_whitespace().collect();
            let size = match f[1] {
                "float" | "float32" | "int" | "uint" | "int32" | "uint32" => 4,
                "double" => 8,
                "ushort" | "short" | "uint16" | "int16" => 2,
                "uchar" | "char" | "uint8" | "int8" => 1,
                t => panic!("property type {t}"),
            };
            props.push((f[2].to_string(), size));
        }
    }
    let stride: usize = props.iter().map(|p| p.1).sum();
    let off = |name: &str| props.iter().take_while(|p| p.0 != name).map(|p| p.1).sum::<usize>();
    let (ox, oid) = (off("x"), off("objectId"));
    (0..n)
        .map(|i| {
            let r = &bytes[end + i * stride..end + (i + 1) * stride];
            let f = |o: usize| f32::from_le_bytes(r[o..o + 4].try_into().unwrap());
            ([f(ox), f(ox + 4), f(ox + 8)], u16::from_le_bytes([r[oid], r[oid + 1]]))
        })
        .collect()
}

#[test]
fn case08_labels_ply_without_object_id_warns() {
    let c = Case::new("c08a");
    let rel = format!("{VAL}/labels.ply");
    let bytes = c.read(&rel);
    let needle = b"property ushort objectId\n";
    let at = bytes.windows(needle.len()).position(|w| w == needle).expect("objectId property");
    let mut renamed = bytes.clone();
    renamed[at..at + needle.len()].copy_from_slice(b"property ushort objectJd\n"); // same layout
    let ply = c.replace(&rel, renamed);
    let p = c.shifted(); // every frame fails: Obj. needs the rendered instance ids
    let r = c.eval(&[&p], &c.out("out"), &["--depth", "render"]);
    r.assert_no_crash("labels.ply without objectId");
    r.assert_stderr(&[s(&ply), "objectId"], "the missing objectId reaches the user");
}

#[test]
fn case08_labels_ply_nearest_vertex_fallback_warns() {
    let c = Case::new("c08b");
    let rel = format!("{VAL}/labels.ply");
    let mut v = ply_vertices(&c.read(&rel));
    v.pop(); // one vertex fewer than the OBJ: labels joined by nearest vertex
    let mut text = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property ushort objectId\nend_header\n",
        v.len()
    );
    for (p, id) in &v {
        text.push_str(&format!("{} {} {} {id}\n", p[0], p[1], p[2]));
    }
    let ply = c.replace(&rel, text);
    let p = c.shifted();
    let r = c.eval(&[&p], &c.out("out"), &["--depth", "render"]);
    r.assert_code(0, "labels.ply with another vertex count");
    r.assert_stderr(&[s(&ply), "nearest"], "the nearest-vertex warning reaches the user");
}

// ---------------------------------------------------------------------------------------------
// Case 9: wrong types and singular transforms in 3RScan.json
// ---------------------------------------------------------------------------------------------

fn case09(name: &str, edit: impl Fn(&mut serde_json::Value)) {
    let c = Case::new(name);
    let mut v: serde_json::Value = serde_json::from_str(&c.read_text("3RScan.json")).unwrap();
    let scan = v[0]["scans"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|s| s["reference"] == "seq01_02")
        .expect("seq01_02 in 3RScan.json");
    edit(scan);
    let j = c.replace("3RScan.json", serde_json::to_string_pretty(&v).unwrap());
    let p = c.shifted(); // every frame fails: Obj. uses the rigid motions
    let r = c.eval(&[&p], &c.out("out"), &[]);
    r.assert_no_crash("a bad 3RScan.json");
    let warned = r.stderr.lines().any(|l| l.starts_with("warning") && l.contains(s(&j)));
    assert!(
        (r.code == Some(2) && r.stderr.contains(s(&j))) || (r.code == Some(0) && warned),
        "a bad 3RScan.json must be an error or a warning naming it (exit {:?}):\n{}",
        r.code,
        tail(&r.stderr)
    );
}

#[test]
fn case09_3rscan_rigid_a_number() {
    case09("c09a", |s| s["rigid"] = serde_json::json!(5));
}

#[test]
fn case09_3rscan_rigid_an_object() {
    case09("c09b", |s| s["rigid"] = serde_json::json!({"instance_reference": 10}));
}

#[test]
fn case09_3rscan_removed_a_string() {
    case09("c09c", |s| s["removed"] = serde_json::json!("22"));
}

#[test]
fn case09_3rscan_singular_rigid_transform() {
    case09("c09d", |s| s["rigid"][0]["transform"] = serde_json::Value::from(vec![0.0f64; 16]));
}

// ---------------------------------------------------------------------------------------------
// Case 10: broken model under --depth render; all-zero depth; a translation of 1e308
// ---------------------------------------------------------------------------------------------

#[test]
fn case10_render_depth_with_broken_model_fails() {
    let c = Case::new("c10a");
    let rel = format!("{VAL}/mesh.obj");
    let mut obj = c.read(&rel);
    obj.truncate(obj.len() / 2);
    obj.extend_from_slice(b"\nf 1/");
    let m = c.replace(&rel, obj);
    let p = c.perfect();
    let r = c.eval(&[&p], &c.out("out"), &["--depth", "render"]);
    r.assert_code(2, "eval --depth render with a broken mesh.obj (half the frames cannot be scored)");
    r.assert_stderr(&[s(&m)], "names the model");
}

#[test]
fn case10_all_zero_depth_gives_no_nan_in_stats() {
    let c = Case::new("c10b");
    let d = c.replace(DEPTH0, png16(540, 960, 0));
    let out = c.out("st");
    std::fs::create_dir_all(&out).unwrap();
    let r = c.stats(&out.join("stats.txt"), &[]);
    r.assert_no_crash("stats on an all-zero depth PNG");
    if r.code == Some(0) {
        let nan = nan_tokens(&out);
        assert!(nan.is_empty(), "nan in stats.txt:\n{}", nan.join("\n"));
        r.assert_stderr(&[s(&d)], "a frame without valid depth is warned about");
    } else {
        r.assert_code(2, "stats on an all-zero depth PNG");
        r.assert_stderr(&[s(&d)], "names the depth file");
    }
}

#[test]
fn case10_translation_1e308_gives_no_nan_in_outputs() {
    let c = Case::new("c10c");
    let text = c.read_text("GT_RIO10.txt");
    let (n, line) = text.lines().enumerate().find(|(_, l)| !l.starts_with('#')).unwrap();
    let mut f: Vec<&str> = line.split_whitespace().collect();
    f[5] = "1e308";
    let bad = f.join(" ");
    let p = c.file("huge.txt", edit_line(&text, n + 1, |_| bad.clone()));
    let out = c.out("out");
    let r = c.eval(&[&p], &out, &[]);
    r.assert_code(0, "a prediction 1e308 m away");
    let nan = nan_tokens(&out);
    assert!(nan.is_empty(), "nan in the outputs:\n{}", nan.join("\n"));
    let frames = pose_lines(&text).count() as f64;
    assert_eq!(summary(&out, "huge", "e_f_015"), (frames - 1.0) / frames, "that frame is a failure");
}

// ---------------------------------------------------------------------------------------------
// Case 11: method names from file stems stay inside --out and never collide
// ---------------------------------------------------------------------------------------------

fn case11(name: &str, file: &str) {
    let c = Case::new(name);
    let gt = c.read_text("GT_RIO10.txt");
    let bad = c.file(file, &gt);
    let other = c.file("other.txt", &gt);
    let out = c.out("out");
    let before: Vec<PathBuf> = files_under(&c.dir);
    let r = c.eval(&[&other, &bad], &out, &[]);
    r.assert_no_crash(&format!("a prediction file named `{file}`"));
    let outside: Vec<PathBuf> =
        files_under(&c.dir).into_iter().filter(|p| !p.starts_with("out") && !before.contains(p)).collect();
    assert!(outside.is_empty(), "`{file}` wrote outside --out: {outside:?}");
    match r.code {
        Some(2) => r.assert_stderr(&[file], "the refusal names the file"),
        Some(0) => {
            // Accepted: the report's files are its own, one folder per method, and a method
            // whose folder is not its file stem was renamed, which stderr must say.
            let files = files_under(&out);
            let count =
                |leaf: &str| files.iter().filter(|p| p.file_name().is_some_and(|n| n == leaf)).count();
            assert_eq!(count("errors.txt"), 2, "{files:?}");
            assert_eq!(count("summary.json"), 3, "two methods' and the report's: {files:?}");
            let stem = file.strip_suffix(".txt").unwrap();
            let folder = files
                .iter()
                .filter(|p| p.file_name().is_some_and(|n| n == "errors.txt"))
                .map(|p| p.parent().unwrap().to_string_lossy().into_owned())
                .find(|d| d != "other")
                .expect("the method's errors.txt");
            if folder != stem {
                r.assert_stderr(&[file], &format!("`{file}` was renamed to `{folder}`: stderr says so"));
            }
            for f in ["summary.md", "summary.csv", "summary.json", "cumulative.png", "cumulative.svg"] {
                assert!(out.join(f).is_file(), "{f} is not the report's file: {files:?}");
            }
            let top: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
            assert_eq!(top["methods"].as_array().map(Vec::len), Some(2), "summary.json is the report's");
        }
        other => panic!("`{file}`: exit {other:?}:\n{}", tail(&r.stderr)),
    }
}

#[test]
fn case11_stem_dotdot_from_triple_dot_txt() {
    case11("c11a", "...txt");
}

#[test]
fn case11_stem_dot_from_double_dot_txt() {
    case11("c11b", "..txt");
}

#[test]
fn case11_stem_summary() {
    case11("c11c", "summary.txt");
}

#[test]
fn case11_stem_cumulative() {
    case11("c11d", "cumulative.txt");
}

#[test]
fn case11_stem_summary_md() {
    case11("c11e", "summary.md.txt");
}

#[test]
fn case11_stem_cumulative_png() {
    case11("c11f", "cumulative.png.txt");
}

// ---------------------------------------------------------------------------------------------
// Case 12: atomic writes on a full disk; truncated stats.txt and prediction files are refused
// ---------------------------------------------------------------------------------------------

/// A tmpfs of `kib` KiB mounted at `dir`, unmounted on drop. None (and a printed note) where
/// mounting is not permitted.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, kib: u32) -> Option<Tmpfs> {
        std::fs::create_dir_all(dir).unwrap();
        let o = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs", s(dir)])
            .output();
        match o {
            Ok(o) if o.status.success() => Some(Tmpfs(dir.to_path_buf())),
            Ok(o) => {
                eprintln!(
                    "note: cannot mount a tmpfs ({}); full-disk case skipped",
                    String::from_utf8_lossy(&o.stderr).trim()
                );
                None
            }
            Err(e) => {
                eprintln!("note: no mount command ({e}); full-disk case skipped");
                None
            }
        }
    }

    /// Writes a filler file leaving about `free` bytes (all of it when 0: until the disk is full).
    fn fill(&self, kib: u32, free: u64) {
        use std::io::Write;
        let mut f = std::fs::File::create(self.0.join("filler")).unwrap();
        let mut left = (kib as u64 * 1024).saturating_sub(free);
        let block = [0xa5u8; 4096];
        while free == 0 || left > 0 {
            let n = if free == 0 { 4096 } else { left.min(4096) as usize };
            if f.write_all(&block[..n]).and_then(|_| f.flush()).is_err() {
                break;
            }
            left = left.saturating_sub(n as u64);
        }
        f.sync_all().ok();
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        Command::new("umount").arg(&self.0).status().ok();
    }
}

/// What is wrong with `out` after a failed run: every file left must be complete (byte-identical
/// to the same file of a run that had room), and no other file may be left.
/// A folder's ownership files (`.relocbench.lock`, `.relocbench-manifest`, whole by construction)
/// are relocbench's own and not outputs.
fn partial_files(out: &Path, reference: Option<&Path>) -> Vec<String> {
    let mut wrong = Vec::new();
    let own =
        |p: &PathBuf| [".relocbench.lock", ".relocbench-manifest"].contains(&p.to_string_lossy().as_ref());
    for rel in files_under(out).into_iter().filter(|p| !own(p)) {
        let got = std::fs::read(out.join(&rel)).unwrap();
        match reference.map(|r| std::fs::read(r.join(&rel))) {
            Some(Ok(want)) if got == want => {}
            Some(Ok(want)) => wrong.push(format!(
                "partial file {} left ({} of {} bytes)",
                rel.display(),
                got.len(),
                want.len()
            )),
            _ => wrong.push(format!("{} left behind ({} bytes)", rel.display(), got.len())),
        }
    }
    wrong
}

/// A full-disk run: no crash, no partial file, and exit code 1 (an output error); all that is
/// wrong is reported together.
fn assert_full_disk(r: &Run, mut wrong: Vec<String>, what: &str) {
    r.assert_no_crash(what);
    if r.code != Some(1) {
        wrong.push(format!("exit code {:?}, not 1 (an output error)", r.code));
    }
    assert!(wrong.is_empty(), "{what}:\n  {}\nstderr:\n{}", wrong.join("\n  "), tail(&r.stderr));
}

#[test]
fn case12_eval_on_a_full_disk_leaves_no_partial_file() {
    let c = Case::new("c12a");
    let p = c.perfect();
    let reference = c.out("reference");
    c.eval(&[&p], &reference, &[]).assert_code(0, "eval with room");
    let total: u64 =
        files_under(&reference).iter().map(|f| std::fs::metadata(reference.join(f)).unwrap().len()).sum();
    let Some(fs) = Tmpfs::mount(&c.out("disk"), 512) else { return };
    fs.fill(512, total / 2); // room for about half of the outputs
    let out = c.out("disk/out");
    let r = c.eval(&[&p], &out, &[]);
    assert_full_disk(&r, partial_files(&out, Some(&reference)), "eval on a full disk");
}

#[test]
fn case12_stats_on_a_full_disk_leaves_no_partial_file() {
    let c = Case::new("c12b");
    let Some(fs) = Tmpfs::mount(&c.out("disk"), 64) else { return };
    fs.fill(64, 0);
    let out = c.out("disk/stats.txt");
    let r = c.stats(&out, &[]);
    std::fs::remove_file(c.out("disk/filler")).unwrap();
    assert_full_disk(&r, partial_files(&c.out("disk"), None), "stats on a full disk");
}

#[test]
fn case12_sequence_on_a_full_disk_leaves_no_partial_file() {
    let c = Case::new("c12c");
    let p = c.perfect();
    let Some(fs) = Tmpfs::mount(&c.out("disk"), 64) else { return };
    fs.fill(64, 0);
    let out = c.out("disk/seq.txt");
    let r = relocbench(&[
        "sequence",
        "--data",
        s(&c.data()),
        "--predictions",
        s(&p),
        "--window",
        "10",
        "--out",
        s(&out),
    ]);
    std::fs::remove_file(c.out("disk/filler")).unwrap();
    assert_full_disk(&r, partial_files(&c.out("disk"), None), "sequence on a full disk");
}

/// `stats.txt` of the val split of [`base`], computed once.
fn base_stats() -> &'static Path {
    static STATS: OnceLock<PathBuf> = OnceLock::new();
    STATS.get_or_init(|| {
        let out = root().join("base-stats.txt");
        relocbench(&["stats", "--data", s(base()), "--split", "val", "--out", s(&out)])
            .assert_code(0, "stats");
        out
    })
}

/// `eval --stats` with the shared stats file cut by `cut`: the released format has no row count,
/// so a cut file is read, and what it lacks is reported: a warning names the stats file and the
/// evaluated frames without a row (and `want`), and Table 7 counts only the frames with a row.
/// Control: the whole file gives no such warning and counts every frame.
fn case12_truncated_stats(name: &str, cut: impl Fn(&str) -> String, want: &str) {
    let c = Case::new(name);
    let full = base_stats();
    let text = std::fs::read_to_string(full).unwrap();
    let p = c.perfect();
    let control = c.eval(&[&p], &c.out("control"), &["--stats", s(full)]);
    control.assert_code(0, "eval --stats, the whole file");
    assert!(!control.stderr.contains("have no row"), "control: {}", control.stderr);
    let rows = text.lines().count() - 1;
    assert_eq!(filters_frames(&c.out("control")), rows);
    let cut_text = cut(&text);
    assert!(cut_text.len() < text.len());
    let st = c.file("stats.txt", cut_text);
    let r = c.eval(&[&p], &c.out("out"), &["--stats", s(&st)]);
    r.assert_code(0, "eval --stats with a cut stats.txt");
    r.assert_stderr(
        &[s(&st), "evaluated frames have no row", want],
        "names the stats file and what it lacks",
    );
    assert!(filters_frames(&c.out("out")) < rows, "Table 7 counts frames without a row");
}

/// The frame count of Table 7's "no filter" row (`OUT/filters.csv`).
fn filters_frames(out: &Path) -> usize {
    let csv = std::fs::read_to_string(out.join("filters.csv")).unwrap();
    let row = csv.lines().find(|l| l.starts_with("1,no filter,")).expect("no filter row");
    row.split(',').nth(2).unwrap().parse().unwrap()
}

#[test]
fn case12_eval_reports_stats_txt_cut_at_a_line_end() {
    // Header and the first half of the rows: complete-looking.
    case12_truncated_stats(
        "c12d",
        |t| {
            let lines: Vec<&str> = t.lines().collect();
            lines[..1 + (lines.len() - 1) / 2].iter().map(|l| format!("{l}\n")).collect()
        },
        "use the",
    );
}

#[test]
fn case12_eval_reports_stats_txt_cut_mid_number() {
    // Cut in the middle of the last number of a middle row (what a full disk leaves).
    case12_truncated_stats(
        "c12e",
        |t| {
            let lines: Vec<&str> = t.lines().collect();
            let keep = 1 + (lines.len() - 1) / 2;
            let mut s: String = lines[..keep].iter().map(|l| format!("{l}\n")).collect();
            let last = lines[keep];
            s.push_str(&last[..last.len() - 4]);
            s
        },
        "no line break: the file may be cut",
    );
}

#[test]
fn case12_eval_refuses_truncated_sequence_output() {
    let c = Case::new("c12f");
    let p = c.perfect();
    let seq = c.out("seq.txt");
    relocbench(&[
        "sequence",
        "--data",
        s(&c.data()),
        "--predictions",
        s(&p),
        "--window",
        "10",
        "--out",
        s(&seq),
    ])
    .assert_code(0, "sequence");
    let text = std::fs::read_to_string(&seq).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let cut: String = lines[..lines.len() - 2].iter().map(|l| format!("{l}\n")).collect();
    let t = c.file("seq_cut.txt", cut);
    let r = c.eval(&[&t], &c.out("out"), &[]);
    r.assert_code(2, "eval of a prediction file written by relocbench and cut at a line end");
    r.assert_stderr(&[s(&t)], "names the file");
}

// ---------------------------------------------------------------------------------------------
// Case 13: exit code 1 for output errors, and outputs checked before the work
// ---------------------------------------------------------------------------------------------

#[test]
fn case13_stats_out_existing_dir_exit_1() {
    let c = Case::new("c13a");
    let out = c.out("a-folder");
    std::fs::create_dir_all(&out).unwrap();
    let t = Instant::now();
    let r = c.stats(&out, &[]);
    eprintln!("stats --out EXISTING_DIR failed after {:.2} s", t.elapsed().as_secs_f64());
    r.assert_code(1, "stats --out EXISTING_DIR");
    r.assert_stderr(&[s(&out)], "names the output");
    assert!(r.stderr.to_lowercase().contains("directory"), "says it is a directory:\n{}", r.stderr);
}

#[test]
fn case13_stats_checks_out_before_reading_any_frame() {
    // A depth PNG that is not a PNG: computing would fail on it. A run that checks --out first
    // reports the output error and never reaches the frame.
    let c = Case::new("c13b");
    c.replace(DEPTH0, b"not a png");
    let out = c.out("a-folder");
    std::fs::create_dir_all(&out).unwrap();
    let r = c.stats(&out, &[]);
    r.assert_code(1, "stats --out EXISTING_DIR on a dataset with a bad frame");
    r.assert_stderr(&[s(&out)], "the output error comes first");
}

#[test]
fn case13_eval_out_is_a_file_exit_1() {
    let c = Case::new("c13c");
    let p = c.perfect();
    let out = c.file("a-file", "x");
    let r = c.eval(&[&p], &out, &[]);
    r.assert_code(1, "eval --out A_FILE");
    r.assert_stderr(&[s(&out)], "names the output");
}

#[test]
fn case13_sequence_out_existing_dir_exit_1() {
    let c = Case::new("c13d");
    let p = c.perfect();
    let out = c.out("a-folder");
    std::fs::create_dir_all(&out).unwrap();
    let r = relocbench(&[
        "sequence",
        "--data",
        s(&c.data()),
        "--predictions",
        s(&p),
        "--window",
        "10",
        "--out",
        s(&out),
    ]);
    r.assert_code(1, "sequence --out EXISTING_DIR");
    r.assert_stderr(&[s(&out)], "names the output");
}

#[test]
fn case13_synth_out_is_a_file_exit_1() {
    let dir = root().join("c13e");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("a-file");
    std::fs::write(&out, "x").unwrap();
    let r = relocbench(&["synth", "--out", s(&out), "--size", "small", "--frames", "2"]);
    std::fs::remove_dir_all(&dir).ok();
    r.assert_code(1, "synth --out A_FILE");
    r.assert_stderr(&[s(&out)], "names the output");
}

#[test]
fn case13_render_out_is_a_file_exit_1() {
    let c = Case::new("c13f");
    let out = c.file("a-file", "x");
    let r = relocbench(&[
        "render",
        "--data",
        s(&c.data()),
        "--seq",
        "seq01_02",
        "--frames",
        "0",
        "--out",
        s(&out),
    ]);
    r.assert_code(1, "render --out A_FILE");
    r.assert_stderr(&[s(&out)], "names the output");
}

// ---------------------------------------------------------------------------------------------
// Case 14: camera.yaml keys inside comments
// ---------------------------------------------------------------------------------------------

#[test]
fn case14_commented_width_in_camera_yaml_is_ignored() {
    let c = Case::new("c14");
    c.remove("intrinsics.txt"); // camera.yaml is the only source
    let yaml = c.read_text(YAML);
    let commented: String = yaml
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("width:") {
                format!("  # width: 7\n{l}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    assert!(commented.contains("# width: 7"));
    c.replace(YAML, commented);
    let p = c.perfect();
    let out = c.out("out");
    let r = c.eval(&[&p], &out, &[]);
    r.assert_code(0, "camera.yaml with `# width: 7`");
    assert!(!r.stderr.contains("7×960"), "the comment set the width:\n{}", r.stderr);
    assert_eq!(summary(&out, "perfect", "e_f_015"), 1.0, "{}", r.stderr);
}

// ---------------------------------------------------------------------------------------------
// Case 15: warnings about sequences the run does not need
// ---------------------------------------------------------------------------------------------

/// The sequences of `metadata.json`, by split.
fn sequences_by_split(data: &Path) -> BTreeMap<&'static str, Vec<String>> {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("metadata.json")).unwrap()).unwrap();
    let mut m: BTreeMap<&'static str, Vec<String>> = BTreeMap::new();
    for scene in v.as_array().unwrap() {
        for split in ["train", "val", "test"] {
            match &scene[split] {
                serde_json::Value::String(s) => m.entry(split).or_default().push(s.clone()),
                serde_json::Value::Array(a) => {
                    m.entry(split).or_default().extend(a.iter().map(|s| s.as_str().unwrap().to_string()))
                }
                _ => {}
            }
        }
    }
    m
}

#[test]
fn case15_val_only_dataset_summarises_unneeded_sequences_in_one_line() {
    let c = Case::from("c15a", base_val_only());
    let p = c.perfect();
    let out = c.out("out");
    let r = c.eval(&[&p], &out, &[]);
    r.assert_code(0, "eval --split val of a `synth --splits val` dataset");
    let by = sequences_by_split(&c.data());
    let unneeded: Vec<&String> = by["train"].iter().chain(&by["test"]).collect();
    assert!(!unneeded.is_empty());
    let lines: Vec<&str> =
        r.stderr.lines().filter(|l| unneeded.iter().any(|s| l.contains(s.as_str()))).collect();
    assert!(
        lines.len() <= 1,
        "{} lines about sequences the run does not need:\n{}",
        lines.len(),
        lines.join("\n")
    );
    assert_eq!(summary(&out, "perfect", "e_f_015"), 1.0);
}

#[test]
fn case15_a_missing_val_sequence_is_still_named() {
    let c = Case::new("c15b");
    let by = sequences_by_split(&c.data());
    let gone = by["val"].last().unwrap().clone();
    let scene = &gone[..5];
    std::fs::remove_dir_all(c.at(&format!("{scene}/{gone}"))).unwrap();
    let p = c.perfect();
    let r = c.eval(&[&p], &c.out("out"), &[]);
    r.assert_no_crash("eval with a val sequence missing");
    r.assert_stderr(&[&gone], "the missing val sequence is named");
}

// ---------------------------------------------------------------------------------------------
// Terminal escapes and huge quotes in messages
// ---------------------------------------------------------------------------------------------

/// A terminal title change, a BEL and a screen clear: what a hostile name would send to a terminal.
const TERMINAL_ESCAPE: &str = "\u{1b}]0;PWNED\u{7}\u{1b}[2J";

/// A prediction file whose name holds [`TERMINAL_ESCAPE`] (the method name is its stem), with one
/// unknown frame so that a warning quotes it: stdout (Table 3) and stderr (notes, problem lines)
/// show the name with `\u{001b}` escapes and hold no ESC or BEL byte. A binary without this check printed
/// the name raw on both.
#[test]
fn control_characters_in_names_are_escaped_on_stdout_and_stderr() {
    let c = Case::new("esc-a");
    let gt = c.read_text("GT_RIO10.txt");
    let lines: String = gt.lines().filter(|l| !l.starts_with('#')).map(|l| format!("{l}\n")).collect();
    let p =
        c.file(&format!("m{TERMINAL_ESCAPE}.txt"), format!("{lines}seq01_02/frame-999999 1 0 0 0 0 0 0\n"));
    let out = c.out("out");
    let data = c.data();
    // Without --quiet: the per-file note quotes the path too.
    let o = Command::new(bin())
        .args(["eval", "--data", s(&data), "--out", s(&out), "--predictions", s(&p)])
        .output()
        .expect("binary runs");
    let r = Run::from(o);
    r.assert_code(0, "eval of a method named with terminal escapes");
    for (stream, text) in [("stdout", &r.stdout), ("stderr", &r.stderr)] {
        assert!(
            !text.contains('\u{1b}') && !text.contains('\u{7}'),
            "{stream} holds a raw terminal control:\n{}",
            text.escape_debug()
        );
        assert!(
            text.contains("m\\u{001b}]0;PWNED\\u{0007}"),
            "{stream} does not show the name escaped:\n{text}"
        );
    }
    r.assert_stderr(&["unknown frame"], "the unknown frame is reported");
}

/// An unknown frame id of 200,000 characters: stderr, `problems.txt` and `summary.json` quote at
/// most its first 120 characters and state its length (`… (200015 bytes in all)`); each stays
/// under 16 KiB. A binary without this check quoted the whole id in all three.
#[test]
fn a_huge_unknown_frame_id_is_quoted_cut_with_its_length() {
    let c = Case::new("esc-b");
    let gt = c.read_text("GT_RIO10.txt");
    let lines: String = gt.lines().filter(|l| !l.starts_with('#')).map(|l| format!("{l}\n")).collect();
    let id = format!("seq01_02/frame-{}", "1".repeat(200_000));
    let p = c.file("big.txt", format!("{lines}{id} 1 0 0 0 0 0 0\n"));
    let out = c.out("out");
    let r = c.eval(&[&p], &out, &[]);
    r.assert_code(0, "eval with a huge unknown frame id");
    let stated = format!("… ({} bytes in all)", id.len());
    r.assert_stderr(&[&stated], "stderr states the id's length");
    assert!(r.stderr.len() < 16 << 10, "stderr is {} bytes", r.stderr.len());
    for name in ["problems.txt", "summary.json"] {
        let text = std::fs::read_to_string(out.join(name)).unwrap();
        assert!(text.len() < 16 << 10, "{name} is {} bytes", text.len());
        assert!(text.contains(&stated), "{name} does not state the id's length:\n{text}");
        assert!(text.contains(&id[..120]) && !text.contains(&id[..121]), "{name}: not cut at 120 characters");
    }
}

// ---------------------------------------------------------------------------------------------
// Statistics files: the released format, rows of other frames, merge completeness
// ---------------------------------------------------------------------------------------------

/// The public RIO10 `plot.py` reader's parsing, transcribed: the first line split on whitespace
/// is the header, each column is found with `header.index(name)`, every later line is a row split
/// on whitespace and each value is Python's `float()` of its field. `Err` where Python raises.
fn released_stats_reader(text: &str) -> Result<Vec<(String, Vec<f64>)>, String> {
    let cols = ["NSSD", "NCCOEFF", "SemanticChange", "GeometricChange", "VoL", "Context", "PoseNovelity"];
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty")?.split_whitespace().collect();
    let index = |n: &str| header.iter().position(|h| *h == n).ok_or(format!("ValueError: {n} not in list"));
    let frame_i = index("frame")?;
    let idx: Vec<usize> = cols.iter().map(|c| index(c)).collect::<Result<_, _>>()?;
    let mut rows = Vec::new();
    for line in lines {
        let v: Vec<&str> = line.split_whitespace().collect();
        let field = |i: usize| v.get(i).copied().ok_or(format!("IndexError: {line:?}"));
        let mut nums = Vec::new();
        for &i in &idx {
            let t = field(i)?;
            nums.push(t.parse::<f64>().map_err(|_| format!("ValueError: float({t:?})"))?);
        }
        rows.push((field(frame_i)?.to_string(), nums));
    }
    Ok(rows)
}

/// `relocbench stats` output reads in the released reader, every row with the values relocbench's
/// own reader gets from it (the header first, no comment line). Negative control: the same file
/// with a `# rows: N` line first fails there (its header is `# rows: N`).
#[test]
fn stats_txt_reads_in_the_released_plot_py_parsing() {
    let text = std::fs::read_to_string(base_stats()).unwrap();
    let rows = released_stats_reader(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(rows.len(), text.lines().count() - 1);
    assert!(rows.len() >= 6);
    for ((frame, nums), line) in rows.iter().zip(text.lines().skip(1)) {
        let f: Vec<&str> = line.split('\t').collect();
        assert_eq!(frame, f[0]);
        for (n, t) in nums.iter().zip(&f[1..]) {
            let want: f64 = t.parse().unwrap();
            assert!(n.to_bits() == want.to_bits() || (n.is_nan() && want.is_nan()));
        }
    }
    let with_comment = format!("# rows: {}\n{text}", rows.len());
    assert!(released_stats_reader(&with_comment).unwrap_err().starts_with("ValueError"));
}

/// Perfect predictions and a stats file with one extra row (a frame the dataset does not have):
/// the row is left out with a warning naming the stats file, and Table 7's "no filter" row counts
/// the evaluated frames only, with E_f 1 (a binary without this check counted the extra row: 0.857 on this
/// data). A larger dataset's stats file (rows of the test split too) gives the same.
#[test]
fn stats_rows_of_frames_not_evaluated_are_left_out_of_table_7() {
    let c = Case::new("st-a");
    let text = std::fs::read_to_string(base_stats()).unwrap();
    let evaluated = text.lines().count() - 1;
    let last = text.lines().last().unwrap();
    let extra = last.replacen(last.split('\t').next().unwrap(), "seq01_02/frame-000999", 1);
    let st = c.file("stats-extra.txt", format!("{text}{extra}\n"));
    let p = c.perfect();
    let out = c.out("out");
    let r = c.eval(&[&p], &out, &["--stats", s(&st)]);
    r.assert_code(0, "eval --stats with an extra row");
    r.assert_stderr(
        &[s(&st), "1 row(s) for frames that are not evaluated", "seq01_02/frame-000999"],
        "warned",
    );
    assert_eq!(filters_frames(&out), evaluated);
    // Reported like unknown prediction frames: in problems.txt and summary.json.
    for name in ["problems.txt", "summary.json"] {
        let text = std::fs::read_to_string(out.join(name)).unwrap();
        assert!(
            text.contains("left out of Table 7") && text.contains("seq01_02/frame-000999"),
            "{name}:\n{text}"
        );
    }
    let csv = std::fs::read_to_string(out.join("filters.csv")).unwrap();
    let no_filter = csv.lines().find(|l| l.starts_with("1,no filter,")).unwrap();
    assert_eq!(no_filter.rsplit(',').next().unwrap(), "1", "{csv}");
    // A larger selection's stats: val and test rows, evaluating val.
    let all = c.out("stats-all.txt");
    c.stats(&all, &[]).assert_code(0, "stats");
    let data = c.data();
    relocbench(&["stats", "--data", s(&data), "--split", "test", "--out", s(&c.out("stats-test.txt"))])
        .assert_code(0, "stats test");
    let test_rows = std::fs::read_to_string(c.out("stats-test.txt")).unwrap();
    let big = c.file("stats-big.txt", format!("{text}{}", test_rows.split_once('\n').unwrap().1));
    let out2 = c.out("out2");
    let r = c.eval(&[&p], &out2, &["--stats", s(&big)]);
    r.assert_code(0, "eval --stats with a larger dataset's stats");
    r.assert_stderr(&["not evaluated ground-truth frames left out"], "warned");
    assert_eq!(filters_frames(&out2), evaluated);
    // A row of a 1 MB frame id: quoted cut, with its length, in stderr, problems.txt, summary.json.
    let huge = last.replacen(
        last.split('\t').next().unwrap(),
        &format!("seq01_02/frame-{}", "9".repeat(1 << 20)),
        1,
    );
    let st = c.file("stats-huge.txt", format!("{text}{huge}\n"));
    let out3 = c.out("out3");
    let r = c.eval(&[&p], &out3, &["--stats", s(&st)]);
    r.assert_code(0, "eval --stats with a huge frame id");
    assert!(r.stderr.len() < 8192 && r.stderr.contains("bytes in all"), "{} bytes of stderr", r.stderr.len());
    for name in ["problems.txt", "summary.json"] {
        let text = std::fs::read_to_string(out3.join(name)).unwrap();
        assert!(text.len() < 65536 && text.contains("bytes in all"), "{name}: {} bytes", text.len());
    }
}

/// `stats --split A A` writes each row once (a repeated name counts once), the bytes of
/// `stats --split A`; a binary without this check wrote every row twice, a file `eval` then refused.
#[test]
fn stats_with_a_sequence_named_twice_writes_each_row_once() {
    let c = Case::new("st-b");
    let data = c.data();
    let seq = sequences_by_split(&data)["val"][0].clone();
    let (once, twice) = (c.out("once.txt"), c.out("twice.txt"));
    relocbench(&["stats", "--data", s(&data), "--split", &seq, "--out", s(&once)]).assert_code(0, "stats A");
    relocbench(&["stats", "--data", s(&data), "--split", &seq, &seq, "--out", s(&twice)])
        .assert_code(0, "stats A A");
    let (a, b) = (std::fs::read_to_string(&once).unwrap(), std::fs::read_to_string(&twice).unwrap());
    assert!(a.lines().count() > 1);
    assert_eq!(a, b, "stats --split A A differs from stats --split A");
}

/// `merge --kind stats --data --split val` of one sequence's part is refused (exit 2, naming the
/// missing sequence), and so is a part holding a row of a frame the dataset does not have (naming
/// the file and frame). Control: both parts merge (exit 0) into the bytes of one run. A binary without this
/// check wrote half the rows and exited 0.
#[test]
fn merge_stats_with_a_selection_checks_completeness() {
    let c = Case::new("st-c");
    let data = c.data();
    let vals = sequences_by_split(&data)["val"].clone();
    assert!(vals.len() >= 2);
    let mut parts = Vec::new();
    for (i, q) in vals.iter().enumerate() {
        let p = c.out(&format!("part-{i}.txt"));
        relocbench(&["stats", "--data", s(&data), "--split", q, "--out", s(&p)]).assert_code(0, "stats part");
        parts.push(p);
    }
    let merged = c.out("merged.txt");
    let merge = |inputs: &[&Path]| {
        let mut args = vec!["merge", "--kind", "stats"];
        args.extend(inputs.iter().map(|p| s(p)));
        args.extend(["--out", s(&merged), "--data", s(&data), "--split", "val"]);
        relocbench(&args)
    };
    let all: Vec<&Path> = parts.iter().map(PathBuf::as_path).collect();
    merge(&all).assert_code(0, "merge of every part");
    assert_eq!(std::fs::read(&merged).unwrap(), std::fs::read(base_stats()).unwrap(), "bytes of one run");
    let r = merge(&all[..1]);
    r.assert_code(2, "merge of one part with --split val");
    r.assert_stderr(&[vals.last().unwrap(), "no rows"], "names the missing sequence");
    // A row of an unknown frame, added to the first part.
    let text = std::fs::read_to_string(&parts[0]).unwrap();
    let last = text.lines().last().unwrap();
    let extra = last.replacen(last.split('\t').next().unwrap(), &format!("{}/frame-000999", vals[0]), 1);
    let bad = c.file("bad-part.txt", format!("{text}{extra}\n"));
    let mut with_bad: Vec<&Path> = vec![&bad];
    with_bad.extend(&all[1..]);
    let r = merge(&with_bad);
    r.assert_code(2, "merge with a row of an unknown frame");
    r.assert_stderr(&[s(&bad), "frame-000999", "not a ground-truth frame"], "names the file and frame");
    // A part cut at a line boundary: the frames it lost have valid depth, so it is refused.
    let lines: Vec<&str> = text.lines().collect();
    let cut = c.file("cut-part.txt", format!("{}\n", lines[..lines.len() - 1].join("\n")));
    let mut with_cut: Vec<&Path> = vec![&cut];
    with_cut.extend(&all[1..]);
    let r = merge(&with_cut);
    r.assert_code(2, "merge of a part cut at a line boundary");
    r.assert_stderr(&["has no row", "valid pixels", "cut or edited"], "says the file is cut");
    // A 1 MB frame id in a row: quoted cut, with its length.
    let huge = last.replacen(
        last.split('\t').next().unwrap(),
        &format!("{}/frame-{}", vals[0], "1".repeat(1 << 20)),
        1,
    );
    let bad = c.file("huge-part.txt", format!("{text}{huge}\n"));
    let mut with_bad: Vec<&Path> = vec![&bad];
    with_bad.extend(&all[1..]);
    let r = merge(&with_bad);
    assert_ne!(r.code, Some(0), "merge with a huge frame id");
    assert!(r.stderr.len() < 4096 && r.stderr.contains("bytes in all"), "{} bytes of stderr", r.stderr.len());
}

/// `merge --kind errors` parses what it merges: free text with a space, a prediction file, and a
/// bad number are refused with the file and line (exit 2); `--data` with `--kind errors` is
/// refused rather than ignored. Control: an `errors.txt` of `eval` merges (exit 0) to its bytes.
#[test]
fn merge_errors_refuses_lines_that_are_not_errors_lines() {
    let c = Case::new("st-d");
    let p = c.perfect();
    let out = c.out("out");
    c.eval(&[&p], &out, &[]).assert_code(0, "eval");
    let errors = out.join("perfect/errors.txt");
    let merged = c.out("merged.txt");
    let merge = |input: &Path, extra: &[&str]| {
        let mut args = vec!["merge", "--kind", "errors", s(input), "--out", s(&merged)];
        args.extend_from_slice(extra);
        relocbench(&args)
    };
    merge(&errors, &[]).assert_code(0, "merge of an errors.txt");
    assert_eq!(std::fs::read(&merged).unwrap(), std::fs::read(&errors).unwrap());
    let text = std::fs::read_to_string(&errors).unwrap();
    for (name, bad) in [
        ("hello.txt", format!("{text}hello world\n")),
        (
            "preds.txt",
            c.read_text("GT_RIO10.txt")
                .lines()
                .filter(|l| !l.starts_with('#'))
                .map(|l| format!("{l}\n"))
                .collect(),
        ),
        ("number.txt", format!("{text}seq01_02/frame-000100 0.1 x 0.3\n")),
    ] {
        let f = c.file(name, bad);
        let r = merge(&f, &[]);
        r.assert_code(2, name);
        r.assert_stderr(&[name, "not an errors.txt line"], "names the file and says why");
    }
    let data = c.data();
    let r = merge(&errors, &["--data", s(&data)]);
    r.assert_code(2, "merge --kind errors --data");
    r.assert_stderr(&["--data and --split are for --kind stats"], "says why");
}

// ---------------------------------------------------------------------------------------------
// Model readers read inside the dataset only
// ---------------------------------------------------------------------------------------------

/// `render --seq seq01_02 --frames 0` into `out`.
fn render_frame0(c: &Case, out: &Path) -> Run {
    let data = c.data();
    relocbench(&["render", "--data", s(&data), "--seq", "seq01_02", "--frames", "0", "--out", s(out)])
}

/// The val model's MTL (as generated: `base()`'s copy) with its `map_Kd` line (line 7) naming
/// `texture`.
fn with_map_kd(c: &Case, texture: &str) -> PathBuf {
    let rel = "seq01/seq01_02/mesh.refined.mtl";
    let mtl = std::fs::read_to_string(base().join(rel)).unwrap();
    assert_eq!(mtl.lines().nth(6), Some("map_Kd mesh.refined_0.png"), "the generator's MTL changed");
    c.replace(rel, mtl.replace("map_Kd mesh.refined_0.png", &format!("map_Kd {texture}")))
}

/// A texture named by an absolute path outside the dataset, by `../../../` out of it, or through
/// a symlink that leads out of it is refused (exit 2) naming the MTL, its line and the path; the
/// binary without this check read and rendered it. Controls: the dataset as generated renders, and a texture
/// of another sequence's folder (inside the dataset root) is read.
#[test]
fn a_texture_outside_the_dataset_is_refused() {
    let c = Case::new("conf-a");
    render_frame0(&c, &c.out("ok")).assert_code(0, "control: render of the generated dataset");
    let secret = c.out("secret.png");
    std::fs::copy(c.at("seq01/seq01_02/mesh.refined_0.png"), &secret).unwrap();
    for (name, texture) in
        [("absolute", s(&secret).to_string()), ("relative", "../../../secret.png".to_string())]
    {
        let mtl = with_map_kd(&c, &texture);
        let r = render_frame0(&c, &c.out(name));
        r.assert_code(2, name);
        r.assert_stderr(&[&format!("{}:7", s(&mtl)), "outside", "secret.png"], name);
    }
    // Inside the dataset root, in another sequence's folder: read.
    with_map_kd(&c, "../seq01_01/mesh.refined_0.png");
    render_frame0(&c, &c.out("sibling")).assert_code(0, "a texture elsewhere in the dataset");
    // A symlink out of the dataset.
    let mtl = with_map_kd(&c, "mesh.refined_0.png");
    let tex = c.at("seq01/seq01_02/mesh.refined_0.png");
    std::fs::remove_file(&tex).unwrap();
    std::os::unix::fs::symlink(&secret, &tex).unwrap();
    let r = render_frame0(&c, &c.out("symlink"));
    r.assert_code(2, "a texture symlinked out of the dataset");
    r.assert_stderr(&[&format!("{}:7", s(&mtl)), "outside", "secret.png"], "symlink");
}

/// `mtllib /etc/passwd` in the val model's OBJ is refused (exit 2) naming the OBJ, line 2 and the
/// path, before the file is opened; a binary without this check opened it.
#[test]
fn an_mtllib_outside_the_dataset_is_refused() {
    let c = Case::new("conf-b");
    let rel = "seq01/seq01_02/mesh.obj";
    let obj = c.read_text(rel);
    assert_eq!(obj.lines().nth(1), Some("mtllib mesh.refined.mtl"));
    let path = c.replace(rel, obj.replacen("mtllib mesh.refined.mtl", "mtllib /etc/passwd", 1));
    let r = render_frame0(&c, &c.out("out"));
    r.assert_code(2, "mtllib /etc/passwd");
    r.assert_stderr(&[&format!("{}:2", s(&path)), "/etc/passwd", "outside"], "names the OBJ, line and path");
}

// ---------------------------------------------------------------------------------------------
// Finite but extreme values
// ---------------------------------------------------------------------------------------------

/// `(file, line)` of every text output under `dir` holding a `nan` or `inf`/`infinity` token.
fn nonfinite_tokens(dir: &Path) -> Vec<String> {
    let mut found = nan_tokens(dir);
    for rel in files_under(dir) {
        let ext = rel.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !["txt", "json", "csv", "md", "svg"].contains(&ext) {
            continue;
        }
        let text = std::fs::read_to_string(dir.join(&rel)).unwrap_or_default();
        for (i, line) in text.lines().enumerate() {
            if line
                .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .any(|t| t.eq_ignore_ascii_case("inf") || t.eq_ignore_ascii_case("infinity"))
            {
                found.push(format!("{}:{}: {line}", rel.display(), i + 1));
            }
        }
    }
    found
}

/// The val ground truth with every quaternion scaled by 1e160 (frame 0's by 1e-160 instead), and
/// frame 1 moved to (1.7e308, 1.7e308, −1.7e308): every rotation is exact (Δθ 0 on the other
/// frames, which score E_f 1 apart from frame 1), and no output holds `nan` or `inf`. A binary without this
/// binary scored Δθ `nan` (norm overflow), counted 1e-160 as a zero quaternion and wrote Δt `nan`.
#[test]
fn extreme_quaternion_scales_and_translations_give_numbers() {
    let c = Case::new("ext-a");
    let gt = c.read_text("GT_RIO10.txt");
    let mut n = 0;
    let lines: String = pose_lines(&gt)
        .map(|f| {
            let k = if n == 0 { 1e-160 } else { 1e160 };
            let q: Vec<String> =
                f[1..5].iter().map(|v| format!("{:e}", v.parse::<f64>().unwrap() * k)).collect();
            let t = if n == 1 { vec!["1.7e308", "1.7e308", "-1.7e308"] } else { f[5..8].to_vec() };
            n += 1;
            format!("{} {} {}\n", f[0], q.join(" "), t.join(" "))
        })
        .collect();
    assert!(n >= 3);
    let p = c.file("extreme.txt", lines);
    let out = c.out("out");
    let r = c.eval(&[&p], &out, &[]);
    r.assert_code(0, "eval of extreme but finite values");
    let errors = std::fs::read_to_string(out.join("extreme/errors.txt")).unwrap();
    for (i, line) in errors.lines().enumerate() {
        let f: Vec<&str> = line.split(' ').collect();
        let rot: f64 = f[2].parse().unwrap();
        if i == 1 {
            let t: f64 = f[1].parse().unwrap();
            assert!(t.is_finite() && t > 1e307, "frame 1: Δt {t}");
        } else {
            assert!(rot < 1e-3, "{line}: Δθ should be 0");
        }
    }
    assert!(
        r.stderr.contains("1.000000e-160") || r.stderr.contains("e-160"),
        "the tiny norm is reported:\n{}",
        r.stderr
    );
    let bad = nonfinite_tokens(&out);
    assert!(bad.is_empty(), "non-finite tokens in outputs:\n{}", bad.join("\n"));
    assert!((summary(&out, "extreme", "e_f_015") - (n as f64 - 1.0) / n as f64).abs() < 1e-9);
}

/// A stats file with GeometricChange 1e308 and −1e308 in two rows is refused (exit 2) naming the
/// file, line and column; a binary without this check drew `<circle cx="inf">` in change_correlation.svg.
/// Control: the file as written is accepted (case 12's control).
#[test]
fn stats_values_beyond_any_measure_are_refused() {
    let c = Case::new("ext-b");
    let text = std::fs::read_to_string(base_stats()).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split('\t').collect();
    let col = header.iter().position(|h| *h == "GeometricChange").unwrap();
    let edited: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut f: Vec<String> = l.split('\t').map(str::to_string).collect();
            if i == 1 || i == 2 {
                f[col] = if i == 1 { "1e308".into() } else { "-1e308".into() };
            }
            f.join("\t") + "\n"
        })
        .collect();
    let st = c.file("stats.txt", edited);
    let p = c.perfect();
    let r = c.eval(&[&p], &c.out("out"), &["--stats", s(&st)]);
    r.assert_code(2, "eval --stats with ±1e308");
    r.assert_stderr(&[&format!("{}:2", s(&st)), "GeometricChange", "beyond"], "names file, line, column");
}

// ---------------------------------------------------------------------------------------------
// Output ownership: outputs are not inputs, a run owns its --out, one run per output
// ---------------------------------------------------------------------------------------------

/// An `--out` that is an input of the run or lies inside `--data` is refused (exit 2) and the
/// input is left byte for byte: eval into the predictions' folder, render into a dataset
/// sequence, stats onto the ground truth, sequence and merge onto their input. A binary without this check
/// overwrote each.
#[test]
fn an_output_that_is_an_input_is_refused() {
    let c = Case::new("own-a");
    let data = c.data();
    let pr = c.out("pr");
    std::fs::create_dir_all(&pr).unwrap();
    let p = pr.join("problems.txt");
    std::fs::write(&p, c.read_text("GT_RIO10.txt")).unwrap();
    let before = |paths: &[PathBuf]| paths.iter().map(|p| std::fs::read(p).unwrap()).collect::<Vec<_>>();
    let guarded = [
        p.clone(),
        c.at("GT_RIO10.txt"),
        c.at("seq01/seq01_02/frame-000000.rendered.depth.png"),
        c.at("seq01/seq01_02/frame-000000.instances.png"),
    ];
    let kept = before(&guarded);
    let runs: Vec<(&str, Vec<&str>)> = vec![
        (
            "eval into the predictions' folder",
            vec!["eval", "--data", s(&data), "--predictions", s(&p), "--out", s(&pr)],
        ),
        (
            "render into a dataset sequence",
            vec![
                "render",
                "--data",
                s(&data),
                "--seq",
                "seq01_02",
                "--model",
                "seq01_01",
                "--frames",
                "0",
                "--out",
            ],
        ),
        ("stats onto the ground truth", vec!["stats", "--data", s(&data), "--out"]),
        (
            "sequence onto its input",
            vec!["sequence", "--data", s(&data), "--predictions", s(&p), "--out", s(&p)],
        ),
        ("merge onto its input", vec!["merge", "--kind", "errors", s(&p), "--out", s(&p)]),
    ];
    let seq_dir = c.at("seq01/seq01_02");
    let gt = c.at("GT_RIO10.txt");
    for (what, mut args) in runs {
        if what.starts_with("render") {
            args.push(s(&seq_dir));
        }
        if what.starts_with("stats") {
            args.push(s(&gt));
        }
        let r = relocbench(&args);
        r.assert_code(2, what);
        assert!(r.stderr.contains("--out"), "{what}: {}", r.stderr);
    }
    assert!(before(&guarded) == kept, "an input changed");
}

/// The commands of the other benchmarks and of the baseline claim their outputs the same way:
/// `convert` onto its input, `relocalize` into the dataset, `synth --layout` into its own input
/// dataset's sequence, the pose-only and layout runs of `eval` into the folder of their inputs
/// are refused with exit 2 before any work, and the inputs stay byte for byte; a second
/// `relocalize` into a folder it did not write is refused (exit 1) unless `--force`. Control: the
/// same `convert` into a fresh file succeeds.
#[test]
fn the_new_commands_claim_their_outputs() {
    let c = Case::new("own-new");
    let data = c.data();
    let gt = c.at("GT_RIO10.txt");
    let kept = std::fs::read(&gt).unwrap();
    let pr = c.out("pr");
    std::fs::create_dir_all(&pr).unwrap();
    let hloc = pr.join("m.txt");
    std::fs::write(&hloc, "seq1/frame00001.png 1 0 0 0 0 0 0\n").unwrap();
    let hloc_kept = std::fs::read(&hloc).unwrap();
    let seq = c.at("seq01/seq01_02");
    let runs: Vec<(&str, Vec<&str>)> = vec![
        ("convert onto its input", vec!["convert", "--from", "hloc", "--to", "pgt", s(&hloc), s(&hloc)]),
        ("relocalize into the dataset", vec!["relocalize", "--data", s(&data), "--out", s(&seq)]),
        (
            "a pose-only eval into its predictions' folder",
            vec![
                "eval",
                "--gt",
                s(&hloc),
                "--gt-format",
                "hloc",
                "--predictions",
                s(&hloc),
                "--format",
                "hloc",
                "--protocol",
                "hloc",
                "--out",
                s(&pr),
            ],
        ),
        (
            "a layout eval into the layout",
            vec![
                "eval",
                "--layout",
                "mapfree",
                "--data",
                s(&data),
                "--predictions",
                s(&hloc),
                "--protocol",
                "hloc",
                "--out",
                s(&seq),
            ],
        ),
    ];
    for (what, args) in runs {
        let r = relocbench(&args);
        r.assert_code(2, what);
        assert!(r.stderr.contains("--out") || r.stderr.contains("input"), "{what}: {}", r.stderr);
    }
    assert!(
        std::fs::read(&gt).unwrap() == kept && std::fs::read(&hloc).unwrap() == hloc_kept,
        "an input changed"
    );
    // A foreign non-empty folder: refused without --force.
    let foreign = c.out("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let r = relocbench(&["relocalize", "--data", s(&data), "--out", s(&foreign)]);
    r.assert_code(1, "relocalize into a foreign folder");
    assert!(r.stderr.contains("--force"), "{}", r.stderr);
    assert!(foreign.join("notes.txt").is_file());
    // Control: a fresh output is accepted.
    let fresh = c.out("converted.txt");
    relocbench(&["convert", "--from", "hloc", "--to", "pgt", s(&hloc), s(&fresh)]).assert_code(0, "convert");
    assert!(fresh.is_file());
}

/// `synth --out ds --frames 8 --seed 3`, then `synth --out ds --frames 4 --seed 1`: `ds` holds
/// exactly the files of a fresh `synth --frames 4 --seed 1`, byte for byte (a binary without this check
/// left frames 4–7 of the first dataset, which became ground truth). A second eval into one
/// folder with fewer methods and no `--report` leaves none of the first run's method folders or
/// `report.html`.
#[test]
fn a_reused_out_holds_only_the_last_runs_files() {
    let c = Case::new("own-b");
    let (ds, fresh) = (c.out("ds"), c.out("fresh"));
    let synth_into = |out: &Path, frames: &str, seed: &str| {
        relocbench(&["synth", "--out", s(out), "--size", "small", "--frames", frames, "--seed", seed])
            .assert_code(0, "synth");
    };
    synth_into(&ds, "8", "3");
    synth_into(&ds, "4", "1");
    synth_into(&fresh, "4", "1");
    let visible = |d: &Path| -> Vec<PathBuf> {
        files_under(d).into_iter().filter(|p| !p.to_string_lossy().starts_with(".relocbench")).collect()
    };
    assert_eq!(visible(&ds), visible(&fresh), "the reused folder holds other files");
    for rel in visible(&fresh) {
        assert!(
            std::fs::read(ds.join(&rel)).unwrap() == std::fs::read(fresh.join(&rel)).unwrap(),
            "{}",
            rel.display()
        );
    }
    // eval: two methods with --report, then one without.
    let gt = c.read_text("GT_RIO10.txt");
    let (a, b) = (c.file("a.txt", &gt), c.file("b.txt", &gt));
    let out = c.out("eval");
    c.eval(&[&a, &b], &out, &["--report", "--report-worst", "1"]).assert_code(0, "eval a b --report");
    assert!(out.join("b").is_dir() && out.join("report.html").is_file());
    c.eval(&[&a], &out, &[]).assert_code(0, "eval a");
    assert!(!out.join("b").exists() && !out.join("report.html").exists(), "{:?}", files_under(&out));
    assert!(out.join("a/errors.txt").is_file() && out.join("summary.json").is_file());
}

/// A non-empty `--out` that no relocbench run wrote is refused (exit 1, naming `--force`) before
/// any work, and nothing is written into it; `--force` empties it and the run succeeds.
#[test]
fn a_foreign_non_empty_out_is_refused_unless_forced() {
    let c = Case::new("own-c");
    let p = c.perfect();
    let out = c.out("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let r = c.eval(&[&p], &out, &[]);
    r.assert_code(1, "eval into a foreign folder");
    r.assert_stderr(&["--force", "notes.txt"], "says why and how");
    assert_eq!(files_under(&out), vec![PathBuf::from("notes.txt")], "something was written");
    c.eval(&[&p], &out, &["--force"]).assert_code(0, "eval --force");
    assert!(!out.join("notes.txt").exists() && out.join("summary.json").is_file());
}

/// While another process holds an output's lock, a run on it is refused (exit 1, "another
/// relocbench run"); once the lock is released it runs. Two concurrent `stats` runs writing
/// different files of one folder both succeed (the docs/scale.md pattern). A run killed with
/// SIGKILL leaves no lock that blocks the next run.
#[test]
fn one_run_per_output_and_a_killed_run_blocks_nothing() {
    let c = Case::new("own-d");
    let parts = c.out("parts");
    std::fs::create_dir_all(&parts).unwrap();
    let a = parts.join("a.txt");
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(parts.join(".a.txt.relocbench-lock"))
        .unwrap();
    lock.try_lock().unwrap();
    let r = c.stats(&a, &[]);
    r.assert_code(1, "stats while another run holds the output");
    r.assert_stderr(&["another relocbench run"], "says so");
    assert!(!a.exists());
    drop(lock);
    // Two runs into one folder, different files, at the same time.
    let data = c.data();
    let spawn = |out: &Path| {
        Command::new(bin())
            .args(["--quiet", "stats", "--data", s(&data), "--split", "val", "--out", s(out)])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (pa, pb) = (spawn(&a), spawn(&parts.join("b.txt")));
    for (name, child) in [("a", pa), ("b", pb)] {
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(parts.join("b.txt")).unwrap());
    // SIGKILL in the middle of an eval, then the same eval.
    let p = c.perfect();
    let out = c.out("killed");
    let mut child = Command::new(bin())
        .args(["--quiet", "eval", "--data", s(&data), "--predictions", s(&p), "--out", s(&out), "--report"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    child.kill().unwrap();
    child.wait().unwrap();
    c.eval(&[&p], &out, &["--report"]).assert_code(0, "eval after a killed eval");
    assert!(out.join("report.html").is_file());
}

/// Output names are checked before the work: a prediction file `report.html.txt` with `--report`
/// is renamed (`method-report.html`) and the report is written; a kept file `o/b` in the way of
/// method `b` is refused before anything is written or removed; a 251-character stem is refused (exit 2)
/// before anything is written. A binary without this check failed each after writing the other outputs.
#[test]
fn output_names_are_checked_before_the_work() {
    let c = Case::new("own-e");
    let gt = c.read_text("GT_RIO10.txt");
    let r_html = c.file("report.html.txt", &gt);
    let out = c.out("o1");
    let r = c.eval(&[&r_html], &out, &["--report", "--report-worst", "1"]);
    r.assert_code(0, "eval of report.html.txt --report");
    assert!(out.join("report.html").is_file() && out.join("method-report.html/errors.txt").is_file());
    // A kept file in the way: a user's file `b` added after a run into `o2`.
    let (a, b) = (c.file("a.txt", &gt), c.file("b.txt", &gt));
    let o2 = c.out("o2");
    c.eval(&[&a], &o2, &[]).assert_code(0, "eval a");
    std::fs::write(o2.join("b"), "mine").unwrap();
    let before = files_under(&o2);
    let r = c.eval(&[&a, &b], &o2, &[]);
    r.assert_code(1, "eval a b with a file b in the way");
    r.assert_stderr(&["in the way"], "names the clash");
    // Nothing written, nothing removed: the last run's files and the user's file stay.
    assert_eq!(files_under(&o2), before);
    assert!(o2.join("a/errors.txt").is_file());
    // A stem too long for a folder name after renaming.
    let long = c.file(&format!("{}.txt", "m".repeat(251)), &gt);
    let o3 = c.out("o3");
    let r = c.eval(&[&long], &o3, &[]);
    r.assert_code(2, "a 251-character stem");
    r.assert_stderr(&["bytes"], "says the name is too long");
    assert!(files_under(&o3).iter().all(|p| p.to_string_lossy().starts_with(".relocbench")));
}

// ---------------------------------------------------------------------------------------------
// Nothing written outside --out
// ---------------------------------------------------------------------------------------------

/// With `XDG_RUNTIME_DIR` unset, a GPU command prints no `XDG_RUNTIME_DIR` line, and neither a
/// finished run nor one killed with SIGKILL right after start leaves a
/// `relocbench-runtime-<pid>` folder in the temporary folder (a binary without this check made one per run
/// and removed it only on a normal exit).
#[test]
fn no_runtime_folder_is_left_behind_and_mesa_stays_quiet() {
    let c = Case::new("rt-a");
    let data = c.data();
    let render = |out: &Path| {
        Command::new(bin())
            .args([
                "--quiet",
                "render",
                "--data",
                s(&data),
                "--seq",
                "seq01_02",
                "--frames",
                "0",
                "--out",
                s(out),
            ])
            .env_remove("XDG_RUNTIME_DIR")
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let leftover = |pid: u32| std::env::temp_dir().join(format!("relocbench-runtime-{pid}"));
    let done = render(&c.out("r1"));
    let pid = done.id();
    let o = done.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        !String::from_utf8_lossy(&o.stderr).contains("XDG_RUNTIME_DIR"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!leftover(pid).exists());
    let mut killed = render(&c.out("r2"));
    std::thread::sleep(std::time::Duration::from_millis(150));
    killed.kill().unwrap();
    killed.wait().unwrap();
    assert!(!leftover(killed.id()).exists(), "{} left behind", leftover(killed.id()).display());
}
