//! PLY reader (docs/rendering.md#models (§3)): ASCII, binary little-endian and binary big-endian.
//!
//! The header is parsed into elements and typed properties. Vertex properties are read **by name**:
//! `x y z` (any numeric type), `red green blue [alpha]` (integer types as 0–255, float types as
//! 0–1), and the 3RScan/RIO10 label properties `objectId`, `globalId`, `NYU40`, `Eigen13`,
//! `RIO27`; every other property, scalar or list, is skipped. Faces are the list property
//! `vertex_indices` (or `vertex_index`) of the `face` element, with any integer count and index
//! types; polygons are fan-triangulated. Other elements are skipped.
//!
//! Errors name the file and what is wrong; for ASCII files also the line.

use std::path::Path;

use glam::Vec3;

use crate::error::{escaped, Error, Result};
use crate::model::Model;

/// A PLY mesh with its per-vertex labels, as read from the file.
#[derive(Clone, Debug, Default)]
pub(crate) struct PlyMesh {
    /// The file, for messages.
    pub(crate) name: String,
    /// Vertex positions (`x y z`).
    pub(crate) positions: Vec<Vec3>,
    /// Vertex colours (`red green blue`, `alpha` = 255 unless present), when the file has them.
    pub(crate) colors: Option<Vec<[u8; 4]>>,
    /// `objectId` per vertex (the instance id; 0 = none).
    pub(crate) object_ids: Option<Vec<u32>>,
    /// `globalId` per vertex.
    pub(crate) global_ids: Option<Vec<u32>>,
    /// `NYU40` class per vertex.
    pub(crate) nyu40: Option<Vec<u32>>,
    /// `Eigen13` class per vertex.
    pub(crate) eigen13: Option<Vec<u32>>,
    /// `RIO27` class per vertex.
    pub(crate) rio27: Option<Vec<u32>>,
    /// Faces, fan-triangulated (a face with `n ≥ 3` indices gives `n − 2` triangles; faces with
    /// fewer than 3 indices are dropped).
    pub(crate) triangles: Vec<[u32; 3]>,
    /// Number of `face` records in the file.
    pub(crate) face_count: usize,
}

