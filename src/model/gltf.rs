//! glTF 2.0 loader (`.gltf` with external or data-URI buffers, `.glb`) (SPEC §3).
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

use crate::error::{Error, Result};
use crate::image::ColorImage;
use crate::model::Model;

fn invalid(path: &Path, msg: impl Into<String>) -> Error {
    Error::invalid(path.display().to_string(), msg)
}

/// Converts a decoded glTF image to RGBA8 (16-bit channels keep the high byte, floats are clamped
/// to 0–1).
fn to_rgba8(img: &gltf::image::Data) -> ColorImage {
    use gltf::image::Format as F;
    let (channels, bytes_per_channel) = match img.format {
        F::R8 => (1, 1),
        F::R8G8 => (2, 1),
        F::R8G8B8 => (3, 1),
        F::R8G8B8A8 => (4, 1),
        F::R16 => (1, 2),
        F::R16G16 => (2, 2),
        F::R16G16B16 => (3, 2),
        F::R16G16B16A16 => (4, 2),
        F::R32G32B32FLOAT => (3, 4),
        F::R32G32B32A32FLOAT => (4, 4),
    };
    let px = channels * bytes_per_channel;
    let chan = |p: &[u8], k: usize| -> u8 {
        let b = &p[k * bytes_per_channel..(k + 1) * bytes_per_channel];
        match bytes_per_channel {
            1 => b[0],
            2 => (u16::from_ne_bytes([b[0], b[1]]) >> 8) as u8,
            _ => (f32::from_ne_bytes([b[0], b[1], b[2], b[3]]).clamp(0.0, 1.0) * 255.0).round() as u8,
        }
    };
    let data = img
        .pixels
        .chunks_exact(px)
        .map(|p| match channels {
            1 => {
                let g = chan(p, 0);
                [g, g, g, 255]
            }
            2 => {
                let g = chan(p, 0);
                [g, g, g, chan(p, 1)]
            }
            3 => [chan(p, 0), chan(p, 1), chan(p, 2), 255],
            _ => [chan(p, 0), chan(p, 1), chan(p, 2), chan(p, 3)],
        })
        .collect();
    ColorImage::from_vec(img.width, img.height, data)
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
    buffers: &'a [gltf::buffer::Data],
    images: &'a [gltf::image::Data],
    model: Model,
    texture_image: Option<usize>,
    next_id: u32,
}

impl Walk<'_> {
    fn node(&mut self, node: gltf::Node, parent: Mat4) -> Result<()> {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            let id = self.next_id;
            self.next_id += 1;
            for prim in mesh.primitives() {
                self.primitive(&mesh, &prim, world, id)?;
            }
        }
        for child in node.children() {
            self.node(child, world)?;
        }
        Ok(())
    }

    fn primitive(&mut self, mesh: &gltf::Mesh, prim: &gltf::Primitive, world: Mat4, id: u32) -> Result<()> {
        use gltf::mesh::Mode;
        let path = self.path;
        let what =
            || format!("mesh {} ({}) primitive {}", mesh.index(), mesh.name().unwrap_or(""), prim.index());
        if !matches!(prim.mode(), Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            log::warn!("{}: {} has mode {:?}; skipped", path.display(), what(), prim.mode());
            return Ok(());
        }
        let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| invalid(path, format!("{} has no POSITION attribute", what())))?
            .map(|p| world.transform_point3(Vec3::from(p)))
            .collect();
        let n = positions.len();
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
                log::warn!(
                    "{}: {} uses TEXCOORD_{}; reading TEXCOORD_0",
                    path.display(),
                    what(),
                    info.tex_coord()
                );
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

/// Loads a `.gltf` or `.glb` file (see the module docs).
pub(crate) fn load_gltf(path: &Path) -> Result<Model> {
    let (doc, buffers, images) = gltf::import(path).map_err(|e| match e {
        gltf::Error::Io(io) => Error::io(path, io),
        other => Error::parse(path, None, format!("bad glTF: {other}")),
    })?;
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| invalid(path, "the glTF file has no scene"))?;
    let mut walk = Walk {
        path,
        buffers: &buffers,
        images: &images,
        model: Model::named(path.display().to_string()),
        texture_image: None,
        next_id: 1,
    };
    for node in scene.nodes() {
        walk.node(node, Mat4::IDENTITY)?;
    }
    let mut model = walk.model;
    match walk.texture_image {
        Some(i) => {
            let img =
                walk.images.get(i).ok_or_else(|| invalid(path, format!("image {i} was not decoded")))?;
            model.texture = Some(to_rgba8(img));
        }
        None => model.uvs = None,
    }
    model.name = path.display().to_string();
    Ok(model)
}
