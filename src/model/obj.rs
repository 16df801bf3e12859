//! OBJ + MTL + texture loader (docs/rendering.md#models (§3)).
//!
//! The OBJ geometry is parsed here rather than with `tobj`'s mesh export: with separate position
//! and UV indices `tobj` renumbers positions per mesh (first use order), which loses the OBJ
//! position index that per-position labels are keyed by.
//!
//! * `v x y z [w]` or `v x y z r g b` (colours 0–1), `vt u v [w]`, `f a b c …` with `p`, `p/t`,
//!   `p//n`, `p/t/n` and negative (relative) indices; polygons are fan-triangulated. `vn`, `o`,
//!   `g`, `s`, `l`, `p` and unknown statements are ignored.
//! * Model vertices: vertex `i < P` is OBJ position `i` (all `P` positions, referenced or not)
//!   with the UV of its first use in a face; every further `(position, uv)` pair of the faces (a
//!   UV seam) is appended after them, in first-use order. [`Model::source_index`] is the 0-based
//!   OBJ position index of each vertex (the identity on the first `P`).
//! * UVs are flipped to top-left origin (`v → 1 − v`).
//! * `mtllib` files are resolved relative to the OBJ's folder, `map_Kd` relative to the MTL's
//!   folder, and decoded with [`ColorImage::load`]. The MTL is read here too: `newmtl` and
//!   `map_Kd` only (`tobj`'s MTL reader panics on some malformed files). A model carries one texture: if the materials
//!   used by faces name more than one different `map_Kd`, loading fails. Without a texture the
//!   UVs are dropped.
//! * [`load_obj_with_labels`] also joins the `objectId` of a `labels.ply` or
//!   `labels.instances.annotated.v2.ply` beside the OBJ (see the `labels` module: by index, or by nearest vertex with a warning).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};

use crate::error::{escaped, Error, Result};
use crate::image::ColorImage;
use crate::model::confine::confined;
use crate::model::labels::{join_labels_counted, LabelJoin};
use crate::model::ply::load_ply;
use crate::model::{warn, LoadWarning, Model};

/// The label files looked for beside an OBJ, in order.
pub(crate) const LABEL_FILES: [&str; 2] = ["labels.ply", "labels.instances.annotated.v2.ply"];

/// An OBJ as loaded, before labels.
pub(crate) struct ObjFile {
    pub(crate) model: Model,
    /// Number of `v` lines (positions), referenced or not.
    pub(crate) position_count: usize,
}

/// Loads an OBJ and its labels PLY, if one sits beside it; a PLY without `objectId` and a join
/// by nearest vertex are warnings.
pub(crate) fn load_obj_with_labels(
    path: &Path,
    root: &Path,
    warnings: &mut Vec<LoadWarning>,
) -> Result<Model> {
    let ObjFile { mut model, position_count } = load_obj(path, root, warnings)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    for name in LABEL_FILES {
        let ply = dir.join(name);
        if ply.is_file() {
            let ply = confined(root, path, None, &ply)?;
            let labels = load_ply(&ply)?;
            let join = join_labels_counted(&mut model, position_count, &labels);
            log::info!("{}: joined objectId from {} ({join:?})", path.display(), ply.display());
            let (model_path, labels_path) = (path.to_path_buf(), ply.clone());
            match join {
                LabelJoin::ByIndex => {}
                LabelJoin::NearestVertex { obj_vertices, ply_vertices } => warn(
                    warnings,
                    LoadWarning::NearestVertex {
                        model: model_path,
                        labels: labels_path,
                        obj_positions: obj_vertices,
                        ply_vertices,
                    },
                ),
                LabelJoin::NoObjectIds => {
                    let missing = if labels.object_ids.is_none() {
                        "the vertex element has no objectId property".to_string()
                    } else {
                        "the PLY has no vertices, so no objectId".to_string()
                    };
                    warn(
                        warnings,
                        LoadWarning::NoObjectIds { model: model_path, labels: labels_path, missing },
                    )
                }
            }
            return Ok(model);
        }
    }
    Ok(model)
}

/// Parses `s` as `f32`, or a parse error at `line`.
fn num(path: &Path, line: usize, s: Option<&str>, what: &str) -> Result<f32> {
    let s = s.ok_or_else(|| Error::parse(path, Some(line), format!("missing {what}")))?;
    s.parse::<f32>()
        .map_err(|_| Error::parse(path, Some(line), format!("bad number \"{}\" for {what}", escaped(s))))
}

