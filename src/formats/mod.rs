//! The pose files of the field's re-localization tools (docs/protocols.md, "Which file, which
//! convention"): read, write and convert them, with the convention of each one explicit.
//!
//! | format | line | convention |
//! |---|---|---|
//! | [`PoseFormat::Rio10`] | `seqXX_YY/frame-NNNNNN qw qx qy qz tx ty tz` | camera-to-world |
//! | [`PoseFormat::Hloc`] (hloc, long-term visual localization) | `name qw qx qy qz tx ty tz` | world-to-camera |
//! | [`PoseFormat::Pgt`] (visloc_pseudo_gt_limitations) | `rgb_file qw qx qy qz tx ty tz [f]` | world-to-camera |
//! | [`PoseFormat::Ace`] (ACE, DSAC*) | `file qw qx qy qz tx ty tz …` (extra columns ignored) | world-to-camera |
//! | [`PoseFormat::Kapture`] (`trajectories.txt`) | `timestamp, device_id, qw, qx, qy, qz, tx, ty, tz` | world-to-device |
//! | [`PoseFormat::Mapfree`] (`pose_<scene>.txt`) | `frame_path qw qx qy qz tx ty tz [confidence]` | world-to-camera |
//! | [`PoseFormat::Cambridge`] (`dataset_test.txt`) | 3 header lines, then `image X Y Z W P Q R` | camera centre + world-to-camera rotation |
//! | [`PoseFormat::Colmap`] (`images.txt`) | `IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME`, then a points line | world-to-camera |
//!
//! Every reader returns a [`PoseFile`] whose entries hold the library's [`Pose`]
//! (camera-to-world) whatever the file's convention; every writer takes camera-to-world poses and
//! writes the format's own convention. The reading rules are those of the RIO10 pose lines
//! (`dataset::Predictions`): blank lines and `#` comments are skipped; `NaN` or infinite values and
//! a zero quaternion mean "no pose" for that entry (recorded); quaternions are normalised (a norm
//! off by more than 1e-3 is recorded); a later entry for the same name replaces an earlier one
//! (recorded); a wrong field count or a token that is not a number is an [`Error::Parse`] naming
//! the file and the 1-based line, or with `lenient` a skipped line that is counted.
//!
//! [`convention_warning`] checks whether a prediction file looks written in the other convention.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};

use crate::camera::Pose;
use crate::dataset::{LineIssue, ParseIssues, ParseOptions, Predictions};
use crate::error::{Error, Result};

/// Which way a file's poses map points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Convention {
    /// Camera coordinates → world coordinates: the translation is the camera centre (RIO10, the
    /// library's [`Pose`]).
    CameraToWorld,
    /// World coordinates → camera coordinates: the translation is `−R·c` (COLMAP, hloc, ACE,
    /// DSAC*, kapture, map-free).
    WorldToCamera,
}

impl Convention {
    /// The other convention.
    pub fn other(self) -> Convention {
        match self {
            Convention::CameraToWorld => Convention::WorldToCamera,
            Convention::WorldToCamera => Convention::CameraToWorld,
        }
    }

    /// `camera-to-world` or `world-to-camera`.
    pub fn name(self) -> &'static str {
        match self {
            Convention::CameraToWorld => "camera-to-world",
            Convention::WorldToCamera => "world-to-camera",
        }
    }
}

/// A pose-file format (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum PoseFormat {
    /// RIO10: `seqXX_YY/frame-NNNNNN qw qx qy qz tx ty tz`, camera-to-world.
    Rio10,
    /// hloc and the long-term visual localization benchmark: `name qw qx qy qz tx ty tz`,
    /// world-to-camera (hloc's `localize_sfm.py` writes it; the benchmark's server reads it).
    Hloc,
    /// The pseudo-ground-truth study (tsattler/visloc_pseudo_gt_limitations, `pgt/` and
    /// `estimates/`): `rgb_file qw qx qy qz tx ty tz [f]`, world-to-camera; the optional ninth
    /// field is the focal length in pixels.
    Pgt,
    /// ACE's `test_ace.py` and DSAC*'s `test.py` pose logs: `file qw qx qy qz tx ty tz` then extra
    /// columns (rotation and translation error, inlier count) that are ignored; world-to-camera.
    Ace,
    /// kapture `sensors/trajectories.txt`: `timestamp, device_id, qw, qx, qy, qz, tx, ty, tz`,
    /// world-to-device; the image names come from `records_camera.txt` beside it.
    Kapture,
    /// The map-free benchmark's `pose_<scene>.txt` (submission) and `poses.txt` (ground truth):
    /// `frame_path qw qx qy qz tx ty tz [confidence]`, world-to-camera.
    Mapfree,
    /// Cambridge Landmarks `dataset_train.txt` / `dataset_test.txt`: three header lines, then
    /// `image X Y Z W P Q R`: the camera centre and the world-to-camera rotation (as DSAC*'s
    /// `setup_cambridge.py` reads it: `t = −R(q)·c`).
    Cambridge,
    /// COLMAP `images.txt` (hloc's `read_write_model.read_images_text`, the ground truth of hloc's
    /// Cambridge and 7-Scenes pipelines): `IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME`, each
    /// followed by one line of 2D points (ignored, possibly empty); world-to-camera.
    Colmap,
}

