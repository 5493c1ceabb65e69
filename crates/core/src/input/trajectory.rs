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
use super::text::{Record, read_text, records};
use crate::error::{Error, Result};
use crate::geometry::Pose;
use crate::timestamp::{Decimal, Nanos};

/// One tracked frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Timestamp.
    pub timestamp: Nanos,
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
    /// The rows skipped because an earlier row has the same timestamp.
    pub repeated: Option<RepeatedStamps>,
}

/// Rows of a trajectory that repeat an earlier row's timestamp: the first row of each
/// timestamp is kept (in a folder, the one in the file of the smaller submap id).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RepeatedStamps {
    /// How many rows were skipped.
    pub count: usize,
    /// The file of the first skipped row (in time order).
    pub path: PathBuf,
    /// Its line, counted from 1.
    pub line: usize,
    /// The line as written.
    pub text: String,
}

impl RepeatedStamps {
    /// The warning for the user.
    pub fn warning(&self) -> String {
        let rows = if self.count == 1 {
            "1 row repeats the timestamp of an earlier row and was".to_string()
        } else {
            format!(
                "{} rows repeat the timestamp of an earlier row and were",
                self.count
            )
        };
        format!(
            "{}:{}: {rows} skipped (the first row of each timestamp is kept); the first: {:?}",
            self.path.display(),
            self.line,
            self.text
        )
    }
}

impl MultimapTrajectory {
    /// The timestamps, ascending.
    pub fn timestamps(&self) -> Vec<Nanos> {
        self.frames.iter().map(|f| f.timestamp).collect()
    }
}

/// Where a frame was read from: the file (in the order of submap ids) and the line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Origin {
    file: usize,
    line: usize,
}

struct RawFrame {
    raw_time: Decimal,
    pose: Pose,
    submap: i64,
    origin: Origin,
}

/// The files read and their text, for the messages that quote a line.
struct Sources {
    files: Vec<PathBuf>,
    texts: Vec<String>,
}

impl Sources {
    fn line(&self, o: Origin) -> String {
        let text = &self.texts[o.file];
        text.lines()
            .nth(o.line - 1)
            .unwrap_or("")
            .trim()
            .to_string()
    }
}

/// Reads a multimap trajectory from a `tum-submap` file or a folder of per-submap files.
/// `unit` overrides the detection of the time unit (nanoseconds when any stamp exceeds
/// 1e10, else seconds). A row that repeats an earlier row's timestamp is skipped (see
/// [`RepeatedStamps`]).
pub fn read_multimap(path: &Path, unit: Option<TimeUnit>) -> Result<MultimapTrajectory> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, "read", e))?;
    let (sources, raw) = if meta.is_dir() {
        read_folder(path)?
    } else {
        let text = read_text(path)?;
        let raw = read_tum_submap(path, &text)?;
        let sources = Sources {
            files: vec![path.to_path_buf()],
            texts: vec![text],
        };
        (sources, raw)
    };
    if raw.is_empty() {
        return Err(Error::file(
            path,
            "expected at least one frame, found no data lines",
        ));
    }
    let detected = unit.is_none();
    let unit = unit.unwrap_or_else(|| TimeUnit::detect(raw.iter().map(|f| &f.raw_time)));
    let hint = match (detected, unit) {
        (true, TimeUnit::Seconds) => {
            "; no timestamp exceeds 1e10, so they are read as seconds: nanoseconds need `slam_time_unit` ns"
        }
        _ => "",
    };
    let mut timed = Vec::with_capacity(raw.len());
    for f in raw {
        let t = f.raw_time.to_nanos(unit).ok_or_else(|| {
            Error::line(
                &sources.files[f.origin.file],
                f.origin.line,
                format!(
                    "column 1 (timestamp): {:?} {} is out of range (timestamps are limited to 4e9 s from 0){hint}",
                    sources.line(f.origin).split_whitespace().next().unwrap_or(""),
                    unit.symbol()
                ),
            )
        })?;
        timed.push((t, f));
    }
    timed.sort_by_key(|(t, f)| (*t, f.origin));
    let mut repeated: Option<RepeatedStamps> = None;
    let mut frames: Vec<Frame> = Vec::with_capacity(timed.len());
    for (t, f) in timed {
        if frames.last().is_some_and(|last| last.timestamp == t) {
            match &mut repeated {
                Some(r) => r.count += 1,
                None => {
                    repeated = Some(RepeatedStamps {
                        count: 1,
                        path: sources.files[f.origin.file].clone(),
                        line: f.origin.line,
                        text: sources.line(f.origin),
                    })
                }
            }
            continue;
        }
        frames.push(Frame {
            timestamp: t,
            pose: f.pose,
            submap: f.submap,
        });
    }
    Ok(MultimapTrajectory { frames, repeated })
}

fn read_tum_submap(path: &Path, text: &str) -> Result<Vec<RawFrame>> {
    let mut out = Vec::new();
    for rec in records(text) {
        if rec.fields.len() == 8 {
            return Err(Error::line(
                path,
                rec.line,
                "expected timestamp tx ty tz qx qy qz qw submap (9 fields), found 8, as in a TUM file without \
                 submap ids: give a folder with one TUM file per submap instead",
            ));
        }
        rec.expect_exactly(path, 9, "timestamp tx ty tz qx qy qz qw submap")?;
        let (raw_time, pose) = parse_tum_fields(path, &rec)?;
        let submap = parse_submap_id(path, rec.line, rec.fields[8])?;
        out.push(RawFrame {
            raw_time,
            pose,
            submap,
            origin: Origin {
                file: 0,
                line: rec.line,
            },
        });
    }
    Ok(out)
}

/// Parses the 8 TUM fields `t tx ty tz qx qy qz qw` of a record, the timestamp as written.
pub(crate) fn parse_tum_fields(path: &Path, rec: &Record<'_>) -> Result<(Decimal, Pose)> {
    let t = rec.decimal(path, 0, "timestamp")?;
    let [tx, ty, tz, qx, qy, qz, qw] =
        rec.numbers(path, 1, ["tx", "ty", "tz", "qx", "qy", "qz", "qw"])?;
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

fn read_folder(dir: &Path) -> Result<(Sources, Vec<RawFrame>)> {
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
    let mut ids: Vec<(i64, PathBuf)> = Vec::with_capacity(files.len());
    for file in files {
        let id = submap_id_from_file_name(&file).ok_or_else(|| {
            Error::file(
                &file,
                "expected a number in the file name (the submap id), found none",
            )
        })?;
        if let Some((_, other)) = ids.iter().find(|(i, _)| *i == id) {
            return Err(Error::file(
                &file,
                format!(
                    "submap id {id} is also the id of {}; each submap needs its own number",
                    other.display()
                ),
            ));
        }
        ids.push((id, file));
    }
    // Files in the order of their submap ids: of two rows with the same timestamp, the
    // one of the smaller id is kept.
    ids.sort_by_key(|(id, _)| *id);
    let mut raw = Vec::new();
    let mut sources = Sources {
        files: Vec::with_capacity(ids.len()),
        texts: Vec::with_capacity(ids.len()),
    };
    for (k, (id, file)) in ids.into_iter().enumerate() {
        let text = read_text(&file)?;
        for rec in records(&text) {
            rec.expect_exactly(&file, 8, "timestamp tx ty tz qx qy qz qw")?;
            let (raw_time, pose) = parse_tum_fields(&file, &rec)?;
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
        sources.files.push(file);
        sources.texts.push(text);
    }
    Ok((sources, raw))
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
