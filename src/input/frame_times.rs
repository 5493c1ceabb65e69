//! Lists of image timestamps (every image of the sequence, tracked or not): one per line,
//! seconds or nanoseconds, as ORB-SLAM3's timestamp files, KITTI's `times.txt` or TUM's
//! `rgb.txt` give them (the first field of each line is read).

use std::path::Path;

use super::TimeUnit;
use super::text::{read_text, records};
use crate::error::{Error, Result};

/// Reads image timestamps in seconds, ascending.
pub fn read_frame_times(path: &Path) -> Result<Vec<f64>> {
    let text = read_text(path)?;
    let raw: Vec<f64> = records(&text)
        .iter()
        .map(|r| r.number(path, 0, "timestamp"))
        .collect::<Result<_>>()?;
    if raw.is_empty() {
        return Err(Error::file(
            path,
            "expected one image timestamp per line, found no data lines",
        ));
    }
    let unit = TimeUnit::detect(&raw);
    let mut times: Vec<f64> = raw.into_iter().map(|t| unit.to_seconds(t)).collect();
    times.sort_by(f64::total_cmp);
    Ok(times)
}

/// The fraction of images whose timestamp is within 1 ms of a tracked frame
/// (`tracked` ascending): the "tracked" column of the paper's Table 1.
pub fn tracked_fraction(images: &[f64], tracked: &[f64]) -> f64 {
    if images.is_empty() {
        return 0.0;
    }
    let hit = images
        .iter()
        .filter(|&&t| {
            let k = tracked.partition_point(|&s| s < t);
            [k.checked_sub(1), (k < tracked.len()).then_some(k)]
                .into_iter()
                .flatten()
                .any(|i| (tracked[i] - t).abs() <= super::SAME_IMAGE_TOLERANCE)
        })
        .count();
    hit as f64 / images.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fraction_counts_matched_images() {
        let images = [0.0, 0.1, 0.2, 0.3];
        let tracked = [0.1000004, 0.3];
        assert_eq!(tracked_fraction(&images, &tracked), 0.5);
    }
}
