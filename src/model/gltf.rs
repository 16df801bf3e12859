//! glTF 2.0 loader (`.gltf` with external or data-URI buffers, `.glb`) (docs/rendering.md#models (§3)).
//!
//! * The default scene (else the first scene) is walked depth-first in document order of the
//!   children, composing node transforms (`world = parent · local`); positions are transformed to
//!   the world frame.
//! * Per primitive: `POSITION`, indices (or implicit `0..n`), `TEXCOORD_0`, `COLOR_0` (as RGBA8),
//!   the material's base-colour texture (decoded images are converted to RGBA8). Modes
//!   `TRIANGLES`, `TRIANGLE_STRIP` and `TRIANGLE_FAN` are read; points and lines are skipped.
//! * Instance ids: from a vertex attribute `_INSTANCE_ID` (scalar, unsigned integer or float) when
//!   a primitive has one; otherwise **every node with a mesh gets its own id, 1, 2, 3, … in
//!   traversal order**, shared by the primitives of that node's mesh (a mesh instanced by two
//!   nodes gets two ids).
//! * A model carries one texture: if the primitives use more than one different base-colour image
//!   the load fails. Primitives without a texture in a textured model get UV (0, 0).

use std::path::Path;

use glam::{Mat4, Vec2, Vec3};

use crate::error::{escaped, Error, Result};
use crate::image::ColorImage;
use crate::model::{warn, LoadWarning, Model};

fn invalid(path: &Path, msg: impl Into<String>) -> Error {
    Error::invalid(path.display().to_string(), msg)
}

/// Reads a scalar `_INSTANCE_ID` accessor as u32.
fn read_instance_ids(path: &Path, acc: gltf::Accessor, buffers: &[gltf::buffer::Data]) -> Result<Vec<u32>> {
    use gltf::accessor::{DataType, Dimensions, Iter};
    if acc.dimensions() != Dimensions::Scalar {
        return Err(invalid(path, "_INSTANCE_ID attribute is not a scalar"));
    }
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| &d.0[..]);
    let missing = || invalid(path, "_INSTANCE_ID accessor has no readable buffer data");
    Ok(match acc.data_type() {
        DataType::U8 => Iter::<u8>::new(acc, get).ok_or_else(missing)?.map(u32::from).collect(),
        DataType::U16 => Iter::<u16>::new(acc, get).ok_or_else(missing)?.map(u32::from).collect(),
        DataType::U32 => Iter::<u32>::new(acc, get).ok_or_else(missing)?.collect(),
        DataType::F32 => Iter::<f32>::new(acc, get)
            .ok_or_else(missing)?
            .map(|v| if v.is_finite() && v >= 0.0 { v.round() as u32 } else { 0 })
            .collect(),
        t => return Err(invalid(path, format!("_INSTANCE_ID has unsupported component type {t:?}"))),
    })
}

struct Walk<'a> {
    path: &'a Path,
    warnings: &'a mut Vec<LoadWarning>,
    buffers: &'a [gltf::buffer::Data],
    model: Model,
    texture_image: Option<usize>,
    next_id: u32,
}

