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
    #[error("{}: cannot {action}: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done: "read", "write", "create the folder", ...
        action: &'static str,
        /// The underlying error (in the message; not a separate `source`, so that error
        /// chains do not print it twice).
        cause: std::io::Error,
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
    pub fn io(path: &Path, action: &'static str, cause: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            action,
            cause,
        }
    }
}

/// `n` and the noun, plural unless `n` is 1: "1 frame", "3 frames", "2 losses".
pub fn plural(n: usize, noun: &str) -> String {
    match (n, noun.ends_with('s')) {
        (1, _) => format!("1 {noun}"),
        (_, true) => format!("{n} {noun}es"),
        _ => format!("{n} {noun}s"),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn plurals() {
        assert_eq!(super::plural(1, "edge"), "1 edge");
        assert_eq!(super::plural(0, "edge"), "0 edges");
        assert_eq!(super::plural(2, "tracking loss"), "2 tracking losses");
    }
}
