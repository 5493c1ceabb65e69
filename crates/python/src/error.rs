//! `submerge.SubmergeError`, a `ValueError` carrying the command line's one-line message.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

pyo3::create_exception!(
    submerge,
    SubmergeError,
    PyValueError,
    "Bad input or parameters: the message is the command line's one line (the file or array, the line or row, what was expected)."
);

/// The library's error as a `SubmergeError`.
pub fn to_py(e: submerge_core::Error) -> PyErr {
    SubmergeError::new_err(e.to_string())
}

/// A `SubmergeError` with this message.
pub fn invalid(message: impl Into<String>) -> PyErr {
    SubmergeError::new_err(message.into())
}

/// Parses a keyword's text value (`metric="cosine"`), naming the keyword on failure.
pub fn parse<T: std::str::FromStr<Err = String>>(keyword: &str, value: &str) -> PyResult<T> {
    value
        .parse()
        .map_err(|e: String| invalid(format!("`{keyword}`: {e}")))
}
