//! Readers and writers of RIO10's small text files (docs/formats.md (§11)): one format's files,
//! kept together, hence the length.
//!
//! Front doors: [`read_camera_yaml`] and [`read_pose_txt`] (the per-sequence and per-frame files);
//! the rest is read through [`crate::dataset::Dataset::open`].
//!
//! Every reader reports errors as [`Error::Parse`] with the file, the 1-based line (where the format
//! has lines) and what is wrong. Writers produce exactly what the readers accept; numbers are
//! written with Rust's shortest round-trip formatting, so `f64` values survive a round trip exactly.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::camera::{Intrinsics, Pose};
use crate::dataset::{scene_name, DatasetProblem, FrameEntry, SceneInfo, Split};
use crate::error::{escaped, Error, Result};

pub(crate) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path, e))
}

/// Writes a whole text file atomically ([`crate::atomic_write::write_atomic_bytes`]).
#[cfg_attr(not(feature = "synth"), allow(dead_code))]
pub(crate) fn write_text(path: &Path, text: &str) -> Result<()> {
    crate::atomic_write::write_atomic_bytes(path, text.as_bytes())
}

/// 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> Option<usize> {
    text.find(needle).map(|at| text[..at].matches('\n').count() + 1)
}

fn parse_f64(path: &Path, line: usize, tok: &str, what: &str) -> Result<f64> {
    tok.parse::<f64>()
        .map_err(|_| Error::parse(path, Some(line), format!("{what}: `{}` is not a number", escaped(tok))))
}

/// Reads `metadata.json`: a JSON array of `{"train": name, "val": name, "test": [names]}`.
///
/// Errors: invalid JSON (with serde's line), an entry that is not an object or lacks `"train"`, a
/// name that is not `<scene>_<n>`, sequences of one entry from different scenes, a sequence named
/// twice.
pub(crate) fn read_metadata(path: &Path) -> Result<Vec<SceneInfo>> {
    let text = read_text(path)?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::parse(path, Some(e.line()), format!("invalid JSON: {e}")))?;
    let entries = value
        .as_array()
        .ok_or_else(|| Error::parse(path, Some(1), "expected a JSON array of {train, val, test} objects"))?;
    let mut scenes: Vec<SceneInfo> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, entry) in entries.iter().enumerate() {
        let obj = entry.as_object().ok_or_else(|| {
            Error::parse(path, None, format!("entry {i} is not an object: {}", escaped(&entry.to_string())))
        })?;
        let mut name_at = |v: &serde_json::Value, key: &str| -> Result<String> {
            let s = v.as_str().ok_or_else(|| {
                Error::parse(
                    path,
                    line_of(&text, &format!("\"{key}\"")),
                    format!(
                        "entry {i}: \"{key}\" must be a sequence name string, found {}",
                        escaped(&v.to_string())
                    ),
                )
            })?;
            if scene_name(s).is_none() {
                return Err(Error::parse(
                    path,
                    line_of(&text, &format!("\"{s}\"")),
                    format!("entry {i}: `{}` is not a sequence name of the form seqXX_YY", escaped(s)),
                ));
            }
            if !seen.insert(s.to_string()) {
                return Err(Error::parse(
                    path,
                    line_of(&text, &format!("\"{s}\"")),
                    format!("entry {i}: sequence {s} is named twice"),
                ));
            }
            Ok(s.to_string())
        };
        let train = obj.get("train").ok_or_else(|| {
            Error::parse(path, None, format!("entry {i} has no \"train\" sequence: {entry}"))
        })?;
        let train = name_at(train, "train")?;
        let val = match obj.get("val") {
            None | Some(serde_json::Value::Null) => None,
            Some(v) => Some(name_at(v, "val")?),
        };
        let test = match obj.get("test") {
            None | Some(serde_json::Value::Null) => Vec::new(),
            Some(serde_json::Value::Array(a)) => {
                a.iter().map(|v| name_at(v, "test")).collect::<Result<Vec<_>>>()?
            }
            Some(serde_json::Value::String(s)) => {
                vec![name_at(&serde_json::Value::String(s.clone()), "test")?]
            }
            Some(v) => {
                return Err(Error::parse(
                    path,
                    line_of(&text, "\"test\""),
                    format!(
                        "entry {i}: \"test\" must be an array of sequence names, found {}",
                        escaped(&v.to_string())
                    ),
                ))
            }
        };
        let scene = scene_name(&train).expect("checked").to_string();
        for other in val.iter().chain(&test) {
            if scene_name(other) != Some(scene.as_str()) {
                return Err(Error::parse(
                    path,
                    line_of(&text, &format!("\"{other}\"")),
                    format!("entry {i}: sequence {other} is not of scene {scene} (train {train})"),
                ));
            }
        }
        scenes.push(SceneInfo { name: scene, train, val, test });
    }
    Ok(scenes)
}

