//! Inputs given as arrays rather than files (NumPy arrays from Python): a multimap
//! trajectory or a ground truth as columns of timestamps, positions and quaternions, and
//! lists of image timestamps. They are checked as files are, and messages name the array
//! by its label and the row (counted from 0, as NumPy does).

use std::path::Path;

use super::TimeUnit;
use super::ground_truth::GroundTruth;
use super::trajectory::{Frame, MultimapTrajectory, RepeatedStamps};
use crate::error::{Error, Result};
use crate::geometry::Pose;
use crate::timestamp::{Decimal, Nanos};

/// Timestamps as numbers: integer nanoseconds, or floats.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeColumn {
    /// Integer nanoseconds (`int64`).
    Nanos(Vec<i64>),
    /// Floats, in seconds unless any exceeds 1e10 (then nanoseconds), as in files. Each is
    /// read as its shortest decimal representation, so a value parsed from a file's text
    /// gives the same nanoseconds as the file.
    Floats(Vec<f64>),
}

impl TimeColumn {
    /// Number of timestamps.
    pub fn len(&self) -> usize {
        match self {
            TimeColumn::Nanos(v) => v.len(),
            TimeColumn::Floats(v) => v.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The timestamps in nanoseconds (`unit` overrides the detection for floats), and the
    /// unit they were read in; a value that is not finite or out of range names its row.
    pub fn to_nanos(&self, label: &str, unit: Option<TimeUnit>) -> Result<(Vec<Nanos>, TimeUnit)> {
        let floats = match self {
            TimeColumn::Nanos(v) => {
                let unit = unit.unwrap_or(TimeUnit::Nanoseconds);
                let scale = 10i64.pow(unit.nanos_exponent());
                let times = v.iter().enumerate().map(|(row, &t)| {
                    t.checked_mul(scale)
                        .filter(|n| (-Nanos::LIMIT..=Nanos::LIMIT).contains(n))
                        .map(Nanos)
                        .ok_or_else(|| out_of_range(label, row, &t.to_string(), unit))
                });
                return Ok((times.collect::<Result<_>>()?, unit));
            }
            TimeColumn::Floats(v) => v,
        };
        let mut decimals = Vec::with_capacity(floats.len());
        for (row, &t) in floats.iter().enumerate() {
            let d = t
                .is_finite()
                .then(|| Decimal::parse(&format!("{t}")))
                .flatten();
            decimals.push(d.ok_or_else(|| {
                Error::format(
                    format!("`{label}` row {row}"),
                    format!("expected a finite timestamp, found {t:?}"),
                )
            })?);
        }
        let unit = unit.unwrap_or_else(|| TimeUnit::detect(&decimals));
        let times = decimals
            .iter()
            .zip(floats)
            .enumerate()
            .map(|(row, (d, t))| {
                d.to_nanos(unit)
                    .ok_or_else(|| out_of_range(label, row, &format!("{t:?}"), unit))
            });
        Ok((times.collect::<Result<_>>()?, unit))
    }
}

fn out_of_range(label: &str, row: usize, value: &str, unit: TimeUnit) -> Error {
    Error::format(
        format!("`{label}` row {row}"),
        format!(
            "timestamp {value} {} is out of range (timestamps are limited to 4e9 s from 0)",
            unit.symbol()
        ),
    )
}

/// Poses as columns: positions `N x 3` and quaternions `N x 4` in TUM's order
/// `qx qy qz qw` (SciPy's `Rotation.as_quat()`), both row-major.
#[derive(Debug, Clone, Copy)]
pub struct PoseColumns<'a> {
    /// `x y z` of each row.
    pub positions: &'a [f64],
    /// `qx qy qz qw` of each row.
    pub quaternions: &'a [f64],
}

impl PoseColumns<'_> {
    /// The pose of every row; fails, naming the array and row, on a length mismatch, a
    /// value that is not finite or a quaternion of zero norm.
    pub fn poses(&self, label: &str, rows: usize) -> Result<Vec<Pose>> {
        if self.positions.len() != rows * 3 || self.quaternions.len() != rows * 4 {
            return Err(Error::format(
                format!("`{label}`"),
                format!(
                    "expected positions {rows} x 3 and quaternions {rows} x 4 for {rows} timestamps, found {} x 3 and {} x 4",
                    self.positions.len() / 3,
                    self.quaternions.len() / 4
                ),
            ));
        }
        let rows = self
            .positions
            .chunks_exact(3)
            .zip(self.quaternions.chunks_exact(4));
        rows.enumerate()
            .map(|(row, (p, q))| {
                Pose::from_wxyz([p[0], p[1], p[2]], [q[3], q[0], q[1], q[2]]).ok_or_else(|| {
                    Error::format(format!("`{label}` row {row}"), format!(
                        "expected a finite position and a unit quaternion qx qy qz qw, found {p:?} and {q:?}"
                    ))
                })
            })
            .collect()
    }
}

