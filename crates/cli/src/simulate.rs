//! `submerge simulate`: write simulated sessions in the formats `evaluate` reads.

use anyhow::{Result, bail};
use submerge_core::error::plural;
use submerge_core::input::ground_truth::read_ground_truth;
use submerge_core::simulate::appearance::{PlaceModel, default_methods};
use submerge_core::simulate::path::Path2;
use submerge_core::simulate::tracking::TrackingModel;
use submerge_core::simulate::write::write_dataset;
use submerge_core::simulate::{SimulationConfig, simulate_campus, simulate_over_path};

use super::args::SimulateArgs;

/// Runs `simulate`.
pub fn run(a: &SimulateArgs) -> Result<()> {
    if !(a.fps.is_finite() && a.fps > 0.0) {
        bail!(
            "--fps: expected a positive number of frames per second, found {}",
            a.fps
        );
    }
    if !(a.min_minutes > 0.0 && a.max_minutes >= a.min_minutes) {
        bail!("--min-minutes and --max-minutes: expected 0 < min <= max");
    }
    let sessions = match &a.from_gt {
        None => {
            if a.sessions == 0 {
                bail!("--sessions: expected at least 1");
            }
            simulate_campus(&SimulationConfig {
                sessions: a.sessions,
                seed: a.seed,
                fps: a.fps,
                minutes: (a.min_minutes, a.max_minutes),
                ..SimulationConfig::default()
            })
        }
        Some(path) => {
            let (gt, _) = read_ground_truth(path, a.gt_format, a.gt_times.as_deref())?;
            // frames at most at --fps (to within a nanosecond)
            let min_step =
                submerge_core::timestamp::Nanos::duration_from_seconds_f64(1.0 / a.fps - 1e-9)
                    .unwrap_or(submerge_core::timestamp::Nanos(i64::MAX));
            let mut keep = Vec::new();
            for (i, &t) in gt.timestamps.iter().enumerate() {
                if keep
                    .last()
                    .is_none_or(|&k: &usize| t - gt.timestamps[k] >= min_step)
                {
                    keep.push(i);
                }
            }
            let times: Vec<f64> = keep.iter().map(|&i| gt.timestamps[i].seconds()).collect();
            let poses: Vec<_> = keep.iter().map(|&i| gt.poses[i]).collect();
            if poses.len() < 20 {
                bail!(
                    "{}: expected at least 20 ground-truth poses to simulate over",
                    path.display()
                );
            }
            let path2 = Path2::from_poses(&times, &poses);
            let mut place = PlaceModel::new(a.seed ^ 0xA11A5, 4.0, 1.5);
            // two stretches of the route that look like two others
            let n = path2.xy.len();
            for k in 0..2 {
                let (i, j) = ((n * (2 * k + 1)) / 7, (n * (2 * k + 4)) / 7);
                place.aliases.push((path2.xy[i], path2.xy[j], 25.0));
            }
            let name = a.name.clone().unwrap_or_else(|| {
                let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
                let parent = path
                    .parent()
                    .and_then(|p| p.file_name())
                    .map(|s| s.to_string_lossy().into_owned());
                match (parent, stem) {
                    (Some(p), Some(s)) => format!("{p}-{s}"),
                    (None, Some(s)) => s,
                    _ => "from-gt".into(),
                }
            });
            vec![simulate_over_path(
                &name,
                &path2,
                &poses,
                &place,
                &default_methods(),
                &TrackingModel::default(),
                a.seed,
            )]
        }
    };
    let truths = write_dataset(&a.out, &sessions)?;
    println!(
        "simulated (not real) sessions written to {}:",
        a.out.display()
    );
    for t in &truths {
        println!(
            "  {}: {}, {} tracked ({:.1}%), {}, {}",
            t.name,
            plural(t.images, "image"),
            t.tracked_frames,
            100.0 * t.tracked_fraction,
            plural(t.submaps, "submap"),
            plural(t.losses, "tracking loss")
        );
    }
    println!(
        "evaluate them with: submerge report --config {}",
        a.out.join("experiments.toml").display()
    );
    Ok(())
}
