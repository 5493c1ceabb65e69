//! The SLAM system's own merging (`--slam-merges`): lines `SUBMAP MAP` giving the map that
//! holds each submap at the end of the run, `#` comments and blank lines skipped, and
//! lines of words only before the first pair (a header such as `submap map`); a line that
//! mixes a word and a number (`O 2`) is an error, not a header.
//!
//! Submap and map ids share one space, as in ORB-SLAM3, where a submap is the map a
//! keyframe was created in (`mnOriginMapId`) and a map that survives keeps that id: an
//! unlisted submap is in the map of its own id, so a file that only lists the submaps
//! that moved (`0 1`: submap 0 ends in map 1) joins them with the submap of that id.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use super::text::{read_text, records_with};
use crate::error::{Error, Result, plural};

/// The map of every listed submap, with where each was listed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlamMerges {
    /// The file (or, for a mapping given in memory, its label).
    pub path: PathBuf,
    /// Submap id to (map id, the line that says so; 0 for a mapping given in memory).
    pub map_of: BTreeMap<i64, (i64, usize)>,
}

/// What one line of the file must hold.
const EXPECTED: &str =
    "SUBMAP MAP: two integer ids, the submap and the map that holds it at the end of the run";

/// A header: a line of words only (`submap map`), before the first pair.
fn is_header(fields: &[&str]) -> bool {
    fields
        .iter()
        .all(|f| f.chars().all(|c| c.is_alphabetic() || c == '_'))
}

/// Reads a `--slam-merges` file.
pub fn read_slam_merges(path: &Path) -> Result<SlamMerges> {
    let text = read_text(path)?;
    let mut merges = SlamMerges {
        path: path.to_path_buf(),
        map_of: BTreeMap::new(),
    };
    for record in records_with(&text, is_header) {
        record.expect_exactly(path, 2, EXPECTED)?;
        let id = |k: usize, name: &str| -> Result<i64> {
            record.fields[k].parse::<i64>().map_err(|_| {
                Error::line(
                    path,
                    record.line,
                    format!(
                        "column {} ({name}): expected an integer id, found {:?}",
                        k + 1,
                        record.fields[k]
                    ),
                )
            })
        };
        let (submap, map) = (id(0, "submap")?, id(1, "map")?);
        merges.insert(submap, map, record.line)?;
    }
    Ok(merges)
}

impl SlamMerges {
    /// The mapping of `pairs` (submap, map), named `label` in messages.
    pub fn from_pairs(label: impl Into<PathBuf>, pairs: &[(i64, i64)]) -> Result<SlamMerges> {
        let mut merges = SlamMerges {
            path: label.into(),
            map_of: BTreeMap::new(),
        };
        for &(submap, map) in pairs {
            merges.insert(submap, map, 0)?;
        }
        Ok(merges)
    }

    /// Adds one line, refusing a submap listed twice.
    fn insert(&mut self, submap: i64, map: i64, line: usize) -> Result<()> {
        if let Some(&(_, first)) = self.map_of.get(&submap) {
            let message = match first {
                0 => format!("submap {submap} is listed twice"),
                _ => format!("submap {submap} is listed twice (first on line {first})"),
            };
            return Err(self.error_at(line, message));
        }
        self.map_of.insert(submap, (map, line));
        Ok(())
    }

    fn error_at(&self, line: usize, message: String) -> Error {
        match line {
            0 => Error::file(&self.path, message),
            l => Error::line(&self.path, l, message),
        }
    }

    /// Fails, at the first such line, when a listed submap is not among the trajectory's
    /// submap ids `known`.
    pub fn check_submaps(&self, known: &BTreeSet<i64>) -> Result<()> {
        for (&submap, &(_, line)) in &self.map_of {
            if !known.contains(&submap) {
                return Err(self.error_at(
                    line,
                    format!(
                        "submap {submap} is not in the trajectory, which has {} ({})",
                        plural(known.len(), "submap"),
                        id_list(known)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The map that holds submap `id` at the end of the run.
    pub fn map(&self, id: i64) -> i64 {
        self.map_of.get(&id).map_or(id, |&(map, _)| map)
    }
}

/// At most the first eight ids, then how many more.
fn id_list(ids: &BTreeSet<i64>) -> String {
    let shown: Vec<String> = ids.iter().take(8).map(i64::to_string).collect();
    match ids.len().saturating_sub(8) {
        0 => shown.join(", "),
        more => format!("{}, ... and {more} more", shown.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The file's merges, or the error's message from the file name on.
    fn read(text: &str) -> std::result::Result<SlamMerges, String> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("merges.txt");
        std::fs::write(&p, text).unwrap();
        read_slam_merges(&p).map_err(|e| {
            let s = e.to_string();
            s[s.find("merges.txt").unwrap()..].to_string()
        })
    }

    #[test]
    fn reads_pairs_comments_and_a_header() {
        let m = read("# ORB-SLAM3\nsubmap map\n0 2\n\n1\t2\n").unwrap();
        assert_eq!(m.map(0), 2);
        assert_eq!(m.map(1), 2);
        assert_eq!(m.map(2), 2, "unlisted: the map of its own id");
        assert_eq!(m.map(7), 7);
    }

    #[test]
    fn refuses_bad_lines_with_their_number() {
        let e = read("0 1\n0 2\n").unwrap_err();
        assert_eq!(
            e,
            "merges.txt:2: submap 0 is listed twice (first on line 1)"
        );
        let e = read("0 1\n2 1.5\n").unwrap_err();
        assert!(e.starts_with("merges.txt:2: column 2 (map): expected an integer id"));
        let e = read("O 2\n0 1\n").unwrap_err();
        assert!(
            e.starts_with("merges.txt:1: column 1 (submap): expected an integer id"),
            "{e}"
        );
        let e = read("0 1 3\n").unwrap_err();
        assert!(e.starts_with("merges.txt:1: expected SUBMAP MAP"), "{e}");
    }

    #[test]
    fn refuses_unknown_submaps() {
        let m = read("0 1\n9 1\n").unwrap();
        let known: BTreeSet<i64> = [0, 1, 2].into();
        let e = m.check_submaps(&known).unwrap_err().to_string();
        assert!(
            e.ends_with(
                "merges.txt:2: submap 9 is not in the trajectory, which has 3 submaps (0, 1, 2)"
            ),
            "{e}"
        );
        let many: BTreeSet<i64> = (0..20).collect();
        assert_eq!(id_list(&many), "0, 1, 2, 3, 4, 5, 6, 7, ... and 12 more");
    }
}
