//! Input formats: the multimap trajectory of the SLAM system, the ground truth of the run,
//! holistic descriptors (`.npy` / `.npz`) and lists of image timestamps.

pub mod descriptors;
pub mod frame_times;
pub mod ground_truth;
pub mod images;
pub mod local_features;
pub mod npy;
pub mod text;
pub mod trajectory;

use std::str::FromStr;

/// Timestamps above this value are nanoseconds: no plausible seconds value is that large
/// (1e10 s after 1970 is the year 2286).
pub const NANOSECOND_THRESHOLD: f64 = 1e10;

/// Two timestamps closer than this (seconds) name the same image: ORB-SLAM3 prints its
/// nanosecond stamps through a double in seconds, which moves them by up to a few hundred
/// nanoseconds, and no camera runs at 1 kHz.
pub const SAME_IMAGE_TOLERANCE: f64 = 1e-3;

/// The unit of the timestamps of a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    /// Seconds.
    Seconds,
    /// Nanoseconds.
    Nanoseconds,
}

impl TimeUnit {
    /// The unit of a set of raw timestamps: nanoseconds when any exceeds 1e10, else seconds.
    pub fn detect<'a>(values: impl IntoIterator<Item = &'a f64>) -> TimeUnit {
        if values.into_iter().any(|v| v.abs() > NANOSECOND_THRESHOLD) {
            TimeUnit::Nanoseconds
        } else {
            TimeUnit::Seconds
        }
    }

    /// A raw value in this unit, in seconds.
    pub fn to_seconds(self, value: f64) -> f64 {
        match self {
            TimeUnit::Seconds => value,
            TimeUnit::Nanoseconds => value * 1e-9,
        }
    }
}

impl FromStr for TimeUnit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "s" | "sec" | "seconds" => Ok(TimeUnit::Seconds),
            "ns" | "nanoseconds" => Ok(TimeUnit::Nanoseconds),
            _ => Err(format!("unknown time unit {s:?}: expected s or ns")),
        }
    }
}
