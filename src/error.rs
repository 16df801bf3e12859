//! The crate's one error type.
//!
//! Variants are grouped by who is at fault: the input files ([`Error::Parse`], [`Error::Invalid`],
//! [`Error::Io`]), the place outputs go to ([`Error::Output`]), the machine ([`Error::NoAdapter`],
//! [`Error::Gpu`]), or a request that exceeds what the device can do ([`Error::TooLarge`]).
//! [`Error::is_input`] tells the first group from the others (the CLI exits with 2 for it, 1 for
//! the rest). Every variant carries the context a user needs to fix the problem: the path, the
//! line, the sizes.

use std::path::{Path, PathBuf};

/// Everything that can go wrong in relocbench.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading an input file (or listing an input folder) failed. (Writers not yet moved to
    /// [`Error::Output`] — `stats.txt`, the generated dataset's text files, model writers — still
    /// report a failed write here.)
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Writing an output file (or creating its folder) failed.
    #[error("cannot write {}: {source}", path.display())]
    Output {
        /// The file or folder being written.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A text or binary file is malformed at a known place.
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number, when the format has lines.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// The input is well-formed but unusable (empty mesh, NaN positions, index out of range, …).
    #[error("{what}: {message}")]
    Invalid {
        /// What was checked: usually a path, or a description of an in-memory input.
        what: String,
        /// What is wrong.
        message: String,
    },
    /// A request exceeds a device limit and cannot be split.
    #[error("{what} is too large: {size} exceeds the device limit {limit}")]
    TooLarge {
        /// What was too large.
        what: String,
        /// Its size (in the unit of `limit`).
        size: u64,
        /// The limit.
        limit: u64,
    },
    /// No GPU adapter could be found.
    #[error("no suitable GPU adapter found.\n{report}\nInstall a Vulkan driver, e.g. on Debian/Ubuntu: `apt-get install -y mesa-vulkan-drivers libvulkan1` (software Vulkan, lavapipe).")]
    NoAdapter {
        /// The adapters that were found and why each was rejected.
        report: String,
    },
    /// The GPU reported an error (device lost, out of memory, validation, map failure…).
    #[error("GPU error: {0}")]
    Gpu(String),
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::Io`] for `path`.
    pub(crate) fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io { path: path.as_ref().to_path_buf(), source }
    }

    /// An [`Error::Output`] for `path` (a file being written or a folder being created).
    pub(crate) fn output(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Output { path: path.as_ref().to_path_buf(), source }
    }

    /// Whether the input is at fault ([`Error::Parse`], [`Error::Invalid`], [`Error::Io`]) rather
    /// than the outputs, the machine or the device ([`Error::Output`], [`Error::NoAdapter`],
    /// [`Error::Gpu`], [`Error::TooLarge`]).
    pub fn is_input(&self) -> bool {
        matches!(self, Error::Parse { .. } | Error::Invalid { .. } | Error::Io { .. })
    }

    /// An [`Error::Parse`] for `path` at 1-based `line`.
    pub(crate) fn parse(path: impl AsRef<Path>, line: Option<usize>, message: impl Into<String>) -> Self {
        Error::Parse { path: path.as_ref().to_path_buf(), line, message: message.into() }
    }

    /// An [`Error::Invalid`].
    pub(crate) fn invalid(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Invalid { what: what.into(), message: message.into() }
    }
}

/// At most this many characters of an input string are quoted in a message ([`escaped`]).
pub const QUOTE_CHARS: usize = 120;

/// `s` with control and invisible characters (a BOM, zero-width spaces, direction marks) written
/// as `\u{…}` escapes, for messages that quote input; a string of more than [`QUOTE_CHARS`]
/// characters is cut there, with its length stated (`… (N bytes in all)`), so that a huge token
/// does not make a huge message, `problems.txt` or `summary.json`. Every message, warning and
/// problem record that quotes input text (a token, a name, a frame id) quotes it through this.
pub fn escaped(s: &str) -> String {
    let mut out = String::with_capacity(s.len().min(4 * QUOTE_CHARS));
    for (n, c) in s.chars().enumerate() {
        if n == QUOTE_CHARS {
            std::fmt::Write::write_fmt(&mut out, format_args!("… ({} bytes in all)", s.len()))
                .expect("string");
            break;
        }
        let invisible = c.is_control()
            || (c.is_whitespace() && c != ' ')
            || matches!(c, '\u{200b}'..='\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2060}'..='\u{2064}' | '\u{feff}' | '\u{ad}');
        if invisible {
            std::fmt::Write::write_fmt(&mut out, format_args!("\\u{{{:04x}}}", c as u32)).expect("string");
        } else {
            out.push(c);
        }
    }
    out
}