/// Writes `metadata.json` (pretty-printed).
#[cfg_attr(not(feature = "synth"), allow(dead_code))]
pub(crate) fn write_metadata(path: &Path, scenes: &[SceneInfo]) -> Result<()> {
    let v: Vec<serde_json::Value> = scenes
        .iter()
        .map(|s| {
            let mut m = serde_json::Map::new();
            m.insert("train".into(), s.train.clone().into());
            if let Some(v) = &s.val {
                m.insert("val".into(), v.clone().into());
            }
            m.insert("test".into(), s.test.clone().into());
            serde_json::Value::Object(m)
        })
        .collect();
    let text = serde_json::to_string_pretty(&v).expect("JSON of strings");
    write_text(path, &(text + "\n"))
}

/// Reads `intrinsics.txt`: `seqXX_YY fx fy cx cy` per line (blank and `#` lines skipped). The
/// image size is RIO10's portrait 540×960 (a `camera.yaml` may override it). Returns the
/// intrinsics and the 1-based line of each sequence.
pub(crate) fn read_intrinsics(path: &Path) -> Result<BTreeMap<String, (Intrinsics, usize)>> {
    let text = read_text(path)?;
    let mut out = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let toks: Vec<&str> = t.split_whitespace().collect();
        if toks.len() != 5 {
            return Err(Error::parse(
                path,
                Some(n),
                format!(
                    "expected `seqXX_YY fx fy cx cy` (5 fields), found {} fields: `{}`",
                    toks.len(),
                    escaped(t)
                ),
            ));
        }
        if scene_name(toks[0]).is_none() {
            return Err(Error::parse(
                path,
                Some(n),
                format!("`{}` is not a sequence name", escaped(toks[0])),
            ));
        }
        let mut v = [0.0; 4];
        for (j, name) in ["fx", "fy", "cx", "cy"].iter().enumerate() {
            v[j] = parse_f64(path, n, toks[j + 1], name)?;
        }
        let k = Intrinsics { fx: v[0], fy: v[1], cx: v[2], cy: v[3], ..Intrinsics::RIO10 }
            .checked()
            .map_err(|m| Error::parse(path, Some(n), format!("sequence {}: {m}", toks[0])))?;
        if out.insert(toks[0].to_string(), (k, n)).is_some() {
            return Err(Error::parse(path, Some(n), format!("sequence {} is listed twice", toks[0])));
        }
    }
    Ok(out)
}

/// Writes `intrinsics.txt` (sequence order as given).
#[cfg_attr(not(feature = "synth"), allow(dead_code))]
pub(crate) fn write_intrinsics(path: &Path, seqs: &[(String, Intrinsics)]) -> Result<()> {
    let mut s = String::new();
    for (name, k) in seqs {
        writeln!(s, "{name} {} {} {} {}", k.fx, k.fy, k.cx, k.cy).expect("string");
    }
    write_text(path, &s)
}

