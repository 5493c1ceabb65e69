//! One run split over processes or machines (Slurm job arrays, Dask, Ray, submitit): the
//! heavy stage of a command cut into [`Shard`](crate::shards::Shard)s whose exact partial results are written to
//! files ([`partial`]) and merged into the document that one process writes, byte for byte.
//!
//! - `vpr-eval`, the benchmark form (database and queries with positions): a shard is a
//!   range of database rows; its partial holds each query's rankings, the count of its
//!   database images before its best positive, and the false pairs binned against the true
//!   pairs' similarities (every shard computes those from the positions; shard 0's partial
//!   carries them, so the merge reads no descriptors);
//! - `vpr-eval`, database and queries with a ground-truth matrix: a shard is a range of
//!   database rows; its partial holds their rows of the similarity matrix;
//! - `vpr-eval`, a sequence against itself: a shard is a range of the tile pairs of the
//!   upper triangle; its partial holds the false pairs binned against the true pairs'
//!   similarities and each frame's best matches;
//! - `evaluate`: a shard is a range of the tasks of `S_vpr`'s screening (bands of tiles of
//!   frame pairs); its partial holds, for each submap pair it touched, the smallest exact
//!   distance and its frame pair;
//! - `report`: a shard is a set of datasets, each with its `S_vpr` partials.
//!
//! The merge hashes the inputs again (they must not have changed), reads the cheap ones, takes
//! the merged heavy stage in place of its own, and writes what the unsharded command
//! writes. Merging is exact: rankings and minima keep the one-process tie-breaks, counts
//! are sums, so the order and the number of shards change nothing.

#[doc(hidden)]
pub mod fingerprint;
pub mod partial;
pub mod run;

pub use partial::{Body, Fingerprint, Partial, Request};
pub use run::{Merged, merge, run_shard};
