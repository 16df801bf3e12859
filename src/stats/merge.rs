//! Joining per-sequence outputs into the bytes of one run (docs/scale.md): `stats.txt` files
//! ([`merge_stats`]) and an evaluation method's `errors.txt` files ([`merge_errors`]).
//!
//! A run of `relocbench stats` writes its sequences in selection order, each sequence's frames in
//! id order; [`merge_stats`] keeps the rows of each input in order and puts the inputs' sequences
//! in the order given (the selection's, e.g. [`crate::dataset::Selection::sequences`]), or in input
//! order without one. `relocbench eval` writes `errors.txt` in frame-id order over all its
//! sequences; [`merge_errors`] sorts the lines by frame id. Either refuses a frame (or a
//! sequence) found in two inputs, naming both files.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::file::{read_stats, StatsRow};
use crate::error::{escaped, Error, Result};

/// The sequence part of a frame id `seqXX_YY/frame-NNNNNN` (the whole id without a `/`).
fn sequence_of(frame: &str) -> &str {
    frame.split_once('/').map_or(frame, |(s, _)| s)
}

/// The rows of the statistics files `inputs`, joined as one `relocbench stats` run over the same
/// sequences writes them: each input's rows in their order, sequences in the order of `order`
/// when given (a sequence not in it is an [`Error::Invalid`]), else in the order they first
/// appear. Write the result with [`super::write_stats`] for the bytes of one run.
///
/// Errors: an unreadable or malformed input ([`read_stats`]'s errors), a sequence found in two
/// inputs ([`Error::Invalid`] naming both files).
pub fn merge_stats(inputs: &[impl AsRef<Path>], order: Option<&[String]>) -> Result<Vec<StatsRow>> {
    let paths: Vec<&Path> = inputs.iter().map(AsRef::as_ref).collect();
    let read = paths.iter().map(read_stats).collect::<Result<Vec<_>>>()?;
    merge_read(&paths, read, order)
}

/// [`merge_stats`] in the order of the selection `seqs` of `data`, checking that the inputs are the
/// whole selection, as one `relocbench stats` run over it writes it. Errors
/// ([`Error::Invalid`] naming the input file, or the inputs):
///
/// - a row of a frame that is not a ground-truth frame of `seqs`;
/// - a sequence of `seqs` with ground truth and no row (a part is missing);
/// - a ground-truth frame without a row, unless `stats` skips it: its depth PNG, read as `stats`
///   reads it, has no valid pixel (then a warning names it). A cut or edited file is an error. For
///   a frame without a depth PNG `stats` renders the depth, which `merge` cannot do: its missing row
///   is warned about.
///
/// and [`merge_stats`]'s errors.
pub fn merge_stats_complete(
    inputs: &[impl AsRef<Path>],
    data: &crate::dataset::Dataset,
    seqs: &[&crate::dataset::Sequence],
) -> Result<Vec<StatsRow>> {
    use std::collections::HashSet;
    let paths: Vec<&Path> = inputs.iter().map(AsRef::as_ref).collect();
    let read = paths.iter().map(read_stats).collect::<Result<Vec<_>>>()?;
    let gt = data.ground_truth(seqs)?;
    // Frame id → the input holding it; sequence → the input holding its rows.
    let mut seen: HashSet<&str> = HashSet::new();
    let mut file_of_seq: HashMap<&str, usize> = HashMap::new();
    for (i, rows) in read.iter().enumerate() {
        for row in rows {
            if !gt.poses.contains_key(&row.frame) {
                return Err(Error::invalid(
                    paths[i].display().to_string(),
                    format!("frame {} is not a ground-truth frame of the selection", escaped(&row.frame)),
                ));
            }
            seen.insert(row.frame.as_str());
            file_of_seq.entry(sequence_of(&row.frame)).or_insert(i);
        }
    }
    let inputs_named = || paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ");
    let mut absent: Vec<&str> =
        gt.poses.keys().map(|id| sequence_of(id)).filter(|s| !file_of_seq.contains_key(s)).collect();
    absent.dedup();
    if !absent.is_empty() {
        return Err(Error::invalid(
            inputs_named(),
            format!(
                "the inputs have no rows of {} sequence(s) of the selection ({}): a part is missing",
                absent.len(),
                absent.join(", ")
            ),
        ));
    }
    let mut rendered = Vec::new();
    for id in gt.poses.keys().filter(|id| !seen.contains(id.as_str())) {
        let holder = paths[file_of_seq[sequence_of(id)]].display().to_string();
        let Some((seq, frame)) = data.frame(id) else {
            return Err(Error::invalid(holder, format!("ground-truth frame {id} has no row")));
        };
        match &frame.depth {
            Some(png) => {
                if super::has_valid_depth(&super::depth_of_png(png, &seq.intrinsics)?) {
                    return Err(Error::invalid(
                        holder,
                        format!(
                            "ground-truth frame {id} has no row, though its depth {} has valid pixels \
                             (stats skips only a frame without one): the file is cut or edited",
                            png.display()
                        ),
                    ));
                }
                log::warn!("{holder}: frame {id} has no row: its depth {} has no valid pixel", png.display());
            }
            None => rendered.push(id.as_str()),
        }
    }
    if !rendered.is_empty() {
        log::warn!(
            "{}: {} ground-truth frame(s) without a depth PNG have no row (first: {}); stats skips one \
             whose rendered depth has no valid pixel, which merge cannot check",
            inputs_named(),
            rendered.len(),
            rendered[0]
        );
    }
    let order: Vec<String> = seqs.iter().map(|s| s.name.clone()).collect();
    merge_read(&paths, read, Some(&order))
}