/// Reads a `camera.yaml`: `camera_intrinsics: {width: W, height: H, model: [fx, fy, cx, cy]}` in
/// block style (one `key: value` per line) or flow style (on one line).
///
/// The grammar is strict and line-based: `#` at the start of a line or after whitespace starts a
/// comment (never a key); a line is blank, `key:` (opens a block mapping), `key: value`,
/// `key: {k: v, …}` (a flow mapping on one line) or `- item` (a block sequence item, skipped). `width`, `height` and `model` are read wherever
/// they are; other keys are ignored. Errors name the file and line: a line of another shape, a
/// duplicate `width`/`height`/`model`/`camera_intrinsics`, a missing key, a size that is not an
/// integer, a `model` that is not 4 numbers, intrinsics that fail [`Intrinsics::checked`].
pub(crate) fn read_camera_yaml(path: &Path) -> Result<Intrinsics> {
    let text = read_text(path)?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    // (line, key, value) of every `key: value` pair, flow items included.
    let mut pairs: Vec<(usize, String, String)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        let line = strip_yaml_comment(raw).trim_end();
        if line.trim().is_empty() || line.trim_start().starts_with("- ") || line.trim() == "-" {
            // Blank, or an item of a block sequence (of a key this reader does not read).
            continue;
        }
        let (key, value) = split_yaml_pair(line.trim_start()).ok_or_else(|| {
            Error::parse(path, Some(n), format!("expected `key: value`, found `{}`", escaped(line.trim())))
        })?;
        if let Some(inner) = value.strip_prefix('{') {
            let inner = inner.strip_suffix('}').ok_or_else(|| {
                Error::parse(
                    path,
                    Some(n),
                    format!("`{}:` flow mapping must close with `}}` on its line", escaped(key)),
                )
            })?;
            pairs.push((n, key.to_string(), String::new()));
            for item in split_flow_items(inner) {
                let item = item.trim();
                if item.is_empty() {
                    continue;
                }
                let (k, v) = split_yaml_pair(item).ok_or_else(|| {
                    Error::parse(
                        path,
                        Some(n),
                        format!(
                            "expected `key: value` in `{}: {{…}}`, found `{}`",
                            escaped(key),
                            escaped(item)
                        ),
                    )
                })?;
                pairs.push((n, k.to_string(), v.to_string()));
            }
        } else {
            pairs.push((n, key.to_string(), value.to_string()));
        }
    }
    let mut found: BTreeMap<&str, (usize, &str)> = BTreeMap::new();
    for (n, k, v) in &pairs {
        if let key @ ("camera_intrinsics" | "width" | "height" | "model") = k.as_str() {
            if let Some((first, _)) = found.insert(key, (*n, v.as_str())) {
                return Err(Error::parse(
                    path,
                    Some(*n),
                    format!("duplicate key `{key}` (first on line {first})"),
                ));
            }
        }
    }
    let get = |key: &str| -> Result<(usize, &str)> {
        found.get(key).copied().ok_or_else(|| {
            Error::invalid(path.display().to_string(), format!("camera.yaml has no `{key}:` line"))
        })
    };
    let size = |key: &str| -> Result<(u32, usize)> {
        let (n, v) = get(key)?;
        v.parse::<u32>()
            .ok()
            .filter(|x| (1..=crate::camera::MAX_IMAGE_SIDE).contains(x))
            .map(|x| (x, n))
            .ok_or_else(|| {
                Error::parse(
                    path,
                    Some(n),
                    format!(
                        "{key}: `{}` is not a pixel count in 1..={} (the largest texture lavapipe and most GPUs render)",
                        escaped(v),
                        crate::camera::MAX_IMAGE_SIDE
                    ),
                )
            })
    };
    let (w, _) = size("width")?;
    let (h, _) = size("height")?;
    let (line, list) = get("model")?;
    let list = list
        .strip_prefix('[')
        .and_then(|r| r.strip_suffix(']'))
        .ok_or_else(|| Error::parse(path, Some(line), "`model:` must be a list [fx, fy, cx, cy]"))?;
    let names = ["fx", "fy", "cx", "cy"];
    let toks: Vec<&str> = list.split(',').map(str::trim).collect();
    if toks.len() != 4 {
        return Err(Error::parse(
            path,
            Some(line),
            format!("`model:` has {} numbers, expected 4 (fx, fy, cx, cy)", toks.len()),
        ));
    }
    let mut v = [0.0; 4];
    for (j, tok) in toks.iter().enumerate() {
        v[j] = parse_f64(path, line, tok, &format!("model {}", names[j]))?;
    }
    Intrinsics::new(v[0], v[1], v[2], v[3], w, h).checked().map_err(|m| Error::parse(path, Some(line), m))
}

