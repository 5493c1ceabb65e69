//! Lists of image timestamps (every image of the sequence, tracked or not): one per line,
//! seconds or nanoseconds, as ORB-SLAM3's timestamp files, KITTI's `times.txt` or TUM's
//! `rgb.txt` give them (the first field of each line is read).

use std::path::Path;

use super::text::{read_text, records};
use super::{SAME_IMAGE_TOLERANCE, TimeUnit};
use crate::error::{Error, Result};
use crate::timestamp::{Nanos, has_within, span};

/// Reads image timestamps, ascending.
pub fn read_frame_times(path: &Path) -> Result<Vec<Nanos>> {
    let text = read_text(path)?;
    let recs = records(&text);
    let raw = recs
        .iter()
        .map(|r| r.decimal(path, 0, "timestamp"))
        .collect::<Result<Vec<_>>>()?;
    if raw.is_empty() {
        return Err(Error::file(
            path,
            "expected one image timestamp per line, found no data lines",
        ));
    }
    let unit = TimeUnit::detect(&raw);
    let mut times = recs
        .iter()
        .zip(&raw)
        .map(|(r, d)| r.nanos(path, 0, d, unit))
        .collect::<Result<Vec<_>>>()?;
    times.sort_unstable();
    Ok(times)
}

/// The fraction of images whose timestamp is within 1 ms of a tracked frame
/// (`tracked` ascending): the "tracked" column of the paper's Table 1.
pub fn tracked_fraction(images: &[Nanos], tracked: &[Nanos]) -> f64 {
    if images.is_empty() {
        return 0.0;
    }
    let hit = images
        .iter()
        .filter(|&&t| has_within(tracked, t, SAME_IMAGE_TOLERANCE))
        .count();
    hit as f64 / images.len() as f64
}

/// The tracked fraction of the images listed in `path` (`images` ascending, as read from
/// it), checked against the trajectory's frames (`tracked` ascending): a list that lies
/// wholly outside the trajectory's time span is another clock or unit, and refused; one
/// that misses some of the trajectory's frames gives a warning with both ranges.
pub fn checked_tracked_fraction(
    path: &Path,
    images: &[Nanos],
    tracked: &[Nanos],
) -> Result<(f64, Option<String>)> {
    let ranges = format!("images {}, trajectory {}", span(images), span(tracked));
    let (Some(&first), Some(&last)) = (images.first(), images.last()) else {
        return Err(Error::file(path, "expected image timestamps, found none"));
    };
    let outside =
        |t: &&Nanos| **t + SAME_IMAGE_TOLERANCE < first || **t > last + SAME_IMAGE_TOLERANCE;
    if tracked.iter().all(|t| outside(&t)) {
        return Err(Error::file(
            path,
            format!(
                "expected the timestamps of the run's images, found none within the trajectory's time span \
                 ({ranges}): another clock or unit?"
            ),
        ));
    }
    let missing = tracked
        .iter()
        .filter(|&&t| !has_within(images, t, SAME_IMAGE_TOLERANCE))
        .count();
    let warning = (missing > 0).then(|| {
        format!(
            "{}: no image timestamp within 1 ms in this list for {missing} of the {} trajectory frames \
             ({ranges}); the tracked fraction counts only the listed images",
            path.display(),
            tracked.len()
        )
    });
    Ok((tracked_fraction(images, tracked), warning))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(v: &[i64]) -> Vec<Nanos> {
        v.iter().map(|&x| Nanos::from_millis(x)).collect()
    }

    #[test]
    fn fraction_counts_matched_images() {
        let images = ms(&[0, 100, 200, 300]);
        let tracked = [Nanos(100_000_400), Nanos::from_millis(300)];
        assert_eq!(tracked_fraction(&images, &tracked), 0.5);
    }

    #[test]
    fn lists_of_another_clock_are_refused_and_partial_ones_warned_about() {
        let p = Path::new("times.txt");
        let tracked = ms(&[1000, 1100, 1200]);
        let e = checked_tracked_fraction(p, &ms(&[0, 100]), &tracked).unwrap_err();
        let e = e.to_string();
        assert!(
            e.starts_with("times.txt: ") && e.contains("images 0 .. 0.1 s, trajectory 1 .. 1.2 s"),
            "{e}"
        );
        let (f, w) = checked_tracked_fraction(p, &ms(&[900, 1000, 1100]), &tracked).unwrap();
        assert_eq!(f, 2.0 / 3.0);
        let w = w.unwrap();
        assert!(
            w.contains(
                "no image timestamp within 1 ms in this list for 1 of the 3 trajectory frames"
            ),
            "{w}"
        );
        let (f, w) = checked_tracked_fraction(p, &ms(&[1000, 1100, 1200, 1300]), &tracked).unwrap();
        assert_eq!((f, w), (0.75, None));
    }
}
