//! Fuzz suite over every parser and reader (RELIABILITY.md): a seeded, structure-aware mutation harness
//! on the stable toolchain, with no dependency beyond the crate (cargo-fuzz needs nightly; a
//! hand-written generator keeps the schedule, the mutators and the seeds in this one file).
//!
//! Each target feeds its public reader, through a file on disk (the readers take paths), with
//! (a) arbitrary bytes and random text, (b) the seed files of `tests/fuzz_data/` cut at every line,
//! and (c) mutations of them: bit flips, byte inserts and deletes, token swaps, numbers replaced by
//! edge values (0, -0, NaN, inf, 1e308, 1e-308, huge integers, …), truncation, duplicated lines,
//! a BOM, CRLF line ends, NUL bytes, and binary fields overwritten with edge values (PNG chunks get
//! their CRC fixed half the time, so the decoder sees more than a checksum error).
//!
//! Every call runs under `catch_unwind` and is checked for:
//! - **no panic** (the input is saved to `target/fuzz-crashes/`),
//! - **allocation within a bound**: the peak of live heap bytes allocated by the calling thread
//!   during the call (a counting `#[global_allocator]`) stays under
//!   `64 MiB + 64 × input bytes` (text formats, PLY, OBJ), or `64 MiB + 4096 × input bytes` for
//!   the targets whose input is a compressed image or embeds one (depth PNG, glTF, GLB: deflate
//!   reaches about 1000:1 and the depth reader holds both the samples and the metres);
//!   allocations on other threads (rayon) are not counted,
//! - **a named error**: `Ok`, or an `Error` whose message names the fuzzed file (its file name),
//!   and, for a text format, an [`Error::Parse`] carries a line number.
//!
//! `cargo test --release --test fuzz` runs 2000 inputs per target (seconds). The long run:
//! `RELOCBENCH_FUZZ_ITERS=1000000 cargo test --release --test fuzz -- --test-threads=1`
//! (`RELOCBENCH_FUZZ_SEED` changes the schedule); each target appends its figures to
//! `target/fuzz-report.txt`. Each target runs in child processes of the test binary: a single
//! allocation over 2 GiB during a call is refused, which aborts the child (an abort cannot be
//! caught); the parent then saves the input as an `abort` finding and starts a new child after it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, RefCell};
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use relocbench::Error;

// ---------------------------------------------------------------------------------------------
// Adapter: the public readers under test. Keep every call into the crate here.
// ---------------------------------------------------------------------------------------------

#[allow(unreachable_pub)]
mod adapter {
    use std::path::Path;

    use relocbench::dataset::{ParseOptions, Predictions};
    use relocbench::{Model, Result};

    /// A prediction file, lenient (malformed lines skipped and counted) or strict.
    pub fn predictions(path: &Path, lenient: bool) -> Result<()> {
        Predictions::read(path, ParseOptions { lenient }).map(drop)
    }

    /// Opens the dataset at `root`, then reads what the opened dataset points to: the ground truth
    /// of every sequence (GT_RIO10.txt, pose.txt), each frame's pose, each sequence's object motions
    /// (3RScan.json).
    pub fn dataset(root: &Path) -> Result<()> {
        let ds = relocbench::dataset::Dataset::open(root)?;
        let seqs: Vec<_> = ds.sequences().iter().collect();
        ds.ground_truth(&seqs)?;
        for s in &seqs {
            for f in &s.frames {
                if f.pose.is_some() {
                    s.load_pose(f)?;
                }
            }
            ds.object_motions(&s.name)?;
        }
        Ok(())
    }

    /// 3RScan's `_info.txt`.
    pub fn info_txt(path: &Path) -> Result<()> {
        relocbench::dataset::read_info_txt(path).map(drop)
    }

    /// A model by extension (OBJ + MTL + labels PLY, PLY, glTF, GLB).
    pub fn model(path: &Path) -> Result<()> {
        Model::load_with_report(path).map(drop)
    }

    /// A 16-bit depth PNG.
    pub fn depth_png(path: &Path) -> Result<()> {
        relocbench::DepthImage::load_png_mm(path).map(drop)
    }

    /// A `stats.txt`.
    pub fn stats(path: &Path) -> Result<()> {
        relocbench::stats::read_stats(path).map(drop)
    }

    /// `merge --kind stats` of one file (its rows in order).
    pub fn merge_stats(path: &Path) -> Result<()> {
        relocbench::stats::merge_stats(&[path], None).map(drop)
    }

    /// A pose file of another benchmark's format (hloc, pgt, ACE, kapture, map-free, Cambridge).
    pub fn pose_file(path: &Path, format: relocbench::formats::PoseFormat) -> Result<()> {
        relocbench::formats::PoseFile::read(path, format, ParseOptions { lenient: false }).map(drop)
    }

    /// The pseudo-ground-truth study's JSON config, as `eval --manifest` reads it.
    pub fn manifest(path: &Path) -> Result<()> {
        relocbench::protocols::Manifest::read(path).map(drop)
    }

    /// A map-free submission archive, as `eval --layout mapfree --predictions submission.zip`
    /// reads it.
    pub fn mapfree_submission(path: &Path) -> Result<()> {
        relocbench::formats::read_mapfree_submission(path, ParseOptions { lenient: false }).map(drop)
    }

    /// map-free's `intrinsics.txt`.
    pub fn mapfree_intrinsics(path: &Path) -> Result<()> {
        relocbench::protocols::read_mapfree_intrinsics(path).map(drop)
    }

