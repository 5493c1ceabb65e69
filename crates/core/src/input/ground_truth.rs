//! Ground-truth trajectories in the layouts of the common datasets, read into one form:
//! timestamps in integer nanoseconds (read from their text exactly), ascending, with a
//! pose each.
//!
//! | format | layout |
//! |---|---|
//! | `tum` | `timestamp tx ty tz qx qy qz qw`, seconds |
//! | `euroc` | `timestamp[ns], px, py, pz, qw, qx, qy, qz, ...` (the 17-column `state_groundtruth_estimate0/data.csv` and ORB-SLAM3's 8-column `EuRoC_left_cam` files; extra columns ignored) |
//! | `kitti` | 12 numbers per line (row-major 3x4 `[R|t]`), plus a times file (seconds, one per line) |
//! | `nclt` | `utime[us],x,y,z,roll,pitch,yaw`, `R = Rz(yaw)Ry(pitch)Rx(roll)`; rows with NaN are skipped |
//! | `newer-college` | `sec,nsec,x,y,z,qx,qy,qz,qw` |

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::text::{Record, header_text, read_text, records};
use super::trajectory::parse_tum_fields;
use crate::error::{Error, Result, plural};
use crate::geometry::Pose;
use crate::timestamp::{Decimal, NANOSECOND_THRESHOLD_POW10, Nanos, TimeUnit};

/// A ground-truth file layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GtFormat {
    /// TUM RGB-D: `timestamp tx ty tz qx qy qz qw` in seconds.
    Tum,
    /// EuRoC: nanoseconds, position, quaternion `w x y z`, extra columns ignored.
    Euroc,
    /// KITTI odometry: 3x4 pose matrices, with timestamps from a separate times file.
    Kitti,
    /// NCLT: microseconds, position, roll, pitch, yaw.
    Nclt,
    /// Newer College: seconds, nanoseconds, position, quaternion `x y z w`.
    NewerCollege,
}

impl GtFormat {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            GtFormat::Tum => "tum",
            GtFormat::Euroc => "euroc",
            GtFormat::Kitti => "kitti",
            GtFormat::Nclt => "nclt",
            GtFormat::NewerCollege => "newer-college",
        }
    }
}

impl fmt::Display for GtFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for GtFormat {
    type Err = crate::error::Error;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "tum" => Ok(GtFormat::Tum),
            "euroc" | "euroc-left-cam" | "euroc_left_cam" => Ok(GtFormat::Euroc),
            "kitti" => Ok(GtFormat::Kitti),
            "nclt" => Ok(GtFormat::Nclt),
            "newer-college" | "newer_college" | "newercollege" => Ok(GtFormat::NewerCollege),
            _ => Err(crate::error::Error::Value(format!(
                "unknown ground-truth format {s:?}: expected tum, euroc, kitti, nclt or newer-college"
            ))),
        }
    }
}

/// A ground-truth trajectory: ascending, distinct timestamps, one pose each.
#[derive(Debug, Clone, Default)]
pub struct GroundTruth {
    /// Timestamps, strictly ascending.
    pub timestamps: Vec<Nanos>,
    /// The pose at each timestamp.
    pub poses: Vec<Pose>,
    /// Rows left out because they held no pose (NaN rows of NCLT).
    pub skipped_rows: usize,
    /// Rows left out because an earlier row has the same timestamp (the first is kept; the
    /// TUM RGB-D ground truth of fr2/desk has one such pair).
    pub duplicate_rows: Vec<usize>,
}

impl GroundTruth {
    /// Builds a ground truth from samples `(time, pose, line)` in any order; of samples with
    /// the same timestamp the one on the earliest line is kept.
    pub fn from_samples(path: &Path, mut samples: Vec<(Nanos, Pose, usize)>) -> Result<Self> {
        if samples.is_empty() {
            return Err(Error::file(
                path,
                "expected ground-truth poses, found no data lines",
            ));
        }
        samples.sort_by_key(|s| (s.0, s.2));
        let mut duplicate_rows = Vec::new();
        samples.dedup_by(|later, earlier| {
            let same = later.0 == earlier.0;
            if same {
                duplicate_rows.push(later.2);
            }
            same
        });
        duplicate_rows.sort_unstable();
        Ok(GroundTruth {
            timestamps: samples.iter().map(|s| s.0).collect(),
            poses: samples.iter().map(|s| s.1).collect(),
            skipped_rows: 0,
            duplicate_rows,
        })
    }

