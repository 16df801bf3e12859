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
//!   command that wrote it and the files it wrote. A rerun of the same command replaces the files
//!   the manifest lists (every file not there before, when the last run did not finish): when it
//!   finishes, those it did not rewrite are deleted, so a run refused or failing before it writes
//!   (a bad input, a name in the way) loses nothing. Other files are kept and may not be names the
//!   run writes. A non-empty folder without a manifest, or whose manifest names another command
//!   (or none), is refused (exit 1) unless `--force`, which replaces everything in it the same
//!   way. So a finished run's `--out` holds its files only, and one command never deletes
//!   another's.
//! * **Nothing of another run's.** An output (file or folder) inside another run's output folder
//!   (one with a manifest) is refused (exit 1, naming that folder and its command) when that run
//!   is running, did not finish, or lists the output's files as its own; a new name inside a
//!   finished run's folder is allowed, and that run's rerun keeps it. A folder this process
//!   claimed is this run's own: a command that runs another inside its own folder (the demo)
//!   nests its outputs there.
//!   Likewise a folder holding a file that another run is writing (its live
//!   `.NAME.relocbench-lock`) is refused, `--force` or not.
//! * **Names first.** [`Claims::folder`] takes the names the run will write at the folder's top
//!   level (method folders, `report.html`, …) and checks each (length, no clash with a kept file)
//!   before the work starts.
//!
//! Use, in a command: `let mut claims = Claims::new("eval", &inputs, data);` then `claims.file(out)?` or
//! `claims.folder(out, force, &names)?` for each output, the work, and `claims.finish()?` at the
//! end (it writes the manifests; without it, the next run treats the folder as an unfinished
//! run's). Commands that run another command inside their own folder (the demo) claim only their
//! own folder and let the inner command claim its subfolder.

use std::collections::BTreeSet;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::common::{CliResult, Failure};

/// The manifest of an output folder.
const MANIFEST: &str = ".relocbench-manifest";
/// The lock file of an output folder.
const FOLDER_LOCK: &str = ".relocbench.lock";
/// The first line of a manifest.
const MANIFEST_HEAD: &str = "# relocbench: the files the last run wrote into this folder";
/// The longest file name most file systems take, bytes.
const MAX_NAME: usize = 255;
/// The manifest line naming the command that wrote the folder.
const COMMAND: &str = "command: ";
/// The suffix of an output file's lock file (`.NAME.relocbench-lock`).
const FILE_LOCK_SUFFIX: &str = ".relocbench-lock";

/// The output folders this process holds (canonical paths): outputs inside them are this
/// process's own (the demo's steps), not another run's.
static HELD_FOLDERS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn held_folders() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    HELD_FOLDERS.lock().unwrap_or_else(|e| e.into_inner())
}

/// A claimed output.
enum Held {
    /// An output file, with its lock file (removed at the end).
    File { _lock: File, lock_path: PathBuf },
    /// An output folder (as given, and canonical), with its lock, the files present when it was
    /// claimed that are not the last run's (kept files), and the last run's files with their
    /// stamps (removed at the end unless rewritten).
    Folder {
        _lock: File,
        dir: PathBuf,
        canonical: PathBuf,
        kept: BTreeSet<PathBuf>,
        stale: Vec<(PathBuf, Stamp)>,
    },
}

/// The outputs one run has claimed (see the module docs).
pub(crate) struct Claims {
    /// The command (`eval`, `synth`, …), recorded in the manifests.
    command: &'static str,
    /// How messages name the output: the flag (`--out`) or the positional argument (`OUTPUT`).
    flag: &'static str,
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

/// The command a manifest's text names (`None`: it names none).
fn manifest_command(text: &str) -> Option<&str> {
    text.lines().find_map(|l| l.strip_prefix(COMMAND)).map(str::trim)
}

/// How a message names the command of a manifest.
fn command_words(command: Option<&str>) -> String {
    match command {
        Some(c) => format!("`relocbench {c}`"),
        None => "a relocbench run that did not record its command".into(),
    }
}

/// Whether another process holds the OS lock of the existing file `path` (opened read-only:
/// nothing is created).
fn locked_by_another(path: &Path) -> bool {
    let Ok(f) = File::open(path) else { return false };
    matches!(f.try_lock_shared(), Err(std::fs::TryLockError::WouldBlock))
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

/// Whether `rel` is an output file's lock file (`.NAME.relocbench-lock`).
fn is_file_lock(rel: &Path) -> bool {
    rel.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('.') && n.ends_with(FILE_LOCK_SUFFIX))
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

/// Takes the OS lock on `path` (created if needed) for the output `output` (named `flag` in
/// messages), or says which run holds it. A lock file that cannot be made is named itself.
fn lock(path: &Path, output: &Path, flag: &str) -> CliResult<File> {
    let lock_failure = |e: std::io::Error| {
        Failure::Runtime(format!(
            "cannot write the lock file {} of {}: {e} (remove what is at that path)",
            path.display(),
            output.display()
        ))
    };
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .map_err(lock_failure)?;
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(std::fs::TryLockError::WouldBlock) => Err(Failure::Runtime(format!(
            "{} is being written by another relocbench run (it holds the lock {}); wait for it to end or \
             choose another {flag}",
            output.display(),
            path.display()
        ))),
        Err(std::fs::TryLockError::Error(e)) => Err(lock_failure(e)),
    }
}

impl Claims {
    /// The claims of a run of `command` whose input files are `inputs` and whose dataset root is
    /// `data`.
    pub(crate) fn new(command: &'static str, inputs: &[&Path], data: Option<&Path>) -> Claims {
        Claims {
            command,
            flag: "--out",
            inputs: inputs.iter().map(|p| canonical(p)).collect(),
            data: data.map(canonical),
            held: Vec::new(),
        }
    }

