//! Frame-level VPR metrics, by the form of `vpr-eval`'s input: similarity matrices
//! (`matrix`), SLAM sequences (`sequence`), database and queries with positions
//! (`benchmark`), and the command line (`cli`).

mod benchmark;
pub(crate) mod benchmark_cli;
mod cli;
mod matrix;
mod sequence;
