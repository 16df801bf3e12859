//! The pose-line format of ground-truth and prediction files (docs/README.md §5, §11): one line per frame,
//! `seqXX_YY/frame-NNNNNN qw qx qy qz tx ty tz` (camera-to-world, scalar-first quaternion,
//! metres), separated by any whitespace. `GT_RIO10.txt` and every method's prediction file use it;
//! this module is its one reader ([`Predictions`]) and its one writer ([`write_predictions`]).
//!
//! * Lines whose first non-blank character is `#` and blank lines are ignored.
//! * `NaN` (any case) or infinite tokens mean "no prediction" for that frame, as does a zero
//!   quaternion (the pose matrix would not be invertible).
//! * Non-unit quaternions are normalised; a warning is recorded when `|‖q‖ − 1| > 1e-3`.
//! * A later line for the same frame replaces an earlier one (recorded as a duplicate).
//! * A malformed line (wrong number of fields, a token that is not a number, a frame id that is not
//!   `<sequence>/frame-<digits>`) is an [`Error::Parse`] naming the file and the 1-based line, or —
//!   with `lenient` — a skipped line that is counted and listed.
//!
//! Problems that are accepted are recorded in [`ParseIssues`] and reported by the evaluation.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};

use crate::camera::Pose;
use crate::error::{Error, Result};

/// Tolerance on `|‖q‖ − 1|` above which a non-unit quaternion is reported.
pub(crate) const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// A problem found on one line of a prediction file.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub(crate) struct LineIssue {
    /// 1-based line number.
    pub line: usize,
    /// The frame id of the line (empty when the line could not be split).
    pub frame: String,
    /// What is wrong.
    pub message: String,
}

/// Everything the parser noticed but accepted (or, when lenient, skipped).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub(crate) struct ParseIssues {
    /// Lines that repeat an earlier frame id (the later line wins).
    pub duplicates: Vec<LineIssue>,
    /// Lines with NaN/infinite tokens or a zero quaternion: recorded as "no prediction".
    pub no_prediction: Vec<LineIssue>,
    /// Lines whose quaternion norm differs from 1 by more than [`QUATERNION_NORM_TOLERANCE`]
    /// (normalised and used).
    pub non_unit_quaternions: Vec<LineIssue>,
    /// Malformed lines skipped in lenient mode.
    pub skipped: Vec<LineIssue>,
}

/// The parsed predictions of one method.
#[derive(Clone, Debug, PartialEq)]
pub struct Predictions {
    /// The method's name: the file stem (`results/grove.txt` → `grove`).
    pub method: String,
    /// Where the predictions came from (for messages).
    pub path: PathBuf,
    /// Frame id → predicted pose; `None` = the file says "no prediction" (NaN tokens).
    pub poses: BTreeMap<String, Option<Pose>>,
    /// Accepted problems (reported by the evaluation).
    pub(crate) issues: ParseIssues,
}

/// Parser options.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ParseOptions {
    /// Skip malformed lines (counted in `ParseIssues::skipped`) instead of failing.
    pub lenient: bool,
}

impl Predictions {
    /// Predictions made in memory (another Rust tool's output, a simulated method): `(frame id,
    /// pose)` pairs, `None` = no prediction. A pose with non-finite entries counts as no prediction
    /// and is listed in `ParseIssues::no_prediction` (its `line` is the 1-based entry number);
    /// a repeated frame id is listed in `ParseIssues::duplicates` and the later entry wins.
    pub fn from_poses(method: &str, poses: impl IntoIterator<Item = (String, Option<Pose>)>) -> Predictions {
        let mut out = Predictions {
            method: method.to_string(),
            path: PathBuf::from(format!("<{method}>")),
            poses: BTreeMap::new(),
            issues: ParseIssues::default(),
        };
        for (i, (frame, pose)) in poses.into_iter().enumerate() {
            let issue =
                |message: &str| LineIssue { line: i + 1, frame: frame.clone(), message: message.into() };
            let pose = match pose {
                Some(p) if !p.is_valid() => {
                    out.issues.no_prediction.push(issue("non-finite pose: no prediction"));
                    None
                }
                other => other,
            };
            if out.poses.contains_key(&frame) {
                out.issues.duplicates.push(issue("frame repeated; the later entry wins"));
            }
            out.poses.insert(frame, pose);
        }
        out
    }