impl PoseFormat {
    /// Every format, in the order of the module docs.
    pub const ALL: [PoseFormat; 8] = [
        PoseFormat::Rio10,
        PoseFormat::Hloc,
        PoseFormat::Pgt,
        PoseFormat::Ace,
        PoseFormat::Kapture,
        PoseFormat::Mapfree,
        PoseFormat::Cambridge,
        PoseFormat::Colmap,
    ];

    /// The name used on the command line (`rio10`, `hloc`, `pgt`, `ace`, `kapture`, `mapfree`).
    pub fn name(self) -> &'static str {
        match self {
            PoseFormat::Rio10 => "rio10",
            PoseFormat::Hloc => "hloc",
            PoseFormat::Pgt => "pgt",
            PoseFormat::Ace => "ace",
            PoseFormat::Kapture => "kapture",
            PoseFormat::Mapfree => "mapfree",
            PoseFormat::Cambridge => "cambridge",
            PoseFormat::Colmap => "colmap",
        }
    }

    /// The format called `name` ([`PoseFormat::name`]; `ltvl` and `dsac` are accepted for hloc
    /// and ace).
    pub fn from_name(name: &str) -> Option<PoseFormat> {
        match name {
            "ltvl" => Some(PoseFormat::Hloc),
            "dsac" | "dsacstar" => Some(PoseFormat::Ace),
            _ => PoseFormat::ALL.into_iter().find(|f| f.name() == name),
        }
    }

    /// The convention of the format's poses.
    /// Cambridge's translation is the camera centre (camera-to-world) while its rotation is
    /// world-to-camera; it is listed as camera-to-world, the meaning of its position.
    pub fn convention(self) -> Convention {
        match self {
            PoseFormat::Rio10 | PoseFormat::Cambridge => Convention::CameraToWorld,
            _ => Convention::WorldToCamera,
        }
    }
}

/// One entry of a pose file.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseEntry {
    /// The image (or frame) name as written in the file; for kapture the image path of
    /// `records_camera.txt`, else `timestamp/device_id`.
    pub name: String,
    /// Camera-to-world pose; `None` = the file says "no pose" (NaN, infinite, zero quaternion).
    pub pose: Option<Pose>,
    /// Map-free's per-frame confidence (ninth field), when present.
    pub confidence: Option<f64>,
    /// The pseudo-ground-truth files' focal length in pixels (ninth field), when present.
    pub focal: Option<f64>,
    /// 1-based line of the file (0 for entries made in memory).
    pub line: usize,
}

impl PoseEntry {
    /// An entry made in memory.
    pub fn new(name: impl Into<String>, pose: Option<Pose>) -> PoseEntry {
        PoseEntry { name: name.into(), pose, confidence: None, focal: None, line: 0 }
    }
}

/// A parsed pose file: its entries in file order (a name repeated later replaces the earlier
/// entry in place) and what the parser accepted or skipped.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseFile {
    /// The format it was read as.
    pub format: PoseFormat,
    /// Where it came from (for messages).
    pub path: PathBuf,
    /// The entries, first occurrence order.
    pub entries: Vec<PoseEntry>,
    pub(crate) issues: ParseIssues,
}

