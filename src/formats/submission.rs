//! The map-free benchmark's submission: a zip archive of `pose_<scene>.txt` files at its root,
//! each in the [`PoseFormat::Mapfree`] format, read as `benchmark/mapfree.py` reads it
//! (`submission_zip.open(f'pose_{scene}.txt')`, UTF-8).

use std::io::Read as _;
use std::path::Path;

use crate::dataset::ParseOptions;
use crate::error::{Error, Result};

use super::{PoseFile, PoseFormat};

/// Largest uncompressed size of one pose file read from an archive (a larger one is refused, so
/// that a hostile archive cannot exhaust memory): 256 MiB, about 2.5 million pose lines.
pub const SUBMISSION_ENTRY_LIMIT: u64 = 256 << 20;

/// Whether `path` starts as a zip archive does (`PK\x03\x04`, or `PK\x05\x06` for an empty one).
pub fn is_zip(path: impl AsRef<Path>) -> bool {
    let mut magic = [0u8; 4];
    std::fs::File::open(path.as_ref()).and_then(|mut f| f.read_exact(&mut magic)).is_ok()
        && (magic == *b"PK\x03\x04" || magic == *b"PK\x05\x06")
}

/// Reads the `pose_<scene>.txt` entries at the root of the submission archive `path`, in archive
/// order, as `(scene, file)`; other entries are ignored, as the benchmark ignores them. Messages
/// name an entry as `<archive>/pose_<scene>.txt` with its line.
///
/// Errors: an unreadable or malformed archive, an entry that is encrypted, larger than
/// [`SUBMISSION_ENTRY_LIMIT`], not UTF-8, or named twice, and every error of the map-free reader.
pub fn read_mapfree_submission(
    path: impl AsRef<Path>,
    options: ParseOptions,
) -> Result<Vec<(String, PoseFile)>> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let bad = |message: String| Error::parse(path, None, message);
    let mut archive = zip::ZipArchive::new(std::io::BufReader::new(file))
        .map_err(|e| bad(format!("not a zip archive: {e}")))?;
    let mut out: Vec<(String, PoseFile)> = Vec::new();
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).map_err(|e| bad(format!("entry {i}: {e}")))?;
        let name = entry.name().map_err(|e| bad(format!("entry {i}: {e}")))?.to_string();
        let Some(scene) = name.strip_prefix("pose_").and_then(|n| n.strip_suffix(".txt")) else {
            continue;
        };
        if !entry.is_file() || scene.is_empty() || scene.contains('/') {
            continue;
        }
        let shown = path.join(&name);
        if entry.encrypted() {
            return Err(Error::parse(&shown, None, "is encrypted"));
        }
        if entry.size() > SUBMISSION_ENTRY_LIMIT {
            return Err(Error::parse(
                &shown,
                None,
                format!("is {} bytes uncompressed, over the limit of {SUBMISSION_ENTRY_LIMIT}", entry.size()),
            ));
        }
        // Grown as read: a header that claims a large size allocates nothing up front.
        let mut bytes = Vec::with_capacity(entry.size().min(1 << 20) as usize);
        (&mut entry)
            .take(SUBMISSION_ENTRY_LIMIT + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| Error::parse(&shown, None, format!("cannot be decompressed: {e}")))?;
        if bytes.len() as u64 > SUBMISSION_ENTRY_LIMIT {
            return Err(Error::parse(
                &shown,
                None,
                format!("is over the limit of {SUBMISSION_ENTRY_LIMIT} bytes"),
            ));
        }
        let text = String::from_utf8(bytes).map_err(|e| {
            Error::parse(
                &shown,
                None,
                format!("is not UTF-8 (byte {}); the benchmark reads UTF-8", e.utf8_error().valid_up_to()),
            )
        })?;
        if out.iter().any(|(s, _)| s == scene) {
            return Err(Error::parse(&shown, None, "is in the archive twice"));
        }
        let poses = PoseFile::parse(&text, &shown, PoseFormat::Mapfree, options)?;
        out.push((scene.to_string(), poses));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use std::io::Write as _;

    use super::*;

    fn archive(entries: &[(&str, &[u8])], method: zip::CompressionMethod) -> std::path::PathBuf {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("relocbench-zip-{}-{n}.zip", std::process::id()));
        let mut w = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
        for (name, bytes) in entries {
            let options = zip::write::SimpleFileOptions::default().compression_method(method);
            w.start_file(*name, options).unwrap();
            w.write_all(bytes).unwrap();
        }
        w.finish().unwrap();
        path
    }

    #[test]
    fn reads_the_pose_files_at_the_root_and_ignores_the_rest() {
        let a = b"seq1/frame_00000.jpg 1 0 0 0 1 2 3 0.5\nseq1/frame_00005.jpg 1 0 0 0 0 0 0 0.9\n";
        let path = archive(
            &[("pose_s00460.txt", a), ("README.md", b"x"), ("sub/pose_s1.txt", a), ("pose_s00461.txt", b"")],
            zip::CompressionMethod::Stored,
        );
        assert!(is_zip(&path));
        let got = read_mapfree_submission(&path, ParseOptions::default()).unwrap();
        let scenes: Vec<&str> = got.iter().map(|(s, _)| s.as_str()).collect();
        assert_eq!(scenes, ["s00460", "s00461"]);
        let f = &got[0].1;
        assert_eq!(f.entries.len(), 2);
        assert_eq!(f.entries[0].confidence, Some(0.5));
        // World-to-camera t = (1, 2, 3) with identity rotation: the centre is −t.
        assert_eq!(f.entries[0].pose.unwrap().center(), glam::DVec3::new(-1.0, -2.0, -3.0));
        assert!(got[1].1.entries.is_empty());
        std::fs::remove_file(&path).ok();
    }

    #[test]
    fn a_deflated_archive_reads_the_same_as_a_stored_one() {
        let text: String =
            (0..500).map(|i| format!("seq1/frame_{:05}.jpg 1 0 0 0 {i} 0 0 0.5\n", 5 * i)).collect();
        let stored = archive(&[("pose_s1.txt", text.as_bytes())], zip::CompressionMethod::Stored);
        let deflated = archive(&[("pose_s1.txt", text.as_bytes())], zip::CompressionMethod::Deflated);
        assert!(std::fs::metadata(&deflated).unwrap().len() < std::fs::metadata(&stored).unwrap().len() / 3);
        let a = read_mapfree_submission(&stored, ParseOptions::default()).unwrap();
        let b = read_mapfree_submission(&deflated, ParseOptions::default()).unwrap();
        assert_eq!(a[0].1.entries, b[0].1.entries);
        assert_eq!(a[0].1.entries.len(), 500);
        std::fs::remove_file(&stored).ok();
        std::fs::remove_file(&deflated).ok();
    }

    #[test]
    fn bad_archives_and_lines_are_located() {
        let path = archive(
            &[("pose_s1.txt", b"seq1/frame_00000.jpg 1 0 0 0 1 2\n")],
            zip::CompressionMethod::Deflated,
        );
        let e = read_mapfree_submission(&path, ParseOptions::default()).unwrap_err().to_string();
        assert!(e.contains(&format!("{}:1:", path.join("pose_s1.txt").display())), "{e}");
        let latin =
            archive(&[("pose_s1.txt", b"seq1/fr\xe9me.jpg 1 0 0 0 0 0 0\n")], zip::CompressionMethod::Stored);
        let e = read_mapfree_submission(&latin, ParseOptions::default()).unwrap_err().to_string();
        assert!(e.contains("is not UTF-8 (byte 7)"), "{e}");
        let not_zip = std::env::temp_dir().join(format!("relocbench-notzip-{}.zip", std::process::id()));
        std::fs::write(&not_zip, b"seq1/frame_00000.jpg 1 0 0 0 0 0 0\n").unwrap();
        assert!(!is_zip(&not_zip));
        let e = read_mapfree_submission(&not_zip, ParseOptions::default()).unwrap_err().to_string();
        assert!(e.contains("not a zip archive"), "{e}");
        for p in [path, latin, not_zip] {
            std::fs::remove_file(p).ok();
        }
    }
}