impl PlyMesh {
    /// The mesh as a model: positions, triangles, colours, instance ids = `objectId`.
    pub(crate) fn into_model(self) -> Model {
        Model {
            name: self.name,
            positions: self.positions,
            triangles: self.triangles,
            colors: self.colors,
            instance_ids: self.object_ids,
            ..Default::default()
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    BinaryLe,
    BinaryBe,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    /// 1-based line of the `element` header line.
    line: usize,
    properties: Vec<Property>,
}

struct Header {
    format: Format,
    elements: Vec<Element>,
    /// Byte offset of the body.
    body: usize,
    /// 1-based line number of the first body line.
    body_line: usize,
}

fn parse_header(path: &Path, data: &[u8]) -> Result<Header> {
    let err = |line: usize, msg: String| Error::parse(path, Some(line), msg);
    let mut pos = 0;
    let mut line_no = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if pos >= data.len() {
            return Err(err(line_no.max(1), "PLY header has no end_header line".into()));
        }
        let end = data[pos..].iter().position(|&b| b == b'\n').map_or(data.len(), |e| pos + e);
        line_no += 1;
        let raw = &data[pos..end];
        pos = (end + 1).min(data.len());
        if line_no == 1 {
            if raw.trim_ascii() != b"ply" {
                return Err(err(1, "not a PLY file: the first line is not \"ply\"".into()));
            }
            continue;
        }
        let line = std::str::from_utf8(raw)
            .map_err(|_| err(line_no, "PLY header line is not valid text".into()))?
            .trim_end_matches('\r');
        let mut tok = line.split_ascii_whitespace();
        match tok.next() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                let f = tok.next().unwrap_or("");
                format = Some(match f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::BinaryLe,
                    "binary_big_endian" => Format::BinaryBe,
                    _ => return Err(err(line_no, format!("unsupported PLY format \"{}\"", escaped(f)))),
                });
                if let Some(v) = tok.next() {
                    if v != "1.0" {
                        return Err(err(line_no, format!("unsupported PLY version \"{}\"", escaped(v))));
                    }
                }
            }
            Some("element") => {
                let (Some(name), Some(count)) = (tok.next(), tok.next()) else {
                    return Err(err(line_no, "element line needs a name and a count".into()));
                };
                let count = count
                    .parse::<usize>()
                    .map_err(|_| err(line_no, format!("bad element count \"{}\"", escaped(count))))?;
                if matches!(name, "vertex" | "face") {
                    if let Some(first) = elements.iter().find(|e| e.name == name) {
                        return Err(err(
                            line_no,
                            format!("a second `element {name}` (the first is on line {})", first.line),
                        ));
                    }
                }
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    line: line_no,
                    properties: Vec::new(),
                });
            }
            Some("property") => {
                let Some(el) = elements.last_mut() else {
                    return Err(err(line_no, "property before any element".into()));
                };
                let t = tok.next().unwrap_or("");
                let bad_type = |t: &str| err(line_no, format!("unknown property type \"{}\"", escaped(t)));
                let kind = if t == "list" {
                    let c = tok.next().unwrap_or("");
                    let i = tok.next().unwrap_or("");
                    let count = Scalar::parse(c).ok_or_else(|| bad_type(c))?;
                    let item = Scalar::parse(i).ok_or_else(|| bad_type(i))?;
                    if count.is_float() {
                        return Err(err(
                            line_no,
                            format!("list count type \"{}\" is not an integer type", escaped(c)),
                        ));
                    }
                    Kind::List { count, item }
                } else {
                    Kind::Scalar(Scalar::parse(t).ok_or_else(|| bad_type(t))?)
                };
                let Some(name) = tok.next() else {
                    return Err(err(line_no, "property has no name".into()));
                };
                el.properties.push(Property { name: name.to_string(), kind });
            }
            Some("end_header") => break,
            Some(other) => {
                return Err(err(line_no, format!("unexpected PLY header keyword \"{}\"", escaped(other))))
            }
        }
    }
    let format = format.ok_or_else(|| err(line_no, "PLY header has no format line".into()))?;
    Ok(Header { format, elements, body: pos, body_line: line_no + 1 })
}

/// Where a vertex property goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slot {
    X,
    Y,
    Z,
    Red,
    Green,
    Blue,
    Alpha,
    ObjectId,
    GlobalId,
    Nyu40,
    Eigen13,
    Rio27,
    Skip,
}

fn slot_of(name: &str) -> Slot {
    match name {
        "x" => Slot::X,
        "y" => Slot::Y,
        "z" => Slot::Z,
        "red" | "r" | "diffuse_red" => Slot::Red,
        "green" | "g" | "diffuse_green" => Slot::Green,
        "blue" | "b" | "diffuse_blue" => Slot::Blue,
        "alpha" | "a" | "diffuse_alpha" => Slot::Alpha,
        "objectId" => Slot::ObjectId,
        "globalId" => Slot::GlobalId,
        "NYU40" => Slot::Nyu40,
        "Eigen13" => Slot::Eigen13,
        "RIO27" => Slot::Rio27,
        _ => Slot::Skip,
    }
}

/// Reads the body values one at a time: ASCII tokens or binary scalars.
struct Body<'a> {
    path: &'a Path,
    data: &'a [u8],
    pos: usize,
    format: Format,
    /// Current line (ASCII).
    line: usize,
}

impl<'a> Body<'a> {
    fn location(&self) -> Option<usize> {
        (self.format == Format::Ascii).then_some(self.line)
    }

    fn truncated(&self, what: &dyn Fn() -> String) -> Error {
        let at = if self.format == Format::Ascii {
            String::new()
        } else {
            format!(" (byte {} of {})", self.pos, self.data.len())
        };
        Error::parse(
            self.path,
            self.location(),
            format!("file is truncated: unexpected end of data in {}{at}", what()),
        )
    }

