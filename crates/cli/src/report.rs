//! `submerge report` and `submerge demo`.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use submerge_core::error::plural;
use submerge_report::build::{
    EvaluatedReport, ReportOptions, evaluate_report, report_files, report_request,
};
use submerge_report::plot::Dpi;
use submerge_report::prelude::*;

use super::evaluate::write_shard;
use submerge_core::simulate::write::write_dataset;
use submerge_core::simulate::{SimulationConfig, simulate_campus};
use submerge_report::demo::{DEMO_RULE, DEMO_SESSION, demo_join};
use submerge_report::experiments::read_experiments;

use super::args::{DemoArgs, Flags, ReportArgs};
use super::progress::Bar;

/// Builds the report of `config` into `out` and prints its tables; returns the number of
/// files written.
fn report(config: &Path, out: &Path, options: &ReportOptions<'_>, flags: &Flags) -> Result<usize> {
    let bar = Bar::new();
    let output = report_files(config, out, options, &bar)?;
    bar.print_warnings(flags);
    print!("{}", output.summary.markdown());
    Ok(output.files.len())
}

/// Runs `report`.
pub fn run(a: &ReportArgs, flags: &Flags) -> Result<()> {
    if let (Some(shard), Some(partial)) = (a.shard.shard, &a.shard.partial) {
        let request = report_request(&a.config, &a.title)?;
        let bar = Bar::new();
        return write_shard(request, shard, partial, &bar, flags, (None, Instant::now()));
    }
    let mut options = ReportOptions::new(&a.title);
    options.dpi = a.figures.dpi;
    let files = report(&a.config, &a.out, &options, flags)?;
    wrote(files, &a.out);
    Ok(())
}

/// Writes a report evaluated already (by `merge`) into `out` and prints its tables.
pub fn write_evaluated(
    report: &EvaluatedReport,
    title: &str,
    out: &Path,
    dpi: Dpi,
    bar: &Bar,
) -> Result<()> {
    let mut options = ReportOptions::new(title);
    options.dpi = dpi;
    let output = report.write(out, &options, bar)?;
    print!("{}", output.summary.markdown());
    wrote(output.files.len(), out);
    Ok(())
}

fn wrote(files: usize, out: &Path) {
    println!(
        "\nwrote {files} files into {}; open {}",
        out.display(),
        out.join("report.html").display()
    );
}

/// The files under `dir`, counted through its subfolders.
fn count_files(dir: &Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |entries| {
        entries
            .flatten()
            .map(|e| match e.file_type() {
                Ok(t) if t.is_dir() => count_files(&e.path()),
                Ok(_) => 1,
                Err(_) => 0,
            })
            .sum()
    })
}

/// Runs `demo`: simulate the built-in campus sessions, join the first, then report on them
/// all, the join included.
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
    let bar = Bar::new();
    let experiments = read_experiments(&data.join("experiments.toml"))?;
    let evaluated = evaluate_report(&experiments, &bar)?;
    let metric = evaluated.options().metric;
    let join = demo_join(&data, &evaluated.summary, metric, &bar)?;
    let mut options = ReportOptions::new("submerge demo: joining submaps of a simulated campus");
    options.dpi = a.figures.dpi;
    options.join = join.as_ref().map(|(report, _)| report);
    options.note = Some(
        "All data on this page are SIMULATED by submerge: a robot driving a generated campus \
         road network in several sessions, tracking losses drawn from a model, and three \
         made-up VPR methods (sim-strong, sim-medium, sim-weak) drawn from a place-appearance \
         model. The numbers show what submerge computes, not how real methods perform.",
    );
    let output = evaluated.write(&a.out, &options, &bar)?;
    // `demo` has no flags of the library's parameters: they are experiments.toml keys.
    bar.print_warnings(&Flags::default());
    print!("{}", output.summary.markdown());
    let data_files = count_files(&data);
    println!(
        "\nwrote {} files into {} ({data_files} of them the simulated data in {}); open {}",
        output.files.len() + data_files,
        a.out.display(),
        data.display(),
        a.out.join("report.html").display()
    );
    let (rule, descriptor) = DEMO_RULE;
    match &join {
        Some((report, _)) => {
            eprintln!(
                "joined {DEMO_SESSION} with {rule} and {descriptor} at the threshold transferred from the other sessions into {}",
                a.out.join("join").display()
            );
            print!("{}", report.summary());
        }
        None => eprintln!(
            "{DEMO_SESSION} is not joined: its threshold is transferred from the other sessions, and there are none (--sessions 2 or more)"
        ),
    }
    eprintln!("done in {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}
