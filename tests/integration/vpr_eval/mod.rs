//! Frame-level VPR metrics, by the form of `vpr-eval`'s input: similarity matrices
//! (`matrix`), SLAM sequences (`sequence`), and the command line (`cli`).

mod cli;
mod matrix;
mod sequence;
