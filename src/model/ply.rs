//! PLY loader (placeholder until the loaders land).
use crate::error::{Error, Result};
use crate::model::Model;
use std::path::Path;
/// A PLY mesh with its per-vertex labels.
#[derive(Clone, Debug, Default)]
pub struct PlyMesh {
    /// The mesh.
    pub model: Model,
}
impl PlyMesh {
    /// The mesh as a model.
    pub fn into_model(self) -> Model {
        self.model
    }
}
/// Loads a PLY file.
pub fn load_ply(path: impl AsRef<Path>) -> Result<PlyMesh> {
    Err(Error::invalid(path.as_ref().display().to_string(), "PLY loading is not implemented yet"))
}