    /// A pose file in the format [`relocbench::formats::detect_format`] finds in its text, as the
    /// CLI reads a pose file given without `--format`. A file that is not UTF-8 text, or whose
    /// format is not detected, is left to the CLI's own message (or its RIO10 fallback, the
    /// `predictions_*` targets) and returns `Ok`.
    pub fn detected_pose_file(path: &Path) -> Result<()> {
        let Ok(text) = std::fs::read_to_string(path) else { return Ok(()) };
        match relocbench::formats::detect_format(&text) {
            Some(format) => pose_file(path, format),
            None => Ok(()),
        }
    }

    /// The scenes of `layout` under `root`, opened for each of `splits`.
    pub fn layout(
        root: &Path,
        layout: relocbench::layouts::Layout,
        splits: &[relocbench::layouts::LayoutSplit],
    ) -> Result<()> {
        for &split in splits {
            relocbench::layouts::open_layout(layout, root, split)?;
        }
        Ok(())
    }

    /// `eval --scan-ids`: the dataset at `root` opened, then the sequence → 3RScan scan id map
    /// read from `path`.
    pub fn scan_ids(root: &Path, path: &Path) -> Result<()> {
        relocbench::dataset::Dataset::open(root)?.with_scan_ids(path).map(drop)
    }

    /// A depth PNG as the pgt protocol reads it (`protocols::read_depth_mm`: the 16-bit values and
    /// the size).
    pub fn pgt_depth(path: &Path) -> Result<()> {
        relocbench::protocols::read_depth_mm(path).map(drop)
    }

    /// `merge --kind errors` of one file, written beside it.
    pub fn merge_errors(path: &Path) -> Result<()> {
        let out = path.with_file_name("merged.txt");
        relocbench::stats::merge_errors(&[path], &out).map(drop)
    }
}

// ---------------------------------------------------------------------------------------------
// Allocation accounting: live bytes and their peak, per thread.
// ---------------------------------------------------------------------------------------------

struct Counting;

thread_local! {
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

fn track(delta: isize) {
    let _ = LIVE.try_with(|l| {
        let v = l.get() + delta;
        l.set(v);
        let _ = PEAK.try_with(|p| {
            if v > p.get() {
                p.set(v)
            }
        });
    });
}

/// One allocation of more than 2 GiB during a fuzz call is refused (the process aborts and the
/// parent reports the input), so that a bomb cannot take the machine's memory.
fn refused(size: usize) -> bool {
    size > (2 << 30) && IN_CALL.try_with(Cell::get).unwrap_or(false)
}

// SAFETY: forwards to the system allocator; the bookkeeping touches only `const` thread-locals
// of `Cell<isize>` (no allocation, no destructor).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if refused(l.size()) {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            track(l.size() as isize);
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        if refused(l.size()) {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc_zeroed(l) };
        if !p.is_null() {
            track(l.size() as isize);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        track(-(l.size() as isize));
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        if refused(new) {
            return std::ptr::null_mut();
        }
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            track(new as isize - l.size() as isize);
        }
        q
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Runs `f`, returning its result and the peak of live bytes it added on this thread.
fn measured<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(base));
    let out = f();
    (out, (PEAK.with(Cell::get) - base).max(0) as usize)
}

// ---------------------------------------------------------------------------------------------
// Panics: caught, their message kept, nothing printed while a fuzz call runs.
// ---------------------------------------------------------------------------------------------

thread_local! {
    static IN_CALL: Cell<bool> = const { Cell::new(false) };
    static PANIC_MSG: RefCell<Option<String>> = const { RefCell::new(None) };
}

fn install_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if IN_CALL.with(Cell::get) {
                let msg = info
                    .payload()
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| info.payload().downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                let at = info.location().map(|l| format!(" at {l}")).unwrap_or_default();
                PANIC_MSG.with(|m| *m.borrow_mut() = Some(format!("{msg}{at}")));
            } else {
                default(info);
            }
        }));
    });
}

// ---------------------------------------------------------------------------------------------
// Inputs: a seeded generator, edge values, mutators.
// ---------------------------------------------------------------------------------------------

/// SplitMix64.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
    fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

const EDGE_NUMBERS: &[&str] = &[
    "0",
    "-0",
    "NaN",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "Infinity",
    "1e308",
    "-1e308",
    "1e309",
    "1e-308",
    "4.9e-324",
    "1e-300",
    "-1",
    "1",
    "2",
    "255",
    "256",
    "65535",
    "65536",
    "2147483647",
    "2147483648",
    "-2147483649",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "18446744073709551616",
    "99999999999999999999999999",
    "1e10",
    "0x10",
    "1.5",
    "",
    "+",
    "-",
    ".",
    "e5",
];

const EDGE_U32: &[u32] =
    &[0, 1, 2, 3, 0xFF, 0x100, 0xFFFF, 0x1_0000, 0x7FFF_FFFF, 0x8000_0000, 0xFFFF_FFFF, 50_000];

fn edge_f32_bits(r: &mut Rng) -> u32 {
    *r.pick(&[
        f32::NAN.to_bits(),
        f32::INFINITY.to_bits(),
        f32::NEG_INFINITY.to_bits(),
        f32::MAX.to_bits(),
        f32::MIN_POSITIVE.to_bits(),
        (-0.0f32).to_bits(),
        1e30f32.to_bits(),
    ])
}

/// Byte ranges of the tokens (maximal runs of non-whitespace).
fn tokens(d: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < d.len() {
        while i < d.len() && d[i].is_ascii_whitespace() {
            i += 1;
        }
        let s = i;
        while i < d.len() && !d[i].is_ascii_whitespace() {
            i += 1;
        }
        if i > s {
            out.push((s, i));
        }
    }
    out
}

