//! `submerge simulate`: write simulated sessions in the formats `evaluate` reads.

use anyhow::Result;
use submerge_core::error::plural;
use submerge_core::simulate::write::write_dataset;
use submerge_core::simulate::{
    FromGroundTruth, SimulationConfig, simulate_campus, simulate_over_ground_truth,
};

use super::args::SimulateArgs;

/// Runs `simulate`.
pub fn run(a: &SimulateArgs) -> Result<()> {
    let sessions = match &a.from_gt {
        None => {
            let mut config = SimulationConfig::default();
            config.sessions = a.sessions;
            config.seed = a.seed;
            config.fps = a.fps;
            config.minutes = (a.min_minutes, a.max_minutes);
            config.validate()?;
            simulate_campus(&config)
        }
        Some(path) => {
            let mut from = FromGroundTruth::new(path);
            from.gt_format = a.gt_format;
            from.gt_times = a.gt_times.clone();
            from.fps = a.fps;
            from.seed = a.seed;
            from.name = a.name.clone();
            vec![simulate_over_ground_truth(&from)?]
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
