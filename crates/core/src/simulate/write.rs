//! Writes simulated sessions in the very formats `evaluate` reads: `slam.txt` (tum-submap),
//! `gt.txt` (TUM), `times.txt` (every image), `descriptors/<method>.npy` (float32, one row
//! per tracked frame in time order), `merges.txt` and `orbslam3.log` (what the SLAM system
//! itself merged and printed, see [`super::merging`]), `truth.json` (what was generated),
//! and an `experiments.toml` listing them all.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::Session;
use super::merging::slam_record;
use crate::atomic::write_atomic;
use crate::error::{Error, Result};
use crate::geometry::Pose;
use crate::input::npy::npy_bytes;

/// What the simulator generated for a session, for checking what `evaluate` reports.
#[derive(Debug, Clone, Serialize)]
pub struct SessionTruth {
    /// The session.
    pub name: String,
    /// Images in the session.
    pub images: usize,
    /// Tracked frames.
    pub tracked_frames: usize,
    /// Submaps.
    pub submaps: usize,
    /// Tracked fraction of the images.
    pub tracked_fraction: f64,
    /// Tracking losses drawn.
    pub losses: usize,
    /// A reminder that none of it is real.
    pub note: &'static str,
}

fn tum_line(out: &mut String, t: f64, p: &Pose) {
    let q = p.rotation.quaternion();
    let _ = write!(
        out,
        "{t:.6} {:.6} {:.6} {:.6} {:.9} {:.9} {:.9} {:.9}",
        p.translation.x, p.translation.y, p.translation.z, q.i, q.j, q.k, q.w
    );
}

/// The `.npy` bytes of a row-major `f32` matrix.
pub fn npy_f32(rows: usize, cols: usize, data: &[f32]) -> Vec<u8> {
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    npy_bytes("<f4", false, &format!("({rows}, {cols})"), &bytes)
}

/// Writes one session into `dir` (created if needed).
pub fn write_session(dir: &Path, s: &Session) -> Result<SessionTruth> {
    std::fs::create_dir_all(dir.join("descriptors"))
        .map_err(|e| Error::io(dir, "create the folder", e))?;
    let mut slam = String::from(
        "# simulated multimap SLAM output (tum-submap): timestamp tx ty tz qx qy qz qw submap\n",
    );
    let mut gt = String::from("# simulated ground truth (TUM): timestamp tx ty tz qx qy qz qw\n");
    let mut times = String::from("# every image of the session, tracked or not (seconds)\n");
    for (i, t) in s.times.iter().enumerate() {
        tum_line(&mut gt, *t, &s.gt[i]);
        gt.push('\n');
        let _ = writeln!(times, "{t:.6}");
        if let Some(tr) = &s.tracked[i] {
            tum_line(&mut slam, *t, &tr.pose);
            let _ = writeln!(slam, " {}", tr.submap);
        }
    }
    write_atomic(&dir.join("slam.txt"), slam.as_bytes())?;
    write_atomic(&dir.join("gt.txt"), gt.as_bytes())?;
    write_atomic(&dir.join("times.txt"), times.as_bytes())?;
    let record = slam_record(s);
    write_atomic(&dir.join("merges.txt"), record.merges_text().as_bytes())?;
    write_atomic(&dir.join("orbslam3.log"), record.log.as_bytes())?;
    let rows = s.tracked_frames();
    for (name, dim, data) in &s.descriptors {
        let path = dir.join("descriptors").join(format!("{name}.npy"));
        write_atomic(&path, &npy_f32(rows, *dim, data))?;
    }
    let truth = SessionTruth {
        name: s.name.clone(),
        images: s.images(),
        tracked_frames: rows,
        submaps: s.submaps(),
        tracked_fraction: s.tracked_fraction(),
        losses: s.losses,
        note: "simulated data: trajectories, tracking losses and descriptors are all generated",
    };
    let mut json = serde_json::to_string_pretty(&truth).expect("plain values");
    json.push('\n');
    write_atomic(&dir.join("truth.json"), json.as_bytes())?;
    Ok(truth)
}

/// The `experiments.toml` text for sessions written into sub-folders of its own folder.
pub fn experiments_toml(sessions: &[Session]) -> String {
    let mut out = String::from(
        "# Datasets for `submerge report --config experiments.toml` (paths relative to this file).\n\
         # These sessions are SIMULATED by `submerge simulate`: not real recordings.\n\n\
         rules = [\"time\", \"vpr\", \"comb1\", \"comb2\"]\n\
         metric = \"cosine\"\n\
         eps_dist = 10.0\n\
         eps_rot = 20.0\n",
    );
    for s in sessions {
        let _ = write!(
            out,
            "\n[[dataset]]\nname = \"{n}\"\nslam = \"{n}/slam.txt\"\ngt = \"{n}/gt.txt\"\ngt_format = \"tum\"\nframe_times = \"{n}/times.txt\"\nslam_merges = \"{n}/merges.txt\"\nslam_log = \"{n}/orbslam3.log\"\n[dataset.descriptors]\n",
            n = s.name
        );
        for (name, _, _) in &s.descriptors {
            let _ = writeln!(out, "{name} = \"{}/descriptors/{name}.npy\"", s.name);
        }
    }
    out
}

/// Writes all sessions and the `experiments.toml` into `dir`.
pub fn write_dataset(dir: &Path, sessions: &[Session]) -> Result<Vec<SessionTruth>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create the folder", e))?;
    let truths = sessions
        .iter()
        .map(|s| write_session(&dir.join(&s.name), s))
        .collect::<Result<Vec<_>>>()?;
    write_atomic(
        &dir.join("experiments.toml"),
        experiments_toml(sessions).as_bytes(),
    )?;
    write_atomic(
        &dir.join("README.txt"),
        b"This folder was written by `submerge simulate`. Everything in it is SIMULATED:\n\
          a robot driving a generated campus road network, tracking losses drawn from a model,\n\
          and descriptors of three made-up VPR methods (sim-strong, sim-medium, sim-weak)\n\
          drawn from a place-appearance model. The files are in the formats `submerge evaluate`\n\
          reads, so they double as examples of those formats.\n",
    )?;
    Ok(truths)
}
