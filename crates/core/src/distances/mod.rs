//! Submap distance matrices: `S_time` from the time intervals of the submaps, `S_vpr` from
//! the descriptors of their frames (dense vectors in `vpr`, bags of words in `bow`).

pub mod bow;
pub mod kernel;
pub mod time;
pub mod vpr;
pub(crate) mod window;

pub use time::time_distances;
pub use vpr::{FramePair, Screening, VprDistances, vpr_distances, vpr_distances_with};