/// The line without its YAML comment (`#` at the start or after whitespace, outside quotes).
fn strip_yaml_comment(line: &str) -> &str {
    let mut quote = None;
    let mut prev_space = true;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') if prev_space => return &line[..i],
            _ => {}
        }
        prev_space = c.is_whitespace();
    }
    line
}

/// `key: value` → `(key, value)` with a plain key (letters, digits, `_`, `-`); the value may be
/// empty (`key:` opens a block mapping).
fn split_yaml_pair(s: &str) -> Option<(&str, &str)> {
    let (key, value) = s.split_once(':')?;
    let key = key.trim();
    let plain = !key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    (plain && (value.is_empty() || value.starts_with([' ', '\t']))).then(|| (key, value.trim()))
}

/// Splits a flow mapping's inside at the commas outside `[…]`.
fn split_flow_items(s: &str) -> Vec<&str> {
    let (mut depth, mut start, mut out) = (0i32, 0, Vec::new());
    for (i, c) in s.char_indices() {
        match c {
            '[' => depth += 1,
            ']' => depth -= 1,
            ',' if depth == 0 => {
                out.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&s[start..]);
    out
}

/// Writes a `camera.yaml` that [`read_camera_yaml`] reads back.
#[cfg_attr(not(feature = "synth"), allow(dead_code))]
pub(crate) fn write_camera_yaml(path: &Path, k: &Intrinsics) -> Result<()> {
    let s = format!(
        "camera_intrinsics:\n  width: {}\n  height: {}\n  model: [{}, {}, {}, {}]\n",
        k.width, k.height, k.fx, k.fy, k.cx, k.cy
    );
    write_text(path, &s)
}

/// Reads a sequence's `instances.txt` (from `semanticsXX.zip`): one instance per line, its id
/// (the `objectId` of `labels.ply` and the instance images, a decimal `u32`), whitespace, then its
/// label, the rest of the line (it may hold spaces, e.g. `kitchen cabinet`; surrounding whitespace
/// is trimmed). Blank lines and lines starting with `#` are skipped.
///
/// Errors name the file and line: an id that is not a `u32`, a line without a label, an id listed
/// twice.
pub(crate) fn read_instances_txt(path: &Path) -> Result<BTreeMap<u32, String>> {
    let text = read_text(path)?;
    let mut out = BTreeMap::new();
    let mut lines_of = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let (id, label) = t.split_once(char::is_whitespace).unwrap_or((t, ""));
        let id: u32 = id.parse().map_err(|_| {
            Error::parse(
                path,
                Some(n),
                format!("`{}` is not an instance id (expected `<id> <label>`)", escaped(id)),
            )
        })?;
        let label = label.trim();
        if label.is_empty() {
            return Err(Error::parse(
                path,
                Some(n),
                format!("instance {id} has no label (expected `<id> <label>`)"),
            ));
        }
        if let Some(first) = lines_of.insert(id, n) {
            return Err(Error::parse(path, Some(n), format!("instance {id} already listed on line {first}")));
        }
        out.insert(id, label.to_string());
    }
    Ok(out)
}

/// Reads a `pose.txt`: 4 non-empty lines of 4 finite numbers, row-major camera-to-world, and a
/// rigid transform: bottom row `0 0 0 1` within 1e-6, rotation orthonormal with determinant +1
/// within 1e-4 (real RIO10 poses are printed from `f32`). Anything else is an [`Error::Parse`]
/// naming the file and the line.
pub(crate) fn read_pose_txt(path: &Path) -> Result<Pose> {
    let text = read_text(path)?;
    let mut m = [0.0f64; 16];
    let mut rows = 0;
    let mut last_line = 0;
    let mut row_lines = [0usize; 4];
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        last_line = n;
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        if rows == 4 {
            return Err(Error::parse(
                path,
                Some(n),
                format!("expected 4 rows of 4 numbers, found a 5th: `{}`", escaped(t)),
            ));
        }
        let toks: Vec<&str> = t.split_whitespace().collect();
        if toks.len() != 4 {
            return Err(Error::parse(
                path,
                Some(n),
                format!("row {} has {} numbers, expected 4: `{}`", rows + 1, toks.len(), escaped(t)),
            ));
        }
        for (j, tok) in toks.iter().enumerate() {
            let x = parse_f64(path, n, tok, "pose entry")?;
            if !x.is_finite() {
                return Err(Error::parse(
                    path,
                    Some(n),
                    format!("row {} entry {}: `{}` is not a finite number", rows + 1, j + 1, escaped(tok)),
                ));
            }
            m[rows * 4 + j] = x;
        }
        row_lines[rows] = n;
        rows += 1;
    }
    if rows < 4 {
        return Err(Error::parse(
            path,
            Some(last_line + 1),
            format!("expected 4 rows of 4 numbers, found {rows} rows (row {} missing)", rows + 1),
        ));
    }
    let bottom = &m[12..16];
    if bottom.iter().zip([0.0, 0.0, 0.0, 1.0]).any(|(a, b)| (a - b).abs() > POSE_BOTTOM_TOLERANCE) {
        return Err(Error::parse(
            path,
            Some(row_lines[3]),
            format!(
                "bottom row must be `0 0 0 1` (within {POSE_BOTTOM_TOLERANCE:e}), found `{} {} {} {}`: not a rigid pose",
                bottom[0], bottom[1], bottom[2], bottom[3]
            ),
        ));
    }
    let pose = Pose::from_rows(m);
    if let Some(why) = rigid_rotation_error(pose.rotation(), POSE_ROTATION_TOLERANCE) {
        return Err(Error::parse(
            path,
            Some(row_lines[0]),
            format!("the rotation part (rows 1-3) {why}: not a rigid pose"),
        ));
    }
    Ok(pose)
}

