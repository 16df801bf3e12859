//! Where the files a model names may lie: a model file (OBJ, MTL, glTF) names other files
//! (`mtllib`, `map_Kd`, buffer and image URIs, the labels PLY beside it), and each is read only
//! when its canonical path (symlinks resolved) lies inside the model's root: the dataset root for
//! a dataset's model ([`crate::Model::load_within`]), else the model's own folder
//! ([`crate::Model::load`]). So `map_Kd /abs/secret.png`, `map_Kd ../../../secret.png`,
//! `mtllib /etc/passwd` or a symlink out of the dataset is refused, naming the file, its line and
//! the path, instead of read (and rendered into a report).

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The canonical root for `model`: `root` when given, else the model's folder.
pub(crate) fn root_of(model: &Path, root: Option<&Path>) -> Result<PathBuf> {
    let r = match root {
        Some(r) => r.to_path_buf(),
        None => match model.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        },
    };
    r.canonicalize().map_err(|e| Error::io(&r, e))
}

/// `file`, a path that `referrer` names (at `line`), when it may be read: its canonical path if
/// that lies inside `root` (canonical). A path that does not exist is returned unchanged, for the
/// caller's own "does not exist" error; one that resolves outside `root` is an [`Error::Parse`]
/// naming `referrer`, `line`, the path as written and where it leads.
pub(crate) fn confined(root: &Path, referrer: &Path, line: Option<usize>, file: &Path) -> Result<PathBuf> {
    match file.canonicalize() {
        Ok(c) if c.starts_with(root) => Ok(c),
        Ok(c) => Err(Error::parse(
            referrer,
            line,
            format!(
                "{} resolves to {}, outside {}: a model reads files inside its dataset (or, loaded on \
                 its own, its folder) only",
                crate::error::escaped(&file.display().to_string()),
                crate::error::escaped(&c.display().to_string()),
                root.display()
            ),
        )),
        Err(_) => Ok(file.to_path_buf()),
    }
}