/// The rows `read` of the files `paths`, joined as [`merge_stats`] describes.
fn merge_read(paths: &[&Path], read: Vec<Vec<StatsRow>>, order: Option<&[String]>) -> Result<Vec<StatsRow>> {
    // Sequence → (first input holding it, its rows in order).
    let mut blocks: Vec<(String, usize, Vec<StatsRow>)> = Vec::new();
    let mut at: HashMap<String, usize> = HashMap::new();
    for (i, (path, rows)) in paths.iter().zip(read).enumerate() {
        let mut current: Option<String> = None;
        for row in rows {
            let seq = sequence_of(&row.frame).to_string();
            let b = match at.get(&seq) {
                Some(&b) if blocks[b].1 != i => {
                    return Err(Error::invalid(
                        path.display().to_string(),
                        format!(
                            "sequence {} is also in {}: each sequence must come from one file",
                            escaped(&seq),
                            paths[blocks[b].1].display()
                        ),
                    ));
                }
                Some(_) if current.as_deref() != Some(seq.as_str()) => {
                    return Err(Error::invalid(
                        path.display().to_string(),
                        format!(
                            "the rows of sequence {} are not contiguous (not a file `relocbench stats` wrote)",
                            escaped(&seq)
                        ),
                    ));
                }
                Some(&b) => b,
                None => {
                    at.insert(seq.clone(), blocks.len());
                    blocks.push((seq.clone(), i, Vec::new()));
                    blocks.len() - 1
                }
            };
            current = Some(seq);
            blocks[b].2.push(row);
        }
    }
    if let Some(order) = order {
        let rank: HashMap<&str, usize> = order.iter().enumerate().map(|(i, s)| (s.as_str(), i)).collect();
        if let Some((seq, i, _)) = blocks.iter().find(|(s, _, _)| !rank.contains_key(s.as_str())) {
            return Err(Error::invalid(
                paths[*i].display().to_string(),
                format!("sequence {} is not in the selection ({})", escaped(seq), order.join(", ")),
            ));
        }
        blocks.sort_by_key(|(s, _, _)| rank[s.as_str()]);
    }
    Ok(blocks.into_iter().flat_map(|(_, _, rows)| rows).collect())
}