impl Walk<'_> {
    /// Walks the tree under `root` depth-first (children in document order) without recursion, so
    /// a deep hierarchy cannot overflow the stack. A node reached twice (a cycle, or a node with
    /// two parents, which glTF forbids: the hierarchy must be disjoint trees) is an error, which
    /// also bounds the walk by the node count.
    fn tree(&mut self, root: gltf::Node, visited: &mut [bool]) -> Result<()> {
        let mut stack = vec![(root, Mat4::IDENTITY)];
        while let Some((node, parent)) = stack.pop() {
            let seen = visited
                .get_mut(node.index())
                .ok_or_else(|| invalid(self.path, format!("node {} does not exist", node.index())))?;
            if std::mem::replace(seen, true) {
                return Err(invalid(
                    self.path,
                    format!(
                        "node {} is reached twice (a cycle, or a node with two parents or listed twice                          in the scene); the node hierarchy must be disjoint trees",
                        node.index()
                    ),
                ));
            }
            let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
            if let Some(mesh) = node.mesh() {
                let id = self.next_id;
                self.next_id += 1;
                for prim in mesh.primitives() {
                    self.primitive(&mesh, &prim, world, id)?;
                }
            }
            let children: Vec<gltf::Node> = node.children().collect();
            stack.extend(children.into_iter().rev().map(|c| (c, world)));
        }
        Ok(())
    }

    fn primitive(&mut self, mesh: &gltf::Mesh, prim: &gltf::Primitive, world: Mat4, id: u32) -> Result<()> {
        use gltf::mesh::Mode;
        let path = self.path;
        let what =
            || format!("mesh {} ({}) primitive {}", mesh.index(), mesh.name().unwrap_or(""), prim.index());
        if !matches!(prim.mode(), Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            let msg = format!("{}: {} has mode {:?}; skipped", path.display(), what(), prim.mode());
            warn(self.warnings, LoadWarning::Other(msg));
            return Ok(());
        }
        let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| invalid(path, format!("{} has no POSITION attribute", what())))?
            .map(|p| world.transform_point3(Vec3::from(p)))
            .collect();
        let n = positions.len();
        if let Some(acc) = prim.indices() {
            use gltf::accessor::DataType;
            if !matches!(acc.data_type(), DataType::U8 | DataType::U16 | DataType::U32) {
                return Err(invalid(
                    path,
                    format!(
                        "{}: indices have component type {:?}, not an unsigned integer",
                        what(),
                        acc.data_type()
                    ),
                ));
            }
        }
        let idx: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        let triangles: Vec<[u32; 3]> = match prim.mode() {
            Mode::Triangles => {
                if !idx.len().is_multiple_of(3) {
                    return Err(invalid(
                        path,
                        format!("{}: {} indices is not a multiple of 3", what(), idx.len()),
                    ));
                }
                idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
            }
            Mode::TriangleStrip => (2..idx.len())
                .map(|j| {
                    if j % 2 == 0 {
                        [idx[j - 2], idx[j - 1], idx[j]]
                    } else {
                        [idx[j - 1], idx[j - 2], idx[j]]
                    }
                })
                .collect(),
            _ => (2..idx.len()).map(|j| [idx[0], idx[j - 1], idx[j]]).collect(),
        };
        if let Some(bad) = idx.iter().find(|&&i| i as usize >= n) {
            return Err(invalid(path, format!("{}: index {bad} out of range ({n} vertices)", what())));
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(invalid(path, format!("{}: vertex {i} has a non-finite position", what())));
        }
        let len_check = |name: &str, len: usize| {
            if len != n {
                Err(invalid(path, format!("{}: {name} has {len} entries for {n} vertices", what())))
            } else {
                Ok(())
            }
        };
        let mut texture = None;
        if let Some(info) = prim.material().pbr_metallic_roughness().base_color_texture() {
            if info.tex_coord() != 0 {
                let msg = format!(
                    "{}: {} uses TEXCOORD_{}; reading TEXCOORD_0",
                    path.display(),
                    what(),
                    info.tex_coord()
                );
                warn(self.warnings, LoadWarning::Other(msg));
            }
            let img = info.texture().source().index();
            match self.texture_image {
                Some(t) if t != img => {
                    return Err(invalid(
                        path,
                        format!(
                            "the materials use more than one base-colour texture (images {t} and {img}); \
                             a model carries one texture"
                        ),
                    ))
                }
                _ => self.texture_image = Some(img),
            }
            texture = Some(img);
        }
        let uvs: Option<Vec<Vec2>> = match (texture, reader.read_tex_coords(0)) {
            (Some(_), Some(t)) => Some(t.into_f32().map(Vec2::from).collect()),
            (Some(_), None) => {
                return Err(invalid(path, format!("{} is textured but has no TEXCOORD_0", what())))
            }
            _ => None,
        };
        if let Some(u) = &uvs {
            len_check("TEXCOORD_0", u.len())?;
        }
        let colors: Option<Vec<[u8; 4]>> = reader.read_colors(0).map(|c| c.into_rgba_u8().collect());
        if let Some(c) = &colors {
            len_check("COLOR_0", c.len())?;
        }
        let custom = prim.attributes().find_map(|(sem, acc)| match sem {
            gltf::Semantic::Extras(name) if name == "INSTANCE_ID" => Some(acc),
            _ => None,
        });
        let ids = match custom {
            Some(acc) => read_instance_ids(path, acc, self.buffers)?,
            None => vec![id; n],
        };
        len_check("_INSTANCE_ID", ids.len())?;
        let part = Model {
            name: String::new(),
            positions,
            triangles,
            uvs,
            texture: None,
            colors,
            instance_ids: Some(ids),
            source_index: None,
        };
        self.model.append(&part);
        Ok(())
    }
}

