//! `submerge evaluate`: read the inputs, run the pipeline, write JSON, CSV and the table.

use anyhow::Result;
use std::path::Path;

use submerge_core::evaluate::{EvaluateOptions, FileEvaluation, default_rules, evaluate_files};
use submerge_core::ground_truth::{AdjacencyParams, AssociationParams};
use submerge_core::partials::{Request, run_shard};
use submerge_core::run::RunFiles;
use submerge_core::shards::Shard;
use submerge_report::prelude::*;
use submerge_report::write_atomic;

use super::args::{EvaluateArgs, Flags, GroundTruthArgs, pairs};
use super::progress::Bar;
use submerge_core::progress::Progress;

/// The ground-truth flags as the library's parameters (checked by the library).
pub fn ground_truth_params(g: &GroundTruthArgs) -> (AdjacencyParams, AssociationParams) {
    (
        AdjacencyParams::new(g.eps_dist, g.eps_rot),
        AssociationParams::new(g.gt_max_gap, g.t_max_diff),
    )
}

/// Runs `evaluate`.
pub fn run(a: &EvaluateArgs, flags: &Flags) -> Result<()> {
    let mut options = EvaluateOptions::default();
    options.rules = match &a.rules {
        Some(r) => r.0.clone(),
        None => default_rules(!a.descriptors.is_empty()),
    };
    (options.adjacency, options.association) = ground_truth_params(&a.ground_truth);
    options.metric = a.metric;
    options.screening = a.compute.screening;
    let mut files = RunFiles::new(&a.slam, Some(a.gt.clone()));
    files.slam_time_unit = a.slam_time_unit;
    files.gt_format = a.ground_truth.gt_format;
    files.gt_times = a.ground_truth.gt_times.clone();
    files.frame_times = a.frame_times.clone();
    files.slam_merges = a.slam_merges.clone();
    files.slam_log = a.slam_log.clone();
    files.descriptors = pairs(&a.descriptors);
    let started = std::time::Instant::now();
    let bar = Bar::new();
    if let (Some(shard), Some(partial)) = (a.shard.shard, &a.shard.partial) {
        if a.json.is_some() || a.out.is_some() {
            anyhow::bail!(
                "--json, --out: a shard writes only its --partial; give them to `submerge merge`"
            );
        }
        let request = Request::Evaluate { files, options };
        return write_shard(
            request,
            shard,
            partial,
            &bar,
            flags,
            (a.compute.timings.as_deref(), started),
        );
    }
    let result = evaluate_files(&files, &options, &bar)?;
    bar.print_warnings(flags);
    let writing = std::time::Instant::now();
    write_evaluation(&result, a.json.as_deref(), a.out.as_deref())?;
    if let Some(path) = &a.compute.timings {
        bar.timed("write outputs", writing.elapsed().as_secs_f64());
        bar.write_timings(path, started, None)?;
    }
    Ok(())
}

/// Writes an evaluation's JSON, folder and table (as `evaluate` and `merge` write them).
pub fn write_evaluation(
    result: &FileEvaluation,
    json: Option<&Path>,
    out: Option<&Path>,
) -> Result<()> {
    let document = result.json();
    if let Some(dir) = out {
        result.write_dir_with(dir, &document)?;
    }
    if let Some(path) = json {
        write_atomic(path, document.as_bytes())?;
    }
    print!("{}", result.table());
    Ok(())
}

/// Runs shard `shard` of `request` and writes its partial to `partial` (and the timings).
pub fn write_shard(
    request: Request,
    shard: Shard,
    partial: &Path,
    bar: &Bar,
    flags: &Flags,
    (timings, started): (Option<&Path>, std::time::Instant),
) -> Result<()> {
    let p = run_shard(request, shard, bar)?;
    bar.print_warnings(flags);
    p.write(partial)?;
    if !super::progress::is_quiet() {
        let (path, count) = (partial.display(), shard.count);
        eprintln!("shard {shard} written to {path} (merge all {count} with `submerge merge`)");
    }
    if let Some(path) = timings {
        bar.write_timings(path, started, None)?;
    }
    Ok(())
}
