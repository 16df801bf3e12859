//! The RIO10 per-frame statistics file `stats.txt` (docs/measures.md#filters (§8)): parse, format, read and write.
//!
//! Tab-separated text (shown here with spaces) in the released format: the header line first, then
//! one row per frame, nothing else (no comment line, so that the public RIO10 scripts, which take
//! the first line as the header and every later line as a row, read the files [`write_stats`]
//! writes):
//!
//! ```text
//! frame  NSSD  NCCOEFF  SemanticChange  GeometricChange  VoL  Context  PoseNovelity
//! seq09_02/frame-000000  0.571  0.531  0.312  296.868  72.369  1.58  316.253
//! ```
//!
//! - Reading skips lines starting with `#` (pandas reads such files with
//!   `read_csv(path, sep='\t', comment='#')`). A comment `# rows: N` before the header, which
//!   earlier relocbench versions wrote, is still checked: a file with another number of rows is
//!   refused as truncated ([`Error::Parse`] naming the file).
//! - Columns are located by their header **name**, so files with reordered columns read the same.
//!   Every one of the eight names must be present exactly once; an unknown name is an error
//!   (`PoseNovelty`, the correct spelling, is accepted as an alias of the released `PoseNovelity`).
//! - Undefined values (e.g. `ζ_s` of a frame where no pixel has an instance id in both renders) are
//!   `f64::NAN` in memory and are **written as `nan`**. Reading takes `nan`, `none`, `na`, `n/a`
//!   and a written infinity (`inf`, `-Infinity`: an η without training poses has no value), signed
//!   or not, case-insensitive, as NaN. An empty field is an error, and so is a value beyond ±1e15,
//!   a numeral that overflows f64 (`1e400`) included: no measure comes near it, and binning and
//!   plotting it would overflow. [`write_stats`] refuses such a value (or an infinity) too, so that
//!   every file it writes reads back.
//! - Fields are separated by tabs; a file without a tab in its header is split on any whitespace
//!   (frame ids contain no spaces). A trailing `\r` is ignored; blank lines are skipped. A last
//!   line without a line break is read with a warning that the file may be cut.
//! - A frame id that appears twice is an error naming both lines.
//! - Numbers are written with Rust's shortest round-trip formatting, so `write_stats` then
//!   [`read_stats`] returns bit-identical values.
//! - Writes are atomic (complete or absent), so a file relocbench wrote is never cut; whether a
//!   file holds every frame of a selection is checked where the selection is known
//!   (`merge_stats_complete`).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::error::{escaped, Error, Result};

/// One frame's statistics: scene change (docs/measures.md#scene-change (§6)) and frame difficulty (docs/measures.md#frame-difficulty (§7)). NaN = undefined.
#[derive(Clone, Debug, PartialEq)]
pub struct StatsRow {
    /// Frame id, `seqXX_YY/frame-NNNNNN`.
    pub frame: String,
    /// `ζ_v`, OpenCV `TM_SQDIFF_NORMED` of the two colour renders, in `[0, 1]` (column `NSSD`).
    pub nssd: f64,
    /// `ρ_v`, OpenCV `TM_CCOEFF_NORMED` of the two colour renders, in `[−1, 1]` (column `NCCOEFF`).
    pub nccoeff: f64,
    /// `ζ_s`, fraction of co-labelled pixels whose instance ids differ, in `[0, 1]`
    /// (column `SemanticChange`).
    pub semantic_change: f64,
    /// `ζ_g`, mean absolute depth difference over pixels valid in both renders, **millimetres**
    /// (column `GeometricChange`).
    pub geometric_change: f64,
    /// `σ`, variance of the Laplacian of the grayscale query image (column `VoL`).
    pub vol: f64,
    /// `ν`, convex-hull volume of the back-projected depth plus the camera centre, m³
    /// (column `Context`).
    pub context: f64,
    /// `η`, minimum DCRE in pixels against the training poses (column `PoseNovelity`, sic).
    pub pose_novelty: f64,
}

/// The largest magnitude of a finite value a statistics file may hold: far above any measure
/// (millimetres, pixels, m³, gray levels²), far below where sums and differences of two values
/// overflow f64. A numeral that overflows (`1e400`) is refused like a finite one beyond it; `nan`
/// and a written `inf` are the undefined value.
pub(crate) const MAX_STATS_VALUE: f64 = 1e15;

/// The header names, in the order [`write_stats`] writes them.
pub(crate) const STATS_COLUMNS: [&str; 8] =
    ["frame", "NSSD", "NCCOEFF", "SemanticChange", "GeometricChange", "VoL", "Context", "PoseNovelity"];

