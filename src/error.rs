//! The one error type of the library: every message names the file, the line or row, and
//! what was expected, so that a user can fix the input without reading the source.

use std::path::{Path, PathBuf};

/// Everything that can go wrong while reading inputs or computing results.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A problem with a whole file (wrong shape, too few rows, unknown format).
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What was expected and what was found.
        message: String,
    },
    /// A problem on one line (or row) of a file; lines count from 1.
    #[error("{}:{line}: {message}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// The line or row, counted from 1.
        line: usize,
        /// What was expected and what was found.
        message: String,
    },
    /// The operating system refused to read or write a file.
    #[error("{}: cannot {action}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done: "read", "write", "create the folder", ...
        action: &'static str,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Inputs that are each valid but do not fit together, or invalid parameters.
    #[error("{0}")]
    Invalid(String),
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A problem with a whole file.
    pub fn file(path: &Path, message: impl Into<String>) -> Self {
        Error::File {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// A problem on one line of a file (1-based).
    pub fn line(path: &Path, line: usize, message: impl Into<String>) -> Self {
        Error::Line {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }

    /// An I/O failure while doing `action` on `path`.
    pub fn io(path: &Path, action: &'static str, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            action,
            source,
        }
    }
}

/// `n` and the noun, plural unless `n` is 1: "1 frame", "3 frames".
pub fn plural(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}
