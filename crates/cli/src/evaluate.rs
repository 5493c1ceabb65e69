//! `submerge evaluate`: read the inputs, run the pipeline, write JSON, CSV and the table.

use anyhow::Result;
use submerge_core::evaluate::{EvaluateOptions, default_rules, evaluate_files};
use submerge_core::ground_truth::{AdjacencyParams, AssociationParams};
use submerge_core::report::write_atomic;
use submerge_core::run::RunFiles;

use super::args::{EvaluateArgs, GroundTruthArgs, pairs};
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
pub fn run(a: &EvaluateArgs) -> Result<()> {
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
    let result = evaluate_files(&files, &options, &bar)?;
    bar.print_warnings();
    let writing = std::time::Instant::now();
    let json = result.json();
    if let Some(dir) = &a.out {
        result.write_dir_with(dir, &json)?;
    }
    if let Some(path) = &a.json {
        write_atomic(path, json.as_bytes())?;
    }
    print!("{}", result.table());
    if let Some(path) = &a.compute.timings {
        bar.timed("write outputs", writing.elapsed().as_secs_f64());
        bar.write_timings(path, started, None)?;
    }
    Ok(())
}