/// Column index in [`STATS_COLUMNS`] of a header name, with the `PoseNovelty` alias.
fn column_of(name: &str) -> Option<usize> {
    if name == "PoseNovelty" {
        return Some(7);
    }
    STATS_COLUMNS.iter().position(|c| *c == name)
}

/// Parses one numeric field; see the module docs for the accepted spellings of "undefined".
fn parse_value(token: &str) -> Option<f64> {
    let lower = token.to_ascii_lowercase();
    match lower.trim_start_matches(['+', '-']) {
        // A written infinity (an η without training poses) has no value: undefined, like nan. A
        // numeral that overflows (1e400) parses to an infinity and is refused by the range check.
        "inf" | "infinity" | "nan" | "none" | "na" | "n/a" => return Some(f64::NAN),
        _ => {}
    }
    token.parse::<f64>().ok()
}

/// Splits a line into `out`: on tabs (fields trimmed) or, for a tab-less file, on whitespace.
fn split_fields<'a>(line: &'a str, tabs: bool, out: &mut Vec<&'a str>) {
    out.clear();
    if tabs {
        out.extend(line.split('\t').map(str::trim));
    } else {
        out.extend(line.split_whitespace());
    }
}

/// Reads a statistics file. Errors ([`Error::Parse`]) name the file, the 1-based line and the
/// problem: missing, duplicate or unknown header column, wrong field count, a field that is not a
/// number, a repeated frame id.
pub fn read_stats(path: impl AsRef<Path>) -> Result<Vec<StatsRow>> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_stats(path, &text)
}

/// [`read_stats`] on text already in memory; `path` is only used in error messages. A last line
/// without a line break is read, with a warning (`log::warn!`) that the file may be cut: files
/// relocbench writes end with one.
pub(crate) fn parse_stats(path: &Path, text: &str) -> Result<Vec<StatsRow>> {
    if !text.is_empty() && !text.ends_with('\n') {
        log::warn!(
            "{}: the last line ({}) has no line break: the file may be cut",
            path.display(),
            text.lines().count()
        );
    }
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)));
    let mut declared: Option<(usize, usize)> = None;
    let (header_line, header) = loop {
        match lines.next() {
            None => {
                return Err(Error::invalid(
                    path.display().to_string(),
                    "empty statistics file: no header line",
                ))
            }
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((n, l)) if l.starts_with('#') => {
                if let Some(count) = l[1..].trim().strip_prefix("rows:") {
                    let count = count.trim().parse::<usize>().map_err(|_| {
                        Error::parse(
                            path,
                            Some(n),
                            format!("row count `{}` is not a number", escaped(count.trim())),
                        )
                    })?;
                    declared = Some((n, count));
                }
            }
            Some(h) => break h,
        }
    };
    let tabs = header.contains('\t');
    let mut names = Vec::new();
    split_fields(header, tabs, &mut names);
    // field_of[c] = index of the field holding column c of STATS_COLUMNS.
    let mut field_of: [Option<usize>; 8] = [None; 8];
    for (f, name) in names.iter().enumerate() {
        let Some(c) = column_of(name) else {
            return Err(Error::parse(
                path,
                Some(header_line),
                format!(
                    "unknown header column `{}` (expected the columns {})",
                    escaped(name),
                    STATS_COLUMNS.join(", ")
                ),
            ));
        };
        if field_of[c].is_some() {
            return Err(Error::parse(
                path,
                Some(header_line),
                format!("header column `{}` appears twice", escaped(name)),
            ));
        }
        field_of[c] = Some(f);
    }
    let missing: Vec<&str> =
        STATS_COLUMNS.iter().zip(&field_of).filter(|(_, f)| f.is_none()).map(|(n, _)| *n).collect();
    if !missing.is_empty() {
        return Err(Error::parse(
            path,
            Some(header_line),
            format!("header is missing the column(s) {}", missing.join(", ")),
        ));
    }
    let field_of = field_of.map(|f| f.expect("checked above"));

    let mut rows = Vec::new();
    let mut seen: HashMap<&str, usize> = HashMap::new();
    let mut fields = Vec::with_capacity(names.len());
    for (line_no, line) in lines {
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        split_fields(line, tabs, &mut fields);
        if fields.len() != names.len() {
            return Err(Error::parse(
                path,
                Some(line_no),
                format!("expected {} fields, found {}", names.len(), fields.len()),
            ));
        }
        let frame = fields[field_of[0]];
        if frame.is_empty() {
            return Err(Error::parse(path, Some(line_no), "empty frame id"));
        }
        let mut v = [0.0f64; 7];
        for (c, slot) in v.iter_mut().enumerate() {
            let token = fields[field_of[c + 1]];
            *slot = parse_value(token).ok_or_else(|| {
                Error::parse(
                    path,
                    Some(line_no),
                    format!(
                        "column {}: `{}` is not a number (undefined is written nan)",
                        STATS_COLUMNS[c + 1],
                        escaped(token)
                    ),
                )
            })?;
            if !slot.is_nan() && slot.abs() > MAX_STATS_VALUE {
                return Err(Error::parse(
                    path,
                    Some(line_no),
                    format!(
                        "column {}: `{}` is beyond ±{MAX_STATS_VALUE:e}, which no measure reaches (binning \
                         and plotting it would overflow; undefined is written nan)",
                        STATS_COLUMNS[c + 1],
                        escaped(token)
                    ),
                ));
            }
        }
        if let Some(first) = seen.insert(frame, line_no) {
            return Err(Error::parse(
                path,
                Some(line_no),
                format!("frame `{}` already appeared on line {first}", escaped(frame)),
            ));
        }
        rows.push(StatsRow {
            frame: frame.to_string(),
            nssd: v[0],
            nccoeff: v[1],
            semantic_change: v[2],
            geometric_change: v[3],
            vol: v[4],
            context: v[5],
            pose_novelty: v[6],
        });
    }
    if let Some((line, count)) = declared {
        if count != rows.len() {
            return Err(Error::parse(
                path,
                Some(line),
                format!("the file declares {count} rows but has {}: truncated or edited", rows.len()),
            ));
        }
    }
    Ok(rows)
}

