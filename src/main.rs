//! The `submerge` command. Its flags and front end are the `submerge-cli` crate, the work
//! the `submerge-core` and `submerge-describe` libraries.

fn main() -> std::process::ExitCode {
    submerge_cli::main()
}