    /// Reads and parses a prediction file; the method name is the file stem.
    pub fn read(path: impl AsRef<Path>, options: ParseOptions) -> Result<Predictions> {
        read_pose_lines(path.as_ref(), options, false)
    }

    /// Parses prediction text; `path` is used in messages only.
    pub fn parse(
        text: &str,
        path: impl AsRef<Path>,
        method: impl Into<String>,
        options: ParseOptions,
    ) -> Result<Predictions> {
        parse_pose_lines(text, path.as_ref(), method.into(), options, false)
    }

    /// Number of frame ids with a valid predicted pose.
    pub fn valid_count(&self) -> usize {
        self.poses.values().filter(|p| p.is_some()).count()
    }
}

/// The header comment that [`write_predictions`] writes: `# frames: N`, the number of pose lines
/// that follow. A reader that finds it refuses a file with another number of lines (a truncated
/// or appended file).
const FRAMES_HEADER: &str = "# frames:";

/// Parses pose lines (module docs). With `strict` (`GT_RIO10.txt`), a frame listed twice and a
/// quaternion whose norm is off by more than [`QUATERNION_NORM_TOLERANCE`] are errors too.
fn parse_pose_lines(
    text: &str,
    path: &Path,
    method: String,
    options: ParseOptions,
    strict: bool,
) -> Result<Predictions> {
    // A UTF-8 byte-order mark (Windows editors) is not part of the first line.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut poses = BTreeMap::new();
    let mut lines_of: BTreeMap<String, usize> = BTreeMap::new();
    let mut issues = ParseIssues::default();
    let mut header: Option<(usize, usize)> = None;
    let mut pose_lines = 0;
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        if line.starts_with('#') {
            if let Some(n) = line.strip_prefix(FRAMES_HEADER) {
                let n = n.trim().parse::<usize>().map_err(|_| {
                    Error::parse(
                        path,
                        Some(line_no),
                        format!("`{FRAMES_HEADER} N` header with a bad count: `{}`", escaped(line)),
                    )
                })?;
                if let Some((first, _)) = header {
                    return Err(Error::parse(
                        path,
                        Some(line_no),
                        format!("second `{FRAMES_HEADER}` header (first on line {first})"),
                    ));
                }
                header = Some((line_no, n));
            }
            continue;
        }
        pose_lines += 1;
        match parse_line(line) {
            Ok(parsed) => {
                let issue = |message: String| LineIssue { line: line_no, frame: parsed.id.clone(), message };
                if let Some(norm) = parsed.non_unit_norm {
                    if strict {
                        return Err(Error::parse(
                            path,
                            Some(line_no),
                            format!(
                                "frame {}: quaternion norm {} is not 1 (tolerance {QUATERNION_NORM_TOLERANCE:e}); ground truth must be exact",
                                escaped(&parsed.id),
                                fmt_norm(norm)
                            ),
                        ));
                    }
                    issues
                        .non_unit_quaternions
                        .push(issue(format!("quaternion norm {}, normalised", fmt_norm(norm))));
                }
                if let Some(why) = &parsed.no_prediction {
                    issues.no_prediction.push(issue(why.clone()));
                }
                if let Some(first) = lines_of.insert(parsed.id.clone(), line_no) {
                    if strict {
                        return Err(Error::parse(
                            path,
                            Some(line_no),
                            format!(
                                "frame {} is listed twice (lines {first} and {line_no})",
                                escaped(&parsed.id)
                            ),
                        ));
                    }
                    issues.duplicates.push(issue(format!(
                        "frame predicted again (first on line {first}); this line replaces the earlier one"
                    )));
                }
                poses.insert(parsed.id.clone(), parsed.pose);
            }
            Err((frame, message)) => {
                if !options.lenient {
                    return Err(Error::parse(path, Some(line_no), message));
                }
                issues.skipped.push(LineIssue { line: line_no, frame, message });
            }
        }
    }
    if let Some((line, n)) = header {
        if n != pose_lines {
            return Err(Error::parse(
                path,
                Some(line),
                format!("the header says {n} frames but the file has {pose_lines} pose lines: truncated or edited"),
            ));
        }
    }
    Ok(Predictions { method, path: path.to_path_buf(), poses, issues })
}