/// Byte ranges of the numbers (runs of digits, with sign, point and exponent around them).
fn numbers(d: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < d.len() {
        if d[i].is_ascii_digit() {
            let mut s = i;
            if s > 0 && (d[s - 1] == b'-' || d[s - 1] == b'.') {
                s -= 1;
            }
            while i < d.len() && (d[i].is_ascii_digit() || matches!(d[i], b'.' | b'e' | b'E' | b'-' | b'+')) {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// Byte offsets where lines start.
fn line_starts(d: &[u8]) -> Vec<usize> {
    std::iter::once(0).chain(d.iter().enumerate().filter(|(_, &b)| b == b'\n').map(|(i, _)| i + 1)).collect()
}

fn mutate(r: &mut Rng, d: &mut Vec<u8>, binary: bool) {
    let n = d.len();
    match r.below(if binary { 16 } else { 14 }) {
        0 if n > 0 => {
            let i = r.below(n);
            d[i] ^= 1 << r.below(8);
        }
        1 => {
            let b = if r.chance(2) {
                *r.pick(&[0u8, 0xFF, b'\n', b'\r', b' ', b'#', b'"', b'[', b'{', b',', b'-', b'.'])
            } else {
                r.next() as u8
            };
            d.insert(r.below(n + 1), b);
        }
        2 if n > 0 => {
            let i = r.below(n);
            let len = 1 + r.below(8.min(n - i));
            d.drain(i..i + len);
        }
        3 => {
            let t = tokens(d);
            if t.len() >= 2 {
                let (a, b) = (*r.pick(&t), *r.pick(&t));
                let (a, b) = if a.0 <= b.0 { (a, b) } else { (b, a) };
                if a.1 <= b.0 {
                    let ta = d[a.0..a.1].to_vec();
                    let tb = d[b.0..b.1].to_vec();
                    d.splice(b.0..b.1, ta);
                    d.splice(a.0..a.1, tb);
                }
            }
        }
        4 | 5 => {
            let t = numbers(d);
            if !t.is_empty() {
                let (s, e) = *r.pick(&t);
                d.splice(s..e, r.pick(EDGE_NUMBERS).bytes());
            }
        }
        6 => {
            let l = line_starts(d);
            d.truncate(*r.pick(&l));
        }
        7 => {
            let l = line_starts(d);
            let k = r.below(l.len());
            let end = l.get(k + 1).copied().unwrap_or(n);
            let line = d[l[k]..end].to_vec();
            let times = 1 + r.below(3);
            for _ in 0..times {
                d.splice(end..end, line.iter().copied());
            }
        }
        8 => {
            d.splice(0..0, [0xEF, 0xBB, 0xBF]);
        }
        9 => {
            let mut out = Vec::with_capacity(n + n / 8);
            for &b in d.iter() {
                if b == b'\n' {
                    out.push(b'\r');
                }
                out.push(b);
            }
            *d = out;
        }
        10 => {
            d.insert(r.below(n + 1), 0);
        }
        11 if n > 0 => {
            d.truncate(r.below(n));
        }
        12 if n > 0 => {
            // Copy a chunk elsewhere.
            let s = r.below(n);
            let len = 1 + r.below(64.min(n - s));
            let chunk = d[s..s + len].to_vec();
            let at = r.below(n + 1);
            d.splice(at..at, chunk);
        }
        13 => {
            let t = tokens(d);
            if !t.is_empty() {
                let (s, e) = *r.pick(&t);
                d.splice(
                    s..e,
                    r.pick(&["", "\"\"", "[]", "{}", "null", "true", "#", ":", "-", "\u{feff}", "é"]).bytes(),
                );
            }
        }
        14 | 15 if n >= 4 => {
            let i = r.below(n - 3);
            let v = if r.chance(3) { edge_f32_bits(r) } else { *r.pick(EDGE_U32) };
            let bytes = if r.chance(2) { v.to_le_bytes() } else { v.to_be_bytes() };
            d[i..i + 4].copy_from_slice(&bytes);
        }
        _ => d.push(r.next() as u8),
    }
}

/// Recomputes the CRC of every PNG chunk that fits in `d`.
fn fix_png_crcs(d: &mut [u8]) {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            }
        }
        !c
    }
    let mut i = 8;
    while i + 12 <= d.len() {
        let len = u32::from_be_bytes(d[i..i + 4].try_into().unwrap()) as usize;
        let Some(end) = (i + 8).checked_add(len).filter(|&e| e + 4 <= d.len()) else { break };
        let c = crc32(&d[i + 4..end]);
        d[end..end + 4].copy_from_slice(&c.to_be_bytes());
        i = end + 4;
    }
}

fn random_bytes(r: &mut Rng) -> Vec<u8> {
    let max = if r.chance(8) { 4096 } else { 300 };
    let n = r.below(max);
    (0..n).map(|_| r.next() as u8).collect()
}

fn random_text(r: &mut Rng, seeds: &[Vec<u8>]) -> Vec<u8> {
    // Tokens drawn from the seeds and the edge values, joined by spaces and newlines.
    let seed = r.pick(seeds);
    let toks = tokens(seed);
    let mut out = Vec::new();
    for _ in 0..r.below(80) {
        if r.chance(3) || toks.is_empty() {
            out.extend_from_slice(r.pick(EDGE_NUMBERS).as_bytes());
        } else {
            let (s, e) = *r.pick(&toks);
            out.extend_from_slice(&seed[s..e]);
        }
        out.push(*r.pick(b"  \t\n\n\n,:"));
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Targets
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    /// Line-oriented text: a Parse error must carry a line.
    Text,
    /// JSON text: serde places syntax errors on a line, schema errors are placed by the entry and
    /// field they name, so a Parse error needs no line.
    Json,
    Binary,
    /// Binary with an image inside: the larger allocation bound.
    Image,
}

struct Target {
    name: &'static str,
    /// Seed files in `tests/fuzz_data/`.
    seeds: &'static [&'static str],
    /// The file the input is written to, relative to the target's folder.
    file: &'static str,
    kind: Kind,
    /// Other files copied into the target's folder once (paths relative to `tests/fuzz_data/`,
    /// then the destination relative to the target's folder).
    fixtures: &'static [(&'static str, &'static str)],
    call: fn(dir: &Path, file: &Path) -> relocbench::Result<()>,
}

const TINY_DATASET: &[(&str, &str)] = &[
    ("metadata.json", "metadata.json"),
    ("intrinsics.txt", "intrinsics.txt"),
    ("pose.txt", "seq01/seq01_01/frame-000000.pose.txt"),
    ("pose.txt", "seq01/seq01_02/frame-000000.pose.txt"),
    ("pose.txt", "seq01/seq01_02/frame-000001.pose.txt"),
    ("camera.yaml", "seq01/seq01_02/camera.yaml"),
    ("GT_RIO10.txt", "GT_RIO10.txt"),
    ("3RScan.json", "3RScan.json"),
];

fn ds(dir: &Path, _: &Path) -> relocbench::Result<()> {
    adapter::dataset(dir)
}

fn model(_: &Path, f: &Path) -> relocbench::Result<()> {
    adapter::model(f)
}

const MODEL_FIXTURES: &[(&str, &str)] =
    &[("mesh.refined.mtl", "mesh.refined.mtl"), ("mesh.refined_0.png", "mesh.refined_0.png")];

/// The pose-file seeds of every format, for format detection.
const POSE_SEEDS: &[&str] = &[
    "predictions.txt",
    "hloc.txt",
    "pgt.txt",
    "ace.txt",
    "trajectories.txt",
    "mapfree_poses.txt",
    "cambridge.txt",
    "colmap_images.txt",
];

/// A 7-Scenes scene: the test split names `seq-02` (two frames), the training split `seq-01`.
const SEVEN_SCENES: &[(&str, &str)] = &[
    ("7scenes_TestSplit.txt", "TestSplit.txt"),
    ("7scenes_TrainSplit.txt", "TrainSplit.txt"),
    ("7scenes_pose.txt", "seq-01/frame-000000.pose.txt"),
    ("7scenes_pose.txt", "seq-02/frame-000000.pose.txt"),
    ("7scenes_pose.txt", "seq-02/frame-000001.pose.txt"),
];

/// A 12-Scenes scene of three frames: the split's first two are the test frames, the second of
/// them without ground truth (`-inf`).
const TWELVE_SCENES: &[(&str, &str)] = &[
    ("12scenes_split.txt", "split.txt"),
    ("12scenes_info.txt", "info.txt"),
    ("12scenes_pose.txt", "data/frame-000000.pose.txt"),
    ("12scenes_pose_inf.txt", "data/frame-000001.pose.txt"),
    ("12scenes_pose.txt", "data/frame-000002.pose.txt"),
];

fn mapfree_scene(d: &Path, _: &Path) -> relocbench::Result<()> {
    adapter::layout(d, relocbench::layouts::Layout::Mapfree, &[relocbench::layouts::LayoutSplit::Test])
}

fn seven_scenes(d: &Path, _: &Path) -> relocbench::Result<()> {
    adapter::layout(d, relocbench::layouts::Layout::SevenScenes, &[relocbench::layouts::LayoutSplit::Test])
}

fn twelve_scenes(d: &Path, _: &Path) -> relocbench::Result<()> {
    use relocbench::layouts::LayoutSplit;
    adapter::layout(d, relocbench::layouts::Layout::TwelveScenes, &[LayoutSplit::Test, LayoutSplit::Train])
}

const TARGETS: &[Target] = &[
    Target {
        name: "predictions_lenient",
        seeds: &["predictions.txt", "GT_RIO10.txt"],
        file: "method.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::predictions(f, true),
    },
    Target {
        name: "predictions_strict",
        seeds: &["predictions.txt", "GT_RIO10.txt"],
        file: "method.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::predictions(f, false),
    },
    Target {
        name: "gt_rio10",
        seeds: &["GT_RIO10.txt"],
        file: "GT_RIO10.txt",
        kind: Kind::Text,
        fixtures: TINY_DATASET,
        call: ds,
    },
    Target {
        name: "intrinsics_txt",
        seeds: &["intrinsics.txt"],
        file: "intrinsics.txt",
        kind: Kind::Text,
        fixtures: TINY_DATASET,
        call: ds,
    },
    Target {
        name: "camera_yaml",
        seeds: &["camera.yaml"],
        file: "seq01/seq01_02/camera.yaml",
        kind: Kind::Text,
        fixtures: TINY_DATASET,
        call: ds,
    },
    Target {
        name: "metadata_json",
        seeds: &["metadata.json"],
        file: "metadata.json",
        kind: Kind::Json,
        fixtures: TINY_DATASET,
        call: ds,
    },
    Target {
        name: "pose_txt",
        seeds: &["pose.txt"],
        file: "seq01/seq01_02/frame-000001.pose.txt",
        kind: Kind::Text,
        fixtures: TINY_DATASET,
        call: ds,
    },
    Target {
        name: "rscan_json",
        seeds: &["3RScan.json"],
        file: "3RScan.json",
        kind: Kind::Json,
        fixtures: TINY_DATASET,
        call: ds,
    },
    Target {
        name: "info_txt",
        seeds: &["_info.txt"],
        file: "_info.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::info_txt(f),
    },
    Target {
        name: "obj",
        seeds: &["mesh.obj"],
        file: "mesh.obj",
        kind: Kind::Text,
        fixtures: MODEL_FIXTURES,
        call: model,
    },
    Target {
        name: "mtl",
        seeds: &["mesh.refined.mtl"],
        file: "mesh.refined.mtl",
        kind: Kind::Text,
        fixtures: &[("mesh.obj", "mesh.obj"), ("mesh.refined_0.png", "mesh.refined_0.png")],
        call: |d, _| adapter::model(&d.join("mesh.obj")),
    },
    Target {
        name: "ply_ascii",
        seeds: &["ascii.ply"],
        file: "model.ply",
        kind: Kind::Text,
        fixtures: &[],
        call: model,
    },
    Target {
        name: "ply_binary_le",
        seeds: &["binary_le.ply"],
        file: "model.ply",
        kind: Kind::Binary,
        fixtures: &[],
        call: model,
    },
    Target {
        name: "ply_binary_be",
        seeds: &["binary_be.ply"],
        file: "model.ply",
        kind: Kind::Binary,
        fixtures: &[],
        call: model,
    },
    Target {
        name: "labels_ply",
        seeds: &["binary_le.ply", "ascii.ply"],
        file: "labels.ply",
        kind: Kind::Binary,
        fixtures: &[
            ("mesh.obj", "mesh.obj"),
            ("mesh.refined.mtl", "mesh.refined.mtl"),
            ("mesh.refined_0.png", "mesh.refined_0.png"),
        ],
        call: |d, _| adapter::model(&d.join("mesh.obj")),
    },
    Target {
        name: "gltf",
        seeds: &["model.gltf"],
        file: "model.gltf",
        kind: Kind::Json,
        fixtures: &[],
        call: model,
    },
    Target {
        name: "glb",
        seeds: &["model.glb"],
        file: "model.glb",
        kind: Kind::Image,
        fixtures: &[],
        call: model,
    },
    Target {
        name: "depth_png",
        seeds: &["depth.png"],
        file: "depth.png",
        kind: Kind::Image,
        fixtures: &[],
        call: |_, f| adapter::depth_png(f),
    },
    Target {
        name: "stats_txt",
        seeds: &["stats.txt"],
        file: "stats.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::stats(f),
    },
    Target {
        name: "merge_stats",
        seeds: &["stats.txt"],
        file: "stats.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::merge_stats(f),
    },
    Target {
        name: "pose_hloc",
        seeds: &["hloc.txt"],
        file: "poses.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::pose_file(f, relocbench::formats::PoseFormat::Hloc),
    },
    Target {
        name: "pose_pgt",
        seeds: &["pgt.txt"],
        file: "poses.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::pose_file(f, relocbench::formats::PoseFormat::Pgt),
    },
    Target {
        name: "pose_ace",
        seeds: &["ace.txt"],
        file: "poses.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::pose_file(f, relocbench::formats::PoseFormat::Ace),
    },
    Target {
        name: "pose_kapture",
        seeds: &["trajectories.txt"],
        file: "trajectories.txt",
        kind: Kind::Text,
        fixtures: &[("records_camera.txt", "records_camera.txt")],
        call: |_, f| adapter::pose_file(f, relocbench::formats::PoseFormat::Kapture),
    },
    Target {
        name: "pose_mapfree",
        seeds: &["mapfree_poses.txt"],
        file: "pose_seq0.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::pose_file(f, relocbench::formats::PoseFormat::Mapfree),
    },
    Target {
        name: "pose_cambridge",
        seeds: &["cambridge.txt"],
        file: "dataset_test.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::pose_file(f, relocbench::formats::PoseFormat::Cambridge),
    },
    Target {
        name: "pgt_manifest",
        seeds: &["pgt_config.json"],
        file: "config.json",
        kind: Kind::Json,
        fixtures: &[],
        call: |_, f| adapter::manifest(f),
    },
    Target {
        name: "mapfree_intrinsics",
        seeds: &["mapfree_intrinsics.txt"],
        file: "intrinsics.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::mapfree_intrinsics(f),
    },
    Target {
        name: "mapfree_submission",
        seeds: &["submission.zip"],
        file: "submission.zip",
        kind: Kind::Binary,
        fixtures: &[],
        call: |_, f| adapter::mapfree_submission(f),
    },
    Target {
        name: "pose_colmap",
        seeds: &["colmap_images.txt"],
        file: "images.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::pose_file(f, relocbench::formats::PoseFormat::Colmap),
    },
    Target {
        name: "detect_format",
        seeds: POSE_SEEDS,
        file: "poses.txt",
        kind: Kind::Text,
        fixtures: &[("records_camera.txt", "records_camera.txt")],
        call: |_, f| adapter::detected_pose_file(f),
    },
    Target {
        name: "layout_7scenes_split",
        seeds: &["7scenes_TestSplit.txt"],
        file: "TestSplit.txt",
        kind: Kind::Text,
        fixtures: SEVEN_SCENES,
        call: seven_scenes,
    },
    Target {
        name: "layout_7scenes_pose",
        seeds: &["7scenes_pose.txt"],
        file: "seq-02/frame-000001.pose.txt",
        kind: Kind::Text,
        fixtures: SEVEN_SCENES,
        call: seven_scenes,
    },
    Target {
        name: "layout_12scenes_split",
        seeds: &["12scenes_split.txt"],
        file: "split.txt",
        kind: Kind::Text,
        fixtures: TWELVE_SCENES,
        call: twelve_scenes,
    },
    Target {
        name: "layout_12scenes_info",
        seeds: &["12scenes_info.txt"],
        file: "info.txt",
        kind: Kind::Text,
        fixtures: TWELVE_SCENES,
        call: twelve_scenes,
    },
    Target {
        name: "layout_12scenes_pose",
        seeds: &["12scenes_pose.txt", "12scenes_pose_inf.txt"],
        file: "data/frame-000000.pose.txt",
        kind: Kind::Text,
        fixtures: TWELVE_SCENES,
        call: twelve_scenes,
    },
    Target {
        name: "layout_cambridge",
        seeds: &["cambridge.txt"],
        file: "dataset_test.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |d, _| {
            use relocbench::layouts::{Layout, LayoutSplit};
            adapter::layout(d, Layout::Cambridge, &[LayoutSplit::Test])
        },
    },
    Target {
        name: "layout_mapfree",
        seeds: &["mapfree_poses.txt"],
        file: "poses.txt",
        kind: Kind::Text,
        fixtures: &[("mapfree_intrinsics.txt", "intrinsics.txt")],
        call: mapfree_scene,
    },
    Target {
        name: "layout_mapfree_intrinsics",
        seeds: &["mapfree_intrinsics.txt"],
        file: "intrinsics.txt",
        kind: Kind::Text,
        fixtures: &[("mapfree_poses.txt", "poses.txt")],
        call: mapfree_scene,
    },
    Target {
        name: "scan_ids",
        seeds: &["scan_ids.txt"],
        file: "eval_scan_ids.txt",
        kind: Kind::Text,
        fixtures: TINY_DATASET,
        call: |d, f| adapter::scan_ids(d, f),
    },
    Target {
        name: "pgt_depth",
        seeds: &["depth.png"],
        file: "frame-000000.depth.png",
        kind: Kind::Image,
        fixtures: &[],
        call: |_, f| adapter::pgt_depth(f),
    },
    Target {
        name: "merge_errors",
        seeds: &["errors.txt"],
        file: "errors.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| adapter::merge_errors(f),
    },
];

