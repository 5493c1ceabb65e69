//! `submerge evaluate`: read the inputs, run the pipeline, write JSON, CSV and the table.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use submerge_core::evaluate::{EvaluateOptions, RunFiles, evaluate_files};
use submerge_core::ground_truth::{AdjacencyParams, AssociationParams};
use submerge_core::report::csv::{curve_csv, curve_file_name};
use submerge_core::report::json::EvaluationJson;
use submerge_core::report::table::{RunSummary, auc_table};
use submerge_core::report::write_atomic;
use submerge_core::rules::{DEFAULT_RULES, Rule};

use super::args::{EvaluateArgs, GroundTruthArgs};
use super::progress::Bar;
use submerge_core::progress::Progress;

/// Splits `NAME=PATH` (a bare path is named by its file stem).
pub fn parse_named(spec: &str) -> Result<(String, PathBuf)> {
    match spec.split_once('=') {
        Some((name, path)) if !name.is_empty() && !path.is_empty() => {
            Ok((name.to_string(), PathBuf::from(path)))
        }
        Some(_) => bail!("--descriptors {spec:?}: expected NAME=PATH"),
        None => {
            let path = PathBuf::from(spec);
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| spec.to_string());
            Ok((name, path))
        }
    }
}

fn check_positive(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        bail!("{name}: expected a positive number, found {v}");
    }
    Ok(())
}

/// The checked parameters of the ground-truth flags: the adjacency and the association.
pub fn ground_truth_params(g: &GroundTruthArgs) -> Result<(AdjacencyParams, AssociationParams)> {
    check_positive("--eps-dist", g.eps_dist)?;
    check_positive("--eps-rot", g.eps_rot)?;
    if !(g.t_max_diff >= 0.0 && g.gt_max_gap >= 0.0) {
        bail!("--t-max-diff and --gt-max-gap: expected non-negative numbers of seconds");
    }
    Ok((
        AdjacencyParams {
            eps_dist: g.eps_dist,
            eps_rot_deg: g.eps_rot,
        },
        AssociationParams {
            max_gap: g.gt_max_gap,
            max_diff: g.t_max_diff,
        },
    ))
}

/// Runs `evaluate`.
pub fn run(a: &EvaluateArgs) -> Result<()> {
    let mut rules = match &a.rules {
        Some(r) => Rule::parse_list(r).map_err(anyhow::Error::msg)?,
        None => DEFAULT_RULES.to_vec(),
    };
    let (adjacency, association) = ground_truth_params(&a.ground_truth)?;
    let named: Vec<(String, PathBuf)> = a
        .descriptors
        .iter()
        .map(|s| parse_named(s))
        .collect::<Result<_>>()?;
    if named.is_empty() {
        if a.rules.is_some() && rules.iter().any(Rule::uses_descriptors) {
            bail!("the rules vpr and comb need descriptors: give --descriptors NAME=PATH");
        }
        rules.retain(|r| !r.uses_descriptors());
    }
    let options = EvaluateOptions {
        rules,
        metric: a.metric,
        adjacency,
        association,
        screening: a.screening,
    };
    let files = RunFiles {
        slam: a.slam.clone(),
        slam_time_unit: a.slam_time_unit,
        gt: a.gt.clone(),
        gt_format: a.ground_truth.gt_format,
        gt_times: a.ground_truth.gt_times.clone(),
        descriptors: named,
        frame_times: a.frame_times.clone(),
    };
    let started = std::time::Instant::now();
    let bar = Bar::new(a.quiet);
    let result = evaluate_files(&files, &options, &bar)?;
    let writing = std::time::Instant::now();
    for w in &result.warnings {
        eprintln!("warning: {w}");
    }
    let (evaluation, prepared, tracked) = (
        &result.evaluation,
        &result.prepared,
        result.tracked_fraction,
    );
    let doc = EvaluationJson::new(
        evaluation,
        &options,
        prepared.frames_total,
        prepared.frames_without_gt,
        tracked,
    );
    let text = doc.to_text();
    if let Some(dir) = &a.out {
        write_out_dir(dir, &text, evaluation)?;
    }
    if let Some(path) = &a.json {
        write_atomic(path, text.as_bytes())?;
    }
    let summary = RunSummary {
        frames_total: prepared.frames_total,
        frames_without_gt: prepared.frames_without_gt,
        tracked_fraction: tracked,
    };
    print!("{}", auc_table(evaluation, &summary));
    if let Some(path) = &a.timings {
        bar.timed("write outputs", writing.elapsed().as_secs_f64());
        bar.write_timings(path, started)?;
    }
    Ok(())
}

fn write_out_dir(
    dir: &Path,
    json: &str,
    evaluation: &submerge_core::evaluate::Evaluation,
) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
    write_atomic(&dir.join("results.json"), json.as_bytes())?;
    for r in &evaluation.results {
        let name = curve_file_name(&r.rule.to_string(), r.descriptor.as_deref());
        write_atomic(&dir.join(name), curve_csv(&r.curve).as_bytes())?;
    }
    Ok(())
}