impl PoseFile {
    /// Reads `path` as `format`. Kapture reads `records_camera.txt` from the folder of `path` for
    /// the image names when it exists.
    pub fn read(path: impl AsRef<Path>, format: PoseFormat, options: ParseOptions) -> Result<PoseFile> {
        let path = path.as_ref();
        let text = read_text(path)?;
        let records = if format == PoseFormat::Kapture {
            let records = path.with_file_name("records_camera.txt");
            if records.is_file() {
                Some(read_records_camera(&records)?)
            } else {
                None
            }
        } else {
            None
        };
        PoseFile::parse_with_records(&text, path, format, options, records.as_ref())
    }

    /// Parses `text` as `format`; `path` is used in messages only (kapture names are
    /// `timestamp/device_id`).
    pub fn parse(
        text: &str,
        path: impl AsRef<Path>,
        format: PoseFormat,
        options: ParseOptions,
    ) -> Result<PoseFile> {
        PoseFile::parse_with_records(text, path.as_ref(), format, options, None)
    }

    fn parse_with_records(
        text: &str,
        path: &Path,
        format: PoseFormat,
        options: ParseOptions,
        records: Option<&HashMap<(String, String), String>>,
    ) -> Result<PoseFile> {
        if format == PoseFormat::Rio10 {
            let p = Predictions::parse(text, path, String::new(), options)?;
            return Ok(PoseFile::from_predictions(&p));
        }
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut out = PoseFile {
            format,
            path: path.to_path_buf(),
            entries: Vec::new(),
            issues: ParseIssues::default(),
        };
        let mut index_of: HashMap<String, usize> = HashMap::new();
        // COLMAP: the line after an image line is its 2D points, whatever it holds.
        let mut points_line_next = false;
        for (i, raw) in text.lines().enumerate() {
            let line_no = i + 1;
            let line = raw.trim();
            if format == PoseFormat::Cambridge && line_no <= 3 {
                continue;
            }
            if points_line_next {
                points_line_next = false;
                continue;
            }
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            points_line_next = format == PoseFormat::Colmap;
            match parse_line(line, format, records) {
                Ok(parsed) => {
                    let issue =
                        |message: String| LineIssue { line: line_no, frame: parsed.name.clone(), message };
                    if let Some(norm) = parsed.non_unit_norm {
                        out.issues
                            .non_unit_quaternions
                            .push(issue(format!("quaternion norm {norm:.6}, normalised")));
                    }
                    if let Some(why) = &parsed.no_pose {
                        out.issues.no_prediction.push(issue(why.clone()));
                    }
                    let entry = PoseEntry {
                        name: parsed.name.clone(),
                        pose: parsed.pose,
                        confidence: parsed.confidence,
                        focal: parsed.focal,
                        line: line_no,
                    };
                    if let Some(&k) = index_of.get(&parsed.name) {
                        let first = out.entries[k].line;
                        out.issues.duplicates.push(issue(format!(
                            "name repeated (first on line {first}); this line replaces the earlier one"
                        )));
                        out.entries[k] = entry;
                    } else {
                        index_of.insert(parsed.name.clone(), out.entries.len());
                        out.entries.push(entry);
                    }
                }
                Err((name, message)) => {
                    if !options.lenient {
                        return Err(Error::parse(path, Some(line_no), message));
                    }
                    out.issues.skipped.push(LineIssue { line: line_no, frame: name, message });
                }
            }
        }
        Ok(out)
    }

    /// The entries of RIO10 predictions (frame ids as names).
    pub fn from_predictions(p: &Predictions) -> PoseFile {
        let entries = p.poses.iter().map(|(id, pose)| PoseEntry::new(id.clone(), *pose)).collect();
        PoseFile { format: PoseFormat::Rio10, path: p.path.clone(), entries, issues: p.issues.clone() }
    }

    /// The entries as RIO10 predictions of `method`, each name mapped to a frame id with
    /// [`frame_key`]. A name that does not map to `<sequence>/frame-<digits>` is an
    /// [`Error::Invalid`] naming the file and the line.
    pub fn to_predictions(&self, method: &str) -> Result<Predictions> {
        let mut poses = BTreeMap::new();
        for e in &self.entries {
            let key = frame_key(&e.name);
            if !crate::dataset::is_frame_id(&key) {
                return Err(Error::invalid(
                    format!("{}:{}", self.path.display(), e.line),
                    format!(
                        "name `{}` does not name a RIO10 frame (`seqXX_YY/frame-NNNNNN[.color.jpg]`)",
                        e.name
                    ),
                ));
            }
            poses.insert(key, e.pose);
        }
        Ok(Predictions {
            method: method.to_string(),
            path: self.path.clone(),
            poses,
            issues: self.issues.clone(),
        })
    }