/// The largest texture accepted, per side (the largest 2D texture wgpu devices offer).
const MAX_TEXTURE_SIDE: u32 = 16384;

/// Decodes percent-escapes of a relative URI (`%20` → space); invalid escapes or text are errors.
fn percent_decode(path: &Path, uri: &str) -> Result<String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
            let v = hex.and_then(|h| u8::from_str_radix(h, 16).ok());
            let Some(v) = v else {
                return Err(invalid(path, format!("URI \"{}\" has a bad %-escape", escaped(uri))));
            };
            out.push(v);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out)
        .map_err(|_| invalid(path, format!("URI \"{}\" is not UTF-8 after %-decoding", escaped(uri))))
}

/// Standard base64 (with or without padding).
fn base64_decode(path: &Path, s: &str) -> Result<Vec<u8>> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    };
    let b = s.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(b.len() / 4 * 3 + 3);
    for chunk in b.chunks(4) {
        let mut acc = 0u32;
        for (k, &c) in chunk.iter().enumerate() {
            let v = val(c).ok_or_else(|| invalid(path, "data URI: invalid base64"))?;
            acc |= v << (18 - 6 * k);
        }
        match chunk.len() {
            4 => out.extend_from_slice(&[(acc >> 16) as u8, (acc >> 8) as u8, acc as u8]),
            3 => out.extend_from_slice(&[(acc >> 16) as u8, (acc >> 8) as u8]),
            2 => out.push((acc >> 16) as u8),
            _ => return Err(invalid(path, "data URI: truncated base64")),
        }
    }
    Ok(out)
}

/// The bytes a buffer or image URI points to: a `data:` URI, or a file relative to the glTF's
/// folder that must be a regular file (no devices, no `file:` or other schemes).
fn read_uri(path: &Path, root: &Path, uri: &str) -> Result<Vec<u8>> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, data) = rest
            .split_once(";base64,")
            .ok_or_else(|| invalid(path, "data URI is not base64 (\";base64,\" missing)"))?;
        return base64_decode(path, data);
    }
    if uri.contains(':') {
        return Err(invalid(
            path,
            format!("URI \"{}\": only data: URIs and relative paths are read", escaped(uri)),
        ));
    }
    let rel = percent_decode(path, uri)?;
    let file = path.parent().unwrap_or(Path::new(".")).join(&rel);
    let file = crate::model::confine::confined(root, path, None, &file)?;
    if !file.is_file() {
        return Err(invalid(
            path,
            format!("URI \"{}\": {} is not a file", escaped(uri), escaped(&file.display().to_string())),
        ));
    }
    std::fs::read(&file).map_err(|e| Error::io(&file, e))
}

/// Decodes the texture's encoded bytes, refusing sizes beyond [`MAX_TEXTURE_SIDE`] and headers that
/// claim more pixels than the data can hold (deflate and JPEG stay below 1100:1) before decoding.
fn decode_texture(path: &Path, what: &str, bytes: &[u8]) -> Result<ColorImage> {
    let bad = |e: &dyn std::fmt::Display| invalid(path, format!("{what}: {e}"));
    let reader =
        image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| bad(&e))?;
    let (w, h) = reader.into_dimensions().map_err(|e| bad(&e))?;
    let pixels = w as u64 * h as u64;
    if w == 0
        || h == 0
        || w > MAX_TEXTURE_SIDE
        || h > MAX_TEXTURE_SIDE
        || pixels * 4 > 1100 * bytes.len() as u64 + (1 << 20)
    {
        return Err(bad(&format!(
            "the image claims {w}×{h} pixels in {} bytes; refused (at most {MAX_TEXTURE_SIDE} per side, and no more \
             pixels than the data can hold)",
            bytes.len()
        )));
    }
    let mut reader =
        image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format().map_err(|e| bad(&e))?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_TEXTURE_SIDE);
    limits.max_image_height = Some(MAX_TEXTURE_SIDE);
    limits.max_alloc = Some(pixels * 16 + (1 << 20));
    reader.limits(limits);
    let img = reader.decode().map_err(|e| bad(&e))?.into_rgba8();
    let (w, h) = img.dimensions();
    Ok(ColorImage::from_vec(w, h, bytemuck::cast_slice(img.as_raw()).to_vec()))
}