/// A quaternion norm for a message: six decimals from 1e-3 to 1e6, else in scientific notation
/// (a norm of 1e-160 or 1e160 stays readable and never prints as `0.000000`).
fn fmt_norm(norm: f64) -> String {
    if (1e-3..1e6).contains(&norm) {
        format!("{norm:.6}")
    } else {
        format!("{norm:.6e}")
    }
}

pub(crate) use crate::error::escaped;

/// Reads a pose-line file: [`Predictions::read`], or with `strict` the rules of `GT_RIO10.txt`.
fn read_pose_lines(path: &Path, options: ParseOptions, strict: bool) -> Result<Predictions> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
        Error::parse(path, Some(line), "not valid UTF-8 text")
    })?;
    let method = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    parse_pose_lines(&text, path, method, options, strict)
}

/// Writes a pose-line file (docs/formats.md (§11)): a `#` header comment, a `# frames: N` line with the number
/// of entries (readers refuse a file whose line count disagrees: a truncated file), then one line per entry,
/// `seqXX_YY/frame-NNNNNN qw qx qy qz tx ty tz` (camera-to-world), `NaN` tokens for `None` or a
/// pose that is not finite. The format of prediction files and of `GT_RIO10.txt`; numbers use
/// Rust's shortest round-trip formatting, so [`Predictions::read`] gives the same `f64` values back.
///
/// The file is written atomically (`crate::atomic_write`): on failure nothing is left.
///
/// Errors: [`Error::Output`] when the file cannot be written.
pub fn write_predictions(path: impl AsRef<Path>, predictions: &[(String, Option<Pose>)]) -> Result<()> {
    let path = path.as_ref();
    let mut s = String::from("# frame qw qx qy qz tx ty tz (camera-to-world, metres; NaN = no prediction)\n");
    writeln!(s, "{FRAMES_HEADER} {}", predictions.len()).expect("string");
    for (id, p) in predictions {
        match p {
            Some(p) if p.world_from_camera.is_finite() => {
                let v = p.to_wxyz_t();
                writeln!(s, "{id} {} {} {} {} {} {} {}", v[0], v[1], v[2], v[3], v[4], v[5], v[6])
                    .expect("string");
            }
            _ => writeln!(s, "{id} NaN NaN NaN NaN NaN NaN NaN").expect("string"),
        }
    }
    crate::atomic_write::write_atomic_bytes(path, s.as_bytes())
}

/// Reads a pose list (`GT_RIO10.txt`) strictly: [`Predictions::read`] without leniency, and a frame
/// listed twice (the error names both lines) or a quaternion whose norm is off by more than
/// `QUATERNION_NORM_TOLERANCE` is an [`Error::Parse`] with file and line too (predictions stay
/// lenient: normalised and recorded). A line without a pose (`NaN` tokens, zero quaternion) gives
/// a pose that is not [`Pose::is_valid`].
pub(crate) fn read_pose_list(path: &Path) -> Result<BTreeMap<String, Pose>> {
    let parsed = read_pose_lines(path, ParseOptions::default(), true)?;
    let nan = Pose::new(glam::DMat4::from_cols_array(&[f64::NAN; 16]));
    Ok(parsed.poses.into_iter().map(|(id, p)| (id, p.unwrap_or(nan))).collect())
}

struct ParsedLine {
    id: String,
    pose: Option<Pose>,
    no_prediction: Option<String>,
    non_unit_norm: Option<f64>,
}

