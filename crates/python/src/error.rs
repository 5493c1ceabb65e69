//! The exceptions of `submerge`: `SubmergeError`, a `ValueError` carrying the command line's
//! one-line message, and its subclasses, chosen by the library error's variant so that
//! users catch them the usual way:
//!
//! - `SubmergeFileNotFoundError` (also a `FileNotFoundError`): a file that does not exist;
//! - `SubmergeOSError` (also an `OSError`): a file the system refused to read or write;
//! - `SubmergeParameterError`: a keyword's value out of range or keywords that do not go
//!   together; `.keyword` names the keyword to change, `.keywords` all those named;
//! - `SubmergeInternalError` (also a `RuntimeError`): a bug in submerge.
//!
//! Errors about a file (`.path`, and `.line` where the message names one) stay plain
//! `SubmergeError`s, as malformed data, as before.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyString, PyTuple, PyType};
use submerge_core::Error;

pyo3::create_exception!(
    submerge,
    SubmergeError,
    PyValueError,
    "Bad input or parameters: the message is the command line's one line (the file or array, the line or row, what was expected)."
);

/// The subclasses of `SubmergeError`, made once per interpreter.
pub struct Classes {
    /// A file that does not exist.
    pub file_not_found: Py<PyType>,
    /// A file the system refused.
    pub os: Py<PyType>,
    /// A keyword's value or a combination of keywords.
    pub parameter: Py<PyType>,
    /// A bug.
    pub internal: Py<PyType>,
}

/// `class NAME(*bases)` in module `submerge`, with `attributes` (class attributes) and `doc`.
fn class<'py>(
    py: Python<'py>,
    name: &str,
    bases: Vec<Bound<'py, PyAny>>,
    doc: &str,
    attributes: &[&str],
) -> PyResult<Py<PyType>> {
    let dict = PyDict::new(py);
    dict.set_item("__doc__", doc)?;
    dict.set_item("__module__", "submerge")?;
    for a in attributes {
        dict.set_item(*a, py.None())?;
    }
    let made =
        py.import("builtins")?
            .getattr("type")?
            .call1((name, PyTuple::new(py, bases)?, dict))?;
    Ok(made.cast_into::<PyType>()?.unbind())
}

/// The subclasses, made on first use.
pub fn classes(py: Python<'_>) -> PyResult<&Classes> {
    static CLASSES: PyOnceLock<Classes> = PyOnceLock::new();
    CLASSES.get_or_try_init(py, || {
        let base = || py.get_type::<SubmergeError>().into_any();
        let builtin = |name: &str| py.import("builtins")?.getattr(name);
        let file = ["path", "line"];
        Ok(Classes {
            file_not_found: class(
                py,
                "SubmergeFileNotFoundError",
                vec![base(), builtin("FileNotFoundError")?],
                "A file that does not exist (a SubmergeError and a FileNotFoundError); `.path` is the file.",
                &file,
            )?,
            os: class(
                py,
                "SubmergeOSError",
                vec![base(), builtin("OSError")?],
                "A file the system refused to read or write (a SubmergeError and an OSError); `.path` is the file.",
                &file,
            )?,
            parameter: class(
                py,
                "SubmergeParameterError",
                vec![base()],
                "A keyword's value out of range, or keywords that do not go together (a SubmergeError, so a ValueError); `.keyword` is the keyword to change, `.keywords` every keyword the message names.",
                &["keyword", "keywords"],
            )?,
            internal: class(
                py,
                "SubmergeInternalError",
                vec![base(), builtin("RuntimeError")?],
                "A bug in submerge (a SubmergeError and a RuntimeError): please report it with the inputs.",
                &[],
            )?,
        })
    })
}

/// Adds `SubmergeError` and its subclasses to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SubmergeError", py.get_type::<SubmergeError>())?;
    let c = classes(py)?;
    for class in [&c.file_not_found, &c.os, &c.parameter, &c.internal] {
        let class = class.bind(py);
        m.add(class.name()?, class)?;
    }
    Ok(())
}

/// An exception of `class` with `message` and the attributes `(name, value)`.
fn raise(
    py: Python<'_>,
    class: &Py<PyType>,
    message: String,
    attributes: &[(&str, Bound<'_, PyAny>)],
) -> PyErr {
    let made = || -> PyResult<PyErr> {
        let value = class.bind(py).call1((message.clone(),))?;
        for (name, v) in attributes {
            value.setattr(*name, v)?;
        }
        Ok(PyErr::from_value(value))
    };
    made().unwrap_or_else(|_| SubmergeError::new_err(message.clone()))
}

/// The library's error as the `SubmergeError` subclass of its variant (under every
/// context): the message is the error's one line.
pub fn to_py(e: Error) -> PyErr {
    Python::attach(|py| {
        let Ok(c) = classes(py) else {
            return SubmergeError::new_err(e.to_string());
        };
        let message = e.to_string();
        let path = |p: &std::path::Path| PyString::new(py, &p.display().to_string()).into_any();
        match e.root() {
            Error::Io { path: p, cause, .. } => {
                let class = match cause.kind() {
                    std::io::ErrorKind::NotFound => &c.file_not_found,
                    _ => &c.os,
                };
                raise(py, class, message, &[("path", path(p))])
            }
            Error::Parameter { field, .. } => keyword_error(py, field, &[field], message),
            Error::Parameters { fields, .. } => match fields.first() {
                Some(first) => keyword_error(py, first, fields, message),
                None => SubmergeError::new_err(message),
            },
            Error::Internal(_) => raise(py, &c.internal, message, &[]),
            Error::File { path: p, .. } | Error::Line { path: p, .. } => {
                let err = SubmergeError::new_err(message);
                let value = err.value(py);
                let _ = value.setattr("path", path(p));
                if let Error::Line { line, .. } = e.root() {
                    let _ = value.setattr("line", *line);
                }
                err
            }
            _ => SubmergeError::new_err(message),
        }
    })
}

/// A `SubmergeParameterError` naming `keyword` (and `keywords`).
fn keyword_error(py: Python<'_>, keyword: &str, keywords: &[&str], message: String) -> PyErr {
    let Ok(c) = classes(py) else {
        return SubmergeError::new_err(message);
    };
    let attributes = (|| -> PyResult<Vec<(&str, Bound<'_, PyAny>)>> {
        Ok(vec![
            ("keyword", keyword.into_pyobject(py)?.into_any()),
            ("keywords", PyTuple::new(py, keywords)?.into_any()),
        ])
    })()
    .unwrap_or_default();
    raise(py, &c.parameter, message, &attributes)
}

/// A `SubmergeError` with this message.
pub fn invalid(message: impl Into<String>) -> PyErr {
    SubmergeError::new_err(message.into())
}

/// A `SubmergeParameterError` about `keyword`: the message reads `` `keyword`: message ``.
pub fn keyword(keyword: &str, message: impl std::fmt::Display) -> PyErr {
    Python::attach(|py| keyword_error(py, keyword, &[keyword], format!("`{keyword}`: {message}")))
}

/// A bug, as a `SubmergeInternalError`.
pub fn internal(message: impl Into<String>) -> PyErr {
    Python::attach(|py| match classes(py) {
        Ok(c) => raise(py, &c.internal, message.into(), &[]),
        Err(_) => SubmergeError::new_err(message.into()),
    })
}

/// Parses a keyword's text value (`metric="cosine"`), naming the keyword on failure.
pub fn parse<T>(name: &str, value: &str) -> PyResult<T>
where
    T: std::str::FromStr,
    T::Err: std::fmt::Display,
{
    value.parse().map_err(|e| keyword(name, e))
}