    /// Names the output `flag` in messages (`OUTPUT` for a positional argument) instead of `--out`.
    pub(crate) fn output_named(mut self, flag: &'static str) -> Claims {
        self.flag = flag;
        self
    }

    /// Refuses `out` (canonical; `shown` as the user wrote it, in the words `what`) when it is an
    /// input, lies inside the data, or (`folder`) holds the data or an input.
    fn not_an_input(&self, what: &str, out: &Path, folder: bool) -> CliResult {
        if let Some(i) = self.inputs.iter().find(|i| *i == out || (folder && i.starts_with(out))) {
            return Err(Failure::Input(format!(
                "{what} would overwrite the input {}: choose an output outside the inputs",
                i.display()
            )));
        }
        if let Some(d) = &self.data {
            if out.starts_with(d) || (folder && d.starts_with(out)) {
                return Err(Failure::Input(format!(
                    "{what} overlaps the dataset {}: outputs go outside --data",
                    d.display()
                )));
            }
        }
        Ok(())
    }

    /// Refuses `out` (canonical) when it would take or mix with another run's files: the nearest
    /// folder above it that holds a manifest (another run's output folder) is running now, did not
    /// finish (its rerun removes every file that was not there before it), or lists `out` (or,
    /// for a folder, a file inside `out`) as its own. A new name inside a finished run's folder is
    /// allowed: that run's rerun keeps it. A folder this process holds is this run's own.
    fn not_inside_another_run(&self, what: &str, out: &Path) -> CliResult {
        let held = held_folders().clone();
        for dir in out.ancestors().skip(1) {
            if held.iter().any(|h| h == dir) {
                return Ok(());
            }
            let manifest = dir.join(MANIFEST);
            if !manifest.is_file() {
                continue;
            }
            let text = std::fs::read_to_string(&manifest).unwrap_or_default();
            let running = locked_by_another(&dir.join(FOLDER_LOCK));
            let complete = text.lines().any(|l| l == "state: complete");
            let rel = out.strip_prefix(dir).unwrap_or(out);
            let owned = text
                .lines()
                .filter_map(|l| l.strip_prefix("file "))
                .filter_map(safe_rel)
                .find(|f| f.starts_with(rel));
            let why = if running {
                "which is running now".to_string()
            } else if !complete {
                "which did not finish (its rerun removes every file it did not find there)".to_string()
            } else if let Some(f) = owned {
                format!("whose file {} this run would overwrite", dir.join(f).display())
            } else {
                return Ok(());
            };
            return Err(Failure::Runtime(format!(
                "{what} lies inside {}, the output folder of {}, {why} (its manifest {} lists the files \
                 it owns); choose {} outside it",
                dir.display(),
                command_words(manifest_command(&text)),
                manifest.display(),
                self.flag
            )));
        }
        Ok(())
    }

    /// Claims the output file `out`: not an input, not inside another run's folder, its folder
    /// writable, no other run on it.
    pub(crate) fn file(&mut self, out: &Path) -> CliResult {
        let what = format!("{} {}", self.flag, out.display());
        self.file_as(out, &what)
    }

