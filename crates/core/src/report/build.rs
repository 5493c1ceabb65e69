//! A report over the datasets of an `experiments.toml`: every dataset evaluated, the
//! summary tables, the figures and the HTML page, all written into one folder.

use std::path::{Path, PathBuf};

use super::experiments::Experiments;
use super::figures::{curves_figure, matrices_figure, runs_figure, trajectory_figure};
use super::html::page;
use super::plot::Figure;
use super::summary::{Summary, summarize};
use super::write_atomic;
use crate::error::{Error, Result};
use crate::evaluate::{FileEvaluation, evaluate_files};
use crate::progress::{Prefixed, Progress};

/// What a report wrote.
#[derive(Debug, Clone)]
pub struct ReportOutput {
    /// The summary tables.
    pub summary: Summary,
    /// The files written, relative paths in the output folder.
    pub files: Vec<PathBuf>,
    /// Warnings of the evaluations.
    pub warnings: Vec<String>,
}

/// Reads `experiments.toml` at `config` and builds its report ([`build_report`]): what
/// `submerge report` does.
pub fn report_files(
    config: &Path,
    out: &Path,
    title: &str,
    note: Option<&str>,
    progress: &dyn Progress,
) -> Result<ReportOutput> {
    let experiments = super::experiments::read_experiments(config)?;
    build_report(&experiments, out, title, note, progress)
}

/// Evaluates every dataset and writes into `out`: `summary.json`, `summary.md`,
/// `summary.csv`, `results/<dataset>.json` (as `evaluate --json`), `figures/*.svg|png`
/// and `report.html`. `note` is shown at the top of the page.
pub fn build_report(
    experiments: &Experiments,
    out: &Path,
    title: &str,
    note: Option<&str>,
    progress: &dyn Progress,
) -> Result<ReportOutput> {
    let mut evaluated: Vec<(String, FileEvaluation)> = Vec::new();
    let mut warnings = Vec::new();
    for d in &experiments.datasets {
        let named = Prefixed {
            inner: progress,
            prefix: format!("{}: ", d.name),
        };
        let fe = evaluate_files(&d.files, &experiments.options, &named)
            .map_err(|e| e.context(format!("dataset {:?}", d.name)))?;
        warnings.extend(fe.run.warnings.iter().map(|w| format!("{}: {w}", d.name)));
        evaluated.push((d.name.clone(), fe));
    }
    let refs: Vec<(String, &FileEvaluation)> =
        evaluated.iter().map(|(n, f)| (n.clone(), f)).collect();
    let summary = summarize(&refs);
    let mut figures: Vec<Figure> = Vec::new();
    progress.start("figures", evaluated.len() as u64 * 3 + 1);
    for (name, fe) in &evaluated {
        figures.push(curves_figure(name, fe)?);
        progress.advance(1);
        figures.push(trajectory_figure(name, fe)?);
        progress.advance(1);
        figures.push(matrices_figure(name, fe)?);
        progress.advance(1);
    }
    let names: Vec<String> = evaluated.iter().map(|(n, _)| n.clone()).collect();
    let fes: Vec<&FileEvaluation> = evaluated.iter().map(|(_, f)| f).collect();
    figures.push(runs_figure(&names, &fes)?);
    progress.advance(1);
    progress.finish();

    for sub in ["results", "figures"] {
        std::fs::create_dir_all(out.join(sub))
            .map_err(|e| Error::io(&out.join(sub), "create the folder", e))?;
    }
    let mut files = Vec::new();
    let mut put = |rel: PathBuf, bytes: &[u8]| -> Result<()> {
        write_atomic(&out.join(&rel), bytes)?;
        files.push(rel);
        Ok(())
    };
    for (name, fe) in &evaluated {
        put(
            PathBuf::from("results").join(format!("{name}.json")),
            fe.json().as_bytes(),
        )?;
    }
    for f in &figures {
        put(
            PathBuf::from("figures").join(format!("{}.svg", f.name)),
            f.svg.as_bytes(),
        )?;
        put(
            PathBuf::from("figures").join(format!("{}.png", f.name)),
            &f.png,
        )?;
    }
    put("summary.json".into(), summary.json().as_bytes())?;
    put("summary.md".into(), summary.markdown().as_bytes())?;
    put("summary.csv".into(), summary.csv().as_bytes())?;
    let html = page(
        title,
        note,
        &summary,
        &figures,
        &experiments.options,
        &warnings,
    );
    put("report.html".into(), html.as_bytes())?;
    Ok(ReportOutput {
        summary,
        files,
        warnings,
    })
}