    /// The warnings of reading the file at `path`: rows skipped without a pose or for a
    /// repeated timestamp.
    pub fn warnings(&self, path: &Path) -> Vec<String> {
        let mut out = Vec::new();
        if self.skipped_rows > 0 {
            out.push(format!(
                "{}: {} without a pose (NaN) skipped",
                path.display(),
                crate::error::plural(self.skipped_rows, "row")
            ));
        }
        if let Some(first) = self.duplicate_rows.first() {
            out.push(format!(
                "{}: {} repeating an earlier timestamp skipped (the first at line {first})",
                path.display(),
                crate::error::plural(self.duplicate_rows.len(), "row")
            ));
        }
        out
    }

    /// The number of poses.
    pub fn len(&self) -> usize {
        self.timestamps.len()
    }

    /// True when there are no poses.
    pub fn is_empty(&self) -> bool {
        self.timestamps.is_empty()
    }

    /// The length of the path through all positions, in metres.
    pub fn path_length(&self) -> f64 {
        self.poses
            .windows(2)
            .map(|w| (w[1].translation - w[0].translation).norm())
            .sum()
    }
}

/// Reads ground truth in `format`, or in the format detected from the file when `None`.
/// `times` is the KITTI times file; when absent, `times.txt` beside the poses is used.
pub fn read_ground_truth(
    path: &Path,
    format: Option<GtFormat>,
    times: Option<&Path>,
) -> Result<(GroundTruth, GtFormat)> {
    let text = read_text(path)?;
    let format = match format {
        Some(f) => f,
        None => detect_format(path, &text)?,
    };
    let gt = match format {
        GtFormat::Tum => parse_tum(path, &text)?,
        GtFormat::Euroc => parse_euroc(path, &text)?,
        GtFormat::Kitti => parse_kitti(path, &text, times)?,
        GtFormat::Nclt => parse_nclt(path, &text)?,
        GtFormat::NewerCollege => parse_newer_college(path, &text)?,
    };
    Ok((gt, format))
}

fn kitti_times_beside(path: &Path) -> Result<PathBuf> {
    let candidate = path.parent().unwrap_or(Path::new(".")).join("times.txt");
    if candidate.is_file() {
        Ok(candidate)
    } else {
        Err(Error::file(
            path,
            "KITTI poses carry no timestamps: give the sequence's times.txt with `gt_times`",
        ))
    }
}

/// Detects the layout of a ground-truth file from its header and its first data line.
pub fn detect_format(path: &Path, text: &str) -> Result<GtFormat> {
    let header = header_text(text).to_ascii_lowercase();
    if header.contains("q_rs_w") || header.contains("[ns]") {
        return Ok(GtFormat::Euroc);
    }
    if header.contains("nsec") {
        return Ok(GtFormat::NewerCollege);
    }
    if header.contains("utime") || header.contains("roll") {
        return Ok(GtFormat::Nclt);
    }
    let recs = records(text);
    let Some(first) = recs.first() else {
        return Err(Error::file(
            path,
            "expected ground-truth poses, found no data lines",
        ));
    };
    let value = |i: usize| first.fields.get(i).and_then(|f| f.parse::<f64>().ok());
    let integral = |i: usize| value(i).is_some_and(|v| v.fract() == 0.0);
    let nanoseconds = || {
        first
            .fields
            .first()
            .and_then(|f| Decimal::parse(f))
            .is_some_and(|d| d.exceeds_pow10(NANOSECOND_THRESHOLD_POW10))
    };
    let n = first.fields.len();
    let detected = match n {
        12 => Some(GtFormat::Kitti),
        7 => Some(GtFormat::Nclt),
        9 if integral(0) && integral(1) && value(1).is_some_and(|v| (0.0..1e9).contains(&v)) => {
            Some(GtFormat::NewerCollege)
        }
        8 if nanoseconds() => Some(GtFormat::Euroc),
        8 => Some(GtFormat::Tum),
        n if n >= 17 && nanoseconds() => Some(GtFormat::Euroc),
        _ => None,
    };
    let hint = if n == 1 {
        " (a list of times? KITTI poses go to `gt`, their times to `gt_times`)"
    } else {
        ""
    };
    detected.ok_or_else(|| {
        Error::line(
            path,
            first.line,
            format!(
                "cannot tell the ground-truth format from a line of {}{hint}: give `gt_format` tum|euroc|kitti|nclt|newer-college",
                plural(n, "field")
            ),
        )
    })
}