// ---------------------------------------------------------------------------------------------
// The run
// ---------------------------------------------------------------------------------------------

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_data")
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target"))
}

/// Scratch folder for the fuzzed files: on tmpfs (`/dev/shm`) when there is one (a disk-backed
/// folder makes the run IO-bound), else under `target/`.
/// The run's id: the parent test process's pid, inherited by its children, so two fuzz runs at
/// once (a long run beside `cargo test`) never share scratch files.
fn run_id() -> String {
    std::env::var("RELOCBENCH_FUZZ_RUN").unwrap_or_else(|_| std::process::id().to_string())
}

fn scratch_dir() -> PathBuf {
    let shm = Path::new("/dev/shm");
    let name = format!("relocbench-fuzz-{}-{}", std::env::var("USER").unwrap_or_default(), run_id());
    if shm.is_dir() {
        shm.join(name)
    } else {
        target_dir().join("fuzz-scratch").join(name)
    }
}

fn fnv(d: &[u8]) -> u64 {
    d.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
}

#[derive(Default)]
struct Report {
    inputs: u64,
    ok: u64,
    errors: u64,
    peak: usize,
    slowest: Duration,
    findings: Vec<String>,
}

fn bound(kind: Kind, input: usize) -> usize {
    let per = if kind == Kind::Image { 4096 } else { 64 };
    (64 << 20) + per * input
}

