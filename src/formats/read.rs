//! Reading pose files: [`PoseFile::read`] / [`PoseFile::parse`] of every format, line by line,
//! and [`detect_format`] from a file's text.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use glam::{DQuat, DVec3};

use super::{frame_key, Convention, PoseEntry, PoseFile, PoseFormat};
use crate::camera::Pose;
use crate::dataset::{LineIssue, ParseIssues, ParseOptions, Predictions};
use crate::error::{escaped, Error, Result};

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
                        // map-free's script skips a line without a pose before it keys it, so
                        // such a line does not replace an earlier pose there.
                        let keep = format == PoseFormat::Mapfree
                            && entry.pose.is_none()
                            && out.entries[k].pose.is_some();
                        out.issues.duplicates.push(issue(if keep {
                            format!(
                                "name repeated (first on line {first}); this line has no pose and is ignored"
                            )
                        } else {
                            format!(
                                "name repeated (first on line {first}); this line replaces the earlier one"
                            )
                        }));
                        if !keep {
                            out.entries[k] = entry;
                        }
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
                        escaped(&e.name)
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

    /// The first line skipped in lenient mode, as `line N: what is wrong`.
    pub fn first_skipped(&self) -> Option<String> {
        self.issues.skipped.first().map(|i| format!("line {}: {}", i.line, i.message))
    }

    /// Lines that said "no pose" (NaN, infinite, zero quaternion).
    pub fn no_pose_lines(&self) -> usize {
        self.issues.no_prediction.len()
    }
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
                    format!(
                        "timestamp `{}` device `{}` has no image in records_camera.txt",
                        escaped(&key.0),
                        escaped(&key.1)
                    ),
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
            token.parse::<f64>().map_err(|_| {
                (name.clone(), format!("field {field} is not a number: `{}`", escaped(token)))
            })?,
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