/// A multimap trajectory from arrays: each row's timestamp, pose and submap id. Rows may
/// come in any order; a row that repeats an earlier timestamp is skipped with a warning, as
/// in files.
pub fn trajectory_from_columns(
    label: &str,
    times: &TimeColumn,
    unit: Option<TimeUnit>,
    poses: PoseColumns<'_>,
    submaps: &[i64],
) -> Result<MultimapTrajectory> {
    let (stamps, _) = times.to_nanos(label, unit)?;
    if stamps.is_empty() {
        return Err(Error::format(
            format!("`{label}`"),
            "expected at least one frame, found none",
        ));
    }
    if submaps.len() != stamps.len() {
        return Err(Error::format(
            format!("`{label}`"),
            format!(
                "expected one submap id per timestamp ({}), found {}",
                stamps.len(),
                submaps.len()
            ),
        ));
    }
    let poses = poses.poses(label, stamps.len())?;
    let mut order: Vec<usize> = (0..stamps.len()).collect();
    order.sort_by_key(|&r| (stamps[r], r));
    let mut frames: Vec<Frame> = Vec::with_capacity(order.len());
    let mut repeated: Option<RepeatedStamps> = None;
    for r in order {
        if frames.last().is_some_and(|f| f.timestamp == stamps[r]) {
            match &mut repeated {
                Some(rep) => rep.count += 1,
                None => {
                    repeated = Some(RepeatedStamps {
                        count: 1,
                        path: label.into(),
                        line: r,
                        text: format!("row {r}: timestamp {} s", stamps[r]),
                    })
                }
            }
            continue;
        }
        frames.push(Frame {
            timestamp: stamps[r],
            pose: poses[r],
            submap: submaps[r],
        });
    }
    Ok(MultimapTrajectory { frames, repeated })
}

/// A ground truth from arrays (rows in any order; of rows with the same timestamp the
/// first is kept, with a warning, as in files).
pub fn ground_truth_from_columns(
    label: &str,
    times: &TimeColumn,
    poses: PoseColumns<'_>,
) -> Result<GroundTruth> {
    let (stamps, _) = times.to_nanos(label, None)?;
    let poses = poses.poses(label, stamps.len())?;
    let samples = stamps
        .into_iter()
        .zip(poses)
        .enumerate()
        .map(|(r, (t, p))| (t, p, r));
    GroundTruth::from_samples(Path::new(label), samples.collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_are_read_as_their_shortest_decimal_text() {
        let floats = TimeColumn::Floats(vec![1400000000.568, 1305031102.175304, 0.1]);
        let (t, unit) = floats.to_nanos("slam", None).unwrap();
        assert_eq!(unit, TimeUnit::Seconds);
        assert_eq!(
            t,
            vec![
                Nanos(1_400_000_000_568_000_000),
                Nanos(1_305_031_102_175_304_000),
                Nanos(100_000_000)
            ]
        );
        let ns = TimeColumn::Floats(vec![1.4e18, 1403715572212143104.0]);
        assert_eq!(ns.to_nanos("gt", None).unwrap().1, TimeUnit::Nanoseconds);
        let ints = TimeColumn::Nanos(vec![5, 7]);
        assert_eq!(
            ints.to_nanos("x", Some(TimeUnit::Seconds)).unwrap().0,
            vec![Nanos(5_000_000_000), Nanos(7_000_000_000)]
        );
        let bad = TimeColumn::Floats(vec![1.0, f64::NAN])
            .to_nanos("slam", None)
            .unwrap_err();
        assert_eq!(
            bad.to_string(),
            "`slam` row 1: expected a finite timestamp, found NaN"
        );
        let far = TimeColumn::Nanos(vec![0, i64::MIN]).to_nanos("gt", None);
        let far = far.unwrap_err().to_string();
        assert!(
            far.starts_with("`gt` row 1: timestamp -9223372036854775808 ns is out of range"),
            "{far}"
        );
        let far = TimeColumn::Floats(vec![1e300]).to_nanos("gt", None);
        let far = far.unwrap_err().to_string();
        assert!(far.contains("timestamp 1e300 ns is out of range"), "{far}");
    }

    #[test]
    fn columns_give_sorted_frames_and_name_bad_rows() {
        let times = TimeColumn::Nanos(vec![30, 10, 20, 10]);
        let p = [0.0; 12];
        let mut q = [0.0, 0.0, 0.0, 1.0].repeat(4);
        let poses = PoseColumns {
            positions: &p,
            quaternions: &q,
        };
        let t = trajectory_from_columns("slam", &times, None, poses, &[1, 2, 3, 4]).unwrap();
        let order: Vec<i64> = t.frames.iter().map(|f| f.submap).collect();
        assert_eq!(
            order,
            vec![2, 3, 1],
            "sorted by time, the first of a repeated stamp kept"
        );
        assert_eq!(t.repeated.as_ref().map(|r| (r.count, r.line)), Some((1, 3)));
        q[8..12].copy_from_slice(&[0.0; 4]);
        let poses = PoseColumns {
            positions: &p,
            quaternions: &q,
        };
        let e = trajectory_from_columns("slam", &times, None, poses, &[1, 2, 3, 4]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("`slam` row 2: expected a finite position and a unit quaternion"),
            "{e}"
        );
        let short = PoseColumns {
            positions: &p[..9],
            quaternions: &q,
        };
        let e = ground_truth_from_columns("gt", &times, short).unwrap_err();
        assert!(
            e.to_string().contains(
                "expected positions 4 x 3 and quaternions 4 x 4 for 4 timestamps, found 3 x 3"
            ),
            "{e}"
        );
    }
}
