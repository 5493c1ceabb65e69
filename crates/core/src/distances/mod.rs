//! Submap distance matrices: `S_time` from the time intervals of the submaps, `S_vpr` from
//! the descriptors of their frames (dense vectors in `vpr`, bags of words in `bow`).

pub mod bow;
#[doc(hidden)]
pub mod fixed_order;
pub mod screening;
#[doc(hidden)]
pub mod tiles;
pub mod time;
pub mod vpr;
pub(crate) mod window;

pub use crate::progress::ScreeningStats;
pub use screening::{Kernel, Screening};
pub use time::time_distances;
pub use vpr::{
    FramePair, Minimum, PartialDistances, VprDistances, vpr_distances, vpr_distances_part,
    vpr_distances_with,
};
