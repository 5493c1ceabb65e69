//! Integration tests of submerge, one topic per file (the layout of ripgrep's tests).

mod bench;
mod cli;
mod figures;
mod formats;
mod fuzz;
mod hand_example;
mod hdc;
mod hloc;
mod join;
mod layout;
mod literal;
mod onnx;
mod orb;
mod properties;
mod random_cases;
mod real_data;
mod shards;
mod simulate_report;
mod slam_system;
mod timestamps;
mod transfer;
mod util;
mod vpr_eval;
