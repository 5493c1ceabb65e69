//! The command line: parse the flags, run the command, print one clear line on error.

// Flag docs are the `--help` text, where `joined_<k>.tum` is plain text, not HTML.
#![allow(rustdoc::invalid_html_tags)]

pub mod args;
mod bench;
mod describe;
mod evaluate;
mod join;
mod merge;
mod progress;
mod report;
mod simulate;
pub mod timings;
mod vpr_eval;

use clap::{CommandFactory, FromArgMatches};

use args::{Cli, Command};

/// The names of the subcommands matched, outermost first.
fn subcommand_path(mut m: &clap::ArgMatches) -> Vec<String> {
    let mut path = Vec::new();
    while let Some((name, sub)) = m.subcommand() {
        path.push(name.to_string());
        m = sub;
    }
    path
}

/// Runs the command line and turns errors into one line on stderr and exit status 1.
pub fn main() -> std::process::ExitCode {
    let parsed = Cli::command()
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m).map(|cli| (cli, subcommand_path(&m))));
    let (cli, flags) = match parsed {
        Ok((cli, path)) => (cli, args::Flags::of(&path)),
        // A flag's value that does not parse is bad input like any other: one line, status 1.
        Err(e) if e.kind() == clap::error::ErrorKind::ValueValidation => {
            let text = e.to_string();
            let line = text
                .lines()
                .next()
                .unwrap_or_default()
                .trim_start_matches("error: ");
            // The subcommand is not known yet: the global flags name parameters.
            eprintln!("error: {}", args::Flags::of(&[]).text(line));
            return std::process::ExitCode::FAILURE;
        }
        Err(e) => e.exit(),
    };
    progress::set_quiet(cli.quiet);
    if let Some(n) = cli.threads {
        // Only fails when a pool already exists, which cannot happen this early.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
    let result = match &cli.command {
        Command::Evaluate(a) => evaluate::run(a, &flags),
        Command::Simulate(a) => simulate::run(a),
        Command::Report(a) => report::run(a, &flags),
        Command::Demo(a) => report::demo(a),
        Command::VprEval(a) => vpr_eval::run(a, &flags),
        Command::Join(a) => join::run(a, &flags),
        Command::Vocabulary(a) => describe::vocabulary(a),
        Command::Describe(a) => describe::describe(a),
        Command::Merge(a) => merge::run(a, &flags),
        Command::Bench(a) => bench::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", flags.error(&e));
            std::process::ExitCode::FAILURE
        }
    }
}
