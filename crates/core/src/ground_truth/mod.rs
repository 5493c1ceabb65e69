//! Ground truth of the run: the pose of every SLAM frame (by timestamp association), and the
//! ground-truth adjacency of submaps that share a place.

pub(crate) mod adjacency;
pub(crate) mod association;

pub use adjacency::{AdjacencyParams, gt_adjacency};
pub use association::{AssociationParams, associate};
