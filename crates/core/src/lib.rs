//! # submerge-core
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
//! - [`geometry`]: poses, Sim(3) and Umeyama, plane projections, the "same place" search;
//! - [`submaps`]: frames grouped by submap, with weights and time intervals;
//! - [`distances`]: the submap distance matrices `S_time` and `S_vpr`;
//! - [`ground_truth`]: timestamp association and the ground-truth adjacency `A_gt`;
//! - [`rules`]: the `time`, `vpr` and combined rules and the activation threshold of each edge;
//! - [`sweep`]: reachability by union-find, weighted coverage and precision, the curve, AUC;
//! - [`run`]: a run loaded for the pipeline (from files, or built in memory);
//! - [`shards`]: a command's heavy stage cut into shards; [`partials`]: their partial
//!   result files and the merge into one process's result;
//! - [`evaluate`]: the whole pipeline for a run and a set of descriptors;
//! - [`join`]: joining submaps: the spanning forest, Sim(3) transforms, the ATE of a joined map;
//! - [`vpr_eval`]: frame-level precision-recall of VPR descriptors (the VPR tutorial's metrics);
//! - [`simulate`] (feature `simulate`): simulated multimap runs;
//! - [`bench`](mod@bench) (feature `simulate`): generated inputs of any size, for `submerge bench`;
//! - [`error`]: the one error type: parameters named by their field, a context chain.
//!
//! Every command of the `submerge` tool is one call here: [`evaluate::evaluate_files`],
//! [`join::join_files`], [`vpr_eval::vpr_eval_files`]; the documents, figures and HTML
//! report are the crate `submerge-report`, over this one.
//!
//! # Example
//!
//! Six frames in three submaps, the first and the last at the same place; how the time
//! rule joins them:
//!
//! ```
//! use submerge_core::evaluate::{EvaluateOptions, evaluate_run};
//! use submerge_core::geometry::Pose;
//! use submerge_core::progress::NoProgress;
//! use submerge_core::rules::Rule;
//! use submerge_core::run::LoadedRun;
//! use submerge_core::timestamp::Nanos;
//!
//! let at = |x: f64| {
//!     let mut p = Pose::identity();
//!     p.translation.x = x;
//!     p
//! };
//! let gt = vec![at(0.0), at(1.0), at(100.0), at(101.0), at(0.5), at(1.5)];
//! let times = (0..6).map(Nanos::from_seconds).collect();
//! let run = LoadedRun::new(times, vec![7, 7, 8, 8, 9, 9], gt.clone()).with_gt(gt);
//! let mut options = EvaluateOptions::default();
//! options.rules = vec![Rule::Time];
//! let evaluation = evaluate_run(&run, &options, &NoProgress)?;
//! assert_eq!(evaluation.submaps.ids, vec![7, 8, 9]);
//! // Submaps 7 and 9 show the same place; 8 is 100 m away.
//! assert!(evaluation.a_gt[[0, 2]] && !evaluation.a_gt[[0, 1]]);
//! // Joining by time first joins 7 with 8 and 8 with 9 (gaps of 1 s), which is wrong
//! // for 8: at full coverage, precision is below 1.
//! let last = evaluation.results[0].curve.points.last().unwrap();
//! assert_eq!(last.coverage, 1.0);
//! assert!(last.precision < 1.0);
//! # Ok::<(), submerge_core::Error>(())
//! ```

#![warn(missing_docs)]

#[doc(hidden)]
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
#[doc(hidden)]
pub mod kernels;
pub mod partials;
pub mod progress;
pub mod rules;
pub mod run;
#[doc(hidden)]
pub mod scratch;
pub mod shards;
#[cfg(feature = "simulate")]
pub mod simulate;
pub mod submaps;
pub mod sweep;
pub mod timestamp;
pub mod vpr_eval;

pub use error::{Error, Result};
