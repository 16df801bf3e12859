//! glTF loader (placeholder until the loaders land).
use crate::error::{Error, Result};
use crate::model::Model;
use std::path::Path;
pub(crate) fn load_gltf(path: &Path) -> Result<Model> {
    Err(Error::invalid(path.display().to_string(), "glTF loading is not implemented yet"))
}
