//! The `submerge` command: flags in `cli::args`, one file per command in `cli`, all the work
//! in the library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