fn bad_quaternion(path: &Path, rec: &Record<'_>) -> Error {
    Error::line(
        path,
        rec.line,
        "expected a unit quaternion, found one of zero norm",
    )
}

fn parse_tum(path: &Path, text: &str) -> Result<GroundTruth> {
    let mut samples = Vec::new();
    for rec in records(text) {
        let other = match rec.fields.len() {
            12 => "KITTI poses have: give `gt_format` kitti",
            n if n >= 17 => "EuRoC's data.csv has: give `gt_format` euroc",
            _ => "",
        };
        if !other.is_empty() {
            return Err(Error::line(
                path,
                rec.line,
                format!(
                    "expected TUM: timestamp tx ty tz qx qy qz qw (8 fields), found {}, as {other}",
                    rec.fields.len()
                ),
            ));
        }
        rec.expect_exactly(path, 8, "TUM: timestamp tx ty tz qx qy qz qw")?;
        let (t, pose) = parse_tum_fields(path, &rec)?;
        samples.push((rec.nanos(path, 0, &t, TimeUnit::Seconds)?, pose, rec.line));
    }
    GroundTruth::from_samples(path, samples)
}

fn parse_euroc(path: &Path, text: &str) -> Result<GroundTruth> {
    let mut samples = Vec::new();
    let mut nanoseconds = false;
    let recs = records(text);
    for rec in &recs {
        rec.expect_at_least(path, 8, "EuRoC: timestamp[ns], px, py, pz, qw, qx, qy, qz")?;
        let t = rec.decimal(path, 0, "timestamp [ns]")?;
        nanoseconds |= t.exceeds_pow10(NANOSECOND_THRESHOLD_POW10);
        let [x, y, z, qw, qx, qy, qz] =
            rec.numbers(path, 1, ["px", "py", "pz", "qw", "qx", "qy", "qz"])?;
        let pose = Pose::from_wxyz([x, y, z], [qw, qx, qy, qz])
            .ok_or_else(|| bad_quaternion(path, rec))?;
        samples.push((
            rec.nanos(path, 0, &t, TimeUnit::Nanoseconds)?,
            pose,
            rec.line,
        ));
    }
    if let Some(first) = recs.first().filter(|_| !nanoseconds) {
        return Err(Error::line(
            path,
            first.line,
            format!(
                "expected EuRoC timestamps in nanoseconds (above 1e10), found all below 1e10 (the first {}), \
                 as TUM's seconds are: a TUM file (timestamp tx ty tz qx qy qz qw) needs `gt_format` tum",
                first.fields[0]
            ),
        ));
    }
    GroundTruth::from_samples(path, samples)
}