/// The encoded bytes of image `index`.
fn image_bytes(
    path: &Path,
    root: &Path,
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    index: usize,
) -> Result<Vec<u8>> {
    let img =
        doc.images().nth(index).ok_or_else(|| invalid(path, format!("image {index} does not exist")))?;
    match img.source() {
        gltf::image::Source::Uri { uri, .. } => read_uri(path, root, uri),
        gltf::image::Source::View { view, .. } => {
            let data = buffers.get(view.buffer().index()).map(|d| &d.0[..]).unwrap_or(&[]);
            let range = view.offset().checked_add(view.length()).map(|end| view.offset()..end);
            match range.and_then(|r| data.get(r)) {
                Some(b) => Ok(b.to_vec()),
                None => Err(invalid(
                    path,
                    format!("image {index}: buffer view {} is out of its buffer", view.index()),
                )),
            }
        }
    }
}

/// Loads a `.gltf` or `.glb` file (see the module docs). Buffers and the one texture are read
/// here rather than with `gltf::import`: only `data:` URIs and relative regular files are read,
/// only the used image is decoded, and its size is bounded before decoding. A panic inside the
/// `gltf` crate (its validation indexes some arrays unchecked) becomes a parse error naming the
/// file.
pub(crate) fn load_gltf(path: &Path, root: &Path, warnings: &mut Vec<LoadWarning>) -> Result<Model> {
    let data = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let mut local = Vec::new();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        load_gltf_data(path, root, &data, &mut local)
    }));
    for w in local {
        warn(warnings, w);
    }
    match result {
        Ok(r) => r,
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(Error::parse(path, None, format!("bad glTF: the glTF reader failed on this file ({msg})")))
        }
    }
}

fn load_gltf_data(path: &Path, root: &Path, data: &[u8], warnings: &mut Vec<LoadWarning>) -> Result<Model> {
    let gltf::Gltf { document: doc, mut blob } =
        gltf::Gltf::from_slice(data).map_err(|e| Error::parse(path, None, format!("bad glTF: {e}")))?;
    let mut buffers = Vec::new();
    for b in doc.buffers() {
        let mut bytes = match b.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                invalid(path, format!("buffer {} refers to a missing GLB BIN chunk", b.index()))
            })?,
            gltf::buffer::Source::Uri(uri) => read_uri(path, root, uri)?,
        };
        if bytes.len() < b.length() {
            return Err(invalid(
                path,
                format!(
                    "buffer {} has {} bytes, fewer than its byteLength {}",
                    b.index(),
                    bytes.len(),
                    b.length()
                ),
            ));
        }
        bytes.resize(bytes.len().next_multiple_of(4), 0);
        buffers.push(gltf::buffer::Data(bytes));
    }
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| invalid(path, "the glTF file has no scene"))?;
    let mut walk = Walk {
        path,
        warnings,
        buffers: &buffers,
        model: Model::named(path.display().to_string()),
        texture_image: None,
        next_id: 1,
    };
    let mut visited = vec![false; doc.nodes().len()];
    for node in scene.nodes() {
        walk.tree(node, &mut visited)?;
    }
    let mut model = walk.model;
    match walk.texture_image {
        Some(i) => {
            let bytes = image_bytes(path, root, &doc, &buffers, i)?;
            model.texture = Some(decode_texture(path, &format!("image {i}"), &bytes)?);
        }
        None => model.uvs = None,
    }
    model.name = path.display().to_string();
    Ok(model)
}
