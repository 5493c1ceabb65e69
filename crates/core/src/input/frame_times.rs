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
    Ok(read_with_unit(path)?.0)
}

/// The timestamps of a file, ascending, and the unit they were read in.
pub fn read_with_unit(path: &Path) -> Result<(Vec<Nanos>, TimeUnit)> {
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
    Ok((times, unit))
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

/// The tracked fraction of the images listed in `path`, checked against the trajectory's
/// frames (`tracked`, ascending). Where the two time spans overlap, every frame should have
/// its image: a list that leaves out most of them (or lies wholly outside) is another clock
/// or unit and refused; one that misses some, or covers only part of the trajectory, gives
/// a warning. Both name the file and both ranges.
pub fn checked_tracked_fraction(path: &Path, tracked: &[Nanos]) -> Result<(f64, Option<String>)> {
    let (images, unit) = read_with_unit(path)?;
    check_tracked_fraction(path, &images, unit, tracked)
}

/// [`checked_tracked_fraction`] of image timestamps already read (`images` ascending, not
/// empty, read in `unit`) from the file or array named `path`.
pub fn check_tracked_fraction(
    path: &Path,
    images: &[Nanos],
    unit: TimeUnit,
    tracked: &[Nanos],
) -> Result<(f64, Option<String>)> {
    if images.is_empty() {
        return Err(Error::file(path, "expected image timestamps, found none"));
    }
    let read_as = match unit {
        TimeUnit::Seconds => "read as seconds: no timestamp exceeds 1e10",
        _ => "read as nanoseconds",
    };
    let ranges = format!(
        "images {}, trajectory {}; {read_as}",
        span(images),
        span(tracked)
    );
    let (first, last) = (images[0], images[images.len() - 1]);
    let inside: Vec<Nanos> = tracked
        .iter()
        .copied()
        .filter(|&t| t + SAME_IMAGE_TOLERANCE >= first && t <= last + SAME_IMAGE_TOLERANCE)
        .collect();
    let matched = inside
        .iter()
        .filter(|&&t| has_within(images, t, SAME_IMAGE_TOLERANCE))
        .count();
    let found = if inside.is_empty() {
        "none within the trajectory's time span".to_string()
    } else {
        format!(
            "an image within 1 ms for only {matched} of the {} trajectory frames in the list's time span",
            inside.len()
        )
    };
    if 2 * matched <= inside.len() {
        return Err(Error::file(
            path,
            format!(
                "expected the timestamps of the run's images, found {found} ({ranges}): another clock or unit?"
            ),
        ));
    }
    let missing = tracked.len() - matched;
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
        let dir = tempfile::tempdir().unwrap();
        let list = |name: &str, text: &str| {
            let p = dir.path().join(name);
            std::fs::write(&p, text).unwrap();
            p
        };
        let tracked = ms(&[1000, 1100, 1200]);
        let e = checked_tracked_fraction(&list("a.txt", "0\n0.1\n"), &tracked).unwrap_err();
        let e = e.to_string();
        assert!(
            e.contains("a.txt: ")
                && e.contains("found none within the trajectory's time span")
                && e.contains("images 0 .. 0.1 s, trajectory 1 .. 1.2 s; read as seconds"),
            "{e}"
        );
        // Relative nanoseconds below 1e10 are read as seconds: one frame meets its image.
        let ns = list("ns.txt", "0\n1000000000\n1100000000\n1200000000\n");
        let e = checked_tracked_fraction(&ns, &ms(&[0, 1000, 1100, 1200])).unwrap_err();
        assert!(
            e.to_string()
                .contains("for only 1 of the 4 trajectory frames"),
            "{e}"
        );
        let part = list("part.txt", "0.9\n1.0\n1.1\n");
        let (f, w) = checked_tracked_fraction(&part, &tracked).unwrap();
        assert_eq!(f, 2.0 / 3.0);
        let w = w.unwrap();
        assert!(
            w.contains(
                "no image timestamp within 1 ms in this list for 1 of the 3 trajectory frames"
            ),
            "{w}"
        );
        let all = list("all.txt", "1.0\n1.1\n1.2\n1.3\n");
        let (f, w) = checked_tracked_fraction(&all, &tracked).unwrap();
        assert_eq!((f, w), (0.75, None));
    }
}
