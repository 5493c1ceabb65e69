//! `submerge report` and `submerge demo`.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use submerge_core::error::plural;
use submerge_core::report::build::report_files;
use submerge_core::simulate::write::write_dataset;
use submerge_core::simulate::{SimulationConfig, simulate_campus};

use super::args::{DemoArgs, ReportArgs};
use super::progress::Bar;

fn report(config: &Path, out: &Path, title: &str, note: Option<&str>) -> Result<()> {
    let bar = Bar::new();
    let output = report_files(config, out, title, note, &bar)?;
    bar.print_warnings();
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
    report(&a.config, &a.out, &a.title, None)
}

/// Runs `demo`: simulate the built-in campus sessions, then report on them.
pub fn demo(a: &DemoArgs) -> Result<()> {
    let start = Instant::now();
    let data = a.out.join("data");
    eprintln!(
        "simulating {} sessions of a robot on a campus (simulated data, not a real recording) ...",
        a.sessions
    );
    let mut config = SimulationConfig::default();
    config.sessions = a.sessions.max(1);
    config.seed = a.seed;
    let sessions = simulate_campus(&config);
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
    )?;
    demo_join(&data, &a.out.join("join"))?;
    eprintln!("done in {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// Joins the first session with comb1 and `sim-strong` at the largest threshold whose
/// precision is still 1, into `out`.
fn demo_join(data: &Path, out: &Path) -> Result<()> {
    let bar = Bar::new();
    let Some(report) = submerge_core::report::demo::demo_join(data, &bar)? else {
        return Ok(());
    };
    eprintln!(
        "joined session-1 with comb1 and sim-strong at threshold {:.4} (the largest with precision 1)",
        report.joining.threshold
    );
    bar.print_warnings();
    report.write_dir(out)?;
    print!("{}", report.summary());
    Ok(())
}
