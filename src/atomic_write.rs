//! Outputs are complete or absent: every file the crate writes goes through [`write_atomic`].
//!
//! The content is written to a temporary file in the destination's own folder (so the final
//! `rename` stays on one file system and is atomic), flushed and synced, then renamed over the
//! destination. On any failure — a full disk, a closed pipe, an error in the caller's writer — the
//! temporary file is removed and the destination is left as it was: never half-written.
//! [`check_writable`] probes a destination before long work starts.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// A unique temporary name next to `path`: `.<name>.tmp-<pid>-<n>`.
fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

/// Writes `path` atomically: `write` fills a buffered writer over a temporary file in the same
/// folder, which is synced and renamed over `path` only when everything succeeded. Missing parent
/// folders are created. A failure is an [`Error::Output`] naming `path`, and leaves no file behind
/// (neither the temporary one nor a partial `path`).
pub(crate) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| Error::output(parent, e))?;
    }
    if path.is_dir() {
        return Err(Error::output(path, std::io::Error::other("is a directory")));
    }
    let tmp = temp_path(path);
    let result = (|| -> std::io::Result<()> {
        let file = File::create(&tmp)?;
        let mut w = BufWriter::with_capacity(1 << 16, file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::output(path, e)
    })
}

/// [`write_atomic`] of a byte slice.
pub(crate) fn write_atomic_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Checks, before long work, that `path` can be written as a file: it is not a folder, and its
/// folder exists (or can be created) and accepts a new file. Creates the folder if needed; writes
/// and removes a probe file; never touches `path` itself.
pub(crate) fn check_writable(path: &Path) -> Result<()> {
    if path.is_dir() {
        return Err(Error::output(path, std::io::Error::other("is a directory, not a file")));
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    check_writable_dir(parent)
}

/// Checks, before long work, that `dir` is (or can be created as) a folder that accepts files.
pub(crate) fn check_writable_dir(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::output(dir, std::io::Error::other("exists and is not a folder")));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::output(dir, e))?;
    let probe = temp_path(&dir.join("probe"));
    File::create(&probe).map_err(|e| Error::output(dir, e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("relocbench-output-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn writes_whole_files_and_leaves_nothing_on_failure() {
        let d = scratch("atomic");
        let p = d.join("sub/out.txt");
        write_atomic_bytes(&p, b"first\n").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"first\n");
        // A writer that fails half-way: the old content stays, no temporary file is left.
        let err = write_atomic(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(matches!(err, Error::Output { .. }), "{err}");
        assert!(err.to_string().contains("out.txt") && err.to_string().contains("disk full"), "{err}");
        assert_eq!(std::fs::read(&p).unwrap(), b"first\n");
        let left: Vec<_> =
            std::fs::read_dir(d.join("sub")).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left.len(), 1, "{left:?}");
        // A folder in the way is refused, before and at write time.
        assert!(check_writable(&d.join("sub")).is_err());
        assert!(write_atomic_bytes(&d.join("sub"), b"x").is_err());
        assert!(check_writable(&d.join("new/dir/file.txt")).is_ok());
        assert!(check_writable_dir(&p).is_err(), "a file is not a folder");
        let _ = std::fs::remove_dir_all(&d);
    }
}
