//! Output ownership: every command claims what it will write before any work, through one
//! [`Claims`] per run.
//!
//! * **Not an input.** An output (file or folder) may not be an input file of the run, lie inside
//!   `--data`, contain `--data`, or (a folder) contain an input file: compared as canonical paths
//!   (symlinks resolved), so `eval --predictions pr/p.txt --out pr`, `render --out DATA/seq…` or
//!   `stats --out DATA/GT_RIO10.txt` are refused before anything is read (exit 2).
//! * **One run per output.** Each claimed output holds an OS lock ([`std::fs::File::try_lock`],
//!   released by the kernel when the process ends, so a SIGKILL leaves no stale lock) on a lock
//!   file: `.NAME.relocbench-lock` beside an output file (removed when the run ends), or
//!   `.relocbench.lock` inside an output folder. A second run on the same output is refused with
//!   a message (exit 1); runs writing different files of one folder do not conflict.
//! * **A run owns its folder.** An output folder keeps a manifest, `.relocbench-manifest`, of the
//!   files the run wrote. A rerun deletes the files the manifest lists (every file not there
//!   before, when the last run did not finish) before writing; other files are kept and may not
//!   be names the run writes. A non-empty folder without a manifest is refused (exit 1) unless
//!   `--force`, which empties it. So a reused `--out` never mixes two runs' files.
//! * **Names first.** [`Claims::folder`] takes the names the run will write at the folder's top
//!   level (method folders, `report.html`, …) and checks each (length, no clash with a kept file)
//!   before the work starts.
//!
//! Use, in a command: `let mut claims = Claims::new(&inputs, data)?;` then `claims.file(out)?` or
//! `claims.folder(out, force, &names)?` for each output, the work, and `claims.finish()?` at the
//! end (it writes the manifests; without it, the next run treats the folder as an unfinished
//! run's). Commands that run another command inside their own folder (the demo) claim only their
//! own folder and let the inner command claim its subfolder.

use std::collections::BTreeSet;
use std::fs::File;
use std::path::{Path, PathBuf};

use super::common::{CliResult, Failure};

/// The manifest of an output folder.
const MANIFEST: &str = ".relocbench-manifest";
/// The lock file of an output folder.
const FOLDER_LOCK: &str = ".relocbench.lock";
/// The first line of a manifest.
const MANIFEST_HEAD: &str = "# relocbench: the files the last run wrote into this folder";
/// The longest file name most file systems take, bytes.
const MAX_NAME: usize = 255;

/// A claimed output.
enum Held {
    /// An output file, with its lock file (removed at the end).
    File { _lock: File, lock_path: PathBuf },
    /// An output folder, with its lock and the files present when it was claimed (kept files).
    Folder { _lock: File, dir: PathBuf, kept: BTreeSet<PathBuf> },
}

/// The outputs one run has claimed (see the module docs).
pub(crate) struct Claims {
    inputs: Vec<PathBuf>,
    data: Option<PathBuf>,
    held: Vec<Held>,
}

/// `path` canonical; a path that does not exist yet is its deepest existing ancestor's canonical
/// path joined with the rest.
fn canonical(path: &Path) -> PathBuf {
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(path)
    };
    let mut rest = Vec::new();
    let mut p = abs.as_path();
    loop {
        if let Ok(c) = p.canonicalize() {
            let mut c = c;
            for part in rest.iter().rev() {
                c.push(part);
            }
            return c;
        }
        match (p.parent(), p.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                p = parent;
            }
            _ => return abs,
        }
    }
}

fn runtime(path: &Path, why: impl std::fmt::Display) -> Failure {
    Failure::Runtime(format!("cannot write {}: {why}", path.display()))
}