    /// [`Claims::file`] for a file the run writes beside its output (`what` names it in
    /// messages: what it is and for which output).
    pub(crate) fn file_as(&mut self, out: &Path, what: &str) -> CliResult {
        let c = canonical(out);
        self.not_an_input(what, &c, false)?;
        self.not_inside_another_run(what, &c)?;
        super::common::check_out_file(out)?;
        let name = out.file_name().ok_or_else(|| runtime(out, "no file name"))?;
        if name.len() + 24 > MAX_NAME {
            return Err(runtime(out, format!("the file name is longer than {} bytes", MAX_NAME - 24)));
        }
        let lock_path = out.with_file_name(format!(".{}{FILE_LOCK_SUFFIX}", name.to_string_lossy()));
        let f = lock(&lock_path, out, self.flag)?;
        self.held.push(Held::File { _lock: f, lock_path });
        Ok(())
    }

    /// Claims the output folder `out`, whose top level will hold `names`: not an input, not
    /// inside another run's folder, no other run on it or on a file in it, written last by this
    /// command (or empty), emptied of the last run's files (or of everything, with `force`), and
    /// each of `names` a possible file name that no kept file takes.
    pub(crate) fn folder(&mut self, out: &Path, force: bool, names: &[String]) -> CliResult {
        self.folder_then(out, force, names, |_| Ok(Vec::new()))
    }