/// Tolerance of `pose.txt`'s bottom row against `0 0 0 1`.
const POSE_BOTTOM_TOLERANCE: f64 = 1e-6;

/// Tolerance of `pose.txt`'s rotation on `‖RᵀR − I‖` (largest entry) and `|det R − 1|`: real
/// RIO10 poses are printed from `f32`, so their rotations are orthonormal to about 1e-6.
const POSE_ROTATION_TOLERANCE: f64 = 1e-4;

/// Why `r` is not a rotation within `tol` (orthonormal columns, determinant +1), or `None`.
pub(crate) fn rigid_rotation_error(r: glam::DMat3, tol: f64) -> Option<String> {
    let e = r.transpose() * r - glam::DMat3::IDENTITY;
    let off = e.to_cols_array().iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let det = r.determinant();
    if off.is_nan() || off > tol {
        Some(format!("is not orthonormal (largest entry of RᵀR − I is {off:.3e}, tolerance {tol:e})"))
    } else if det.is_nan() || (det - 1.0).abs() > tol {
        Some(format!("has determinant {det:.6}, not +1 (tolerance {tol:e})"))
    } else {
        None
    }
}

/// Writes a `pose.txt` (4 rows × 4 numbers, row-major).
#[cfg_attr(not(feature = "synth"), allow(dead_code))]
pub(crate) fn write_pose_txt(path: &Path, pose: &Pose) -> Result<()> {
    let r = pose.to_rows();
    let mut s = String::new();
    for row in r.chunks(4) {
        writeln!(s, "{} {} {} {}", row[0], row[1], row[2], row[3]).expect("string");
    }
    write_text(path, &s)
}

#[derive(Default)]
struct Files {
    digits: String,
    color: Option<PathBuf>,
    pose: Option<PathBuf>,
    depth: Option<PathBuf>,
    instances: Option<PathBuf>,
}

/// What [`list_frames`] found in a sequence's folders.
pub(crate) struct Listing {
    /// The frames in increasing index order.
    pub(crate) frames: Vec<FrameEntry>,
    /// Index into the semantics places of the folder the instance images were taken from.
    pub(crate) semantics: Option<usize>,
}