/// The per-frame error files `inputs` (`OUT/<method>/errors.txt` of `relocbench eval` runs over
/// disjoint sequences, one method) joined into `out` as one run over all of them writes it: the
/// lines sorted by frame id. Written atomically; returns the number of lines.
///
/// Errors: an unreadable input ([`Error::Io`]), a line that is not an `errors.txt` line (each
/// line is parsed, and its values checked against their domain: `Δt` ≥ 0, `Δθ` in `[0, 180]`,
/// DCRE in `[0, 1]` or `nan`) or a frame id found twice ([`Error::Parse`] naming the file and
/// line, and the other file), an unwritable `out` ([`Error::Output`]).
///
/// An input with no line is accepted: `eval` writes one line per *predicted* frame, so the
/// `errors.txt` of a run over a sequence the method predicted no frame of is empty.
pub fn merge_errors(inputs: &[impl AsRef<Path>], out: &Path) -> Result<usize> {
    let mut lines: Vec<(String, String)> = Vec::new();
    let mut seen: HashMap<String, (PathBuf, usize)> = HashMap::new();
    for path in inputs.iter().map(AsRef::as_ref) {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        for (n, line) in text.lines().enumerate() {
            let frame = errors_line_frame(line)
                .map_err(|why| Error::parse(path, Some(n + 1), format!("not an errors.txt line ({why})")))?;
            if let Some((other, m)) = seen.insert(frame.to_string(), (path.to_path_buf(), n + 1)) {
                return Err(Error::parse(
                    path,
                    Some(n + 1),
                    format!("frame {} is also in {} line {m}", escaped(frame), other.display()),
                ));
            }
            lines.push((frame.to_string(), line.to_string()));
        }
    }
    lines.sort_by(|a, b| a.0.cmp(&b.0));
    let mut text = String::with_capacity(lines.iter().map(|(_, l)| l.len() + 1).sum());
    for (_, l) in &lines {
        text.push_str(l);
        text.push('\n');
    }
    crate::atomic_write::write_atomic_bytes(out, text.as_bytes())?;
    Ok(lines.len())
}

/// Whether `id` is a frame id `seqXX_YY/frame-NNNNNN` (any number of digits).
pub(crate) fn is_frame_id(id: &str) -> bool {
    let Some((seq, frame)) = id.split_once('/') else { return false };
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let seq_ok =
        seq.strip_prefix("seq").and_then(|r| r.split_once('_')).is_some_and(|(a, b)| digits(a) && digits(b));
    seq_ok && frame.strip_prefix("frame-").is_some_and(digits)
}