fn save_crash(t: &Target, what: &str, input: &[u8]) -> PathBuf {
    let dir = target_dir().join("fuzz-crashes");
    std::fs::create_dir_all(&dir).unwrap();
    let ext = Path::new(t.file).extension().and_then(|e| e.to_str()).unwrap_or("bin");
    let p = dir.join(format!("{}-{what}-{:016x}.{ext}", t.name, fnv(input)));
    std::fs::write(&p, input).unwrap();
    p
}

fn check_one(t: &Target, dir: &Path, file: &Path, input: &[u8], rep: &mut Report) {
    std::fs::write(file, input).unwrap();
    let start = Instant::now();
    IN_CALL.with(|c| c.set(true));
    let (res, peak) = measured(|| std::panic::catch_unwind(AssertUnwindSafe(|| (t.call)(dir, file))));
    IN_CALL.with(|c| c.set(false));
    let took = start.elapsed();
    rep.inputs += 1;
    rep.peak = rep.peak.max(peak);
    rep.slowest = rep.slowest.max(took);
    let finding = |what: &str, detail: String, rep: &mut Report| {
        if rep.findings.len() < 20 {
            let p = if t.name == "selftest" { PathBuf::from("-") } else { save_crash(t, what, input) };
            rep.findings.push(format!("{what}: {detail} (input {})", p.display()));
        }
    };
    if peak > bound(t.kind, input.len()) {
        finding("alloc", format!("peak {peak} bytes > bound {}", bound(t.kind, input.len())), rep);
    }
    if took > Duration::from_secs(5) {
        finding("slow", format!("{:.1} s for {} bytes", took.as_secs_f64(), input.len()), rep);
    }
    match res {
        Err(_) => {
            let msg = PANIC_MSG.with(|m| m.borrow_mut().take()).unwrap_or_default();
            finding("panic", msg, rep);
        }
        Ok(Ok(())) => rep.ok += 1,
        Ok(Err(e)) => {
            rep.errors += 1;
            let name = Path::new(t.file).file_name().unwrap().to_str().unwrap();
            let msg = e.to_string();
            if !msg.contains(name) {
                finding("unnamed", format!("error does not name {name}: {msg}"), rep);
            } else if let (Error::Parse { line: None, .. }, Kind::Text) = (&e, t.kind) {
                finding("noline", format!("parse error without a line: {msg}"), rep);
            }
        }
    }
}

