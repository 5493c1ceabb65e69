//! Joining submaps (issue 7, in progress): the similarity transforms between submaps and
//! the absolute trajectory error of a joined map. So far: [`forest`], the spanning forest
//! a rule gives at a threshold, [`matches`], the frame pairs behind a VPR edge, and
//! [`alignment`], the Sim(3) alignment of corresponding
//! points (Umeyama) and the ATE after it, as evo computes it.

pub mod alignment;
pub mod forest;
pub mod matches;

pub use alignment::{Sim3, ate_rmse, umeyama};
pub use forest::{EdgeKind, ForestEdge, spanning_forest};
pub use matches::{Match, matched_pairs};