/// Adds the `frame-NNNNNN.*` files of `dir` to `frames` (file names only, nothing is opened).
/// With `instances_only` (a semantics folder apart from the frames), only
/// `frame-NNNNNN.instances.png` is taken and other names are ignored; else unrecognised `frame-`
/// names are added to `problems`. Returns the number of instance images seen.
fn scan_frames(
    seq: &str,
    dir: &Path,
    instances_only: bool,
    frames: &mut BTreeMap<u32, Files>,
    problems: &mut Vec<DatasetProblem>,
) -> Result<usize> {
    let mut instance_images = 0;
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    for entry in rd {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(rest) = name.strip_prefix("frame-") else { continue };
        let parsed = rest.split_once('.').and_then(|(d, kind)| Some((d, kind, d.parse::<u32>().ok()?)));
        let Some((digits, kind, index)) = parsed else {
            if !instances_only {
                problems.push(DatasetProblem::new(seq, format!("{seq}: unrecognised frame file {name}")));
            }
            continue;
        };
        if instances_only && kind != "instances.png" {
            continue;
        }
        let f = frames.entry(index).or_default();
        f.digits = digits.to_string();
        let path = entry.path();
        match kind {
            "color.jpg" | "color.png" => f.color = Some(path),
            "pose.txt" => f.pose = Some(path),
            "rendered.depth.png" => f.depth = Some(path),
            "instances.png" => {
                f.instances = Some(path);
                instance_images += 1;
            }
            _ => {}
        }
    }
    Ok(instance_images)
}

/// Lists the frames of one sequence: the `frame-NNNNNN.*` files of its frames folder `dir`, with
/// the instance images of the first of `semantics` (the semantics places, in lookup order) that
/// holds `instances.txt` or a `frame-NNNNNN.instances.png` (`dir` itself when it is one of them).
/// Unrecognised `frame-` names and missing per-frame files are added to `problems`: colour always;
/// pose, depth (and instance images, when a semantics folder was found) for train/val sequences
/// (test sequences have no public poses).
pub(crate) fn list_frames(
    seq: &str,
    split: Split,
    dir: &Path,
    semantics: &[PathBuf],
    problems: &mut Vec<DatasetProblem>,
) -> Result<Listing> {
    let mut frames: BTreeMap<u32, Files> = BTreeMap::new();
    let in_frames_dir = scan_frames(seq, dir, false, &mut frames, problems)?;
    // `dir` is itself one of the semantics places (merged or flat), so the search ends there at
    // the latest when the frames folder holds instance images.
    let mut found = None;
    for (i, place) in semantics.iter().enumerate() {
        let list = place.join("instances.txt").is_file();
        if place == dir {
            if in_frames_dir > 0 || list {
                found = Some(i);
                break;
            }
            continue;
        }
        if !place.is_dir() {
            continue;
        }
        let mut images: BTreeMap<u32, Files> = BTreeMap::new();
        if scan_frames(seq, place, true, &mut images, problems)? > 0 || list {
            // A frames folder later in the order keeps no instance images of its own.
            frames.values_mut().for_each(|f| f.instances = None);
            for (index, img) in images {
                let f = frames.entry(index).or_default();
                if f.digits.is_empty() {
                    f.digits = img.digits;
                }
                f.instances = img.instances;
            }
            found = Some(i);
            break;
        }
    }
    let posed = split != Split::Test;
    let mut out = Vec::with_capacity(frames.len());
    for (index, f) in frames {
        let id = format!("{seq}/frame-{}", f.digits);
        if f.color.is_none() {
            problems.push(DatasetProblem::new(seq, format!("{id}: color image missing")));
        }
        if posed && f.pose.is_none() {
            problems.push(DatasetProblem::new(seq, format!("{id}: pose.txt missing")));
        }
        if posed && f.depth.is_none() {
            problems.push(DatasetProblem::new(seq, format!("{id}: rendered.depth.png missing")));
        }
        if posed && found.is_some() && f.instances.is_none() {
            problems.push(DatasetProblem::new(seq, format!("{id}: instances.png missing")));
        }
        out.push(FrameEntry {
            id,
            index,
            color: f.color,
            pose: f.pose,
            depth: f.depth,
            instances: f.instances,
        });
    }
    Ok(Listing { frames: out, semantics: found })
}

/// The file name stem `frame-NNNNNN` of frame `index` (six digits, as RIO10).
#[cfg_attr(not(feature = "synth"), allow(dead_code))]
pub(crate) fn frame_stem(index: u32) -> String {
    format!("frame-{index:06}")
}