/// The child's part: runs inputs `skip..iters` of the target's schedule (generating, not running,
/// the first `skip`), writing the index of the input being run to `progress` before each call.
fn run_child(t: &Target, iters: u64, seed: u64, skip: u64, progress: &Path) -> Report {
    use std::os::unix::fs::FileExt;
    install_panic_hook();
    let dir = scratch_dir().join(t.name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let data = data_dir();
    for (from, to) in t.fixtures {
        let to = dir.join(to);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(data.join(from), &to).unwrap();
    }
    // Frames need a colour image to be listed; it is never decoded.
    if t.fixtures == TINY_DATASET {
        for f in ["seq01/seq01_01/frame-000000", "seq01/seq01_02/frame-000000", "seq01/seq01_02/frame-000001"]
        {
            std::fs::write(dir.join(f).with_extension("color.jpg"), b"not decoded").unwrap();
        }
    }
    let file = dir.join(t.file);
    std::fs::create_dir_all(file.parent().unwrap()).unwrap();
    let seeds: Vec<Vec<u8>> = t.seeds.iter().map(|s| std::fs::read(data.join(s)).unwrap()).collect();
    // The seeds must load: a seed that fails would make every mutation a test of one error path.
    for s in &seeds {
        std::fs::write(&file, s).unwrap();
        if let Err(e) = (t.call)(&dir, &file) {
            panic!("{}: seed does not load: {e}", t.name);
        }
    }
    let prog = std::fs::File::create(progress).unwrap();
    let mut rng = Rng(seed ^ fnv(t.name.as_bytes()));
    let mut rep = Report::default();
    // Every seed cut at every line (and at 64 places for binary seeds), then the random schedule.
    let mut fixed: Vec<Vec<u8>> = Vec::new();
    for s in &seeds {
        for &l in &line_starts(s) {
            fixed.push(s[..l].to_vec());
        }
        if t.kind != Kind::Text && t.kind != Kind::Json {
            for k in (0..s.len()).step_by((s.len() / 64).max(1)) {
                fixed.push(s[..k].to_vec());
            }
        }
    }
    let binary = matches!(t.kind, Kind::Binary | Kind::Image);
    let mut index = 0u64;
    let mut fixed = fixed.into_iter();
    while index < iters {
        let input = fixed.next().unwrap_or_else(|| match rng.below(16) {
            0 => random_bytes(&mut rng),
            1 => random_text(&mut rng, &seeds),
            _ => {
                let mut d = rng.pick(&seeds).clone();
                for _ in 0..1 + rng.below(4) {
                    mutate(&mut rng, &mut d, binary);
                }
                if matches!(t.name, "depth_png" | "pgt_depth") && rng.chance(2) {
                    fix_png_crcs(&mut d);
                }
                d
            }
        });
        if index >= skip {
            prog.write_at(&index.to_le_bytes(), 0).unwrap();
            check_one(t, &dir, &file, &input, &mut rep);
        }
        index += 1;
    }
    rep
}

/// Runs one target in child processes (an allocation the system refuses aborts the process, which
/// `catch_unwind` cannot catch): when a child aborts, the input it was running is saved as an
/// `abort` finding and a new child goes on after it.
fn fuzz(name: &str) {
    let t = TARGETS.iter().find(|t| t.name == name).expect("target");
    let iters: u64 = std::env::var("RELOCBENCH_FUZZ_ITERS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
    let seed: u64 = std::env::var("RELOCBENCH_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let progress = scratch_dir().join(format!("{name}.progress"));
    std::fs::create_dir_all(progress.parent().unwrap()).unwrap();
    if let Ok(skip) = std::env::var("RELOCBENCH_FUZZ_CHILD_SKIP") {
        let rep = run_child(t, iters, seed, skip.parse().unwrap(), &progress);
        println!(
            "FUZZREPORT {} {} {} {} {}",
            rep.inputs,
            rep.ok,
            rep.errors,
            rep.peak,
            rep.slowest.as_nanos()
        );
        for f in &rep.findings {
            println!("FINDING {f}");
        }
        return;
    }
    let start = Instant::now();
    let mut total = Report::default();
    let mut skip = 0u64;
    loop {
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args([name, "--exact", "--nocapture", "--test-threads=1"])
            .env("RELOCBENCH_FUZZ_CHILD_SKIP", skip.to_string())
            .env("RELOCBENCH_FUZZ_RUN", run_id())
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        for l in stdout.lines() {
            if let Some(r) = l.find("FUZZREPORT ").map(|i| &l[i + 11..]) {
                let v: Vec<u128> = r.split(' ').map(|x| x.parse().unwrap()).collect();
                total.inputs += v[0] as u64;
                total.ok += v[1] as u64;
                total.errors += v[2] as u64;
                total.peak = total.peak.max(v[3] as usize);
                total.slowest = total.slowest.max(Duration::from_nanos(v[4] as u64));
            } else if let Some(f) = l.find("FINDING ").map(|i| &l[i + 8..]) {
                total.findings.push(f.to_string());
            }
        }
        if out.status.success() {
            break;
        }
        let stderr = String::from_utf8_lossy(&out.stderr);
        let at = std::fs::read(&progress)
            .ok()
            .filter(|b| b.len() == 8)
            .map(|b| u64::from_le_bytes(b.try_into().unwrap()));
        let input = std::fs::read(scratch_dir().join(name).join(t.file));
        match (at, input) {
            (Some(at), Ok(input)) if at >= skip && !stdout.contains("seed does not load") => {
                let p = save_crash(t, "abort", &input);
                let why = stderr.lines().find(|l| l.contains("memory allocation")).unwrap_or("").to_string();
                total.inputs += at - skip + 1; // the child died before its report
                total.findings.push(format!(
                    "abort: input {at} killed the process ({:?}) {why} (input {})",
                    out.status,
                    p.display()
                ));
                skip = at + 1;
                if total.findings.len() >= 20 || skip >= iters {
                    break;
                }
            }
            _ => panic!("{name}: the child failed before fuzzing:\n{stdout}\n{stderr}"),
        }
    }
    let _ = std::fs::remove_dir_all(scratch_dir().join(name));
    let _ = std::fs::remove_file(&progress);
    // The run's folder goes with its last target (it is not empty while another target runs).
    let _ = std::fs::remove_dir(scratch_dir());
    let line = format!(
        "{:<20} inputs {:>9}  ok {:>8}  errors {:>9}  findings {:>3}  peak alloc {:>9.1} KiB  slowest {:>6.3} s  wall {:>7.1} s  seed {seed}",
        t.name,
        total.inputs,
        total.ok,
        total.errors,
        total.findings.len(),
        total.peak as f64 / 1024.0,
        total.slowest.as_secs_f64(),
        start.elapsed().as_secs_f64()
    );
    println!("{line}");
    for f in &total.findings {
        println!("  {f}");
    }
    if std::env::var_os("RELOCBENCH_FUZZ_ITERS").is_some() {
        use std::io::Write;
        std::fs::create_dir_all(target_dir()).unwrap();
        let mut out = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(target_dir().join("fuzz-report.txt"))
            .unwrap();
        writeln!(out, "{line}").unwrap();
        for f in &total.findings {
            writeln!(out, "  {f}").unwrap();
        }
    }
    assert!(
        total.findings.is_empty(),
        "{name}: {} findings:\n{}",
        total.findings.len(),
        total.findings.join("\n")
    );
}

macro_rules! targets {
    ($($name:ident),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                fuzz(stringify!($name));
            }
        )*

        #[test]
        fn every_target_has_a_test() {
            let tests = [$(stringify!($name)),*];
            for t in TARGETS {
                assert!(tests.contains(&t.name), "{} has no test", t.name);
            }
            assert_eq!(tests.len(), TARGETS.len());
        }
    };
}

targets!(
    predictions_lenient,
    predictions_strict,
    gt_rio10,
    intrinsics_txt,
    camera_yaml,
    metadata_json,
    pose_txt,
    rscan_json,
    info_txt,
    obj,
    mtl,
    ply_ascii,
    ply_binary_le,
    ply_binary_be,
    labels_ply,
    gltf,
    glb,
    depth_png,
    stats_txt,
    merge_stats,
    merge_errors,
    pose_hloc,
    pose_pgt,
    pose_ace,
    pose_kapture,
    pose_mapfree,
    pose_cambridge,
    pgt_manifest,
    mapfree_intrinsics,
    mapfree_submission,
    pose_colmap,
    detect_format,
    layout_7scenes_split,
    layout_7scenes_pose,
    layout_12scenes_split,
    layout_12scenes_info,
    layout_12scenes_pose,
    layout_cambridge,
    layout_mapfree,
    layout_mapfree_intrinsics,
    scan_ids,
    pgt_depth,
);

/// The harness itself: the allocation counter sees an allocation, a caught panic is reported with
/// its message, and an error that does not name the file is a finding.
#[test]
fn harness_detects_what_it_checks() {
    install_panic_hook();
    let (v, peak) = measured(|| vec![1u8; 10 << 20]);
    assert!(peak >= 10 << 20, "{peak}");
    drop(v);
    let bad = Target {
        name: "selftest",
        seeds: &[],
        file: "x.txt",
        kind: Kind::Text,
        fixtures: &[],
        call: |_, f| {
            let s = std::fs::read(f).unwrap();
            match s.first() {
                Some(b'p') => panic!("boom"),
                Some(b'a') => {
                    let v = vec![7u8; 80 << 20];
                    assert_eq!(v[1], 7);
                    Ok(())
                }
                Some(b'u') => Err(Error::Invalid { what: "somewhere".into(), message: "unnamed".into() }),
                Some(b'l') => {
                    Err(Error::Parse { path: f.to_path_buf(), line: None, message: "no line".into() })
                }
                _ => Ok(()),
            }
        },
    };
    let dir = scratch_dir().join("selftest");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("x.txt");
    let mut rep = Report::default();
    for input in [&b"ok"[..], b"p", b"a", b"u", b"l"] {
        check_one(&bad, &dir, &file, input, &mut rep);
    }
    let kinds: Vec<&str> = rep.findings.iter().map(|f| f.split(':').next().unwrap()).collect();
    assert_eq!(kinds, ["panic", "alloc", "unnamed", "noline"], "{:?}", rep.findings);
    assert!(rep.findings[0].contains("boom"), "{}", rep.findings[0]);
    assert_eq!((rep.inputs, rep.ok, rep.errors), (5, 2, 2));
}
