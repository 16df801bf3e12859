//! 3RScan metadata: `3RScan.json` (rescan alignment and rigid object motions) and the
//! `sequence.zip/_info.txt` camera description (docs/formats.md (§11)).
//!
//! **Units.** 3RScan stores matrices as 16 numbers in column-major order. The file does not say
//! whether translations are metres or millimetres, so the reader
//! ([`Dataset::object_motions`](crate::dataset::Dataset::object_motions)) reads it from the data: a
//! transform whose translation has a component larger than `MM_THRESHOLD` (20, far beyond any
//! room measured in metres, far below any room measured in millimetres) is taken to be in
//! millimetres and its translation is divided by 1000. The decision is per transform. Rotation
//! parts are unit-free and kept as stored.
//!
//! **Scan ids.** `3RScan.json` names scans by 3RScan's hash ids, RIO10 by `seqXX_YY`. A
//! two-column file (`read_scan_ids`, `scan_ids.txt` in the dataset root or given with
//! `relocbench eval --scan-ids`) maps one to the other; without it the sequence name is the id
//! (as in the synthetic data).
//!
//! **Orientation.** 3RScan images are landscape (960×540); RIO10 ships the same camera rotated to
//! portrait (540×960). [`portrait_from_landscape`] converts intrinsics and
//! [`landscape_from_portrait_camera`] the camera frame, for a rotation of the image by 90°
//! clockwise (the direction that maps 3RScan's `cx ≈ 480` onto RIO10's `cy ≈ 490`).

use std::path::Path;

use glam::{DMat4, DVec4};

use crate::camera::Intrinsics;
use crate::dataset::rio10::read_text;
use crate::dataset::ObjectMotion;
use crate::error::{escaped, Error, Result};

/// Reads a sequence → 3RScan scan id map: one `seqXX_YY <scan id>` pair per line, separated by
/// whitespace; `#` starts a comment line. A line without exactly two fields, or a sequence listed
/// twice, is an error naming the file and line.
pub(crate) fn read_scan_ids(path: &Path) -> Result<std::collections::BTreeMap<String, String>> {
    let text = read_text(path)?;
    let mut map = std::collections::BTreeMap::new();
    let mut lines_of = std::collections::BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = t.split_whitespace().collect();
        let [seq, id] = fields[..] else {
            return Err(Error::parse(
                path,
                Some(line_no),
                format!("expected `<sequence> <3RScan scan id>`, found {} field(s)", fields.len()),
            ));
        };
        if let Some(first) = lines_of.insert(seq.to_string(), line_no) {
            return Err(Error::parse(
                path,
                Some(line_no),
                format!("sequence {} already mapped on line {first}", escaped(seq)),
            ));
        }
        map.insert(seq.to_string(), id.to_string());
    }
    Ok(map)
}

/// A translation component above this magnitude means the transform is in millimetres.
pub(crate) const MM_THRESHOLD: f64 = 20.0;

/// A transform read from `3RScan.json`, converted to metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Transform {
    /// The matrix (column vectors), translation in metres.
    pub(crate) matrix: DMat4,
    /// True when the stored translation was judged to be in millimetres and divided by 1000.
    pub(crate) millimetres: bool,
}

/// One rescan entry of `3RScan.json`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RscanScan {
    /// The rescan's id (`"reference"` field of the scan).
    pub(crate) id: String,
    /// `scan.transform`: maps rescan coordinates to reference coordinates (metres); identity when
    /// absent.
    pub(crate) transform: Transform,
    /// The rigid object motions (`rigid[]`): `instance_reference` and its transform.
    pub(crate) rigid: Vec<ObjectMotion>,
    /// Instance ids listed under `removed` (numbers, or objects with `instance_reference`).
    pub(crate) removed: Vec<u32>,
    /// Instance ids listed under `nonrigid`.
    pub(crate) nonrigid: Vec<u32>,
}

/// One reference scan entry of `3RScan.json` with its rescans.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RscanReference {
    /// The reference scan's id.
    pub(crate) id: String,
    /// `"type"` (e.g. `"train"`, `"validation"`, `"test"`), empty when absent.
    pub(crate) kind: String,
    /// Its rescans.
    pub(crate) scans: Vec<RscanScan>,
}