    /// Number of entries with a pose.
    pub fn valid_count(&self) -> usize {
        self.entries.iter().filter(|e| e.pose.is_some()).count()
    }

    /// Lines skipped in lenient mode.
    pub fn skipped_lines(&self) -> usize {
        self.issues.skipped.len()
    }

    /// Lines that said "no pose" (NaN, infinite, zero quaternion).
    pub fn no_pose_lines(&self) -> usize {
        self.issues.no_prediction.len()
    }
}

/// The key two pose files are matched by: the name with a trailing image extension
/// (`.color.jpg`, `.color.png`, `.jpg`, `.jpeg`, `.png`) removed, so `seq01_02/frame-000000`,
/// `seq01_02/frame-000000.color.jpg` and `seq01_02/frame-000000.png` meet.
pub fn frame_key(name: &str) -> String {
    for ext in [".color.jpg", ".color.png", ".jpg", ".jpeg", ".png", ".JPG", ".PNG"] {
        if let Some(stem) = name.strip_suffix(ext) {
            return stem.to_string();
        }
    }
    name.to_string()
}

/// Detects the format of a pose file from its text where that is unambiguous: Cambridge's
/// `Visual Landmark Dataset` header → cambridge; COLMAP's `# Image list with two lines of data per
/// image` header → colmap; a `#` line that mentions kapture, or every pose line of 9 comma-separated fields → kapture; every pose line of
/// 8 fields starting with a RIO10 frame id → rio10; every pose line of more than 9 fields, not
/// all starting with a RIO10 frame id → ace (its extra columns). Anything else (hloc, pgt and
/// map-free lines look alike) is `None`: pass the format.
pub fn detect_format(text: &str) -> Option<PoseFormat> {
    let mut counts = Vec::new();
    let mut all_frame_ids = true;
    let mut all_kapture = true;
    if text.trim_start_matches('\u{feff}').starts_with("Visual Landmark Dataset") {
        return Some(PoseFormat::Cambridge);
    }
    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if line.starts_with('#') {
            if line.contains("kapture") {
                return Some(PoseFormat::Kapture);
            }
            if line.starts_with("# Image list with two lines of data per image") {
                return Some(PoseFormat::Colmap);
            }
            continue;
        }
        all_kapture &= line.split(',').count() == 9;
        let fields: Vec<&str> = line.split_whitespace().collect();
        all_frame_ids &= crate::dataset::is_frame_id(fields[0]);
        counts.push(fields.len());
    }
    if counts.is_empty() {
        return None;
    }
    if all_kapture {
        return Some(PoseFormat::Kapture);
    }
    if counts.iter().all(|&n| n == 8) && all_frame_ids {
        return Some(PoseFormat::Rio10);
    }
    if counts.iter().all(|&n| n > 9) && !all_frame_ids {
        return Some(PoseFormat::Ace);
    }
    None
}