/// Every file under `dir` (relative), the folder's own lock and manifest left out.
fn files_under(dir: &Path) -> BTreeSet<PathBuf> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeSet<PathBuf>) {
        let Ok(rd) = std::fs::read_dir(d) else { return };
        for e in rd.flatten() {
            let p = e.path();
            let Ok(t) = e.file_type() else { continue };
            if t.is_dir() {
                walk(base, &p, out);
            } else if let Ok(rel) = p.strip_prefix(base) {
                out.insert(rel.to_path_buf());
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(dir, dir, &mut out);
    out.remove(Path::new(MANIFEST));
    out.remove(Path::new(FOLDER_LOCK));
    out
}

/// Removes the empty folders under `dir` (deepest first), not `dir` itself.
fn remove_empty_dirs(dir: &Path) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            remove_empty_dirs(&e.path());
            let _ = std::fs::remove_dir(e.path());
        }
    }
}

/// A manifest entry as a safe relative path (no `..`, not absolute), or None.
fn safe_rel(entry: &str) -> Option<PathBuf> {
    let p = PathBuf::from(entry);
    let ok = !entry.is_empty() && p.components().all(|c| matches!(c, std::path::Component::Normal(_)));
    ok.then_some(p)
}

/// Takes the OS lock on `path` (created if needed), or says which run holds it.
fn lock(path: &Path, output: &Path) -> CliResult<File> {
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .map_err(|e| runtime(output, e))?;
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(std::fs::TryLockError::WouldBlock) => Err(Failure::Runtime(format!(
            "{} is being written by another relocbench run (it holds the lock {}); wait for it to end or \
             choose another --out",
            output.display(),
            path.display()
        ))),
        Err(std::fs::TryLockError::Error(e)) => Err(runtime(output, e)),
    }
}

impl Claims {
    /// The claims of a run whose input files are `inputs` and whose dataset root is `data`.
    pub(crate) fn new(inputs: &[&Path], data: Option<&Path>) -> Claims {
        Claims {
            inputs: inputs.iter().map(|p| canonical(p)).collect(),
            data: data.map(canonical),
            held: Vec::new(),
        }
    }

    /// Refuses `out` (canonical) when it is an input, lies inside the data, or (`folder`) holds
    /// the data or an input.
    fn not_an_input(&self, shown: &Path, out: &Path, folder: bool) -> CliResult {
        if let Some(i) = self.inputs.iter().find(|i| *i == out || (folder && i.starts_with(out))) {
            return Err(Failure::Input(format!(
                "--out {} would overwrite the input {}: choose an output outside the inputs",
                shown.display(),
                i.display()
            )));
        }
        if let Some(d) = &self.data {
            if out.starts_with(d) || (folder && d.starts_with(out)) {
                return Err(Failure::Input(format!(
                    "--out {} overlaps the dataset {}: outputs go outside --data",
                    shown.display(),
                    d.display()
                )));
            }
        }
        Ok(())
    }

    /// Claims the output file `out`: not an input, its folder writable, no other run on it.
    pub(crate) fn file(&mut self, out: &Path) -> CliResult {
        let c = canonical(out);
        self.not_an_input(out, &c, false)?;
        super::common::check_out_file(out)?;
        let name = out.file_name().ok_or_else(|| runtime(out, "no file name"))?;
        if name.len() + 24 > MAX_NAME {
            return Err(runtime(out, format!("the file name is longer than {} bytes", MAX_NAME - 24)));
        }
        let lock_path = out.with_file_name(format!(".{}.relocbench-lock", name.to_string_lossy()));
        let f = lock(&lock_path, out)?;
        self.held.push(Held::File { _lock: f, lock_path });
        Ok(())
    }