/// The parsed `3RScan.json`.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct RscanDatabase {
    /// The reference scans in file order.
    pub(crate) references: Vec<RscanReference>,
}

impl RscanDatabase {
    /// The rescan with id `id`, in any reference.
    pub(crate) fn scan(&self, id: &str) -> Option<&RscanScan> {
        self.references.iter().flat_map(|r| &r.scans).find(|s| s.id == id)
    }
}

/// A column-major 4×4 from 16 JSON numbers, with the millimetre rule of the module docs.
pub(crate) fn transform_from_column_major(v: &[f64; 16]) -> Transform {
    let mut m = DMat4::from_cols_array(v);
    let t = m.w_axis.truncate();
    let millimetres = t.abs().max_element() > MM_THRESHOLD;
    if millimetres {
        m.w_axis = DVec4::new(t.x / 1000.0, t.y / 1000.0, t.z / 1000.0, m.w_axis.w);
    }
    Transform { matrix: m, millimetres }
}

/// Tolerance of a rigid object motion's rotation part (orthonormal, determinant +1), on the
/// largest entry of `RᵀR − I` and on `|det R − 1|`.
const RIGID_TOLERANCE: f64 = 1e-3;

/// Reads `3RScan.json` (schema in docs/formats.md (§11)). Every error is an [`Error::Parse`] naming the file,
/// serde's line for invalid JSON, and else the JSON location of the bad value, e.g.
/// `[0].scans[3].rigid`: a field of the wrong type (`rigid`, `removed`, `nonrigid` not arrays,
/// a transform not 16 numbers, an id not an integer), a missing field, a scan transform that is
/// not finite and invertible, a rigid motion that is not rigid (rotation orthonormal with
/// determinant +1 within 1e-3, bottom row `0 0 0 1`). Nothing malformed is skipped.
pub(crate) fn read_rscan_json(path: &Path) -> Result<RscanDatabase> {
    use serde_json::Value;
    let text = read_text(path)?;
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| Error::parse(path, Some(e.line()), format!("invalid JSON: {e}")))?;
    let bad = |at: &str, msg: String| Error::parse(path, None, format!("{at}: {msg}"));
    let refs =
        v.as_array().ok_or_else(|| bad("(top level)", "expected a JSON array of reference scans".into()))?;
    let matrix = |v: Option<&Value>, at: &str| -> Result<Option<Transform>> {
        let Some(v) = v else { return Ok(None) };
        if v.is_null() {
            return Ok(None);
        }
        let a = v.as_array().ok_or_else(|| bad(at, format!("must be an array of 16 numbers, found {v}")))?;
        if a.len() != 16 {
            return Err(bad(at, format!("has {} numbers, expected 16", a.len())));
        }
        let mut m = [0.0; 16];
        for (i, x) in a.iter().enumerate() {
            m[i] = x.as_f64().ok_or_else(|| bad(&format!("{at}[{i}]"), format!("`{x}` is not a number")))?;
        }
        let t = transform_from_column_major(&m);
        if !(t.matrix.is_finite() && t.matrix.determinant().abs() > 1e-12) {
            return Err(bad(at, "is not an invertible matrix (singular or not finite)".into()));
        }
        Ok(Some(t))
    };
    let id_of = |v: &Value, at: &str| -> Result<u32> {
        let n = match v {
            Value::Object(o) => o.get("instance_reference").and_then(Value::as_u64),
            other => other.as_u64(),
        };
        n.and_then(|n| u32::try_from(n).ok()).ok_or_else(|| bad(at, format!("`{v}` is not an instance id")))
    };
    let array = |v: Option<&'_ Value>, at: &str| -> Result<Vec<Value>> {
        match v {
            None | Some(Value::Null) => Ok(Vec::new()),
            Some(Value::Array(a)) => Ok(a.clone()),
            Some(other) => Err(bad(at, format!("must be an array, found {other}"))),
        }
    };
    let mut out = RscanDatabase::default();
    for (i, r) in refs.iter().enumerate() {
        let at = format!("[{i}]");
        let id = r
            .get("reference")
            .and_then(Value::as_str)
            .ok_or_else(|| bad(&format!("{at}.reference"), "missing or not a string id".into()))?
            .to_string();
        let kind = r.get("type").and_then(Value::as_str).unwrap_or("").to_string();
        let mut scans = Vec::new();
        for (j, s) in array(r.get("scans"), &format!("{at}.scans"))?.iter().enumerate() {
            let at = format!("[{i}].scans[{j}]");
            let sid = s
                .get("reference")
                .and_then(Value::as_str)
                .ok_or_else(|| bad(&format!("{at}.reference"), "missing or not a string id".into()))?
                .to_string();
            let transform = matrix(s.get("transform"), &format!("{at}.transform"))?
                .unwrap_or(Transform { matrix: DMat4::IDENTITY, millimetres: false });
            let mut rigid = Vec::new();
            for (k, m) in array(s.get("rigid"), &format!("{at}.rigid"))?.iter().enumerate() {
                let at = format!("{at}.rigid[{k}]");
                let instance = m
                    .get("instance_reference")
                    .ok_or_else(|| bad(&at, "missing instance_reference".into()))
                    .and_then(|v| id_of(v, &format!("{at}.instance_reference")))?;
                let t_at = format!("{at}.transform");
                let t = matrix(m.get("transform"), &t_at)?.ok_or_else(|| bad(&t_at, "missing".into()))?;
                let rows = t.matrix.row(3);
                if let Some(why) = crate::dataset::rio10::rigid_rotation_error(
                    glam::DMat3::from_mat4(t.matrix),
                    RIGID_TOLERANCE,
                ) {
                    return Err(bad(&t_at, format!("is not a rigid motion: its rotation {why}")));
                }
                if (rows - DVec4::W).abs().max_element() > 1e-6 {
                    return Err(bad(
                        &t_at,
                        format!("is not a rigid motion: bottom row {rows} is not 0 0 0 1"),
                    ));
                }
                rigid.push(ObjectMotion { instance, reference_to_rescan: t.matrix });
            }
            let ids = |key: &str| -> Result<Vec<u32>> {
                let at = format!("{at}.{key}");
                array(s.get(key), &at)?
                    .iter()
                    .enumerate()
                    .map(|(k, v)| id_of(v, &format!("{at}[{k}]")))
                    .collect()
            };
            let removed = ids("removed")?;
            let nonrigid = ids("nonrigid")?;
            scans.push(RscanScan { id: sid, transform, rigid, removed, nonrigid });
        }
        out.references.push(RscanReference { id, kind, scans });
    }
    Ok(out)
}

