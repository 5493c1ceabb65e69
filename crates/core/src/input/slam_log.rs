//! ORB-SLAM3's console output (`--slam-log`): the events of the run counted by the lines
//! that announce them, for the paper's Table 1 (maps created, merges, loops) and beside
//! them what else goes wrong in tracking.
//!
//! Each count is the number of lines that contain one message, as ORB-SLAM3 v1.0 prints it
//! to stdout at its default verbosity ([`MESSAGES`] lists them). Closed loops are
//! `loops - bad_loops`, successful initialisations `initializations -
//! wrong_initializations`. The file is read line by line, so a long log is
//! never held whole; bytes that are not UTF-8 (a terminal's colour codes) are allowed.

use std::io::BufRead;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{Error, Result};

/// The counts of one log. Counts are of events, except `local_map_failures` (frames).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SlamLogCounts {
    /// Maps created ("Creation of new map with id"), the first one at start-up included.
    pub maps_created: u64,
    /// Merges detected ("*Merge detected"); each is carried out.
    pub merges: u64,
    /// Loops detected ("*Loop detected"), `bad_loops` of them then rejected.
    pub loops: u64,
    /// Loops rejected by the inertial check after their detection ("BAD LOOP!!!").
    pub bad_loops: u64,
    /// Merges not attempted because the IMU was not initialised ("merge is aborted").
    pub merges_aborted: u64,
    /// Active maps reset and thrown away ("Frames set to lost", once per reset).
    pub map_resets: u64,
    /// Map initialisations attempted ("New Map created with"), `wrong_initializations`
    /// of them then undone.
    pub initializations: u64,
    /// Monocular initialisations undone ("Wrong initialization").
    pub wrong_initializations: u64,
    /// Relocalisations in an existing map ("Relocalized!!").
    pub relocalizations: u64,
    /// Frames not tracked against the local map ("Fail to track local map!", printed for
    /// every such frame, lost ones included).
    pub local_map_failures: u64,
}

/// One counted message: the JSON name of its count and the text a line must contain.
pub type Message = (&'static str, &'static str);

/// Every message counted, by the name of its count in [`SlamLogCounts`] and JSON.
pub const MESSAGES: [Message; 10] = [
    ("maps_created", "Creation of new map with id"),
    ("merges", "*Merge detected"),
    ("loops", "*Loop detected"),
    ("bad_loops", "BAD LOOP!!!"),
    ("merges_aborted", "merge is aborted"),
    ("map_resets", "Frames set to lost"),
    ("initializations", "New Map created with"),
    ("wrong_initializations", "Wrong initialization"),
    ("relocalizations", "Relocalized!!"),
    ("local_map_failures", "Fail to track local map!"),
];

/// A log's counts, with the file they were read from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlamLog {
    /// The log file.
    pub path: PathBuf,
    /// What it counts.
    pub counts: SlamLogCounts,
}

impl SlamLogCounts {
    /// The count named `name` in [`MESSAGES`].
    fn slot(&mut self, name: &str) -> &mut u64 {
        match name {
            "maps_created" => &mut self.maps_created,
            "merges" => &mut self.merges,
            "loops" => &mut self.loops,
            "bad_loops" => &mut self.bad_loops,
            "merges_aborted" => &mut self.merges_aborted,
            "map_resets" => &mut self.map_resets,
            "initializations" => &mut self.initializations,
            "wrong_initializations" => &mut self.wrong_initializations,
            "relocalizations" => &mut self.relocalizations,
            "local_map_failures" => &mut self.local_map_failures,
            other => unreachable!("no count named {other}"),
        }
    }

    /// Adds the messages of one line.
    fn count_line(&mut self, line: &str) {
        for (name, text) in MESSAGES {
            if line.contains(text) {
                *self.slot(name) += 1;
            }
        }
    }
}

/// Reads and counts an ORB-SLAM3 console log. A file that is binary, or holds no line
/// creating a map (every ORB-SLAM3 run prints one for its first map), is refused.
pub fn read_slam_log(path: &Path) -> Result<SlamLog> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
    let mut reader = std::io::BufReader::with_capacity(1 << 16, file);
    let mut counts = SlamLogCounts::default();
    let mut line = Vec::new();
    let (mut offset, mut number) = (0usize, 0usize);
    loop {
        line.clear();
        let n = reader
            .read_until(b'\n', &mut line)
            .map_err(|e| Error::io(path, "read", e))?;
        if n == 0 {
            break;
        }
        number += 1;
        if let Some(k) = line.iter().position(|&b| b == 0) {
            return Err(Error::line(
                path,
                number,
                format!(
                    "expected ORB-SLAM3's console output (text), found a NUL byte at byte {}",
                    offset + k
                ),
            ));
        }
        counts.count_line(&String::from_utf8_lossy(&line));
        offset += n;
    }
    if counts.maps_created == 0 {
        let found = match number {
            0 => "the file is empty".to_string(),
            n => format!("none of its {n} lines does"),
        };
        return Err(Error::file(
            path,
            format!(
                "expected ORB-SLAM3's console output, where every run prints \
                 \"Creation of new map with id\" for its first map; {found}"
            ),
        ));
    }
    Ok(SlamLog {
        path: path.to_path_buf(),
        counts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(bytes: &[u8]) -> std::result::Result<SlamLogCounts, String> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("log.txt");
        std::fs::write(&p, bytes).unwrap();
        read_slam_log(&p).map(|l| l.counts).map_err(|e| {
            let s = e.to_string();
            s[s.find("log.txt").unwrap()..].to_string()
        })
    }

    #[test]
    fn every_message_has_its_count() {
        for (k, (name, text)) in MESSAGES.iter().enumerate() {
            let mut c = SlamLogCounts::default();
            c.count_line(&format!("  {text} 3"));
            let json = serde_json::to_value(c).unwrap();
            for (j, (other, _)) in MESSAGES.iter().enumerate() {
                assert_eq!(json[other], u64::from(j == k), "{name} counted as {other}");
            }
        }
        assert_eq!(
            serde_json::to_value(SlamLogCounts::default())
                .unwrap()
                .as_object()
                .unwrap()
                .len(),
            MESSAGES.len()
        );
    }

    #[test]
    fn counts_lines_of_a_log() {
        let log = b"Creation of new map with id: 0\nCreation of new map with last KF id: 0\n\
                   Fail to track local map!\n\x1b[31mFail to track local map!\x1b[0m\n\
                   Creation of new map with id: 1\n*Merge detected\n*Loop detected\xff\n";
        let c = read(log).unwrap();
        assert_eq!((c.maps_created, c.merges, c.loops), (2, 1, 1));
        assert_eq!(c.local_map_failures, 2);
    }

    #[test]
    fn refuses_what_is_not_a_log() {
        assert_eq!(
            read(b"").unwrap_err(),
            "log.txt: expected ORB-SLAM3's console output, where every run prints \
             \"Creation of new map with id\" for its first map; the file is empty"
        );
        assert!(
            read(b"a\nb\n")
                .unwrap_err()
                .ends_with("none of its 2 lines does")
        );
        assert_eq!(
            read(b"Creation of new map with id: 0\n\x93NUMPY\x00\x01").unwrap_err(),
            "log.txt:2: expected ORB-SLAM3's console output (text), found a NUL byte at byte 37"
        );
    }
}
