//! Models: triangle meshes with optional UVs + texture, vertex colours and instance ids (docs/rendering.md#models (§3)).
//!
//! A [`Model`] is a plain CPU mesh with one index space: every vertex has a position and, when the
//! model has them, a UV, a colour and an instance id. Loaders that read formats with separate
//! position and UV indices (OBJ) split vertices as needed and keep, per vertex, the index of the
//! position in the source file ([`Model::source_index`]) so per-position labels can be joined.
//!
//! UVs are stored in image convention: `(0, 0)` is the top-left corner of the texture (OBJ's `v`
//! is flipped on load; glTF already uses this convention).

use glam::{Affine3A, Vec2, Vec3};

use crate::error::{Error, Result};
use crate::image::ColorImage;

/// A triangle mesh ready to be validated and uploaded.
#[derive(Clone, Debug, Default)]
pub struct Model {
    /// A name for messages (usually the file path).
    pub name: String,
    /// Vertex positions, metres, world frame.
    pub positions: Vec<Vec3>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex texture coordinates (top-left origin), when the model is textured.
    pub uvs: Option<Vec<Vec2>>,
    /// The texture sampled at [`Model::uvs`].
    pub texture: Option<ColorImage>,
    /// Per-vertex RGBA8 colours.
    pub colors: Option<Vec<[u8; 4]>>,
    /// Per-vertex instance ids (0 = none). A triangle takes the id of its first vertex.
    pub instance_ids: Option<Vec<u32>>,
    /// Per-vertex index of the position in the source file (OBJ `v` lines), when it differs from
    /// the vertex index.
    pub source_index: Option<Vec<u32>>,
}

impl Model {
    /// An empty model with a name.
    pub(crate) fn named(name: impl Into<String>) -> Self {
        Model { name: name.into(), ..Default::default() }
    }

    /// Checks what the renderer relies on: non-empty, finite positions, indices in range, attribute
    /// arrays of the vertex count, a texture when there are UVs. The error names the model.
    /// [`crate::Renderer::upload`] runs it; a model built in memory (e.g. from another program's
    /// arrays) can be checked with it before that.
    pub fn validate(&self) -> Result<()> {
        let what = || if self.name.is_empty() { "model".to_string() } else { self.name.clone() };
        let n = self.positions.len();
        if n == 0 || self.triangles.is_empty() {
            return Err(Error::invalid(
                what(),
                format!("empty mesh ({n} vertices, {} triangles)", self.triangles.len()),
            ));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::invalid(
                what(),
                format!("vertex {i} has a non-finite position {:?}", self.positions[i]),
            ));
        }
        if let Some((t, tri)) =
            self.triangles.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i as usize >= n))
        {
            return Err(Error::invalid(
                what(),
                format!("triangle {t} has index out of range: {tri:?} with {n} vertices"),
            ));
        }
        let check_len = |name: &str, len: Option<usize>| match len {
            Some(l) if l != n => {
                Err(Error::invalid(what(), format!("{name} has {l} entries but the mesh has {n} vertices")))
            }
            _ => Ok(()),
        };
        check_len("uvs", self.uvs.as_ref().map(Vec::len))?;
        check_len("colors", self.colors.as_ref().map(Vec::len))?;
        check_len("instance_ids", self.instance_ids.as_ref().map(Vec::len))?;
        check_len("source_index", self.source_index.as_ref().map(Vec::len))?;
        if let Some(uvs) = &self.uvs {
            if let Some(i) = uvs.iter().position(|uv| !uv.is_finite()) {
                return Err(Error::invalid(what(), format!("vertex {i} has a non-finite uv")));
            }
        }
        if let Some(tex) = &self.texture {
            if tex.width == 0 || tex.height == 0 || tex.data.len() != tex.width as usize * tex.height as usize
            {
                return Err(Error::invalid(
                    what(),
                    format!("texture has a bad size {}×{}", tex.width, tex.height),
                ));
            }
        }
        Ok(())
    }

    /// Axis-aligned bounds `(min, max)`; `None` for an empty model.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.positions.first()?;
        Some(self.positions.iter().fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))))
    }

    /// The model with every position transformed by `m`.
    pub fn transformed(&self, m: Affine3A) -> Model {
        let mut out = self.clone();
        for p in &mut out.positions {
            *p = m.transform_point3(*p);
        }
        out
    }

    /// Appends `other`'s triangles. Attributes present in only one of the two get defaults on the
    /// other side (uv (0,0), colour mid grey, id 0). Textures cannot be merged: `self`'s is kept and
    /// `other` must have none, or the same dimensions (a shared atlas).
    pub fn append(&mut self, other: &Model) {
        let n0 = self.positions.len();
        let n1 = other.positions.len();
        fn merge<T: Clone>(a: &mut Option<Vec<T>>, b: &Option<Vec<T>>, n0: usize, n1: usize, d: T) {
            if a.is_none() && b.is_none() {
                return;
            }
            let av = a.get_or_insert_with(|| vec![d.clone(); n0]);
            match b {
                Some(bv) => av.extend_from_slice(bv),
                None => av.extend(std::iter::repeat_n(d, n1)),
            }
        }
        merge(&mut self.uvs, &other.uvs, n0, n1, Vec2::ZERO);
        merge(&mut self.colors, &other.colors, n0, n1, [128, 128, 128, 255]);
        merge(&mut self.instance_ids, &other.instance_ids, n0, n1, 0);
        self.source_index = None;
        if self.texture.is_none() {
            self.texture = other.texture.clone();
        }
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(other.triangles.iter().map(|t| t.map(|i| i + n0 as u32)));
    }
}