/// Writes a `3RScan.json` (matrices column-major, metres) that [`read_rscan_json`] reads back.
#[cfg_attr(not(feature = "synth"), allow(dead_code))]
pub(crate) fn write_rscan_json(path: &Path, db: &RscanDatabase) -> Result<()> {
    use serde_json::{json, Value};
    let cols = |m: &DMat4| -> Value { m.to_cols_array().to_vec().into() };
    let refs: Vec<Value> = db
        .references
        .iter()
        .map(|r| {
            json!({
                "reference": r.id,
                "type": r.kind,
                "scans": r.scans.iter().map(|s| json!({
                    "reference": s.id,
                    "transform": cols(&s.transform.matrix),
                    "rigid": s.rigid.iter().map(|m| json!({
                        "instance_reference": m.instance,
                        "instance_rescan": m.instance,
                        "transform": cols(&m.reference_to_rescan),
                    })).collect::<Vec<_>>(),
                    "nonrigid": s.nonrigid,
                    "removed": s.removed,
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    let text = serde_json::to_string_pretty(&refs).expect("JSON");
    crate::dataset::rio10::write_text(path, &(text + "\n"))
}

/// Reads 3RScan's `_info.txt` colour camera: `m_calibrationColorIntrinsic = fx 0 cx 0 0 fy cy 0 0 0
/// 1 0 0 0 0 1` (row-major 4×4) and `m_colorWidth`, `m_colorHeight`. Returns the **landscape**
/// intrinsics as stored; see [`portrait_from_landscape`] for RIO10's orientation. The intrinsics
/// must pass [`Intrinsics::checked`] (errors name the file and line).
pub fn read_info_txt(path: &Path) -> Result<Intrinsics> {
    let text = read_text(path)?;
    let mut k: Option<[f64; 16]> = None;
    let mut k_line = 0;
    let (mut w, mut h) = (None, None);
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let Some((key, value)) = line.split_once('=') else { continue };
        let (key, value) = (key.trim(), value.trim());
        match key {
            "m_calibrationColorIntrinsic" => {
                let v: Vec<f64> = value
                    .split_whitespace()
                    .map(|t| {
                        t.parse::<f64>().map_err(|_| {
                            Error::parse(path, Some(n), format!("{key}: `{}` is not a number", escaped(t)))
                        })
                    })
                    .collect::<Result<_>>()?;
                if v.len() != 16 {
                    return Err(Error::parse(
                        path,
                        Some(n),
                        format!("{key} has {} numbers, expected 16", v.len()),
                    ));
                }
                k = Some(v.try_into().expect("16"));
                k_line = n;
            }
            "m_colorWidth" | "m_colorHeight" => {
                let x = value.parse::<u32>().map_err(|_| {
                    Error::parse(path, Some(n), format!("{key}: `{value}` is not a pixel count"))
                })?;
                if key == "m_colorWidth" {
                    w = Some((x, n))
                } else {
                    h = Some((x, n))
                }
            }
            _ => {}
        }
    }
    let k =
        k.ok_or_else(|| Error::invalid(path.display().to_string(), "no m_calibrationColorIntrinsic line"))?;
    let w = w.ok_or_else(|| Error::invalid(path.display().to_string(), "no m_colorWidth line"))?;
    let h = h.ok_or_else(|| Error::invalid(path.display().to_string(), "no m_colorHeight line"))?;
    // Row-major: fx = k[0], cx = k[2], fy = k[5], cy = k[6].
    Intrinsics::new(k[0], k[5], k[2], k[6], w.0, h.0).checked().map_err(|m| {
        let line = if m.contains("width") {
            w.1
        } else if m.contains("height") {
            h.1
        } else {
            k_line
        };
        Error::parse(path, Some(line), m)
    })
}

/// Intrinsics of a landscape image rotated 90° clockwise into portrait: landscape pixel `(c, r)`
/// lands on portrait pixel `(H−1−r, c)`, so `fx' = fy`, `fy' = fx`, `cx' = H−1−cy`, `cy' = cx`,
/// `W' = H`, `H' = W`.
pub fn portrait_from_landscape(k: &Intrinsics) -> Intrinsics {
    Intrinsics {
        fx: k.fy,
        fy: k.fx,
        cx: (k.height as f64 - 1.0) - k.cy,
        cy: k.cx,
        width: k.height,
        height: k.width,
    }
}

/// `landscape_camera_from_portrait_camera` (the matrix `M`) for the rotation of [`portrait_from_landscape`]: a
/// landscape camera-to-world pose `P` becomes the portrait pose `P · M` (portrait x = −landscape y,
/// portrait y = landscape x, z unchanged).
pub fn landscape_from_portrait_camera() -> DMat4 {
    DMat4::from_cols(DVec4::new(0.0, -1.0, 0.0, 0.0), DVec4::X, DVec4::Z, DVec4::W)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removed_nonrigid_and_units_are_kept_per_scan() {
        let dir = std::env::temp_dir().join(format!("relocbench-rscan-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("3RScan.json");
        std::fs::write(
            &path,
            r#"[{"reference": "r", "type": "train", "scans": [
                {"reference": "s", "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],
                 "nonrigid": [3], "removed": [{"instance_reference": 4}]},
                {"reference": "t", "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 250,0,0,1]}]}]"#,
        )
        .unwrap();
        let db = read_rscan_json(&path).unwrap();
        let s = db.scan("s").unwrap();
        assert_eq!((s.removed.clone(), s.nonrigid.clone()), (vec![4], vec![3]));
        assert!(!s.transform.millimetres);
        let t = db.scan("t").unwrap();
        assert!(t.transform.millimetres, "a 250 translation is millimetres");
        assert_eq!(t.transform.matrix.w_axis.x, 0.25);
        assert!(db.scan("u").is_none());
        std::fs::remove_dir_all(&dir).ok();
    }
}
