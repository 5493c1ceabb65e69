//! The multimap trajectory of the SLAM system: every tracked frame with its timestamp, its
//! pose in its own submap's frame, and the id of that submap.
//!
//! Two layouts are read:
//! - one `tum-submap` text file, `timestamp tx ty tz qx qy qz qw submap` per line;
//! - a folder with one trajectory file per submap (TUM, or the EuRoC-style output of
//!   ORB-SLAM3's writer, `1e9*t tx ty tz qx qy qz qw`), the submap id being the last number
//!   in each file's name. ORB-SLAM3 writes no map id; per-map files come from calling its
//!   per-map trajectory writer for each map of the Atlas.

use std::path::{Path, PathBuf};

use super::TimeUnit;
use super::text::{read_text, records};
use crate::error::{Error, Result};
use crate::geometry::Pose;

/// One tracked frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Timestamp in seconds.
    pub timestamp: f64,
    /// Pose in the frame of its submap.
    pub pose: Pose,
    /// The submap's id, as the SLAM output names it.
    pub submap: i64,
}

/// All frames of a multimap SLAM run, sorted by timestamp, no two with the same timestamp.
#[derive(Debug, Clone)]
pub struct MultimapTrajectory {
    /// The frames in ascending time.
    pub frames: Vec<Frame>,
}

impl MultimapTrajectory {
    /// Builds a trajectory from frames in any order; fails on duplicate timestamps.
    pub fn from_frames(mut frames: Vec<Frame>) -> Result<Self> {
        frames.sort_by(|a, b| a.timestamp.total_cmp(&b.timestamp));
        for w in frames.windows(2) {
            if w[0].timestamp == w[1].timestamp {
                return Err(Error::Invalid(format!(
                    "two frames have the same timestamp {} s (submaps {} and {})",
                    w[0].timestamp, w[0].submap, w[1].submap
                )));
            }
        }
        Ok(MultimapTrajectory { frames })
    }

    /// The timestamps, ascending.
    pub fn timestamps(&self) -> Vec<f64> {
        self.frames.iter().map(|f| f.timestamp).collect()
    }
}

/// Where a frame was read from, for error messages.
struct Origin {
    file: usize,
    line: usize,
}

struct RawFrame {
    raw_time: f64,
    pose: Pose,
    submap: i64,
    origin: Origin,
}

/// Reads a multimap trajectory from a `tum-submap` file or a folder of per-submap files.
/// `unit` overrides the detection of the time unit (nanoseconds when any stamp exceeds
/// 1e10, else seconds).
pub fn read_multimap(path: &Path, unit: Option<TimeUnit>) -> Result<MultimapTrajectory> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, "read", e))?;
    let (files, raw) = if meta.is_dir() {
        read_folder(path)?
    } else {
        let raw = read_tum_submap(path, 0)?;
        (vec![path.to_path_buf()], raw)
    };
    if raw.is_empty() {
        return Err(Error::file(
            path,
            "expected at least one frame, found no data lines",
        ));
    }
    let unit = unit.unwrap_or_else(|| TimeUnit::detect(raw.iter().map(|f| &f.raw_time)));
    let mut raw = raw;
    raw.sort_by(|a, b| a.raw_time.total_cmp(&b.raw_time));
    for w in raw.windows(2) {
        if w[0].raw_time == w[1].raw_time {
            let (a, b) = (&w[0].origin, &w[1].origin);
            return Err(Error::line(
                &files[b.file],
                b.line,
                format!(
                    "duplicate timestamp {}: the same as {}:{}; every frame needs its own timestamp",
                    w[1].raw_time,
                    files[a.file].display(),
                    a.line
                ),
            ));
        }
    }
    let frames = raw
        .into_iter()
        .map(|f| Frame {
            timestamp: unit.to_seconds(f.raw_time),
            pose: f.pose,
            submap: f.submap,
        })
        .collect();
    Ok(MultimapTrajectory { frames })
}

