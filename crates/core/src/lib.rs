//! # submerge
//!
//! How much of a multimap SLAM run could place recognition join, and how much of that
//! joining would be right? `submerge` implements the evaluation of Weißflog, Schubert,
//! Protzel and Neubert, "Towards Revisiting Visual Place Recognition for Joining Submaps in
//! Multimap SLAM" (TAROS 2024).
//!
//! The pipeline, one module per stage:
//! - [`input`]: the multimap trajectory, ground truth, descriptors, image timestamps;
//! - [`timestamp`]: timestamps as integer nanoseconds, read from their decimal text;
//! - [`descriptors`]: descriptor matrices and the metric between them;
//! - [`submaps`]: frames grouped by submap, with weights and time intervals;
//! - [`distances`]: the submap distance matrices `S_time` and `S_vpr`;
//! - [`ground_truth`]: timestamp association and the ground-truth adjacency `A_gt`;
//! - [`rules`]: the `time`, `vpr` and combined rules and the activation threshold of each edge;
//! - [`sweep`]: reachability by union-find, weighted coverage and precision, the curve, AUC;
//! - [`evaluate`]: the whole pipeline for a run and a set of descriptors;
//! - [`join`]: joining submaps: Sim(3) alignment and the ATE of a joined map (in progress);
//! - [`report`]: JSON, CSV and text outputs, written atomically.
//! - [`bench`]: generated inputs of any size and the timings of a run, for `submerge bench`;
//! - [`scratch`]: the buffers each worker thread keeps for the length of a parallel call.

pub mod atomic;
#[cfg(feature = "simulate")]
pub mod bench;
pub mod descriptors;
pub mod distances;
pub mod error;
pub mod evaluate;
pub mod geometry;
pub mod ground_truth;
pub mod input;
pub mod join;
pub mod progress;
#[cfg(feature = "report")]
pub mod report;
pub mod rules;
pub mod run;
pub mod scratch;
#[cfg(feature = "simulate")]
pub mod simulate;
pub mod submaps;
pub mod sweep;
pub mod timestamp;
pub mod vpr_eval;

pub use error::{Error, Result};