/// Formats one value: shortest round-trip decimal, `nan` for NaN, `inf`/`-inf` for infinities.
fn fmt_value(out: &mut String, v: f64) {
    if v.is_nan() {
        out.push_str("nan");
    } else {
        let _ = write!(out, "{v}");
    }
}

/// The file's text for `rows`: the header, one line per row, `\n` line ends (the released format:
/// no comment line).
pub fn format_stats(rows: &[StatsRow]) -> String {
    let mut out = STATS_COLUMNS.join("\t");
    out.push('\n');
    for r in rows {
        out.push_str(&r.frame);
        for v in [r.nssd, r.nccoeff, r.semantic_change, r.geometric_change, r.vol, r.context, r.pose_novelty]
        {
            out.push('\t');
            fmt_value(&mut out, v);
        }
        out.push('\n');
    }
    out
}

/// Writes `rows` as a statistics file (columns in `STATS_COLUMNS` order, NaN as `nan`),
/// atomically: complete or absent ([`Error::Output`] naming the file on failure). Frame ids must
/// not be empty, start with `#` or contain tabs or line breaks, and values must be NaN or within
/// ±1e15, as [`read_stats`] requires ([`Error::Invalid`] otherwise).
pub fn write_stats(path: impl AsRef<Path>, rows: &[StatsRow]) -> Result<()> {
    let path = path.as_ref();
    if let Some(r) = rows
        .iter()
        .find(|r| r.frame.is_empty() || r.frame.starts_with('#') || r.frame.contains(['\t', '\n', '\r']))
    {
        return Err(Error::invalid(
            path.display().to_string(),
            format!(
                "frame id `{}` is empty, starts with # or contains a tab or line break",
                escaped(&r.frame)
            ),
        ));
    }
    for r in rows {
        let values =
            [r.nssd, r.nccoeff, r.semantic_change, r.geometric_change, r.vol, r.context, r.pose_novelty];
        if let Some((c, v)) =
            values.iter().enumerate().find(|(_, v)| !v.is_nan() && v.abs() > MAX_STATS_VALUE)
        {
            return Err(Error::invalid(
                path.display().to_string(),
                format!(
                    "frame {}: column {} is {v}, beyond ±{MAX_STATS_VALUE:e} (undefined is NaN, written nan)",
                    escaped(&r.frame),
                    STATS_COLUMNS[c + 1]
                ),
            ));
        }
    }
    crate::atomic_write::write_atomic_bytes(path, format_stats(rows).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extreme_finite_values_are_refused_with_line_and_column() {
        let text = format_stats(&[row("s/frame-0"), row("s/frame-1")]);
        let p = Path::new("st.txt");
        // Values that overflow f64 (1e309, 1e400) and literal infinities are refused too: they are
        // not the undefined value `nan`.
        for v in ["1e308", "-1e308", "1.5e15", "1e309", "1e400", "-1e400"] {
            let bad = text.replacen("\t3\t", &format!("\t{v}\t"), 1);
            let e = parse_stats(p, &bad).unwrap_err().to_string();
            assert!(
                e.contains("st.txt:2")
                    && e.contains("GeometricChange")
                    && e.contains("beyond")
                    && e.contains(&format!("`{v}`")),
                "{v}: {e}"
            );
        }
        // Controls: ±1e15 itself and nan (undefined) are read.
        for v in ["1e15", "-1e15", "nan", "NaN"] {
            assert!(parse_stats(p, &text.replacen("\t3\t", &format!("\t{v}\t"), 1)).is_ok(), "{v}");
        }
    }

    #[test]
    fn undefined_spellings() {
        for t in ["nan", "NaN", "-nan", "+nan", "NAN", "none", "N/A"] {
            assert!(parse_value(t).unwrap().is_nan(), "{t}");
        }
        // Written infinities are undefined; an overflowing numeral is an infinity (refused later).
        for t in ["inf", "-inf", "+Infinity", "INF"] {
            assert!(parse_value(t).unwrap().is_nan(), "{t}");
        }
        assert_eq!(parse_value("1e400"), Some(f64::INFINITY));
        assert_eq!(parse_value("1e-3"), Some(1e-3));
        assert_eq!(parse_value(""), None);
        assert_eq!(parse_value("0.3.1"), None);
    }

    fn row(f: &str) -> StatsRow {
        StatsRow {
            frame: f.into(),
            nssd: 0.5,
            nccoeff: 0.25,
            semantic_change: f64::NAN,
            geometric_change: 3.0,
            vol: 1.0,
            context: 2.0,
            pose_novelty: 4.0,
        }
    }

    #[test]
    fn a_row_count_comment_of_older_files_is_still_checked() {
        let text = format_stats(&[row("s/frame-0"), row("s/frame-1")]);
        assert!(text.starts_with("frame\t"), "{text}");
        let p = Path::new("st.txt");
        assert_eq!(parse_stats(p, &text).unwrap().len(), 2);
        // An older relocbench file: `# rows: N` first. One row cut off: refused, naming the file
        // and the comment's line.
        let older = format!("# rows: 2\n{text}");
        assert_eq!(parse_stats(p, &older).unwrap().len(), 2);
        let cut: String = older.lines().take(3).map(|l| format!("{l}\n")).collect();
        let e = parse_stats(p, &cut).unwrap_err().to_string();
        assert!(e.contains("st.txt:1") && e.contains("declares 2 rows but has 1"), "{e}");
        assert!(parse_stats(p, "# rows: x\nframe").is_err());
    }

    /// The parsing of the public RIO10 `plot.py` reader, transcribed: the first line split on
    /// whitespace is the header, each column is found with `header.index(name)` (a `ValueError`
    /// when missing), every later line is a row split on whitespace, and each value is
    /// `float(values[i])` (Python's `float` takes `nan` and `inf`).
    fn released_reader(text: &str) -> std::result::Result<Vec<(String, Vec<f64>)>, String> {
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().ok_or("empty file")?.split_whitespace().collect();
        let index = |name: &str| {
            header.iter().position(|h| *h == name).ok_or(format!("ValueError: {name:?} is not in list"))
        };
        let frame_i = index("frame")?;
        let cols: Vec<usize> =
            STATS_COLUMNS[1..].iter().map(|c| index(c)).collect::<std::result::Result<_, _>>()?;
        let mut rows = Vec::new();
        for line in lines {
            let values: Vec<&str> = line.split_whitespace().collect();
            let get = |i: usize| values.get(i).copied().ok_or(format!("IndexError in line {line:?}"));
            let mut v = Vec::new();
            for &i in &cols {
                let t = get(i)?;
                v.push(
                    t.parse::<f64>().map_err(|_| format!("ValueError: could not convert {t:?} to float"))?,
                );
            }
            rows.push((get(frame_i)?.to_string(), v));
        }
        Ok(rows)
    }

    #[test]
    fn written_files_read_in_the_released_reader() {
        let mut b = row("seq01_02/frame-000001");
        b.geometric_change = f64::INFINITY;
        let rows = [row("seq01_02/frame-000000"), b];
        let text = format_stats(&rows);
        let read = released_reader(&text).unwrap();
        assert_eq!(read.len(), 2);
        for (r, (frame, v)) in rows.iter().zip(&read) {
            assert_eq!(&r.frame, frame);
            let want =
                [r.nssd, r.nccoeff, r.semantic_change, r.geometric_change, r.vol, r.context, r.pose_novelty];
            for (a, b) in want.iter().zip(v) {
                assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{a} vs {b}");
            }
        }
        // Negative controls: a comment line first (the header is then `# rows: 2`), or a comment
        // line after the header, breaks the released reader.
        let e = released_reader(&format!("# rows: 2\n{text}")).unwrap_err();
        assert!(e.contains("ValueError"), "{e}");
        assert!(released_reader(&format!("{text}# end\n")).is_err());
    }
}