/// True for `<sequence>/frame-<digits>` with a non-empty sequence name of ASCII letters, digits,
/// `_` and `-` (as `metadata.json` requires).
pub(crate) fn is_frame_id(id: &str) -> bool {
    let Some((seq, frame)) = id.split_once('/') else { return false };
    let Some(digits) = frame.strip_prefix("frame-") else { return false };
    !seq.is_empty()
        && seq.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
        && !digits.is_empty()
        && digits.bytes().all(|b| b.is_ascii_digit())
}

fn parse_number(token: &str) -> Option<f64> {
    // Rust's parser accepts "NaN", "nan", "inf", "-inf", "infinity" and ordinary decimals.
    token.parse::<f64>().ok()
}

fn parse_line(line: &str) -> std::result::Result<ParsedLine, (String, String)> {
    let tokens: Vec<&str> = line.split_whitespace().collect();
    let id = tokens[0].to_string();
    if !is_frame_id(&id) {
        return Err((
            String::new(),
            format!(
                "expected a frame id like `seq01_02/frame-000123` as the first field, found `{}`",
                escaped(tokens[0])
            ),
        ));
    }
    if tokens.len() != 8 {
        return Err((id, format!("expected 8 fields (frame qw qx qy qz tx ty tz), found {}", tokens.len())));
    }
    let mut v = [0.0f64; 7];
    for (k, token) in tokens[1..].iter().enumerate() {
        v[k] = parse_number(token).ok_or_else(|| {
            let field = ["qw", "qx", "qy", "qz", "tx", "ty", "tz"][k];
            (id.clone(), format!("field {field} is not a number: `{}`", escaped(token)))
        })?;
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Ok(ParsedLine {
            id,
            pose: None,
            no_prediction: Some("NaN or infinite value: no prediction".into()),
            non_unit_norm: None,
        });
    }
    // Normalised without overflow or underflow: scaled by the largest component first, so that
    // components of 1e160 or 1e-160 give the same rotation as the unit quaternion.
    let q = DQuat::from_xyzw(v[1], v[2], v[3], v[0]);
    let largest = v[..4].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if largest == 0.0 {
        return Ok(ParsedLine {
            id,
            pose: None,
            no_prediction: Some("zero quaternion: no prediction".into()),
            non_unit_norm: None,
        });
    }
    // In the ordinary range the plain division (so that results stay bit for bit those of the
    // plain normalisation); outside it, the scaled one.
    let plain = q.length();
    let (unit, norm) = if plain.is_finite() && plain > 1e-150 {
        (q / plain, plain)
    } else {
        let scaled = q / largest;
        let scaled_norm = scaled.length();
        // The norm itself, saturated at f64::MAX where it is beyond f64 (components near 1.8e308).
        (scaled / scaled_norm, (largest * scaled_norm).min(f64::MAX))
    };
    let non_unit_norm = ((norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE).then_some(norm);
    let pose = Pose::from_quat_translation(unit, DVec3::new(v[4], v[5], v[6]));
    Ok(ParsedLine { id, pose: Some(pose), no_prediction: None, non_unit_norm })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Predictions> {
        Predictions::parse(text, "p.txt", "p", ParseOptions::default())
    }

    fn line_of(e: Error) -> (Option<usize>, String) {
        match e {
            Error::Parse { line, message, path } => {
                assert_eq!(path, Path::new("p.txt"));
                (line, message)
            }
            other => panic!("expected a parse error, got {other}"),
        }
    }

    #[test]
    fn from_poses_records_invalid_and_repeated_entries() {
        let a = Pose::from_quat_translation(DQuat::IDENTITY, DVec3::new(1.0, 2.0, 3.0));
        let nan = Pose::from_quat_translation(DQuat::IDENTITY, DVec3::new(f64::NAN, 0.0, 0.0));
        let p = Predictions::from_poses(
            "m",
            [("s/f0".to_string(), Some(a)), ("s/f1".to_string(), Some(nan)), ("s/f0".to_string(), None)],
        );
        assert_eq!(p.poses.len(), 2);
        assert_eq!(p.poses["s/f0"], None, "the later entry wins");
        assert_eq!(p.poses["s/f1"], None);
        assert_eq!(p.issues.no_prediction.len(), 1);
        assert_eq!((p.issues.duplicates.len(), p.issues.duplicates[0].line), (1, 3));
        assert_eq!(p.valid_count(), 0);
    }

    #[test]
    fn good_file_with_comments_and_blank_lines() {
        let p = parse(
            "# header\n\nseq01_02/frame-000000 1 0 0 0 1 2 3\n  seq01_02/frame-000001\t0 1 0 0 0 0 0  \n",
        )
        .unwrap();
        assert_eq!(p.poses.len(), 2);
        let a = p.poses["seq01_02/frame-000000"].unwrap();
        assert_eq!(a.center(), DVec3::new(1.0, 2.0, 3.0));
        assert_eq!(p.issues, ParseIssues::default());
        assert_eq!(p.valid_count(), 2);
    }

    #[test]
    fn nan_tokens_are_no_prediction() {
        let p = parse(
            "seq01_02/frame-000000 NaN nan NaN NaN NaN NaN NaN\nseq01_02/frame-000001 1 0 0 0 inf 0 0\n",
        )
        .unwrap();
        assert_eq!(p.poses["seq01_02/frame-000000"], None);
        assert_eq!(p.poses["seq01_02/frame-000001"], None);
        assert_eq!(p.issues.no_prediction.len(), 2);
        assert_eq!(p.valid_count(), 0);
    }

    #[test]
    fn zero_quaternion_is_no_prediction() {
        let p = parse("seq01_02/frame-000000 0 0 0 0 1 1 1\n").unwrap();
        assert_eq!(p.poses["seq01_02/frame-000000"], None);
        assert_eq!(p.issues.no_prediction[0].line, 1);
    }

    #[test]
    fn non_unit_quaternion_is_normalised_and_reported() {
        let p =
            parse("seq01_02/frame-000000 2 0 0 0 0 0 0\nseq01_02/frame-000001 1.0005 0 0 0 0 0 0\n").unwrap();
        let q = p.poses["seq01_02/frame-000000"].unwrap().quat();
        assert!((q.length() - 1.0).abs() < 1e-12 && (q.w.abs() - 1.0).abs() < 1e-12);
        // Only the first is off by more than 1e-3.
        assert_eq!(p.issues.non_unit_quaternions.len(), 1);
        assert_eq!(p.issues.non_unit_quaternions[0].line, 1);
    }

    #[test]
    fn extreme_quaternion_scales_give_the_unit_rotation() {
        // A unit quaternion (w, x, y, z), then the same times 1e160, 1e-160 and 1e308.
        let (w, x, y, z) = (0.5f64, -0.5, 0.5, 0.5);
        let unit = parse(&format!("seq01_02/frame-000000 {w} {x} {y} {z} 1 2 3\n")).unwrap();
        let u = unit.poses["seq01_02/frame-000000"].unwrap().quat();
        for k in [1e160, 1e-160, 1e308, 1e-300] {
            let text = format!("seq01_02/frame-000000 {} {} {} {} 1 2 3\n", w * k, x * k, y * k, z * k);
            let p = parse(&text).unwrap();
            let q = p.poses["seq01_02/frame-000000"].unwrap_or_else(|| panic!("{k}: no pose")).quat();
            assert!(q.is_finite() && (q.length() - 1.0).abs() < 1e-12, "{k}: {q:?}");
            assert!((q.dot(u).abs() - 1.0).abs() < 1e-12, "{k}: {q:?} vs {u:?}");
            let msg = &p.issues.non_unit_quaternions[0].message;
            assert!(!msg.contains("inf") && !msg.contains("NaN") && !msg.contains("0.000000,"), "{k}: {msg}");
        }
        // Negative control: the plain norm of 1e160 components overflows, that of 1e-300 ones
        // underflows to 0, and that of 1e-160 ones is below the 1e-12 "zero" cut once used.
        assert!(!DQuat::from_xyzw(1e160, 1e160, 0.0, 0.0).length().is_finite());
        assert_eq!(DQuat::from_xyzw(1e-300, 0.0, 0.0, 0.0).length(), 0.0);
        assert!(DQuat::from_xyzw(1e-160, 0.0, 0.0, 0.0).length() < 1e-12);
        // All zero stays "no prediction".
        let p = parse("seq01_02/frame-000000 0 0 0 -0 1 2 3\n").unwrap();
        assert!(p.poses["seq01_02/frame-000000"].is_none());
    }

    #[test]
    fn later_duplicate_wins() {
        let p = parse("seq01_02/frame-000000 1 0 0 0 0 0 0\nseq01_02/frame-000000 1 0 0 0 5 0 0\n").unwrap();
        assert_eq!(p.poses["seq01_02/frame-000000"].unwrap().center().x, 5.0);
        assert_eq!(p.issues.duplicates.len(), 1);
        assert_eq!(p.issues.duplicates[0].line, 2);
    }

    #[test]
    fn malformed_lines_name_the_line() {
        let cases = [
            ("seq01_02/frame-000000 1 0 0 0 0 0\n", "expected 8 fields"),
            ("seq01_02/frame-000000 1 0 0 0 0 0 0 9\n", "expected 8 fields"),
            ("seq01_02/frame-000000 1 0 0 zero 0 0 0\n", "field qz is not a number"),
            ("frame-000000 1 0 0 0 0 0 0\n", "expected a frame id"),
            ("seq01_02/frame-00a000 1 0 0 0 0 0 0\n", "expected a frame id"),
            ("seq01_02/image-000000 1 0 0 0 0 0 0\n", "expected a frame id"),
            ("/frame-000000 1 0 0 0 0 0 0\n", "expected a frame id"),
            ("1 0 0 0 0 0 0 0\n", "expected a frame id"),
        ];
        for (text, needle) in cases {
            let text = format!("# comment\nseq01_02/frame-000009 1 0 0 0 0 0 0\n{text}");
            let (line, msg) = line_of(parse(&text).unwrap_err());
            assert_eq!(line, Some(3), "{text}");
            assert!(msg.contains(needle), "{msg} should contain {needle}");
        }
    }

    #[test]
    fn error_display_names_file_and_line() {
        let e = parse("seq01_02/frame-000000 1 0\n").unwrap_err();
        assert!(e.to_string().starts_with("p.txt:1: "), "{e}");
    }

    #[test]
    fn lenient_skips_and_counts() {
        let text = "seq01_02/frame-000000 1 0 0 0 0 0 0\nbad line\nseq01_02/frame-000001 1 0 0 x 0 0 0\n";
        let p = Predictions::parse(text, "p.txt", "p", ParseOptions { lenient: true }).unwrap();
        assert_eq!(p.poses.len(), 1);
        assert_eq!(p.issues.skipped.iter().map(|i| i.line).collect::<Vec<_>>(), vec![2, 3]);
        assert_eq!(p.issues.skipped[1].frame, "seq01_02/frame-000001");
    }

    #[test]
    fn write_then_read_round_trips() {
        let dir = std::env::temp_dir().join(format!("relocbench-pred-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pose =
            Pose::from_quat_translation(DQuat::from_xyzw(0.1, -0.3, 0.2, 0.9), DVec3::new(1.0, 2.0, 3.0));
        let path = dir.join("m.txt");
        write_predictions(
            &path,
            &[("s_01/frame-000001".into(), Some(pose)), ("s_01/frame-000002".into(), None)],
        )
        .unwrap();
        let p = Predictions::read(&path, ParseOptions::default()).unwrap();
        assert_eq!(p.method, "m");
        let back = p.poses["s_01/frame-000001"].unwrap();
        assert!(back.world_from_camera.abs_diff_eq(pose.world_from_camera, 1e-12));
        assert_eq!(p.poses["s_01/frame-000002"], None);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn invalid_utf8_names_the_line() {
        let dir = std::env::temp_dir().join(format!("relocbench-pred8-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.txt");
        std::fs::write(&path, b"seq01_02/frame-000000 1 0 0 0 0 0 0\nseq\xff\n").unwrap();
        match Predictions::read(&path, ParseOptions::default()).unwrap_err() {
            Error::Parse { line, .. } => assert_eq!(line, Some(2)),
            other => panic!("{other}"),
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
