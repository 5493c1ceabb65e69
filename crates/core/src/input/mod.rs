//! Input formats: the multimap trajectory of the SLAM system, the ground truth of the run,
//! holistic descriptors (`.npy` / `.npz`), lists of image timestamps and what the SLAM
//! system itself merged and logged, from files or (`arrays`) from arrays in memory.

pub mod arrays;
pub mod bow_file;
pub mod descriptors;
pub mod frame_times;
pub mod ground_truth;
pub mod hloc;
pub mod npy;
pub mod npz;
pub mod positions;
pub mod slam_log;
pub mod slam_merges;
pub mod summary;
pub mod text;
pub mod trajectory;

use crate::timestamp::Nanos;
pub use crate::timestamp::TimeUnit;

/// Two timestamps closer than this name the same image: ORB-SLAM3 prints its nanosecond
/// stamps through a double in seconds, which moves them by up to a few hundred
/// nanoseconds, and no camera runs at 1 kHz.
pub const SAME_IMAGE_TOLERANCE: Nanos = Nanos::from_millis(1);
