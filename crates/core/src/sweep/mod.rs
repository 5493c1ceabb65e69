//! Reachability, weighted coverage and precision, and the precision-coverage curve of a rule
//! over all its thresholds.
//!
//! - Reachability `R = nonzero(A^n)` is the transitive closure of `A`: two submaps reach each
//!   other when they lie in one connected component of the graph of `A`.
//! - With `W = w w^T` and the main diagonal left out of every sum,
//!   coverage `c = sum(R . W) / sum(W)` and precision `p = sum(R . R_gt . W) / sum(R . W)`.
//! - The curve has one point per distinct activation value, ascending, for the state just
//!   above that value, and a first point for the state below all values (the edges that
//!   are always present) when its coverage is > 0. The sweep adds edges in order to a
//!   union-find whose components carry the weight of each ground-truth class they hold.
//! - Beyond the paper: the coverage at a least precision (C@100P) and the state at a
//!   threshold transferred from other runs ([`AtPrecision`], [`State`], [`transfer`](mod@transfer)).

pub(crate) mod auc;
pub(crate) mod curve;
pub(crate) mod metrics;
pub(crate) mod operating;
pub(crate) mod slam_merging;
pub mod transfer;
pub(crate) mod union_find;

pub use auc::auc;
pub use curve::{Curve, CurvePoint, Edge, sweep};
pub use metrics::{Weighted, weighted_metrics};
pub use operating::{AtPrecision, PRECISION_KEYS, PRECISION_LEVELS, State};
pub use slam_merging::{SlamMerging, slam_merging};
pub use transfer::{Transferred, chosen_threshold, transfer};
pub use union_find::{UnionFind, components};