    /// Claims the output folder `out`, whose top level will hold `names`: not an input, no other
    /// run on it, emptied of the last run's files (or of everything, with `force`), and each of
    /// `names` a possible file name that no kept file takes.
    pub(crate) fn folder(&mut self, out: &Path, force: bool, names: &[String]) -> CliResult {
        let c = canonical(out);
        self.not_an_input(out, &c, true)?;
        super::common::check_out_dir(out)?;
        for n in names {
            if n.len() > MAX_NAME - 16 {
                return Err(Failure::Input(format!(
                    "{}: the output name {:?}… is {} bytes, longer than {} (the file system's limit less \
                     room for suffixes): rename the input",
                    out.display(),
                    n.chars().take(40).collect::<String>(),
                    n.len(),
                    MAX_NAME - 16
                )));
            }
        }
        let manifest = out.join(MANIFEST);
        let foreign = |present: &BTreeSet<PathBuf>| {
            Failure::Runtime(format!(
                "--out {} is not empty and no relocbench run wrote it ({} file(s), e.g. {}): choose an empty \
                 folder, or pass --force to empty it",
                out.display(),
                present.len(),
                present.iter().next().map(|p| p.display().to_string()).unwrap_or_default()
            ))
        };
        // Refused before the lock file is made: nothing is written into a folder that is not ours.
        let present = files_under(out);
        if !force && !manifest.is_file() && !present.is_empty() {
            return Err(foreign(&present));
        }
        let f = lock(&out.join(FOLDER_LOCK), out)?;
        let present = files_under(out);
        if force {
            for rel in &present {
                std::fs::remove_file(out.join(rel)).map_err(|e| runtime(&out.join(rel), e))?;
            }
        } else if manifest.is_file() {
            let text = std::fs::read_to_string(&manifest).map_err(|e| runtime(&manifest, e))?;
            let complete = text.lines().any(|l| l == "state: complete");
            let listed = |prefix: &str| -> BTreeSet<PathBuf> {
                text.lines().filter_map(|l| l.strip_prefix(prefix)).filter_map(safe_rel).collect()
            };
            let remove: Vec<&PathBuf> = if complete {
                let written = listed("file ");
                present.iter().filter(|p| written.contains(*p)).collect()
            } else {
                // The last run did not finish: every file that was not there before it is its.
                let kept = listed("keep ");
                present.iter().filter(|p| !kept.contains(*p)).collect()
            };
            for rel in remove {
                std::fs::remove_file(out.join(rel)).map_err(|e| runtime(&out.join(rel), e))?;
            }
        } else if !present.is_empty() {
            return Err(foreign(&present));
        }
        remove_empty_dirs(out);
        let kept = files_under(out);
        for n in names {
            if let Some(k) =
                kept.iter().find(|k| k.components().next().is_some_and(|c| c.as_os_str() == n.as_str()))
            {
                return Err(Failure::Runtime(format!(
                    "--out {}: the run writes {n}, and {} (not written by relocbench) is in the way",
                    out.display(),
                    out.join(k).display()
                )));
            }
        }
        // Until the run finishes, the manifest says which files were there before it.
        let mut text = format!("{MANIFEST_HEAD}\nstate: running\n");
        for k in &kept {
            text.push_str(&format!("keep {}\n", k.display()));
        }
        relocbench_write(&manifest, &text)?;
        self.held.push(Held::Folder { _lock: f, dir: out.to_path_buf(), kept });
        Ok(())
    }

    /// Ends the run: each claimed folder's manifest lists the files the run wrote. The locks are
    /// released, and the lock files of output files removed, when `self` drops (also when the run
    /// fails).
    pub(crate) fn finish(self) -> CliResult {
        for h in &self.held {
            match h {
                Held::File { .. } => {}
                Held::Folder { dir, kept, .. } => {
                    let mut text = format!("{MANIFEST_HEAD}\nstate: complete\n");
                    for f in files_under(dir).difference(kept) {
                        text.push_str(&format!("file {}\n", f.display()));
                    }
                    relocbench_write(&dir.join(MANIFEST), &text)?;
                }
            }
        }
        Ok(())
    }
}