/// Writes `entries` (camera-to-world) to `path` in `format`, atomically. Entries without a pose
/// are written as `NaN` fields (RIO10's "no prediction"; every reader here reads them as no pose);
/// map-free entries without a confidence get none (8 fields). Kapture writes `trajectories.txt`
/// to `path` and `records_camera.txt` beside it (timestamps are the entry indices, the device is
/// `camera`). RIO10 names are mapped with [`frame_key`] and must be frame ids.
///
/// Errors: [`Error::Invalid`] for a name the format cannot hold (whitespace, a comma in kapture,
/// not a frame id in RIO10), [`Error::Output`] when a file cannot be written.
pub fn write_pose_file(path: impl AsRef<Path>, format: PoseFormat, entries: &[PoseEntry]) -> Result<()> {
    let path = path.as_ref();
    for e in entries {
        if e.name.is_empty() || e.name.chars().any(char::is_whitespace) {
            return Err(Error::invalid(
                path.display().to_string(),
                format!("name `{}` is empty or holds whitespace; a pose line cannot hold it", e.name),
            ));
        }
    }
    if format == PoseFormat::Rio10 {
        let mut preds = Vec::with_capacity(entries.len());
        for e in entries {
            let key = frame_key(&e.name);
            if !crate::dataset::is_frame_id(&key) {
                return Err(Error::invalid(
                    path.display().to_string(),
                    format!("name `{}` is not a RIO10 frame id (`seqXX_YY/frame-NNNNNN`)", e.name),
                ));
            }
            preds.push((key, e.pose));
        }
        return crate::dataset::write_predictions(path, &preds);
    }
    let w2c = |p: &Option<Pose>| -> Option<[f64; 7]> {
        let p = p.as_ref().filter(|p| p.is_valid())?;
        let m = p.camera_from_world();
        let q = DQuat::from_mat4(&m).normalize();
        let t = m.w_axis.truncate();
        Some([q.w, q.x, q.y, q.z, t.x, t.y, t.z])
    };
    let nan7 = "NaN NaN NaN NaN NaN NaN NaN";
    let mut s = String::new();
    match format {
        PoseFormat::Kapture => {
            let mut records = String::from("# kapture format: 1.1\n# timestamp, device_id, image_path\n");
            s.push_str("# kapture format: 1.1\n# timestamp, device_id, qw, qx, qy, qz, tx, ty, tz\n");
            for (i, e) in entries.iter().enumerate() {
                if e.name.contains(',') {
                    return Err(Error::invalid(
                        path.display().to_string(),
                        format!("name `{}` holds a comma; kapture records cannot hold it", e.name),
                    ));
                }
                match w2c(&e.pose) {
                    Some(v) => writeln!(
                        s,
                        "{i}, camera, {}, {}, {}, {}, {}, {}, {}",
                        v[0], v[1], v[2], v[3], v[4], v[5], v[6]
                    ),
                    None => writeln!(s, "{i}, camera, NaN, NaN, NaN, NaN, NaN, NaN, NaN"),
                }
                .expect("string");
                writeln!(records, "{i}, camera, {}", e.name).expect("string");
            }
            crate::atomic_write::write_atomic_bytes(
                &path.with_file_name("records_camera.txt"),
                records.as_bytes(),
            )?;
        }
        PoseFormat::Cambridge => {
            s.push_str("Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\n");
            for e in entries {
                match e.pose.as_ref().filter(|p| p.is_valid()) {
                    Some(p) => {
                        let c = p.center();
                        let q = p.quat().conjugate();
                        writeln!(s, "{} {} {} {} {} {} {} {}", e.name, c.x, c.y, c.z, q.w, q.x, q.y, q.z)
                    }
                    None => writeln!(s, "{} {nan7}", e.name),
                }
                .expect("string");
            }
        }
        PoseFormat::Colmap => {
            s.push_str("# Image list with two lines of data per image:\n");
            s.push_str("#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n");
            for (i, e) in entries.iter().enumerate() {
                match w2c(&e.pose) {
                    Some(v) => writeln!(
                        s,
                        "{} {} {} {} {} {} {} {} 1 {}\n",
                        i + 1,
                        v[0],
                        v[1],
                        v[2],
                        v[3],
                        v[4],
                        v[5],
                        v[6],
                        e.name
                    ),
                    None => writeln!(s, "{} {nan7} 1 {}\n", i + 1, e.name),
                }
                .expect("string");
            }
        }
        _ => {
            for e in entries {
                match w2c(&e.pose) {
                    Some(v) => {
                        write!(s, "{} {} {} {} {} {} {} {}", e.name, v[0], v[1], v[2], v[3], v[4], v[5], v[6])
                    }
                    None => write!(s, "{} {nan7}", e.name),
                }
                .expect("string");
                match (format, e.confidence, e.focal) {
                    (PoseFormat::Mapfree, Some(c), _) => write!(s, " {c}").expect("string"),
                    (PoseFormat::Pgt, _, Some(f)) => write!(s, " {f}").expect("string"),
                    _ => {}
                }
                s.push('\n');
            }
        }
    }
    crate::atomic_write::write_atomic_bytes(path, s.as_bytes())
}

/// The rule that flags a prediction file written in the other convention, and its verdict.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ConventionCheck {
    /// Frames with both a ground-truth and a predicted pose.
    pub frames: usize,
    /// Median distance between predicted and ground-truth camera centres, metres, as read.
    pub median_as_read_m: f64,
    /// The same median after inverting every prediction.
    pub median_inverted_m: f64,
}

impl ConventionCheck {
    /// The factor by which the median must fall: 10.
    pub const FACTOR: f64 = 10.0;
    /// Frames needed before the check says anything: 3.
    pub const MIN_FRAMES: usize = 3;

