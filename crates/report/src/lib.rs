//! # submerge-report
//!
//! What `submerge` shows of the pipeline of [`submerge_core`]: the `--json` documents,
//! one CSV per curve, the tables on stdout, the figures ([`plot`] draws them, [`figures`]
//! picks what a report shows), the HTML report of an `experiments.toml` ([`build`]), and
//! the built-in demo ([`demo`]). Everything is written atomically (a temporary file in the
//! same folder, then a rename). It formats only: every number comes from the core.

#![warn(missing_docs)]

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

pub use join::JoinOutput;
pub use json::EvaluationOutput;
pub use submerge_core::atomic::{write_atomic, write_atomic_with};
pub use vpr_eval::VprEvalPlot;

/// The output traits, for `use submerge_report::prelude::*`.
pub mod prelude {
    pub use crate::{EvaluationOutput, JoinOutput, VprEvalPlot};
}
