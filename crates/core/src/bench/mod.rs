//! Benchmarks' inputs: generated runs and descriptors of any size ([`inputs`]), for
//! `submerge bench`.

pub mod inputs;

pub use inputs::{BenchFiles, BenchSize, write_bench_inputs};