    /// True when the predictions look inverted: at least [`ConventionCheck::MIN_FRAMES`] frames
    /// and `median_inverted_m · 10 ≤ median_as_read_m` with `median_as_read_m > 0`.
    pub fn looks_swapped(&self) -> bool {
        self.frames >= Self::MIN_FRAMES
            && self.median_as_read_m > 0.0
            && self.median_inverted_m * Self::FACTOR <= self.median_as_read_m
    }
}

/// Compares each prediction with the ground truth of the same [`frame_key`] (both camera-to-world
/// as read) and with its inverse; `None` when no frame has both.
pub fn convention_check<'a>(
    ground_truth: &HashMap<String, Pose>,
    predictions: impl IntoIterator<Item = (&'a str, &'a Pose)>,
) -> Option<ConventionCheck> {
    let mut as_read = Vec::new();
    let mut inverted = Vec::new();
    for (name, p) in predictions {
        let Some(gt) = ground_truth.get(&frame_key(name)) else { continue };
        if !p.is_valid() || !gt.is_valid() {
            continue;
        }
        as_read.push((p.center() - gt.center()).length());
        let inv = Pose::new(p.camera_from_world());
        inverted.push((inv.center() - gt.center()).length());
    }
    if as_read.is_empty() {
        return None;
    }
    Some(ConventionCheck {
        frames: as_read.len(),
        median_as_read_m: median(&mut as_read),
        median_inverted_m: median(&mut inverted),
    })
}

/// [`convention_check`] of a pose file, with a `log::warn!` naming the file, the convention it was
/// read in and the one that fits, when [`ConventionCheck::looks_swapped`]. Returns the check.
pub fn convention_warning(file: &PoseFile, ground_truth: &HashMap<String, Pose>) -> Option<ConventionCheck> {
    let check = convention_check(
        ground_truth,
        file.entries.iter().filter_map(|e| e.pose.as_ref().map(|p| (e.name.as_str(), p))),
    )?;
    if check.looks_swapped() {
        let read = file.format.convention();
        log::warn!(
            "{}: the poses look {} but were read as {} ({}): the median distance to the ground-truth camera \
             centres is {:.3} m as read and {:.3} m with every pose inverted ({} frames); check --format",
            file.path.display(),
            read.other().name(),
            read.name(),
            file.format.name(),
            check.median_as_read_m,
            check.median_inverted_m,
            check.frames
        );
    }
    Some(check)
}

/// Median of `v` (mean of the two middle values for an even count); sorts `v`.
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
        Error::parse(path, Some(line), "not valid UTF-8 text")
    })
}

/// kapture `records_camera.txt`: `timestamp, device_id, image_path` → (timestamp, device) → path.
fn read_records_camera(path: &Path) -> Result<HashMap<(String, String), String>> {
    let text = read_text(path)?;
    let mut out = HashMap::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 3 || fields.iter().any(|f| f.is_empty()) {
            return Err(Error::parse(
                path,
                Some(i + 1),
                format!("expected 3 fields (timestamp, device_id, image_path), found {}", fields.len()),
            ));
        }
        out.insert((fields[0].to_string(), fields[1].to_string()), fields[2].to_string());
    }
    Ok(out)
}

struct ParsedLine {
    name: String,
    pose: Option<Pose>,
    confidence: Option<f64>,
    focal: Option<f64>,
    no_pose: Option<String>,
    non_unit_norm: Option<f64>,
}

const FIELDS: [&str; 7] = ["qw", "qx", "qy", "qz", "tx", "ty", "tz"];