/// Resolves a 1-based (or negative, relative) OBJ index against `count` entries.
fn resolve(path: &Path, line: usize, s: &str, count: usize, what: &str) -> Result<u32> {
    let i: i64 = s
        .parse()
        .map_err(|_| Error::parse(path, Some(line), format!("bad {what} index \"{}\"", escaped(s))))?;
    let k = if i > 0 { i - 1 } else { count as i64 + i };
    if i == 0 || k < 0 || k >= count as i64 {
        return Err(Error::parse(
            path,
            Some(line),
            format!("{what} index {i} out of range ({count} {what}s defined so far)"),
        ));
    }
    Ok(k as u32)
}

struct Material {
    /// The `map_Kd` file, with the MTL and line that named it.
    texture: Option<(PathBuf, PathBuf, usize)>,
}

/// Reads a text file; invalid UTF-8 is a parse error at its line.
fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        Error::parse(path, Some(line), "not valid UTF-8 text")
    })
}

/// Loads the MTL at `mtl` (the error names it when it is missing). Only `newmtl NAME` and
/// `map_Kd [options] FILE` are read (the file name is the last token after options); every other
/// statement is ignored.
fn load_mtl(
    obj: &Path,
    line: usize,
    mtl: &Path,
    root: &Path,
    out: &mut HashMap<String, Material>,
) -> Result<()> {
    let mtl = &confined(root, obj, Some(line), mtl)?;
    if !mtl.is_file() {
        return Err(Error::parse(
            obj,
            Some(line),
            format!("mtllib: material file {} does not exist", escaped(&mtl.display().to_string())),
        ));
    }
    let text = read_text(mtl)?;
    let dir = mtl.parent().unwrap_or(Path::new("."));
    let mut current: Option<String> = None;
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        let l = raw.trim();
        let (key, rest) = l.split_once(|c: char| c.is_ascii_whitespace()).unwrap_or((l, ""));
        let rest = rest.trim();
        match key {
            "newmtl" => {
                if rest.is_empty() {
                    return Err(Error::parse(mtl, Some(n), "newmtl without a material name"));
                }
                out.insert(rest.to_string(), Material { texture: None });
                current = Some(rest.to_string());
            }
            "map_Kd" => {
                let Some(name) = &current else {
                    return Err(Error::parse(mtl, Some(n), "map_Kd before any newmtl"));
                };
                let file = if rest.starts_with('-') {
                    rest.split_ascii_whitespace().last().unwrap_or("")
                } else {
                    rest
                };
                if file.is_empty() || file.starts_with('-') {
                    return Err(Error::parse(mtl, Some(n), "map_Kd without a file name"));
                }
                let texture = confined(root, mtl, Some(n), &dir.join(file.replace('\\', "/")))?;
                out.insert(name.clone(), Material { texture: Some((texture, mtl.to_path_buf(), n)) });
            }
            _ => {}
        }
    }
    Ok(())
}

