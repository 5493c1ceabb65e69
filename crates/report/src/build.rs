//! A report over the datasets of an `experiments.toml`: every dataset evaluated, the
//! summary tables, the figures and the HTML page, all written into one folder.

use crate::prelude::*;
use std::path::{Path, PathBuf};

use super::experiments::Experiments;
use super::figures::{
    MatricesChoice, curves_figure, matrices_figure, runs_figure, trajectory_figure,
};
use super::html::{JoinSection, Page, page};
use super::plot::{Dpi, FORMATS, Figure};
use super::summary::{Summary, summarize};
use super::write_atomic;
use submerge_core::error::{Error, Result};
use submerge_core::evaluate::{Evaluated, FileEvaluation, evaluate_experiments};
use submerge_core::join::JoinReport;
use submerge_core::partials::Request;
use submerge_core::progress::Progress;
use submerge_core::shards::Plan;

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

/// How a report is written: its title, a note at the top, the PNGs' resolution, and a
/// join to show beside the evaluation.
#[derive(Debug, Clone, Copy)]
pub struct ReportOptions<'a> {
    /// The title of `report.html`.
    pub title: &'a str,
    /// A note shown at the top of the page (e.g. that the data are simulated).
    pub note: Option<&'a str>,
    /// The resolution of the PNG figures.
    pub dpi: Dpi,
    /// A join written into `join/` and shown in its own section.
    pub join: Option<&'a JoinReport>,
}

impl<'a> ReportOptions<'a> {
    /// A report titled `title` at print resolution, with no note and no join.
    pub fn new(title: &'a str) -> Self {
        ReportOptions {
            title,
            note: None,
            dpi: Dpi::default(),
            join: None,
        }
    }
}

/// Reads `experiments.toml` at `config` and builds its report ([`build_report`]): what
/// `submerge report` does.
pub fn report_files(
    config: &Path,
    out: &Path,
    options: &ReportOptions<'_>,
    progress: &dyn Progress,
) -> Result<ReportOutput> {
    let experiments = super::experiments::read_experiments(config)?;
    build_report(&experiments, out, options, progress)
}

/// The figures of the evaluated datasets: curves, trajectory and matrices of each, then the
/// runs over all.
fn draw_figures(
    evaluated: &[Evaluated],
    summary: &Summary,
    choice: &MatricesChoice,
    progress: &dyn Progress,
) -> Result<Vec<Figure>> {
    let mut figures: Vec<Figure> = Vec::new();
    progress.start("figures", evaluated.len() as u64 * 3 + 1);
    for (name, fe) in evaluated {
        figures.push(curves_figure(name, fe, summary)?);
        progress.advance(1);
        figures.push(trajectory_figure(name, fe)?);
        progress.advance(1);
        figures.push(matrices_figure(name, fe, choice)?);
        progress.advance(1);
    }
    let names: Vec<String> = evaluated.iter().map(|(n, _)| n.clone()).collect();
    let fes: Vec<&FileEvaluation> = evaluated.iter().map(|(_, f)| f).collect();
    figures.push(runs_figure(&names, &fes)?);
    progress.advance(1);
    progress.finish();
    Ok(figures)
}

/// The evaluations of a report's datasets and their summary, before anything is written.
#[derive(Debug, Clone)]
pub struct EvaluatedReport {
    /// Each dataset's name and evaluation, in the file's order.
    evaluated: Vec<Evaluated>,
    /// The tables over all datasets.
    pub summary: Summary,
    /// Warnings of the evaluations.
    pub warnings: Vec<String>,
    /// The options every dataset was evaluated with.
    options: submerge_core::evaluate::EvaluateOptions,
    /// The descriptor of the matrices figure, when the file names one.
    matrices: Option<String>,
}

/// The request of a sharded `report`: `config` read now, so that every shard and the
/// merge evaluate what it held (the merge checks that it has not changed since).
pub fn report_request(config: &Path, title: &str) -> Result<Request> {
    let config_digest = submerge_core::partials::fingerprint::digest(config, None)?;
    Ok(Request::Report {
        config: config.to_path_buf(),
        title: title.to_string(),
        experiments: Box::new(super::experiments::read_experiments(config)?),
        config_digest,
    })
}

