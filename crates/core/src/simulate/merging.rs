//! What a simulated session's SLAM system merged and printed, as ORB-SLAM3 would report
//! it: `merges.txt` (the map that holds each submap at the end) and a console log.
//!
//! ORB-SLAM3's place recognition is strict, so the simulated system merges a new map into
//! an older one only when it sees a place of that map again from very close (within
//! [`SEEN_AGAIN_M`] metres and [`SEEN_AGAIN_DEG`] degrees) during its first
//! [`MERGE_WINDOW_S`] seconds, and closes a loop when a map sees its own place again after
//! [`LOOP_MIN_GAP_S`] seconds. As in ORB-SLAM3's visual merge, the merged map takes the id
//! of the newer map. Nothing is drawn at random: a session always gives the same record.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::Session;
use crate::geometry::Pose;
use crate::sweep::UnionFind;

/// Two views closer than this (metres) show the same place to the simulated system.
pub const SEEN_AGAIN_M: f64 = 2.0;
/// ... and at most this far apart in orientation (degrees).
pub const SEEN_AGAIN_DEG: f64 = 10.0;
/// A new map looks for older maps during its first seconds only.
pub const MERGE_WINDOW_S: f64 = 8.0;
/// A loop needs the place to have been seen this long before (seconds).
pub const LOOP_MIN_GAP_S: f64 = 60.0;

/// The SLAM system's own account of a session.
#[derive(Debug, Clone, PartialEq)]
pub struct SlamRecord {
    /// Every submap with the map that holds it at the end, ascending.
    pub maps: Vec<(i64, i64)>,
    /// The console output, in ORB-SLAM3's words.
    pub log: String,
}

fn seen_again(a: &Pose, b: &Pose) -> bool {
    (a.translation - b.translation).norm() < SEEN_AGAIN_M
        && a.rotation_angle_to(b).to_degrees() < SEEN_AGAIN_DEG
}

/// The record of a session (see the module).
pub fn slam_record(s: &Session) -> SlamRecord {
    let frames: Vec<(usize, i64)> = (0..s.images())
        .filter_map(|i| s.tracked[i].map(|t| (i, t.submap)))
        .collect();
    let mut of_submap: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
    for &(i, j) in &frames {
        of_submap.entry(j).or_default().push(i);
    }
    let ids: Vec<i64> = of_submap.keys().copied().collect();
    let mut log = String::from(
        "# SIMULATED console output in the words of ORB-SLAM3 (submerge simulate): not a real run\n",
    );
    let mut maps = UnionFind::new(ids.len());
    let mut last_image = None;
    for (k, &id) in ids.iter().enumerate() {
        let own = &of_submap[&id];
        let first = own[0];
        // ids that were skipped belong to maps created and then thrown away
        let previous = k.checked_sub(1).map_or(-1, |p| ids[p]);
        for gone in previous + 1..id {
            let _ = writeln!(log, "Creation of new map with id: {gone}");
            log.push_str("Fail to track local map!\n24 Frames set to lost\n");
        }
        let lost = first - last_image.map_or(first, |l: usize| l + 1);
        log.push_str(&"Fail to track local map!\n".repeat(lost.min(50)));
        let _ = writeln!(log, "Creation of new map with id: {id}");
        log.push_str("New Map created with 150 points\n");
        let window: Vec<usize> = own
            .iter()
            .copied()
            .filter(|&i| s.times[i] - s.times[first] <= MERGE_WINDOW_S)
            .collect();
        for (older, &oid) in ids[..k].iter().enumerate() {
            let meets = of_submap[&oid]
                .iter()
                .any(|&o| window.iter().any(|&w| seen_again(&s.gt[w], &s.gt[o])));
            if meets && maps.union(older, k).is_some() {
                log.push_str("*Merge detected\nMerge finished!\n");
            }
        }
        log.push_str(&"*Loop detected\n".repeat(loops(s, own)));
        last_image = own.last().copied();
    }
    // the merged map takes the newest id of its submaps
    let mut newest: BTreeMap<usize, i64> = BTreeMap::new();
    for (k, &id) in ids.iter().enumerate() {
        let root = maps.find(k);
        let e = newest.entry(root).or_insert(id);
        *e = (*e).max(id);
    }
    let maps = ids
        .iter()
        .enumerate()
        .map(|(k, &id)| (id, newest[&maps.find(k)]))
        .collect();
    SlamRecord { maps, log }
}

/// Loops of one submap (its images `own`, ascending): frames that see a place of the same
/// submap again after [`LOOP_MIN_GAP_S`], at most one per [`LOOP_MIN_GAP_S`].
fn loops(s: &Session, own: &[usize]) -> usize {
    let mut count = 0;
    let mut last_loop = f64::NEG_INFINITY;
    for (n, &i) in own.iter().enumerate() {
        let t = s.times[i];
        if t - last_loop < LOOP_MIN_GAP_S {
            continue;
        }
        let closes = own[..n]
            .iter()
            .take_while(|&&o| t - s.times[o] >= LOOP_MIN_GAP_S)
            .any(|&o| seen_again(&s.gt[i], &s.gt[o]));
        if closes {
            count += 1;
            last_loop = t;
        }
    }
    count
}

impl SlamRecord {
    /// `merges.txt`: every submap and the map that holds it at the end.
    pub fn merges_text(&self) -> String {
        let mut out = String::from(
            "# SIMULATED (submerge simulate): the map that holds each submap at the end of the run\n\
             # submap map\n",
        );
        for (submap, map) in &self.maps {
            let _ = writeln!(out, "{submap} {map}");
        }
        out
    }
}