    /// Next ASCII token, skipping whitespace and counting lines.
    fn token(&mut self) -> Option<&'a str> {
        let d = self.data;
        while self.pos < d.len() && d[self.pos].is_ascii_whitespace() {
            if d[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        if self.pos >= d.len() {
            return None;
        }
        let start = self.pos;
        while self.pos < d.len() && !d[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        // Non-UTF-8 bytes are reported as a bad number by the caller.
        Some(std::str::from_utf8(&d[start..self.pos]).unwrap_or("\u{FFFD}"))
    }

    /// Reads one value of type `t` as f64 (every PLY scalar type is exact in f64).
    fn value(&mut self, t: Scalar, what: &dyn Fn() -> String) -> Result<f64> {
        if self.format == Format::Ascii {
            let Some(tok) = self.token() else { return Err(self.truncated(what)) };
            let v = if t.is_float() {
                tok.parse::<f64>().ok()
            } else {
                tok.parse::<i64>().ok().map(|v| v as f64)
            };
            let (lo, hi) = match t {
                Scalar::I8 => (i8::MIN as f64, i8::MAX as f64),
                Scalar::U8 => (0.0, u8::MAX as f64),
                Scalar::I16 => (i16::MIN as f64, i16::MAX as f64),
                Scalar::U16 => (0.0, u16::MAX as f64),
                Scalar::I32 => (i32::MIN as f64, i32::MAX as f64),
                Scalar::U32 => (0.0, u32::MAX as f64),
                Scalar::F32 | Scalar::F64 => (f64::NEG_INFINITY, f64::INFINITY),
            };
            return match v {
                Some(v) if t.is_float() || (lo..=hi).contains(&v) => Ok(v),
                _ => Err(Error::parse(
                    self.path,
                    Some(self.line),
                    format!("bad number \"{}\" for a {t:?} value in {}", escaped(tok), what()),
                )),
            };
        }
        let n = t.size();
        if self.pos + n > self.data.len() {
            return Err(self.truncated(what));
        }
        let b = &self.data[self.pos..self.pos + n];
        self.pos += n;
        let le = self.format == Format::BinaryLe;
        macro_rules! rd {
            ($ty:ty) => {{
                let a = b.try_into().expect("sized");
                (if le { <$ty>::from_le_bytes(a) } else { <$ty>::from_be_bytes(a) }) as f64
            }};
        }
        Ok(match t {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => rd!(i16),
            Scalar::U16 => rd!(u16),
            Scalar::I32 => rd!(i32),
            Scalar::U32 => rd!(u32),
            Scalar::F32 => rd!(f32),
            Scalar::F64 => rd!(f64),
        })
    }

    /// Skips one binary value without converting it.
    fn skip_binary(&mut self, bytes: usize, what: &dyn Fn() -> String) -> Result<()> {
        if self.pos + bytes > self.data.len() {
            return Err(self.truncated(what));
        }
        self.pos += bytes;
        Ok(())
    }

    fn skip_property(&mut self, kind: &Kind, what: &dyn Fn() -> String) -> Result<()> {
        match *kind {
            Kind::Scalar(t) => {
                if self.format == Format::Ascii {
                    self.value(t, what)?;
                } else {
                    self.skip_binary(t.size(), what)?;
                }
            }
            Kind::List { count, item } => {
                let n = self.list_len(count, what)?;
                if self.format == Format::Ascii {
                    for _ in 0..n {
                        self.value(item, what)?;
                    }
                } else {
                    self.skip_binary(n * item.size(), what)?;
                }
            }
        }
        Ok(())
    }

    fn list_len(&mut self, count: Scalar, what: &dyn Fn() -> String) -> Result<usize> {
        let n = self.value(count, what)?;
        if n < 0.0 {
            return Err(Error::parse(
                self.path,
                self.location(),
                format!("negative list length in {}", what()),
            ));
        }
        Ok(n as usize)
    }
}

/// Loads a PLY file (see the module docs for what is read).
pub(crate) fn load_ply(path: impl AsRef<Path>) -> Result<PlyMesh> {
    let path = path.as_ref();
    let data = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_ply(path, &data)
}

fn parse_ply(path: &Path, data: &[u8]) -> Result<PlyMesh> {
    let header = parse_header(path, data)?;
    let hdr_err = |line: usize, msg: String| Error::parse(path, Some(line), msg);
    let vertex_el = header
        .elements
        .iter()
        .find(|e| e.name == "vertex")
        .ok_or_else(|| hdr_err(header.body_line - 1, "PLY header has no \"vertex\" element".into()))?;
    for axis in ["x", "y", "z"] {
        if !vertex_el.properties.iter().any(|p| p.name == axis && matches!(p.kind, Kind::Scalar(_))) {
            return Err(hdr_err(vertex_el.line, format!("vertex element has no scalar property \"{axis}\"")));
        }
    }
    let n_vertices = vertex_el.count;
    let slots: Vec<Slot> = vertex_el
        .properties
        .iter()
        .map(|p| if matches!(p.kind, Kind::Scalar(_)) { slot_of(&p.name) } else { Slot::Skip })
        .collect();
    let has = |s: Slot| slots.contains(&s);
    // Guard allocations against absurd counts in a corrupt header: every vertex needs ≥ 1 byte.
    let reserve = |n: usize| n.min(data.len());
    let mut mesh = PlyMesh {
        name: path.display().to_string(),
        positions: Vec::with_capacity(reserve(n_vertices)),
        colors: (has(Slot::Red) || has(Slot::Green) || has(Slot::Blue))
            .then(|| Vec::with_capacity(reserve(n_vertices))),
        object_ids: has(Slot::ObjectId).then(|| Vec::with_capacity(reserve(n_vertices))),
        global_ids: has(Slot::GlobalId).then(|| Vec::with_capacity(reserve(n_vertices))),
        nyu40: has(Slot::Nyu40).then(|| Vec::with_capacity(reserve(n_vertices))),
        eigen13: has(Slot::Eigen13).then(|| Vec::with_capacity(reserve(n_vertices))),
        rio27: has(Slot::Rio27).then(|| Vec::with_capacity(reserve(n_vertices))),
        ..Default::default()
    };
    let mut body = Body { path, data, pos: header.body, format: header.format, line: header.body_line };
    for el in &header.elements {
        if el.name == "vertex" {
            read_vertices(&mut body, el, &slots, &mut mesh)?;
        } else if el.name == "face" {
            read_faces(&mut body, el, n_vertices, &mut mesh)?;
        } else {
            for i in 0..el.count {
                for p in &el.properties {
                    body.skip_property(&p.kind, &|| format!("{} {i} of {}", el.name, el.count))?;
                }
            }
        }
    }
    Ok(mesh)
}

fn read_vertices(body: &mut Body, el: &Element, slots: &[Slot], mesh: &mut PlyMesh) -> Result<()> {
    let color_scale: Vec<f64> = el
        .properties
        .iter()
        .map(|p| match p.kind {
            Kind::Scalar(t) if t.is_float() => 255.0,
            _ => 1.0,
        })
        .collect();
    let n = el.count;
    for v in 0..n {
        let what = || format!("vertex {v} of {n}");
        let mut xyz = [0.0f64; 3];
        let mut rgba = [0u8, 0, 0, 255];
        let mut labels = [0u32; 5];
        for (k, p) in el.properties.iter().enumerate() {
            let slot = slots[k];
            let t = match (&p.kind, slot) {
                (Kind::Scalar(t), s) if s != Slot::Skip => *t,
                (kind, _) => {
                    body.skip_property(kind, &what)?;
                    continue;
                }
            };
            let val = body.value(t, &what)?;
            let label = |x: f64| -> Result<u32> {
                if x >= 0.0 && x <= u32::MAX as f64 && x.fract() == 0.0 {
                    Ok(x as u32)
                } else {
                    Err(Error::parse(
                        body.path,
                        body.location(),
                        format!("bad label value {x} for \"{}\" in vertex {v}", p.name),
                    ))
                }
            };
            match slot {
                Slot::X => xyz[0] = val,
                Slot::Y => xyz[1] = val,
                Slot::Z => xyz[2] = val,
                Slot::Red | Slot::Green | Slot::Blue | Slot::Alpha => {
                    let c = (val * color_scale[k]).round().clamp(0.0, 255.0) as u8;
                    let i = match slot {
                        Slot::Red => 0,
                        Slot::Green => 1,
                        Slot::Blue => 2,
                        _ => 3,
                    };
                    rgba[i] = c;
                }
                Slot::ObjectId => labels[0] = label(val)?,
                Slot::GlobalId => labels[1] = label(val)?,
                Slot::Nyu40 => labels[2] = label(val)?,
                Slot::Eigen13 => labels[3] = label(val)?,
                Slot::Rio27 => labels[4] = label(val)?,
                Slot::Skip => unreachable!("skipped above"),
            }
        }
        mesh.positions.push(Vec3::new(xyz[0] as f32, xyz[1] as f32, xyz[2] as f32));
        if let Some(c) = &mut mesh.colors {
            c.push(rgba);
        }
        let arrays =
            [&mut mesh.object_ids, &mut mesh.global_ids, &mut mesh.nyu40, &mut mesh.eigen13, &mut mesh.rio27];
        for (a, l) in arrays.into_iter().zip(labels) {
            if let Some(a) = a {
                a.push(l);
            }
        }
    }
    Ok(())
}

fn read_faces(body: &mut Body, el: &Element, n_vertices: usize, mesh: &mut PlyMesh) -> Result<()> {
    let idx = el
        .properties
        .iter()
        .position(|p| {
            matches!(p.kind, Kind::List { .. }) && (p.name == "vertex_indices" || p.name == "vertex_index")
        })
        .ok_or_else(|| {
            Error::parse(body.path, Some(el.line), "face element has no list property \"vertex_indices\"")
        })?;
    let Kind::List { count, item } = el.properties[idx].kind else { unreachable!("checked") };
    if item.is_float() {
        return Err(Error::parse(body.path, Some(el.line), "face vertex_indices has a float item type"));
    }
    let n = el.count;
    mesh.face_count += n;
    mesh.triangles.reserve(n.min(body.data.len()));
    let mut poly: Vec<u32> = Vec::with_capacity(8);
    for f in 0..n {
        let what = || format!("face {f} of {n}");
        for (k, p) in el.properties.iter().enumerate() {
            if k != idx {
                body.skip_property(&p.kind, &what)?;
                continue;
            }
            let len = body.list_len(count, &what)?;
            poly.clear();
            for _ in 0..len {
                // The header gives the vertex count, so indices are checked as they are read.
                let i = body.value(item, &what)?;
                if i < 0.0 || i >= n_vertices as f64 {
                    let problem = if i < 0.0 { "negative vertex index" } else { "vertex index" };
                    return Err(Error::parse(
                        body.path,
                        body.location(),
                        format!("face {f}: {problem} {i} out of range ({n_vertices} vertices)"),
                    ));
                }
                poly.push(i as u32);
            }
            for j in 2..poly.len() {
                mesh.triangles.push([poly[0], poly[j - 1], poly[j]]);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &[u8]) -> Result<PlyMesh> {
        parse_ply(Path::new("t.ply"), s)
    }

    #[test]
    fn ascii_with_unknown_properties_and_lists() {
        let s = b"ply\r\nformat ascii 1.0\r\ncomment hi\r\nelement vertex 4\r\nproperty float x\r\n\
property double y\r\nproperty list uchar int junk\r\nproperty float z\r\nproperty short w\r\n\
property ushort objectId\r\nelement face 1\r\nproperty list uchar uint vertex_index\r\n\
property float q\r\nelement edge 1\r\nproperty int a\r\nend_header\r\n\
0 0 2 5 6 0 -1 7\r\n1 0 0 0 0 9\r\n1 1 1 9 0 0 11\r\n0 1 0 0 -3 2\r\n4 0 1 2 3 0.5\r\n42\r\n";
        let m = parse(s).unwrap();
        assert_eq!(m.positions[0], Vec3::new(0.0, 0.0, 0.0));
        assert_eq!(m.positions[2], Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(m.object_ids, Some(vec![7, 9, 11, 2]));
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert!(m.colors.is_none());
    }

    #[test]
    fn errors_name_the_line() {
        let s = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
property float z\nend_header\n0 0 0\n1 x 0\n";
        let e = parse(s).unwrap_err().to_string();
        assert!(e.contains("t.ply:9") && e.contains("bad number \"x\""), "{e}");
        let s = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
property float z\nend_header\n0 0 0\n1 0\n";
        let e = parse(s).unwrap_err().to_string();
        assert!(e.contains("truncated") && e.contains("vertex 1 of 2"), "{e}");
    }

    /// A fuzz finding (ply_ascii, ply_binary_le/be): a second `element vertex` with more
    /// properties than the first indexed past the first one's property slots (a panic).
    #[test]
    fn a_second_vertex_element_is_an_error_at_its_line() {
        let s = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
property float z\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n\
property uchar red\nend_header\n0 0 0\n0 0 0 9\n";
        let e = parse(s).unwrap_err().to_string();
        assert!(
            e.contains("t.ply:7") && e.contains("second `element vertex`") && e.contains("line 3"),
            "{e}"
        );
    }

    // Moved from tests/suite/loaders.rs (PlyMesh is internal): labels, index types, unknown properties.

    fn ply_header(format: &str, vertex_props: &str, n_v: usize, face_prop: &str, n_f: usize) -> String {
        format!(
            "ply\nformat {format} 1.0\nelement vertex {n_v}\n{vertex_props}element face {n_f}\n{face_prop}\nend_header\n"
        )
    }

    const XYZ: &str = "property float x\nproperty float y\nproperty float z\n";

    #[test]
    fn ply_labels_round_trip_ascii_and_binary() {
        let dir = std::env::temp_dir().join(format!("relocbench-ply-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cube = |id: u32| {
            let positions: Vec<Vec3> = (0..8)
                .map(|i| {
                    Vec3::new(
                        (i & 1) as f32 - 1.0,
                        0.5 + ((i >> 1) & 1) as f32,
                        2.0 + 1.125 * (i >> 2) as f32,
                    )
                })
                .collect();
            let triangles = vec![[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1]];
            Model {
                positions,
                triangles,
                instance_ids: Some(vec![id; 8]),
                colors: Some(vec![[0; 4]; 8]),
                ..Model::named("cube")
            }
        };
        let m = cube(65535);
        for binary in [false, true] {
            let path = dir.join(format!("l{binary}.ply"));
            m.save_labels_ply(&path, binary).unwrap();
            let p = load_ply(&path).unwrap();
            assert_eq!(p.positions, m.positions);
            assert_eq!(p.triangles, m.triangles);
            assert_eq!(p.object_ids, m.instance_ids);
            assert_eq!(p.rio27, Some(vec![0; 8]));
            assert!(p.colors.as_ref().unwrap().iter().all(|c| c[3] == 255 && c[..3] != [0, 0, 0]));
            let model = Model::load(&path).unwrap();
            assert_eq!(model.instance_ids, m.instance_ids);
        }
        let too_big = cube(70000);
        let e = too_big.save_labels_ply(&dir.join("big.ply"), false).unwrap_err().to_string();
        assert!(e.contains("70000") && e.contains("big.ply"), "{e}");
        // The OBJ writer's labels.ply: global ids equal object ids, one NYU40 class per vertex.
        m.save_obj(&dir).unwrap();
        m.save_labels_ply(&dir.join("labels.ply"), true).unwrap();
        let labels = load_ply(dir.join("labels.ply")).unwrap();
        assert_eq!(labels.positions.len(), 8);
        assert_eq!(labels.global_ids, labels.object_ids);
        assert_eq!(labels.nyu40.as_ref().map(Vec::len), Some(8));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn ply_uint_and_int_face_indices_and_vertex_index_name() {
        let verts: Vec<[f32; 3]> = vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
        for (ty, name) in [("int", "vertex_indices"), ("uint", "vertex_indices"), ("uint", "vertex_index")] {
            let mut b =
                ply_header("binary_little_endian", XYZ, 4, &format!("property list uchar {ty} {name}"), 1)
                    .into_bytes();
            for v in &verts {
                for c in v {
                    b.extend(c.to_le_bytes());
                }
            }
            b.push(4);
            for i in [0u32, 1, 2, 3] {
                b.extend(i.to_le_bytes());
            }
            let path = format!("{ty}-{name}.ply");
            let p = parse_ply(Path::new(&path), &b).unwrap();
            assert_eq!(p.triangles, vec![[0, 1, 2], [0, 2, 3]], "{ty} {name}");
            assert_eq!(p.face_count, 1);
            // A negative int index is an error; the same bytes as uint are just out of range.
            let n = b.len();
            b[n - 4..].copy_from_slice(&(-1i32).to_le_bytes());
            let e = parse_ply(Path::new(&path), &b).unwrap_err().to_string();
            let expect = if ty == "int" { "negative vertex index" } else { "out of range" };
            assert!(
                e.contains(expect) && e.contains("face 0") && e.contains(&format!("{ty}-{name}.ply")),
                "{e}"
            );
        }
    }

    #[test]
    fn ply_unknown_properties_and_elements_are_skipped() {
        // Vertex: double x, short junk, float y, list uchar float normals, float z, uchar red, green,
        // blue, int objectId, double quality; face: int flags before the list, list ushort uint, float
        // after; an extra element "edge" with a list; big- and little-endian.
        let vprops =
            "property double x\nproperty short junk\nproperty float y\nproperty list uchar float nrm\n\
                      property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
                      property int objectId\nproperty double quality\n";
        for le in [true, false] {
            let fmt = if le { "binary_little_endian" } else { "binary_big_endian" };
            let header = format!(
                "ply\nformat {fmt} 1.0\ncomment x\nobj_info y\nelement edge 2\nproperty list uchar int ends\n\
                 element vertex 3\n{vprops}element face 1\nproperty int flags\n\
                 property list ushort uint vertex_indices\nproperty float w\nend_header\n"
            );
            let mut b = header.into_bytes();
            macro_rules! put {
                ($v:expr) => {
                    if le {
                        b.extend($v.to_le_bytes())
                    } else {
                        b.extend($v.to_be_bytes())
                    }
                };
            }
            for e in 0..2i32 {
                b.push(2);
                put!(e);
                put!(7i32);
            }
            for (i, p) in [[0.5f64, 1.0, 2.0], [3.0, 4.0, 5.0], [6.0, 7.0, 8.0]].iter().enumerate() {
                put!(p[0]);
                put!(-3i16);
                put!(p[1] as f32);
                b.push(i as u8); // list of i floats
                for _ in 0..i {
                    put!(9.5f32);
                }
                put!(p[2] as f32);
                b.extend([10 * i as u8, 20, 30]);
                put!(100 + i as i32);
                put!(0.25f64);
            }
            put!(-1i32);
            put!(3u16);
            for i in [2u32, 1, 0] {
                put!(i);
            }
            put!(1.5f32);
            let p = parse_ply(Path::new(&format!("{fmt}.ply")), &b).unwrap();
            assert_eq!(
                p.positions,
                vec![Vec3::new(0.5, 1., 2.), Vec3::new(3., 4., 5.), Vec3::new(6., 7., 8.)]
            );
            assert_eq!(p.object_ids, Some(vec![100, 101, 102]));
            assert_eq!(p.colors.as_ref().unwrap()[2], [20, 20, 30, 255]);
            assert_eq!(p.triangles, vec![[2, 1, 0]]);
            assert!(p.global_ids.is_none());
        }
        // The same in ASCII.
        let ascii = format!(
            "ply\nformat ascii 1.0\nelement vertex 3\n{vprops}element face 1\nproperty int flags\n\
                 property list ushort uint vertex_indices\nproperty float w\nelement edge 1\n\
                 property list uchar int ends\nend_header\n\
                 0.5 -3 1 0 2 0 20 30 100 0.25\n3 -3 4 1 9.5 5 10 20 30 101 0.25\n\
                 6 -3 7 2 9.5 9.5 8 20 20 30 102 0.25\n-1 3 2 1 0 1.5\n2 0 1\n"
        );
        let p = parse_ply(Path::new("ascii.ply"), ascii.as_bytes()).unwrap();
        assert_eq!(p.positions[2], Vec3::new(6., 7., 8.));
        assert_eq!(p.object_ids, Some(vec![100, 101, 102]));
        assert_eq!(p.triangles, vec![[2, 1, 0]]);
    }
}