fn parse_line(
    line: &str,
    format: PoseFormat,
    records: Option<&HashMap<(String, String), String>>,
) -> std::result::Result<ParsedLine, (String, String)> {
    let (name, numbers): (String, Vec<&str>) = if format == PoseFormat::Kapture {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 9 {
            return Err((
                String::new(),
                format!("expected 9 comma-separated fields (timestamp, device_id, qw, qx, qy, qz, tx, ty, tz), found {}", fields.len()),
            ));
        }
        let key = (fields[0].to_string(), fields[1].to_string());
        let name = match records {
            Some(r) => r.get(&key).cloned().ok_or_else(|| {
                (
                    String::new(),
                    format!("timestamp {} device {} has no image in records_camera.txt", key.0, key.1),
                )
            })?,
            None => format!("{}/{}", key.0, key.1),
        };
        (name, fields[2..].to_vec())
    } else if format == PoseFormat::Colmap {
        let tokens: Vec<&str> = line.split_whitespace().collect();
        if tokens.len() < 10 {
            return Err((
                String::new(),
                format!(
                    "expected 10 fields (IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME), found {}",
                    tokens.len()
                ),
            ));
        }
        (tokens[9].to_string(), tokens[1..8].to_vec())
    } else {
        let tokens: Vec<&str> = line.split_whitespace().collect();
        let name = tokens[0].to_string();
        let n = tokens.len();
        let ok = match format {
            PoseFormat::Hloc | PoseFormat::Cambridge => n == 8,
            PoseFormat::Pgt | PoseFormat::Mapfree => n == 8 || n == 9,
            PoseFormat::Ace => n >= 8,
            PoseFormat::Rio10 | PoseFormat::Kapture | PoseFormat::Colmap => unreachable!("parsed elsewhere"),
        };
        if !ok {
            let expected = match format {
                PoseFormat::Hloc => "8 fields (name qw qx qy qz tx ty tz)",
                PoseFormat::Cambridge => "8 fields (image X Y Z W P Q R)",
                PoseFormat::Pgt => "8 or 9 fields (rgb_file qw qx qy qz tx ty tz [focal])",
                PoseFormat::Mapfree => "8 or 9 fields (frame_path qw qx qy qz tx ty tz [confidence])",
                _ => "at least 8 fields (file qw qx qy qz tx ty tz …)",
            };
            return Err((name, format!("expected {expected}, found {n}")));
        }
        let keep = if format == PoseFormat::Ace { 8 } else { n };
        (name, tokens[1..keep].to_vec())
    };
    let mut v = Vec::with_capacity(numbers.len());
    for (k, token) in numbers.iter().enumerate() {
        let field =
            FIELDS.get(k).copied().unwrap_or(if format == PoseFormat::Pgt { "focal" } else { "confidence" });
        v.push(
            token
                .parse::<f64>()
                .map_err(|_| (name.clone(), format!("field {field} is not a number: `{token}`")))?,
        );
    }
    let mut parsed =
        ParsedLine { name, pose: None, confidence: None, focal: None, no_pose: None, non_unit_norm: None };
    if let Some(&extra) = v.get(7) {
        match format {
            PoseFormat::Pgt => {
                if !(extra.is_finite() && extra > 0.0) {
                    return Err((parsed.name, format!("focal length {extra} is not a positive number")));
                }
                parsed.focal = Some(extra);
            }
            PoseFormat::Mapfree if extra.is_finite() => parsed.confidence = Some(extra),
            _ => {}
        }
    }
    if v[..7].iter().any(|x| !x.is_finite())
        || (format == PoseFormat::Mapfree && v.get(7).is_some_and(|c| !c.is_finite()))
    {
        parsed.no_pose = Some("NaN or infinite value: no pose".into());
        return Ok(parsed);
    }
    // Cambridge: X Y Z first, then the quaternion.
    let v: Vec<f64> = if format == PoseFormat::Cambridge { [&v[3..7], &v[0..3]].concat() } else { v };
    let q = DQuat::from_xyzw(v[1], v[2], v[3], v[0]);
    let norm = q.length();
    if norm.is_nan() || norm <= 1e-12 {
        parsed.no_pose = Some("zero quaternion: no pose".into());
        return Ok(parsed);
    }
    parsed.non_unit_norm = ((norm - 1.0).abs() > crate::dataset::QUATERNION_NORM_TOLERANCE).then_some(norm);
    let q = q / norm;
    let t = DVec3::new(v[4], v[5], v[6]);
    // World-to-camera (R, t): the camera-to-world pose is (Rᵀ, −Rᵀ·t).
    let pose = match format.convention() {
        Convention::CameraToWorld if format == PoseFormat::Cambridge => {
            Pose::from_quat_translation(q.conjugate(), t)
        }
        Convention::CameraToWorld => Pose::from_quat_translation(q, t),
        Convention::WorldToCamera => {
            let r = q.conjugate();
            Pose::from_quat_translation(r, -(r * t))
        }
    };
    parsed.pose = Some(pose);
    Ok(parsed)
}

#[cfg(test)]
mod tests;
