//! The one error type of the library: every message names the file, the line or row, and
//! what was expected, so that a user can fix the input without reading the source.
//!
//! Each variant says what kind of mistake it is, so that a front end can act on it: a
//! missing file is an [`Error::Io`] (Python raises a `FileNotFoundError`), a parameter out
//! of range an [`Error::Parameter`] naming its field, which is also the keyword of the
//! Python package. Messages name parameters by their field in backticks (`` `eps_dist` ``);
//! a front end shows them in its own terms (the command line as its flag, `--eps-dist`) by
//! [`Error::render`].

use std::path::{Path, PathBuf};

/// Everything that can go wrong while reading inputs or computing results.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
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
    /// A parameter outside its range: the field of the options struct (the Python
    /// keyword) and what was expected.
    #[error("`{field}`: {message}")]
    Parameter {
        /// The field, as the options struct names it.
        field: &'static str,
        /// What was expected and what was found.
        message: String,
    },
    /// The caller cancelled the computation ([`crate::progress::Progress::cancelled`]).
    #[error("cancelled")]
    Cancelled,
    /// Parameters that do not go together, or one that needs another: the fields named
    /// (the Python keywords), and the message, which names them in backticks.
    #[error("{message}")]
    Parameters {
        /// The fields, as the options struct names them; the first is the one to change.
        fields: Vec<&'static str>,
        /// What goes with what.
        message: String,
    },
    /// A value given as text that does not parse (a rule, a precision, a layout), before
    /// it is known which parameter it was given for ([`Error::for_field`] says).
    #[error("{0}")]
    Value(String),
    /// Malformed data that has no file of its own: an array given in memory, a member of an
    /// archive, a NumPy header in a buffer.
    #[error("{what}: {message}")]
    Format {
        /// The data, as the user named it (`` `descriptors` d ``, `run.npz[utmDb]`).
        what: String,
        /// What was expected and what was found.
        message: String,
    },
    /// Inputs that are each valid but do not fit together (sizes, dimensions, shards of
    /// different runs, clocks that never meet).
    #[error("{0}")]
    Mismatch(String),
    /// A bug: a state the library should never reach.
    #[error("internal: {0}")]
    Internal(String),
    /// What fits no other variant.
    #[error("{0}")]
    Invalid(String),
    /// A figure could not be drawn or encoded.
    #[error("cannot draw {figure}: {message}")]
    Plot {
        /// The figure's file name without extension.
        figure: String,
        /// What the plotting or encoding library said.
        message: String,
    },
    /// An error while working on `what` (a descriptor, a dataset): the chain is kept, and
    /// the message reads `what: cause` (the cause is in the message, not a separate
    /// `source`, so that error chains do not print it twice).
    #[error("{what}: {cause}")]
    Context {
        /// What was being worked on.
        what: String,
        /// The error underneath.
        cause: Box<Error>,
    },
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

impl Error {
    /// A parameter `field` outside its range.
    pub fn parameter(field: &'static str, message: impl Into<String>) -> Self {
        Error::Parameter {
            field,
            message: message.into(),
        }
    }

    /// Parameters `fields` that do not go together; `message` names them in backticks.
    pub fn parameters(fields: &[&'static str], message: String) -> Self {
        Error::Parameters {
            fields: fields.to_vec(),
            message,
        }
    }

    /// A value given as text that does not parse.
    pub fn value(message: impl Into<String>) -> Self {
        Error::Value(message.into())
    }

    /// A [`Error::Value`] as the value of parameter `field` ([`Error::Parameter`]), and a
    /// [`Error::Parameter`] as a bare value (`field` `None`, for a front end that names
    /// the parameter itself, as the command line's parser does); other errors as they are.
    pub fn for_field(self, field: Option<&'static str>) -> Self {
        match (self, field) {
            (Error::Value(message), Some(field)) => Error::Parameter { field, message },
            (Error::Parameter { message, .. }, None) => Error::Value(message),
            (e, _) => e,
        }
    }

    /// Malformed data `what` that has no file of its own.
    pub fn format(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Format {
            what: what.into(),
            message: message.into(),
        }
    }

    /// Inputs that each are valid but do not fit together.
    pub fn mismatch(message: impl Into<String>) -> Self {
        Error::Mismatch(message.into())
    }

    /// A state the library should never reach.
    pub fn internal(message: impl Into<String>) -> Self {
        Error::Internal(message.into())
    }

    /// This error as the cause of a failure while working on `what`.
    pub fn context(self, what: impl Into<String>) -> Self {
        Error::Context {
            what: what.into(),
            cause: Box::new(self),
        }
    }

    /// The error under every [`Error::Context`].
    pub fn root(&self) -> &Error {
        match self {
            Error::Context { cause, .. } => cause.root(),
            e => e,
        }
    }
}

impl Error {
    /// The message as [`Display`](std::fmt::Display) writes it, with every parameter shown
    /// by `name` (the command line's `--eps-dist` for `eps_dist`) where it knows the field:
    /// the field of [`Error::Parameter`] by matching, the backticked names inside the
    /// messages by [`map_parameters`]; paths and I/O causes are written as they are.
    pub fn render(&self, name: &dyn Fn(&str) -> Option<String>) -> String {
        let text = |t: &str| map_parameters(t, name);
        match self {
            Error::Parameter { field, message } => {
                let shown = name(field).unwrap_or_else(|| format!("`{field}`"));
                format!("{shown}: {}", text(message))
            }
            Error::Context { what, cause } => format!("{}: {}", text(what), cause.render(name)),
            Error::File { path, message } => format!("{}: {}", path.display(), text(message)),
            Error::Line {
                path,
                line,
                message,
            } => format!("{}:{line}: {}", path.display(), text(message)),
            Error::Format { what, message } => format!("{what}: {}", text(message)),
            Error::Io { .. } => self.to_string(),
            e => text(&e.to_string()),
        }
    }