/// Loads an OBJ with its MTL and texture (no labels).
pub(crate) fn load_obj(path: &Path, root: &Path, warnings: &mut Vec<LoadWarning>) -> Result<ObjFile> {
    let text = read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut positions: Vec<Vec3> = Vec::new();
    let mut colors: Vec<[u8; 4]> = Vec::new();
    let mut has_colors = false;
    let mut uvs: Vec<Vec2> = Vec::new();
    let mut materials: HashMap<String, Material> = HashMap::new();
    let mut current_material: Option<String> = None;
    let mut used_materials: Vec<String> = Vec::new();
    // Per position, the uv of its first use (vertex = position index); further (position, uv)
    // pairs are extra vertices, numbered `EXTRA | k` until the position count is known.
    let mut first_uv: Vec<u32> = Vec::new();
    let mut more: HashMap<(u32, u32), u32> = HashMap::new();
    let mut extra_src: Vec<u32> = Vec::new();
    let mut extra_uv: Vec<u32> = Vec::new();
    const UNUSED: u32 = u32::MAX - 1;
    const EXTRA: u32 = 1 << 31;
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut any_uv = false;
    let mut poly: Vec<u32> = Vec::with_capacity(8);
    const NONE: u32 = u32::MAX;
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let l = raw.trim();
        let (key, rest) = l.split_once(|c: char| c.is_ascii_whitespace()).unwrap_or((l, ""));
        match key {
            "v" => {
                let mut t = rest.split_ascii_whitespace();
                let p = Vec3::new(
                    num(path, line, t.next(), "x")?,
                    num(path, line, t.next(), "y")?,
                    num(path, line, t.next(), "z")?,
                );
                if !p.is_finite() {
                    return Err(Error::parse(
                        path,
                        Some(line),
                        format!("vertex {} has a non-finite position {p}", positions.len() + 1),
                    ));
                }
                let extra: Vec<&str> = t.collect();
                let mut c = [128, 128, 128, 255];
                if extra.len() >= 3 {
                    has_colors = true;
                    for k in 0..3 {
                        let v = num(path, line, Some(extra[k]), "vertex colour")?;
                        c[k] = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                    }
                }
                positions.push(p);
                colors.push(c);
                first_uv.push(UNUSED);
            }
            "vt" => {
                let mut t = rest.split_ascii_whitespace();
                let u = num(path, line, t.next(), "u")?;
                let v = match t.next() {
                    Some(s) => num(path, line, Some(s), "v")?,
                    None => 0.0,
                };
                if !(u.is_finite() && v.is_finite()) {
                    return Err(Error::parse(path, Some(line), "non-finite texture coordinate"));
                }
                uvs.push(Vec2::new(u, 1.0 - v));
            }
            "f" => {
                poly.clear();
                for corner in rest.split_ascii_whitespace() {
                    let mut parts = corner.split('/');
                    let p = resolve(path, line, parts.next().unwrap_or(""), positions.len(), "position")?;
                    let t = match parts.next() {
                        Some(s) if !s.is_empty() => {
                            any_uv = true;
                            resolve(path, line, s, uvs.len(), "texture coordinate")?
                        }
                        _ => NONE,
                    };
                    let slot = &mut first_uv[p as usize];
                    let v = if *slot == UNUSED {
                        *slot = t;
                        p
                    } else if *slot == t {
                        p
                    } else {
                        *more.entry((p, t)).or_insert_with(|| {
                            extra_src.push(p);
                            extra_uv.push(t);
                            EXTRA | (extra_src.len() as u32 - 1)
                        })
                    };
                    poly.push(v);
                }
                if poly.len() < 3 {
                    return Err(Error::parse(path, Some(line), format!("face with {} vertices", poly.len())));
                }
                if let Some(m) = &current_material {
                    if !used_materials.contains(m) {
                        used_materials.push(m.clone());
                    }
                }
                for j in 2..poly.len() {
                    triangles.push([poly[0], poly[j - 1], poly[j]]);
                }
            }
            "mtllib" => {
                // The rest of the line may name several files; a name with spaces is tried whole.
                let whole = dir.join(rest.trim());
                if whole.is_file() || !rest.trim().contains(' ') {
                    load_mtl(path, line, &whole, root, &mut materials)?;
                } else {
                    for name in rest.split_ascii_whitespace() {
                        load_mtl(path, line, &dir.join(name), root, &mut materials)?;
                    }
                }
            }
            "usemtl" => {
                let name = rest.trim().to_string();
                if !materials.contains_key(&name) {
                    let msg =
                        format!("{}:{line}: usemtl {}: no such material", path.display(), escaped(&name));
                    warn(warnings, LoadWarning::Other(msg));
                }
                current_material = Some(name);
            }
            _ => {}
        }
    }
    let mut textures: Vec<&(PathBuf, PathBuf, usize)> = Vec::new();
    for m in &used_materials {
        if let Some(t) = materials.get(m).and_then(|m| m.texture.as_ref()) {
            if !textures.iter().any(|u| u.0 == t.0) {
                textures.push(t);
            }
        }
    }
    if textures.len() > 1 {
        return Err(Error::invalid(
            path.display().to_string(),
            format!(
                "the materials use {} different textures ({}); a model carries one texture",
                textures.len(),
                textures.iter().map(|t| escaped(&t.0.display().to_string())).collect::<Vec<_>>().join(", ")
            ),
        ));
    }
    let texture = match textures.first() {
        Some((t, mtl, line)) if any_uv => {
            if !t.is_file() {
                return Err(Error::parse(
                    mtl,
                    Some(*line),
                    format!(
                        "map_Kd: texture file {} (used by {}) does not exist",
                        escaped(&t.display().to_string()),
                        path.display()
                    ),
                ));
            }
            Some(ColorImage::load(t)?)
        }
        _ => None,
    };
    if positions.len() + extra_src.len() >= EXTRA as usize {
        return Err(Error::invalid(path.display().to_string(), "too many vertices"));
    }
    let n_pos = positions.len() as u32;
    for t in &mut triangles {
        for v in t {
            if *v & EXTRA != 0 {
                *v = n_pos + (*v & !EXTRA);
            }
        }
    }
    let src: Vec<u32> = (0..n_pos).chain(extra_src.iter().copied()).collect();
    let uv_index = first_uv.iter().chain(&extra_uv);
    let model = Model {
        name: path.display().to_string(),
        positions: src.iter().map(|&p| positions[p as usize]).collect(),
        triangles,
        uvs: texture.is_some().then(|| {
            uv_index.map(|&t| if t == NONE || t == UNUSED { Vec2::ZERO } else { uvs[t as usize] }).collect()
        }),
        texture,
        colors: has_colors.then(|| src.iter().map(|&p| colors[p as usize]).collect()),
        instance_ids: None,
        source_index: Some(src),
    };
    Ok(ObjFile { model, position_count: positions.len() })
}
