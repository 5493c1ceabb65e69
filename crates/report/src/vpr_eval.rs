//! The figure of `vpr-eval`: every method's precision-recall curve (the paper's Fig. 2).

use std::path::Path;

use super::plot::curves::{PrLine, pr_figure};
use super::plot::{Dpi, FORMATS};
use submerge_core::atomic::Outputs;
use submerge_core::error::{Error, Result};
use submerge_core::vpr_eval::{VprEvalReport, thin};

/// The format of the figure file `path` (`svg`, `png` or `pdf`, by its extension); fails
/// for any other name (checked before any work is done).
pub fn check_plot_path(path: &Path) -> Result<&'static str> {
    let ext = path.extension().and_then(|e| e.to_str());
    FORMATS
        .into_iter()
        .find(|f| ext.is_some_and(|e| e.eq_ignore_ascii_case(f)))
        .ok_or_else(|| {
            Error::parameter(
                "plot",
                format!(
                    "{}: expected a .png, .svg or .pdf file name",
                    path.display()
                ),
            )
        })
}

/// The precision-recall figure of `vpr-eval`.
pub trait VprEvalPlot {
    /// Draws the precision-recall curves into `path`, an SVG, PNG (at `dpi`) or PDF by its
    /// extension.
    fn write_plot(&self, path: &Path, dpi: Dpi) -> Result<()>;
    /// [`VprEvalReport::write_plot`] as one of the outputs of a run.
    fn stage_plot(&self, out: &mut Outputs, path: &Path, dpi: Dpi) -> Result<()>;
}

impl VprEvalPlot for VprEvalReport {
    /// Draws the precision-recall curves into `path`, an SVG, PNG (at `dpi`) or PDF by its
    /// extension.
    fn write_plot(&self, path: &Path, dpi: Dpi) -> Result<()> {
        let mut out = Outputs::new();
        self.stage_plot(&mut out, path, dpi)?;
        out.commit()
    }

    /// [`VprEvalReport::write_plot`] as one of the outputs of a run.
    fn stage_plot(&self, out: &mut Outputs, path: &Path, dpi: Dpi) -> Result<()> {
        let format = check_plot_path(path)?;
        let methods: Vec<PrLine> = self
            .methods
            .iter()
            .map(|(n, r)| (n.clone(), r.auc, thin(&r.curve)))
            .collect();
        let title = format!("precision-recall ({} mode)", self.options.mode);
        let fig = pr_figure(&title, &methods)?;
        let bytes = fig.bytes(format, dpi)?;
        out.stage(path, |w| w.write_all(&bytes))
    }
}