fn read_tum_submap(path: &Path, file: usize) -> Result<Vec<RawFrame>> {
    let text = read_text(path)?;
    let mut out = Vec::new();
    for rec in records(&text) {
        rec.expect_exactly(path, 9, "timestamp tx ty tz qx qy qz qw submap")?;
        let (raw_time, pose) = parse_tum_fields(path, &rec)?;
        let submap = parse_submap_id(path, rec.line, rec.fields[8])?;
        out.push(RawFrame {
            raw_time,
            pose,
            submap,
            origin: Origin {
                file,
                line: rec.line,
            },
        });
    }
    Ok(out)
}

/// Parses the 8 TUM fields `t tx ty tz qx qy qz qw` of a record.
pub(crate) fn parse_tum_fields(path: &Path, rec: &super::text::Record<'_>) -> Result<(f64, Pose)> {
    let [t, tx, ty, tz, qx, qy, qz, qw] = rec.numbers(
        path,
        0,
        ["timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"],
    )?;
    let pose = Pose::from_wxyz([tx, ty, tz], [qw, qx, qy, qz]).ok_or_else(|| {
        Error::line(
            path,
            rec.line,
            "expected a unit quaternion qx qy qz qw, found one of zero norm",
        )
    })?;
    Ok((t, pose))
}

fn parse_submap_id(path: &Path, line: usize, field: &str) -> Result<i64> {
    if let Ok(v) = field.parse::<i64>() {
        return Ok(v);
    }
    match field.parse::<f64>() {
        Ok(v) if v.fract() == 0.0 && v.abs() < 9e15 => Ok(v as i64),
        _ => Err(Error::line(
            path,
            line,
            format!("column 9 (submap): expected an integer submap id, found {field:?}"),
        )),
    }
}

/// The submap id of a per-submap file: the last run of digits in its name.
pub fn submap_id_from_file_name(path: &Path) -> Option<i64> {
    let name = path.file_stem()?.to_str()?;
    let bytes = name.as_bytes();
    let end = bytes.iter().rposition(|b| b.is_ascii_digit())? + 1;
    let start = bytes[..end]
        .iter()
        .rposition(|b| !b.is_ascii_digit())
        .map_or(0, |p| p + 1);
    name[start..end].parse().ok()
}

fn read_folder(dir: &Path) -> Result<(Vec<PathBuf>, Vec<RawFrame>)> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, "read the folder", e))?;
    let mut files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(dir, "read the folder", e))?;
        let p = entry.path();
        let hidden = p
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with('.'));
        if p.is_file() && !hidden {
            files.push(p);
        }
    }
    files.sort();
    if files.is_empty() {
        return Err(Error::file(
            dir,
            "expected one trajectory file per submap in this folder, found no files",
        ));
    }
    let mut ids: Vec<(i64, usize)> = Vec::new();
    let mut raw = Vec::new();
    for (k, file) in files.iter().enumerate() {
        let id = submap_id_from_file_name(file).ok_or_else(|| {
            Error::file(
                file,
                "expected a number in the file name (the submap id), found none",
            )
        })?;
        if let Some(&(_, other)) = ids.iter().find(|(i, _)| *i == id) {
            return Err(Error::file(
                file,
                format!(
                    "submap id {id} is also the id of {}; each submap needs its own number",
                    files[other].display()
                ),
            ));
        }
        ids.push((id, k));
        let text = read_text(file)?;
        for rec in records(&text) {
            rec.expect_exactly(file, 8, "timestamp tx ty tz qx qy qz qw")?;
            let (raw_time, pose) = parse_tum_fields(file, &rec)?;
            raw.push(RawFrame {
                raw_time,
                pose,
                submap: id,
                origin: Origin {
                    file: k,
                    line: rec.line,
                },
            });
        }
    }
    Ok((files, raw))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn submap_ids_from_names() {
        assert_eq!(
            submap_id_from_file_name(Path::new("f_map_12.txt")),
            Some(12)
        );
        assert_eq!(
            submap_id_from_file_name(Path::new("dir3/KeyFrameTrajectory_7.txt")),
            Some(7)
        );
        assert_eq!(submap_id_from_file_name(Path::new("map2_v10")), Some(10));
        assert_eq!(submap_id_from_file_name(Path::new("trajectory.txt")), None);
    }
}
