//! Outputs: the `--json` document, one CSV per curve, the table on stdout, the figures
//! ([`plot`] draws them, [`figures`] picks what a report shows), all written atomically (a
//! temporary file in the same folder, then a rename).
//!
//! Without the `report` feature only the text outputs are built (the JSON document, the
//! curve CSVs, the table and the reading of thresholds from a report's summary), which the
//! library's `evaluate` and `join` need.

#[cfg(feature = "report")]
pub mod build;
pub mod csv;
#[cfg(feature = "report")]
pub mod demo;
#[cfg(feature = "report")]
pub mod experiments;
#[cfg(feature = "report")]
pub mod figures;
#[cfg(feature = "report")]
pub mod html;
#[cfg(feature = "report")]
pub mod join;
pub mod json;
#[cfg(feature = "report")]
pub mod plot;
#[cfg(feature = "report")]
pub mod summary;
pub mod table;
pub mod transfer;
#[cfg(feature = "report")]
pub mod vpr_eval;

pub use crate::atomic::{write_atomic, write_atomic_with};