impl Drop for Claims {
    /// Removes the lock files of output files (finished or failed: an output file's folder keeps
    /// no trace of the lock); a folder's lock file stays, beside its manifest.
    fn drop(&mut self) {
        for h in &self.held {
            if let Held::File { lock_path, .. } = h {
                let _ = std::fs::remove_file(lock_path);
            }
        }
    }
}

/// Writes a manifest atomically (a temporary file synced, then renamed over it; exit 1 on
/// failure), so a manifest is whole or the previous one.
fn relocbench_write(path: &Path, text: &str) -> CliResult {
    use std::io::Write as _;
    let tmp = path.with_file_name(format!("{MANIFEST}.tmp-{}", std::process::id()));
    let write = || -> std::io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        runtime(path, e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("relocbench-claims-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_rerun_removes_its_own_files_and_keeps_others() {
        let d = scratch("rerun");
        let out = d.join("out");
        let mut c = Claims::new(&[], None);
        c.folder(&out, false, &[]).unwrap();
        std::fs::create_dir_all(out.join("m")).unwrap();
        std::fs::write(out.join("m/a.txt"), "1").unwrap();
        std::fs::write(out.join("b.txt"), "1").unwrap();
        c.finish().unwrap();
        // A file the user adds afterwards is not the run's.
        std::fs::write(out.join("mine.txt"), "keep").unwrap();
        let mut c = Claims::new(&[], None);
        c.folder(&out, false, &[]).unwrap();
        assert!(!out.join("m").exists() && !out.join("b.txt").exists());
        assert!(out.join("mine.txt").is_file());
        // ... but it may not take a name the run writes.
        drop(c);
        let e = Claims::new(&[], None).folder(&out, false, &["mine.txt".into()]).err().unwrap();
        assert!(e.message().contains("in the way"), "{}", e.message());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn an_unfinished_run_is_cleaned_whole_and_a_foreign_folder_refused() {
        let d = scratch("unfinished");
        let out = d.join("out");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("old.txt"), "1").unwrap();
        // A non-empty folder no run wrote: refused, then emptied with force.
        let e = Claims::new(&[], None).folder(&out, false, &[]).err().unwrap();
        assert!(e.message().contains("--force"), "{}", e.message());
        let mut c = Claims::new(&[], None);
        c.folder(&out, true, &[]).unwrap();
        assert!(!out.join("old.txt").exists());
        std::fs::write(out.join("partial.txt"), "1").unwrap();
        drop(c); // no finish: the run "died"
        let mut c = Claims::new(&[], None);
        c.folder(&out, false, &[]).unwrap();
        assert!(!out.join("partial.txt").exists());
        c.finish().unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn inputs_and_data_are_not_outputs_and_locks_exclude_a_second_claim() {
        let d = scratch("inputs");
        let data = d.join("data");
        std::fs::create_dir_all(data.join("seq")).unwrap();
        let input = d.join("p.txt");
        std::fs::write(&input, "x").unwrap();
        let c = Claims::new(&[&input], Some(&data));
        let mut c = c;
        for bad in [input.clone(), data.join("GT.txt")] {
            assert_eq!(c.file(&bad).err().unwrap().code(), 2, "{}", bad.display());
        }
        for bad in [d.clone(), data.join("seq"), data.clone()] {
            assert_eq!(c.folder(&bad, false, &[]).err().unwrap().code(), 2, "{}", bad.display());
        }
        // Control: an output beside them is claimed; a second claim of it is refused.
        c.file(&d.join("o.txt")).unwrap();
        let e = Claims::new(&[], None).file(&d.join("o.txt")).err().unwrap();
        assert!(e.code() == 1 && e.message().contains("another relocbench run"), "{}", e.message());
        // Another file of the same folder is not locked by it.
        Claims::new(&[], None).file(&d.join("o2.txt")).unwrap();
        c.finish().unwrap();
        assert!(!d.join(".o.txt.relocbench-lock").exists());
        Claims::new(&[], None).file(&d.join("o.txt")).unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }
}
