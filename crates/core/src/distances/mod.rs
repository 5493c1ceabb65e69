//! Submap distance matrices: `S_time` from the time intervals of the submaps, `S_vpr` from
//! the descriptors of their frames (dense vectors in `vpr`, bags of words in `bow`).

pub mod amx;
pub mod bf16;
pub mod bow;
pub mod fixed_order;
pub mod integer;
pub mod kernel;
pub mod screening;
pub mod tiles;
pub mod time;
pub mod vpr;
pub(crate) mod window;

pub use screening::{Kernel, Screening, ScreeningStats};
pub use time::time_distances;
pub use vpr::{
    FramePair, Minimum, PartialDistances, VprDistances, vpr_distances, vpr_distances_part,
    vpr_distances_with,
};
