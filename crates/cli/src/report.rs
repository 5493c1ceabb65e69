//! `submerge report` and `submerge demo`.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use submerge_core::error::plural;
use submerge_core::report::build::build_report;
use submerge_core::report::experiments::read_experiments;
use submerge_core::simulate::write::write_dataset;
use submerge_core::simulate::{SimulationConfig, simulate_campus};

use submerge_core::evaluate::{EvaluateOptions, RunFiles, evaluate_files};
use submerge_core::join::RelativePose;
use submerge_core::rules::Rule;

use super::args::{DemoArgs, GroundTruthArgs, JoinArgs, ReportArgs};
use super::progress::Bar;

fn report(config: &Path, out: &Path, title: &str, note: Option<&str>, quiet: bool) -> Result<()> {
    let experiments = read_experiments(config)?;
    let bar = Bar::new(quiet);
    let output = build_report(&experiments, out, title, note, &bar)?;
    for w in &output.warnings {
        eprintln!("warning: {w}");
    }
    print!("{}", output.summary.markdown());
    println!(
        "\nwrote {} files into {}; open {}",
        output.files.len(),
        out.display(),
        out.join("report.html").display()
    );
    Ok(())
}

/// Runs `report`.
pub fn run(a: &ReportArgs) -> Result<()> {
    report(&a.config, &a.out, &a.title, None, a.quiet)
}

/// Runs `demo`: simulate the built-in campus sessions, then report on them.
pub fn demo(a: &DemoArgs) -> Result<()> {
    let start = Instant::now();
    let data = a.out.join("data");
    eprintln!(
        "simulating {} sessions of a robot on a campus (simulated data, not a real recording) ...",
        a.sessions
    );
    let sessions = simulate_campus(&SimulationConfig {
        sessions: a.sessions.max(1),
        seed: a.seed,
        ..SimulationConfig::default()
    });
    let truths = write_dataset(&data, &sessions)?;
    for t in &truths {
        eprintln!(
            "  {}: {}, {:.1}% tracked, {}",
            t.name,
            plural(t.images, "image"),
            100.0 * t.tracked_fraction,
            plural(t.submaps, "submap")
        );
    }
    eprintln!("evaluating time, vpr, comb1 and comb2 with three simulated VPR methods ...");
    report(
        &data.join("experiments.toml"),
        &a.out,
        "submerge demo: joining submaps of a simulated campus",
        Some(
            "All data on this page are SIMULATED by submerge: a robot driving a generated campus \
             road network in several sessions, tracking losses drawn from a model, and three \
             made-up VPR methods (sim-strong, sim-medium, sim-weak) drawn from a place-appearance \
             model. The numbers show what submerge computes, not how real methods perform.",
        ),
        a.quiet,
    )?;
    demo_join(&data, &a.out.join("join"), a.quiet)?;
    eprintln!("done in {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// Joins the first session with comb1 and `sim-strong` at the largest threshold whose
/// precision is still 1 (read off its curve), into `out`.
fn demo_join(data: &Path, out: &Path, quiet: bool) -> Result<()> {
    let session = data.join("session-1");
    let descriptors = session.join("descriptors/sim-strong.npy");
    let rule = Rule::parse_list("comb1").map_err(anyhow::Error::msg)?[0];
    let files = RunFiles {
        slam: session.join("slam.txt"),
        gt: session.join("gt.txt"),
        descriptors: vec![("sim-strong".into(), descriptors.clone())],
        ..RunFiles::default()
    };
    let options = EvaluateOptions {
        rules: vec![rule],
        ..EvaluateOptions::default()
    };
    let evaluation = evaluate_files(&files, &options, &submerge_core::progress::NoProgress)?;
    let curve = &evaluation.evaluation.results[0].curve;
    let Some(tau) = curve
        .points
        .iter()
        .rev()
        .find(|p| p.precision == 1.0 && p.threshold.is_finite())
        .map(|p| p.threshold.next_up())
    else {
        return Ok(());
    };
    eprintln!(
        "joining session-1 with comb1 and sim-strong at threshold {tau:.4} (the largest with precision 1) ..."
    );
    let args = JoinArgs {
        slam: files.slam,
        slam_time_unit: None,
        gt: Some(files.gt),
        ground_truth: GroundTruthArgs {
            gt_format: None,
            gt_times: None,
            eps_dist: options.adjacency.eps_dist,
            eps_rot: options.adjacency.eps_rot_deg,
            t_max_diff: options.association.max_diff,
            gt_max_gap: options.association.max_gap,
        },
        descriptors: Some(format!("sim-strong={}", descriptors.display())),
        rule: "comb1".into(),
        threshold: tau,
        relative_pose: RelativePose::SamePlace,
        metric: Default::default(),
        tradeoff_points: 24,
        out: out.to_path_buf(),
        json: None,
        timings: None,
        quiet,
    };
    super::join::run(&args)
}
