//! OBJ + MTL + texture loader (placeholder until the loaders land).
use crate::error::{Error, Result};
use crate::model::Model;
use std::path::Path;
pub(crate) fn load_obj_with_labels(path: &Path) -> Result<Model> {
    Err(Error::invalid(path.display().to_string(), "OBJ loading is not implemented yet"))
}
