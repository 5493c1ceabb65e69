//! Outputs: the `--json` document, one CSV per curve, the table on stdout, the figures
//! ([`plot`] draws them, [`figures`] picks what a report shows), all written atomically (a
//! temporary file in the same folder, then a rename).

pub mod build;
pub mod csv;
pub mod demo;
pub mod experiments;
pub mod figures;
pub mod html;
pub mod join;
pub mod json;
pub mod plot;
pub mod summary;
pub mod table;
pub mod transfer;
pub mod vpr_eval;

pub use crate::atomic::{write_atomic, write_atomic_with};
