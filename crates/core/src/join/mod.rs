//! Joining submaps: the spanning forest a rule gives at a threshold, the Sim(3) of every
//! forest edge, their composition into one frame per component, the joined trajectories,
//! and with ground truth the ATE of the joined map against that of the unjoined submaps.
//!
//! In pipeline order: [`JoinContext`] (distances and ground-truth alignments, once),
//! [`spanning_forest`] (the edges taken, most confident first), [`matched_pairs`] (the frame
//! pairs behind a VPR edge), [`RelativePose`] (estimators of a transform from
//! correspondences), [`JoinedEdge`] (the transform of each edge), [`join_at`] (transforms
//! into each component's frame, joined trajectories, ATE), [`tradeoff()`](fn@tradeoff) (the
//! same over thresholds); [`join_files`] and [`join_run`] run them all, with [`crate::geometry`]
//! (Sim(3), Umeyama and the ATE as evo computes it) under all of them.

pub(crate) mod compose;
pub(crate) mod context;
pub(crate) mod edges;
pub(crate) mod files;
pub(crate) mod forest;
pub(crate) mod matches;
pub(crate) mod relative;
pub(crate) mod tradeoff;

pub use crate::geometry::{Ate, Sim3, ate_rmse, umeyama};
pub use compose::{JoinedComponent, Joining, join_at};
pub use context::{GtAlignment, JoinContext, JoinOptions, RelativePose};
pub use edges::{EdgeMethod, JoinedEdge};
pub use files::{JoinAt, JoinReport, Threshold, join_files, join_inputs, join_run};
pub use forest::{EdgeKind, ForestEdge, spanning_forest};
pub use matches::{Match, best_partners, matched_pairs};
pub use tradeoff::{TradeoffPoint, tradeoff, tradeoff_thresholds};