mod confine;
mod gltf;
mod labels;
mod obj;
mod ply;
mod write;

pub(crate) use obj::LABEL_FILES;

/// A warning raised while loading a model. Each one is also logged with `log::warn!` when it is
/// raised; [`Model::load_with_report`] returns them too.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum LoadWarning {
    /// The labels PLY beside an OBJ has no `objectId` vertex property (or no vertices): every
    /// instance id of the model is 0, so instance-based measures (`Obj.`) see no objects.
    NoObjectIds {
        /// The model file.
        model: std::path::PathBuf,
        /// The labels PLY.
        labels: std::path::PathBuf,
        /// What the PLY lacks.
        missing: String,
    },
    /// The labels PLY has another vertex count than the OBJ has positions: each OBJ position took
    /// the `objectId` of the nearest PLY vertex.
    NearestVertex {
        /// The model file.
        model: std::path::PathBuf,
        /// The labels PLY.
        labels: std::path::PathBuf,
        /// Number of OBJ positions (`v` lines).
        obj_positions: usize,
        /// Number of PLY vertices.
        ply_vertices: usize,
    },
    /// Any other problem the loader worked around (an unknown material, a skipped primitive…):
    /// the message names the file.
    Other(String),
}

impl std::fmt::Display for LoadWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadWarning::NoObjectIds { model, labels, missing } => write!(
                f,
                "{}: {missing}; every instance id of {} is 0 (instance measures such as Obj. see no objects)",
                labels.display(),
                model.display()
            ),
            LoadWarning::NearestVertex { model, labels, obj_positions, ply_vertices } => write!(
                f,
                "{}: the OBJ has {obj_positions} positions but {} has {ply_vertices} vertices; joining objectId by nearest vertex",
                model.display(),
                labels.display()
            ),
            LoadWarning::Other(m) => f.write_str(m),
        }
    }
}

/// Logs `w` with `log::warn!` and keeps it for the caller.
pub(crate) fn warn(out: &mut Vec<LoadWarning>, w: LoadWarning) {
    log::warn!("{w}");
    out.push(w);
}

impl Model {
    /// Loads a model by extension: `.obj` (with its MTL and texture, and `labels.ply` /
    /// `labels.instances.annotated.v2.ply` beside it when present), `.ply`, `.gltf`/`.glb`.
    /// Warnings are logged (`log::warn!`); [`Model::load_with_report`] also returns them.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Model> {
        Model::load_with_report(path).map(|(m, _)| m)
    }

    /// [`Model::load`], also returning the warnings raised while loading (each was logged too).
    ///
    /// The files the model names (MTL, texture, glTF buffers and images, labels PLY) are read
    /// only from inside the model's folder (canonical paths, symlinks resolved); one elsewhere is
    /// an [`Error::Parse`] naming the file, line and path. [`Model::load_within`] widens that to a
    /// dataset root.
    pub fn load_with_report(path: impl AsRef<std::path::Path>) -> Result<(Model, Vec<LoadWarning>)> {
        let path = path.as_ref();
        Model::load_in(path, &confine::root_of(path, None)?)
    }

    /// [`Model::load_with_report`] for a model of a dataset: the model file itself and the files it
    /// names must lie inside `root` (the dataset root; canonical paths, symlinks resolved), and
    /// nowhere else: a `mesh.obj` that is a symlink out of the dataset is an [`Error::Parse`]
    /// naming it and where it leads.
    pub fn load_within(
        path: impl AsRef<std::path::Path>,
        root: impl AsRef<std::path::Path>,
    ) -> Result<(Model, Vec<LoadWarning>)> {
        let path = path.as_ref();
        let root = confine::root_of(path, Some(root.as_ref()))?;
        confine::confined(&root, path, None, path)?;
        Model::load_in(path, &root)
    }

    /// Loads `path`, reading referenced files inside the canonical `root` only.
    fn load_in(path: &std::path::Path, root: &std::path::Path) -> Result<(Model, Vec<LoadWarning>)> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let mut warnings = Vec::new();
        let model = match ext.as_deref() {
            Some("obj") => obj::load_obj_with_labels(path, root, &mut warnings)?,
            Some("ply") => ply::load_ply(path)?.into_model(),
            Some("gltf") | Some("glb") => gltf::load_gltf(path, root, &mut warnings)?,
            _ => {
                return Err(Error::invalid(
                    path.display().to_string(),
                    "unknown model format (expected .obj, .ply, .gltf or .glb)",
                ))
            }
        };
        model.validate()?;
        Ok((model, warnings))
    }
}
