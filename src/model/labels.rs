//! Joining labels to an OBJ (placeholder until the loaders land).
use crate::model::ply::PlyMesh;
use crate::model::Model;
/// How labels were joined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabelJoin {
    /// By vertex index.
    ByIndex,
}
/// Joins `objectId` labels of `labels` onto `model`.
pub fn join_labels(_model: &mut Model, _labels: &PlyMesh) -> LabelJoin {
    LabelJoin::ByIndex
}