/// Evaluates every dataset of `experiments` and summarizes them (the first half of
/// [`build_report`]).
pub fn evaluate_report(
    experiments: &Experiments,
    progress: &dyn Progress,
) -> Result<EvaluatedReport> {
    let (evaluated, warnings) = evaluate_experiments(experiments, &mut Plan::Whole, progress)?;
    Ok(EvaluatedReport::new(experiments, evaluated, warnings))
}

/// Evaluates every dataset and writes into `out`: `summary.json`, `summary.md`,
/// `summary.csv`, `results/<dataset>.json` (as `evaluate --json`),
/// `figures/*.svg|png|pdf`, the join's folder `join/` when there is one, and
/// `report.html`.
pub fn build_report(
    experiments: &Experiments,
    out: &Path,
    options: &ReportOptions<'_>,
    progress: &dyn Progress,
) -> Result<ReportOutput> {
    evaluate_report(experiments, progress)?.write(out, options, progress)
}

impl EvaluatedReport {
    /// The report of the evaluations of `experiments`' datasets (whole, or merged from a
    /// sharded run's partials), with the warnings of reading them.
    pub fn new(
        experiments: &Experiments,
        evaluated: Vec<Evaluated>,
        warnings: Vec<String>,
    ) -> Self {
        let refs: Vec<(String, &FileEvaluation)> =
            evaluated.iter().map(|(n, f)| (n.clone(), f)).collect();
        let summary = summarize(&refs, experiments.target_precision);
        EvaluatedReport {
            evaluated,
            summary,
            warnings,
            options: experiments.options.clone(),
            matrices: experiments.matrices.clone(),
        }
    }

    /// The options every dataset was evaluated with.
    pub fn options(&self) -> &submerge_core::evaluate::EvaluateOptions {
        &self.options
    }

    /// Draws the figures and writes the report into `out` (the second half of
    /// [`build_report`]).
    pub fn write(
        &self,
        out: &Path,
        options: &ReportOptions<'_>,
        progress: &dyn Progress,
    ) -> Result<ReportOutput> {
        let (evaluated, summary, warnings) = (&self.evaluated, &self.summary, &self.warnings);
        let choice = MatricesChoice::pick(self.matrices.as_deref(), summary);
        let figures = draw_figures(evaluated, summary, &choice, progress)?;
        let join_figures = options.join.map(|j| j.figures()).transpose()?;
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
        for (name, fe) in evaluated {
            put(
                PathBuf::from("results").join(format!("{name}.json")),
                fe.json().as_bytes(),
            )?;
        }
        for f in &figures {
            for format in FORMATS {
                let rel = PathBuf::from("figures").join(format!("{}.{format}", f.name));
                put(rel, &f.bytes(format, options.dpi)?)?;
            }
        }
        put("summary.json".into(), summary.json().as_bytes())?;
        put("summary.md".into(), summary.markdown().as_bytes())?;
        put("summary.csv".into(), summary.csv().as_bytes())?;
        if let Some(j) = options.join {
            let figures = join_figures.as_deref().unwrap_or_default();
            let written = j.write_dir_with(&out.join("join"), options.dpi, figures)?;
            files.extend(written.into_iter().map(|f| PathBuf::from("join").join(f)));
        }
        let join = options
            .join
            .zip(join_figures.as_deref())
            .map(|(report, figures)| JoinSection { report, figures });
        let html = page(&Page {
            title: options.title,
            note: options.note,
            summary,
            figures: &figures,
            join,
            options: &self.options,
            warnings,
        });
        write_atomic(&out.join("report.html"), html.as_bytes())?;
        files.push("report.html".into());
        Ok(ReportOutput {
            summary: summary.clone(),
            files,
            warnings: warnings.clone(),
        })
    }
}