/// The frame id of one line of `errors.txt` as `relocbench eval` writes it (docs/formats.md#errorstxt):
/// exactly four fields separated by one space, a frame id `seqXX_YY/frame-NNNNNN`, then `Δt`
/// (metres, finite, ≥ 0), `Δθ` (degrees, in `[0, 180]`) and DCRE (a fraction of the image diagonal
/// in `[0, 1]`, or `nan` where it is undefined). Otherwise why not, with the offending text quoted
/// ([`crate::error::escaped`]).
pub(crate) fn errors_line_frame(line: &str) -> std::result::Result<&str, String> {
    let fields: Vec<&str> = line.split(' ').collect();
    if fields.len() != 4 {
        return Err(format!(
            "expected 4 fields `frame Δt Δθ DCRE`, found {}: `{}`",
            fields.len(),
            escaped(line)
        ));
    }
    if !is_frame_id(fields[0]) {
        return Err(format!("`{}` is not a frame id seqXX_YY/frame-NNNNNN", escaped(fields[0])));
    }
    for (k, v) in fields[1..].iter().enumerate() {
        let (name, domain) = [
            ("Δt", "a distance in metres, finite and ≥ 0"),
            ("Δθ", "an angle in degrees in [0, 180]"),
            ("DCRE", "in [0, 1], or nan where undefined"),
        ][k];
        let Ok(x) = v.parse::<f64>() else {
            return Err(format!("{name} `{}` is not a number", escaped(v)));
        };
        // `nan` is the undefined DCRE only; `-0` is refused with the negatives (eval writes no sign).
        let ok = match k {
            0 => x.is_finite() && x.is_sign_positive(),
            1 => x.is_sign_positive() && x <= 180.0,
            _ => (x.is_sign_positive() && x <= 1.0) || (x.is_nan() && v.eq_ignore_ascii_case("nan")),
        };
        if !ok {
            let hint = if k == 2 && x == -1.0 {
                " (the public code writes -1 for an undefined DCRE; relocbench writes nan)"
            } else {
                ""
            };
            return Err(format!("{name} `{}` is out of range: {name} is {domain}{hint}", escaped(v)));
        }
    }
    Ok(fields[0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::{format_stats, write_stats};

    fn row(frame: &str, v: f64) -> StatsRow {
        StatsRow {
            frame: frame.into(),
            nssd: v,
            nccoeff: f64::NAN,
            semantic_change: 0.1 + v,
            geometric_change: 1.0 / 3.0,
            vol: 7.0,
            context: 2.5,
            pose_novelty: v * 1e-7,
        }
    }

    #[test]
    fn stats_in_selection_order_and_refusals() {
        let dir = std::env::temp_dir().join(format!("relocbench-merge-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = vec![row("seq02_01/frame-000000", 0.5), row("seq02_01/frame-000001", 0.25)];
        let b = vec![row("seq01_01/frame-000000", 0.75)];
        let (pa, pb) = (dir.join("a.txt"), dir.join("b.txt"));
        write_stats(&pa, &a).unwrap();
        write_stats(&pb, &b).unwrap();
        let whole: Vec<StatsRow> = a.iter().chain(&b).cloned().collect();
        let merged = merge_stats(&[&pa, &pb], None).unwrap();
        assert_eq!(format_stats(&merged), format_stats(&whole));
        let order = ["seq01_01".to_string(), "seq02_01".to_string()];
        let merged = merge_stats(&[&pa, &pb], Some(&order)).unwrap();
        let expected: Vec<StatsRow> = b.iter().chain(&a).cloned().collect();
        assert_eq!(format_stats(&merged), format_stats(&expected));
        // A sequence in two files, and one outside the order.
        let e = merge_stats(&[&pa, &pa], None).unwrap_err().to_string();
        assert!(e.contains("seq02_01") && e.contains("also in"), "{e}");
        let e = merge_stats(&[&pa, &pb], Some(&order[..1])).unwrap_err().to_string();
        assert!(e.contains("seq02_01") && e.contains("not in the selection"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn errors_sorted_by_frame_and_refusals() {
        let dir = std::env::temp_dir().join(format!("relocbench-merge-errors-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (pa, pb, out) = (dir.join("a.txt"), dir.join("b.txt"), dir.join("out.txt"));
        std::fs::write(&pa, "seq02_01/frame-000000 0.1 0.2 nan\nseq02_01/frame-000003 1 2 0.3\n").unwrap();
        std::fs::write(&pb, "seq01_01/frame-000007 0.5 0.5 0.5\n").unwrap();
        assert_eq!(merge_errors(&[&pa, &pb], &out).unwrap(), 3);
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            "seq01_01/frame-000007 0.5 0.5 0.5\nseq02_01/frame-000000 0.1 0.2 nan\nseq02_01/frame-000003 1 2 0.3\n"
        );
        let e = merge_errors(&[&pa, &pa], &out).unwrap_err().to_string();
        assert!(e.contains("also in") && e.contains("seq02_01/frame-000000"), "{e}");
        std::fs::write(&pb, "garbage\n").unwrap();
        let e = merge_errors(&[&pb], &out).unwrap_err().to_string();
        assert!(e.contains("b.txt:1"), "{e}");
        // Lines with a space that are not errors lines: free text, a prediction line, a bad number.
        for bad in [
            "hello world",
            "seq01_01/frame-000000 1 0 0 0 0 0 0",
            "seq01_01/frame-000000 0.1 x 0.3",
            "frame 0.1 0.2 0.3",
            "seq01_01/frame-000000  0.1 0.2",
        ] {
            std::fs::write(&pb, format!("{bad}\n")).unwrap();
            let e = merge_errors(&[&pb], &out).unwrap_err().to_string();
            assert!(e.contains("b.txt:1") && e.contains("not an errors.txt line"), "{bad}: {e}");
        }
        // Control: a line as eval writes it is accepted.
        assert_eq!(errors_line_frame("seq01_01/frame-000007 0.5 0.5 nan"), Ok("seq01_01/frame-000007"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
