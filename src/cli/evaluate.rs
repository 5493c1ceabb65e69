//! `submerge evaluate`: read the inputs, run the pipeline, write JSON, CSV and the table.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use submerge::evaluate::{EvaluateOptions, NamedDescriptors, evaluate_run, prepare};
use submerge::ground_truth::{AdjacencyParams, AssociationParams};
use submerge::input::descriptors::read_descriptor_file;
use submerge::input::frame_times::{read_frame_times, tracked_fraction};
use submerge::input::ground_truth::read_ground_truth;
use submerge::input::trajectory::read_multimap;
use submerge::report::csv::{curve_csv, curve_file_name};
use submerge::report::json::EvaluationJson;
use submerge::report::table::{RunSummary, auc_table};
use submerge::report::write_atomic;
use submerge::rules::Rule;

use super::args::EvaluateArgs;
use super::progress::Bar;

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

/// Runs `evaluate`.
pub fn run(a: &EvaluateArgs) -> Result<()> {
    let mut rules = Rule::parse_list(&a.rules).map_err(anyhow::Error::msg)?;
    check_positive("--eps-dist", a.eps_dist)?;
    check_positive("--eps-rot", a.eps_rot)?;
    if !(a.t_max_diff >= 0.0 && a.gt_max_gap >= 0.0) {
        bail!("--t-max-diff and --gt-max-gap: expected non-negative numbers of seconds");
    }
    let named: Vec<(String, PathBuf)> = a
        .descriptors
        .iter()
        .map(|s| parse_named(s))
        .collect::<Result<_>>()?;
    for (k, (name, _)) in named.iter().enumerate() {
        if named[..k].iter().any(|(n, _)| n == name) {
            bail!("--descriptors: the name {name:?} is given twice");
        }
    }
    if named.is_empty() {
        if a.rules != "time,vpr,comb1,comb2" && rules.iter().any(Rule::uses_descriptors) {
            bail!("the rules vpr and comb need descriptors: give --descriptors NAME=PATH");
        }
        rules.retain(|r| !r.uses_descriptors());
    }
    let options = EvaluateOptions {
        rules,
        metric: a.metric,
        adjacency: AdjacencyParams {
            eps_dist: a.eps_dist,
            eps_rot_deg: a.eps_rot,
        },
        association: AssociationParams {
            max_gap: a.gt_max_gap,
            max_diff: a.t_max_diff,
        },
    };
    let trajectory = read_multimap(&a.slam, a.slam_time_unit)?;
    let (gt, _format) = read_ground_truth(&a.gt, a.gt_format, a.gt_times.as_deref())?;
    if gt.skipped_rows > 0 {
        eprintln!(
            "warning: {}: {} rows without a pose (NaN) were skipped",
            a.gt.display(),
            gt.skipped_rows
        );
    }
    if let Some(first) = gt.duplicate_rows.first() {
        eprintln!(
            "warning: {}: {} rows repeat an earlier timestamp and were skipped (the first at line {first})",
            a.gt.display(),
            gt.duplicate_rows.len()
        );
    }
    let files = named
        .iter()
        .map(|(_, p)| read_descriptor_file(p))
        .collect::<submerge::Result<Vec<_>>>()?;
    let file_refs: Vec<_> = files.iter().collect();
    let prepared = prepare(
        &trajectory,
        &gt,
        &a.gt.display().to_string(),
        &file_refs,
        &options.association,
    )?;
    if prepared.frames_without_gt > 0 {
        eprintln!(
            "warning: {} of {} frames have no ground truth within {} s and are left out",
            prepared.frames_without_gt, prepared.frames_total, a.t_max_diff
        );
    }
    let tracked = match &a.frame_times {
        Some(p) => Some(tracked_fraction(
            &read_frame_times(p)?,
            &trajectory.timestamps(),
        )),
        None => None,
    };
    let descriptors: Vec<NamedDescriptors<'_>> = named
        .iter()
        .zip(&files)
        .zip(&prepared.rows)
        .map(|(((name, _), file), rows)| NamedDescriptors {
            name: name.clone(),
            matrix: &file.matrix,
            rows: rows.clone(),
        })
        .collect();
    let bar = Bar::new(a.quiet);
    let evaluation = evaluate_run(&prepared.run, &descriptors, &options, &bar)?;
    let doc = EvaluationJson::new(
        &evaluation,
        &options,
        prepared.frames_total,
        prepared.frames_without_gt,
        tracked,
    );
    let text = doc.to_text();
    if let Some(dir) = &a.out {
        write_out_dir(dir, &text, &evaluation)?;
    }
    if let Some(path) = &a.json {
        write_atomic(path, text.as_bytes())?;
    }
    let summary = RunSummary {
        frames_total: prepared.frames_total,
        frames_without_gt: prepared.frames_without_gt,
        tracked_fraction: tracked,
    };
    print!("{}", auc_table(&evaluation, &summary));
    Ok(())
}

fn write_out_dir(
    dir: &Path,
    json: &str,
    evaluation: &submerge::evaluate::Evaluation,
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
