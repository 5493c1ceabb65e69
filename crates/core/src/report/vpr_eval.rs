//! The figure of `vpr-eval`: every method's precision-recall curve (the paper's Fig. 2).

use std::path::Path;

use super::plot::curves::{PrLine, pr_figure};
use super::write_atomic;
use crate::error::{Error, Result};
use crate::vpr_eval::{VprEvalReport, thin};

/// Fails unless `path` names a `.png` or `.svg` file (checked before any work is done).
pub fn check_plot_path(path: &Path) -> Result<()> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("png" | "svg") => Ok(()),
        _ => Err(Error::Invalid(format!(
            "`plot` {}: expected a .png or .svg file name",
            path.display()
        ))),
    }
}

impl VprEvalReport {
    /// Draws the precision-recall curves into `path`, an SVG or PNG by its extension.
    pub fn write_plot(&self, path: &Path) -> Result<()> {
        check_plot_path(path)?;
        let methods: Vec<PrLine> = self
            .methods
            .iter()
            .map(|(n, r)| (n.clone(), r.auc, thin(&r.curve)))
            .collect();
        let title = format!("precision-recall ({} mode)", self.options.mode);
        let fig = pr_figure(&title, &methods)?;
        match path.extension().and_then(|e| e.to_str()) {
            Some("svg") => write_atomic(path, fig.svg.as_bytes()),
            _ => write_atomic(path, &fig.png),
        }
    }
}