    /// [`Claims::folder`] with more top-level names that `more` gives from the kept files (a
    /// costly list is only made when a file is kept), checked the same way before the manifest
    /// says the run started.
    pub(crate) fn folder_then(
        &mut self,
        out: &Path,
        force: bool,
        names: &[String],
        more: impl FnOnce(&BTreeSet<PathBuf>) -> CliResult<Vec<String>>,
    ) -> CliResult {
        let flag = self.flag;
        let c = canonical(out);
        let what = format!("{flag} {}", out.display());
        self.not_an_input(&what, &c, true)?;
        self.not_inside_another_run(&what, &c)?;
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
                "{flag} {} is not empty and no relocbench run wrote it ({} file(s), e.g. {}): choose an \
                 empty folder, or pass --force to empty it",
                out.display(),
                present.len(),
                present.iter().next().map(|p| p.display().to_string()).unwrap_or_default()
            ))
        };
        let present = files_under(out);
        // A file of the folder that another run is writing (a single-file output inside it).
        if let Some(l) = present.iter().find(|p| is_file_lock(p) && locked_by_another(&out.join(p))) {
            return Err(Failure::Runtime(format!(
                "{flag} {}: a file in it is being written by another relocbench run (it holds the lock \
                 {}); wait for it to end or choose another {flag}",
                out.display(),
                out.join(l).display()
            )));
        }
        // Refused before the lock file is made: nothing is written into a folder that is not ours.
        let text = if manifest.is_file() {
            Some(std::fs::read_to_string(&manifest).map_err(|e| runtime(&manifest, e))?)
        } else {
            None
        };
        if !force {
            match &text {
                None if !present.is_empty() => return Err(foreign(&present)),
                Some(t) if manifest_command(t) != Some(self.command) => {
                    return Err(Failure::Runtime(format!(
                        "{flag} {} was written by {} (its manifest {}), and this `relocbench {}` run would \
                         delete that run's files: choose another folder, or pass --force to empty it",
                        out.display(),
                        command_words(manifest_command(t)),
                        manifest.display(),
                        self.command
                    )))
                }
                _ => {}
            }
        }
        let f = lock(&out.join(FOLDER_LOCK), out, flag)?;
        let present = files_under(out);
        // The files this run replaces: removed when it finishes, if it did not rewrite them, so a
        // run refused or failing before it writes (a bad input, a name in the way) loses nothing.
        let stale: BTreeSet<PathBuf> = if force {
            present.clone()
        } else if manifest.is_file() {
            let text = std::fs::read_to_string(&manifest).map_err(|e| runtime(&manifest, e))?;
            if manifest_command(&text) != Some(self.command) {
                // Another command wrote it between the check above and the lock.
                return Err(Failure::Runtime(format!(
                    "{flag} {} was written by {}: choose another folder, or pass --force to empty it",
                    out.display(),
                    command_words(manifest_command(&text))
                )));
            }
            let complete = text.lines().any(|l| l == "state: complete");
            let listed = |prefix: &str| -> BTreeSet<PathBuf> {
                text.lines().filter_map(|l| l.strip_prefix(prefix)).filter_map(safe_rel).collect()
            };
            if complete {
                let written = listed("file ");
                present.iter().filter(|p| written.contains(*p)).cloned().collect()
            } else {
                // The last run did not finish: every file that was not there before it is its.
                let kept = listed("keep ");
                present.iter().filter(|p| !kept.contains(*p)).cloned().collect()
            }
        } else if !present.is_empty() {
            return Err(foreign(&present));
        } else {
            BTreeSet::new()
        };
        let kept: BTreeSet<PathBuf> = present.difference(&stale).cloned().collect();
        let mut names = names.to_vec();
        names.extend(more(&kept)?);
        for n in &names {
            if let Some(k) =
                kept.iter().find(|k| k.components().next().is_some_and(|c| c.as_os_str() == n.as_str()))
            {
                return Err(Failure::Runtime(format!(
                    "{flag} {}: the run writes {n}, and {} (not written by relocbench) is in the way",
                    out.display(),
                    out.join(k).display()
                )));
            }
        }
        let stale = stale.into_iter().filter_map(|rel| stamp(&out.join(&rel)).map(|st| (rel, st))).collect();
        // Until the run finishes, the manifest says which files were there before it.
        let mut text = format!("{MANIFEST_HEAD}\n{COMMAND}{}\nstate: running\n", self.command);
        for k in &kept {
            text.push_str(&format!("keep {}\n", k.display()));
        }
        relocbench_write(&manifest, &text)?;
        held_folders().push(c.clone());
        self.held.push(Held::Folder { _lock: f, dir: out.to_path_buf(), canonical: c, kept, stale });
        Ok(())
    }

    /// Ends the run: each claimed folder loses the last run's files that this run did not
    /// rewrite, and its manifest lists the files the run wrote. The locks are released, and the
    /// lock files of output files removed, when `self` drops (also when the run fails).
    pub(crate) fn finish(self) -> CliResult {
        for h in &self.held {
            match h {
                Held::File { .. } => {}
                Held::Folder { dir, kept, stale, .. } => {
                    for (rel, st) in stale {
                        let p = dir.join(rel);
                        if stamp(&p).as_ref() == Some(st) {
                            std::fs::remove_file(&p).map_err(|e| runtime(&p, e))?;
                        }
                    }
                    remove_empty_dirs(dir);
                    let mut text = format!("{MANIFEST_HEAD}\n{COMMAND}{}\nstate: complete\n", self.command);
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

/// What tells a file apart from a rewrite of it: its device and inode (a rewrite through the
/// atomic writer is a new file), modification time and length. `None` when it is gone.
fn stamp(path: &Path) -> Option<Stamp> {
    let m = std::fs::symlink_metadata(path).ok()?;
    #[cfg(unix)]
    let id = {
        use std::os::unix::fs::MetadataExt;
        (m.dev(), m.ino())
    };
    #[cfg(not(unix))]
    let id = (0, 0);
    Some(Stamp { id, modified: m.modified().ok(), len: m.len() })
}

/// See [`stamp`].
#[derive(Debug, PartialEq, Eq)]
struct Stamp {
    id: (u64, u64),
    modified: Option<std::time::SystemTime>,
    len: u64,
}

impl Drop for Claims {
    /// Removes the lock files of output files (finished or failed: an output file's folder keeps
    /// no trace of the lock); a folder's lock file stays, beside its manifest, and the folder is
    /// no longer this process's.
    fn drop(&mut self) {
        for h in &self.held {
            match h {
                Held::File { lock_path, .. } => {
                    let _ = std::fs::remove_file(lock_path);
                }
                Held::Folder { canonical, .. } => {
                    let mut held = held_folders();
                    if let Some(i) = held.iter().position(|p| p == canonical) {
                        held.remove(i);
                    }
                }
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
        let mut c = Claims::new("synth", &[], None);
        c.folder(&out, false, &[]).unwrap();
        std::fs::create_dir_all(out.join("m")).unwrap();
        std::fs::write(out.join("m/a.txt"), "1").unwrap();
        std::fs::write(out.join("b.txt"), "1").unwrap();
        c.finish().unwrap();
        // A file the user adds afterwards is not the run's.
        std::fs::write(out.join("mine.txt"), "keep").unwrap();
        // ... but it may not take a name the run writes; refused before anything is removed.
        let e = Claims::new("synth", &[], None).folder(&out, false, &["mine.txt".into()]).err().unwrap();
        assert!(e.message().contains("in the way"), "{}", e.message());
        assert!(out.join("m/a.txt").is_file() && out.join("b.txt").is_file());
        // A rerun that fails before writing (a bad input) keeps the last run's files.
        let mut c = Claims::new("synth", &[], None);
        c.folder(&out, false, &[]).unwrap();
        drop(c);
        assert!(out.join("m/a.txt").is_file() && out.join("b.txt").is_file());
        // A rerun that finishes holds its files only: b.txt rewritten (atomically), m/a.txt not.
        let mut c = Claims::new("synth", &[], None);
        c.folder(&out, false, &[]).unwrap();
        std::fs::write(out.join(".b.tmp"), "2").unwrap();
        std::fs::rename(out.join(".b.tmp"), out.join("b.txt")).unwrap();
        c.finish().unwrap();
        assert!(!out.join("m").exists(), "the last run's file the rerun did not write");
        assert_eq!(std::fs::read_to_string(out.join("b.txt")).unwrap(), "2");
        assert!(out.join("mine.txt").is_file());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn an_unfinished_run_is_cleaned_whole_and_a_foreign_folder_refused() {
        let d = scratch("unfinished");
        let out = d.join("out");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("old.txt"), "1").unwrap();
        // A non-empty folder no run wrote: refused, then emptied with force.
        let e = Claims::new("synth", &[], None).folder(&out, false, &[]).err().unwrap();
        assert!(e.message().contains("--force"), "{}", e.message());
        let mut c = Claims::new("synth", &[], None);
        c.folder(&out, true, &[]).unwrap();
        std::fs::write(out.join("partial.txt"), "1").unwrap();
        drop(c); // no finish: the run "died"
        let mut c = Claims::new("synth", &[], None);
        c.folder(&out, false, &[]).unwrap();
        c.finish().unwrap();
        assert!(!out.join("partial.txt").exists() && !out.join("old.txt").exists());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn inputs_and_data_are_not_outputs_and_locks_exclude_a_second_claim() {
        let d = scratch("inputs");
        let data = d.join("data");
        std::fs::create_dir_all(data.join("seq")).unwrap();
        let input = d.join("p.txt");
        std::fs::write(&input, "x").unwrap();
        let c = Claims::new("synth", &[&input], Some(&data));
        let mut c = c;
        for bad in [input.clone(), data.join("GT.txt")] {
            assert_eq!(c.file(&bad).err().unwrap().code(), 2, "{}", bad.display());
        }
        for bad in [d.clone(), data.join("seq"), data.clone()] {
            assert_eq!(c.folder(&bad, false, &[]).err().unwrap().code(), 2, "{}", bad.display());
        }
        // Control: an output beside them is claimed; a second claim of it is refused.
        c.file(&d.join("o.txt")).unwrap();
        let e = Claims::new("synth", &[], None).file(&d.join("o.txt")).err().unwrap();
        assert!(e.code() == 1 && e.message().contains("another relocbench run"), "{}", e.message());
        // Another file of the same folder is not locked by it.
        Claims::new("synth", &[], None).file(&d.join("o2.txt")).unwrap();
        c.finish().unwrap();
        assert!(!d.join(".o.txt.relocbench-lock").exists());
        Claims::new("synth", &[], None).file(&d.join("o.txt")).unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn outputs_nest_only_in_this_processs_folders_and_commands_do_not_mix() {
        let d = scratch("nest");
        let out = d.join("out");
        let mut outer = Claims::new("demo", &[], None);
        outer.folder(&out, false, &[]).unwrap();
        // The demo's own steps: a file and a folder inside its folder.
        let mut inner = Claims::new("stats", &[], None);
        inner.file(&out.join("stats.txt")).unwrap();
        std::fs::write(out.join("stats.txt"), "rows\n").unwrap();
        let mut eval = Claims::new("eval", &[], None);
        eval.folder(&out.join("eval"), false, &[]).unwrap();
        std::fs::write(out.join("eval/summary.md"), "table\n").unwrap();
        eval.finish().unwrap();
        drop(inner);
        outer.finish().unwrap();
        // Another run's files: refused, naming the owner.
        let e = Claims::new("stats", &[], None).file(&out.join("stats.txt")).err().unwrap();
        assert!(e.code() == 1 && e.message().contains("`relocbench demo`"), "{}", e.message());
        let e = Claims::new("stats", &[], None).file(&out.join("eval/summary.md")).err().unwrap();
        assert!(e.message().contains("`relocbench eval`"), "{}", e.message());
        let e = Claims::new("render", &[], None).folder(&out.join("eval"), false, &[]).err().unwrap();
        assert!(e.message().contains("output folder of"), "{}", e.message());
        // A new name inside the finished demo's folder is another run's to write.
        Claims::new("eval", &[], None).folder(&out.join("mine"), false, &[]).unwrap();
        // Another command on the folder itself: refused; the same command: accepted.
        let e = Claims::new("eval", &[], None).folder(&out, false, &[]).err().unwrap();
        assert!(
            e.message().contains("`relocbench demo`") && e.message().contains("--force"),
            "{}",
            e.message()
        );
        Claims::new("demo", &[], None).folder(&out, false, &[]).unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }
}