fn parse_kitti(path: &Path, text: &str, times_path: Option<&Path>) -> Result<GroundTruth> {
    let poses = records(text);
    let mut matrices = Vec::with_capacity(poses.len());
    for rec in &poses {
        if rec.fields.len() != 12 {
            return Err(Error::line(
                path,
                rec.line,
                format!(
                    "expected 12 numbers (KITTI: a row-major 3x4 pose matrix), found {}",
                    rec.fields.len()
                ),
            ));
        }
        let mut m = [0.0; 12];
        for (k, v) in m.iter_mut().enumerate() {
            *v = rec.number(path, k, "pose matrix entry")?;
        }
        let pose = Pose::from_matrix_3x4(&m)
            .ok_or_else(|| Error::line(path, rec.line, "expected a rotation matrix"))?;
        matrices.push((pose, rec.line));
    }
    let times_path = match times_path {
        Some(t) => t.to_path_buf(),
        None => kitti_times_beside(path)?,
    };
    let times_text = read_text(&times_path)?;
    let times: Vec<Nanos> = records(&times_text)
        .iter()
        .map(|r| {
            if r.fields.len() != 1 {
                return Err(Error::line(
                    &times_path,
                    r.line,
                    format!(
                        "expected one time in seconds per line (KITTI's times.txt), found {}",
                        plural(r.fields.len(), "field")
                    ),
                ));
            }
            let t = r.decimal(&times_path, 0, "time [s]")?;
            r.nanos(&times_path, 0, &t, TimeUnit::Seconds)
        })
        .collect::<Result<_>>()?;
    if matrices.len() != times.len() {
        return Err(Error::file(
            path,
            format!(
                "expected as many poses as timestamps in {} ({}), found {}",
                times_path.display(),
                times.len(),
                matrices.len()
            ),
        ));
    }
    let samples = matrices
        .into_iter()
        .zip(times)
        .map(|((pose, line), t)| (t, pose, line))
        .collect();
    GroundTruth::from_samples(path, samples)
}

fn parse_nclt(path: &Path, text: &str) -> Result<GroundTruth> {
    let mut samples = Vec::new();
    let mut skipped = 0;
    for rec in records(text) {
        rec.expect_at_least(path, 7, "NCLT: utime, x, y, z, roll, pitch, yaw")?;
        let utime = rec.decimal(path, 0, "utime [us]")?;
        let mut v = [0.0; 6];
        let names = ["x", "y", "z", "roll", "pitch", "yaw"];
        for k in 0..6 {
            v[k] = rec.number_or_nan(path, k + 1, names[k])?;
        }
        if v.iter().any(|x| x.is_nan()) {
            skipped += 1;
            continue;
        }
        let pose = Pose::from_roll_pitch_yaw([v[0], v[1], v[2]], v[3], v[4], v[5])
            .ok_or_else(|| Error::line(path, rec.line, "expected finite positions and angles"))?;
        let t = rec.nanos(path, 0, &utime, TimeUnit::Microseconds)?;
        samples.push((t, pose, rec.line));
    }
    let mut gt = GroundTruth::from_samples(path, samples)?;
    gt.skipped_rows = skipped;
    Ok(gt)
}

fn parse_newer_college(path: &Path, text: &str) -> Result<GroundTruth> {
    let mut samples = Vec::new();
    for rec in records(text) {
        rec.expect_at_least(path, 9, "Newer College: sec, nsec, x, y, z, qx, qy, qz, qw")?;
        let sec = rec.decimal(path, 0, "sec")?;
        let nsec = rec.decimal(path, 1, "nsec")?;
        let [x, y, z, qx, qy, qz, qw] =
            rec.numbers(path, 2, ["x", "y", "z", "qx", "qy", "qz", "qw"])?;
        let pose = Pose::from_wxyz([x, y, z], [qw, qx, qy, qz])
            .ok_or_else(|| bad_quaternion(path, &rec))?;
        let t = rec.nanos(path, 0, &sec, TimeUnit::Seconds)?
            + rec.nanos(path, 1, &nsec, TimeUnit::Nanoseconds)?;
        if t.0.abs() > Nanos::LIMIT {
            return Err(Error::line(
                path,
                rec.line,
                "sec + nsec is out of range (timestamps are limited to 4e9 s from 0)",
            ));
        }
        samples.push((t, pose, rec.line));
    }
    GroundTruth::from_samples(path, samples)
}
