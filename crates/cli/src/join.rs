//! `submerge join`: flags into one [`join_files`] call, its report into files and a summary.

use anyhow::Result;
use submerge_core::join::{JoinAt, JoinOptions, Threshold, join_files};
use submerge_core::run::RunFiles;
use submerge_report::prelude::*;
use submerge_report::write_atomic;

use super::args::NamedPath;
use super::args::{Flags, JoinArgs};
use super::evaluate::ground_truth_params;
use super::progress::Bar;
use submerge_core::progress::Progress;

/// Runs `join`.
pub fn run(a: &JoinArgs, flags: &Flags) -> Result<()> {
    let mut options = JoinOptions::new(a.rule);
    let (adjacency, association) = ground_truth_params(&a.ground_truth);
    options.metric = a.metric;
    options.relative_pose = a.relative_pose;
    options.screening = a.compute.screening;
    options.adjacency = adjacency;
    let mut files = RunFiles::new(&a.slam, a.gt.clone());
    files.slam_time_unit = a.slam_time_unit;
    files.gt_format = a.ground_truth.gt_format;
    files.gt_times = a.ground_truth.gt_times.clone();
    files.descriptors = a.descriptors.iter().map(NamedPath::pair).collect();
    let started = std::time::Instant::now();
    let bar = Bar::new();
    let threshold = match (&a.threshold_from, a.threshold) {
        (Some(summary), _) => Threshold::FromSummary {
            summary: summary.clone(),
            held_out: a.held_out.clone(),
        },
        (None, _) if a.held_out.is_some() => anyhow::bail!(
            "--held-out names a dataset of --threshold-from SUMMARY.json, which is missing"
        ),
        (None, Some(t)) => Threshold::Below(t),
        (None, None) => anyhow::bail!("expected --threshold TAU or --threshold-from SUMMARY.json"),
    };
    let at = JoinAt::with(threshold, a.tradeoff_points);
    let report = join_files(&files, &options, &association, &at, &bar)?;
    bar.print_warnings(flags);
    let writing = std::time::Instant::now();
    report.write_dir(&a.out, a.figures.dpi)?;
    if let Some(path) = &a.json {
        write_atomic(path, report.json().as_bytes())?;
    }
    print!("{}", report.summary());
    if let Some(path) = &a.compute.timings {
        bar.timed("figures and outputs", writing.elapsed().as_secs_f64());
        bar.write_timings(path, started, None)?;
    }
    Ok(())
}
