//! Outputs: the `--json` document, one CSV per curve, the table on stdout, all written
//! atomically (a temporary file in the same folder, then a rename).

pub mod atomic;
pub mod csv;
pub mod json;
pub mod table;

pub use atomic::write_atomic;