    /// The parameter to change, where the root of this error is one: the field of
    /// [`Error::Parameter`], the first of [`Error::Parameters`].
    pub fn field(&self) -> Option<&'static str> {
        match self.root() {
            Error::Parameter { field, .. } => Some(field),
            Error::Parameters { fields, .. } => fields.first().copied(),
            _ => None,
        }
    }

    /// A [`Error::Format`] about the data named as `path` is read: the same error, on that
    /// file (the readers of streams name their data by a label; a reader of a file gives
    /// its path as the label).
    pub fn in_file(self, path: &Path) -> Self {
        match self {
            Error::Format { what, message } if what == path.display().to_string() => Error::File {
                path: path.to_path_buf(),
                message,
            },
            e => e,
        }
    }
}

/// `text` with every backticked name that `name` knows replaced by what it returns; other
/// backticks stay as they are.
pub fn map_parameters(text: &str, name: impl Fn(&str) -> Option<String>) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find('`') {
        out.push_str(&rest[..start]);
        let after = &rest[start + 1..];
        let known = after
            .find('`')
            .and_then(|end| name(&after[..end]).map(|flag| (flag, end + 1)));
        match known {
            Some((flag, len)) => {
                out.push_str(&flag);
                rest = &after[len..];
            }
            None => {
                out.push('`');
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// Adds what was being worked on to an error, as [`Error::context`] does.
pub trait ResultExt<T> {
    /// The error, if any, as the cause of a failure while working on `what`.
    fn context(self, what: impl FnOnce() -> String) -> Result<T>;
}

impl<T> ResultExt<T> for Result<T> {
    fn context(self, what: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| e.context(what()))
    }
}

/// Fails unless `value` of parameter `field` is a positive finite number.
pub fn check_positive(field: &'static str, value: f64) -> Result<()> {
    match value.is_finite() && value > 0.0 {
        true => Ok(()),
        false => Err(Error::parameter(
            field,
            format!("expected a positive number, found {value}"),
        )),
    }
}

/// Fails unless `value` of parameter `field` is a non-negative number of seconds.
pub fn check_seconds(field: &'static str, value: f64) -> Result<()> {
    match value >= 0.0 {
        true => Ok(()),
        false => Err(Error::parameter(
            field,
            format!("expected a non-negative number of seconds, found {value}"),
        )),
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
    use super::Error;

    #[test]
    fn parameters_are_named_by_the_front_end_and_contexts_keep_the_chain() {
        let e = Error::parameter("eps_dist", "expected a positive number").context("dataset \"a\"");
        assert_eq!(
            e.to_string(),
            "dataset \"a\": `eps_dist`: expected a positive number"
        );
        let flag = |f: &str| (f == "eps_dist").then(|| "--eps-dist".to_string());
        assert_eq!(
            super::map_parameters(&e.to_string(), flag),
            "dataset \"a\": --eps-dist: expected a positive number"
        );
        assert!(matches!(
            e.root(),
            Error::Parameter {
                field: "eps_dist",
                ..
            }
        ));
        // Unknown names and lone backticks stay as they are.
        let e = Error::Invalid("`other` and ` alone".into());
        assert_eq!(e.render(&flag), "`other` and ` alone");
        // The field is matched, not found in the text; paths are never rewritten.
        let e = Error::parameter("eps_dist", "expected a positive number").context("dataset \"a\"");
        assert_eq!(
            e.render(&flag),
            "dataset \"a\": --eps-dist: expected a positive number"
        );
        assert_eq!(e.field(), Some("eps_dist"));
        let e = Error::file(std::path::Path::new("`eps_dist`.csv"), "see `eps_dist`");
        assert_eq!(e.render(&flag), "`eps_dist`.csv: see --eps-dist");
        let e = Error::parameter("other", "expected `eps_dist` below");
        assert_eq!(e.render(&flag), "`other`: expected --eps-dist below");
    }

    #[test]
    fn plurals() {
        assert_eq!(super::plural(1, "edge"), "1 edge");
        assert_eq!(super::plural(0, "edge"), "0 edges");
        assert_eq!(super::plural(2, "tracking loss"), "2 tracking losses");
    }
}
