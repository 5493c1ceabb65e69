//! `submerge join`: read the inputs, join the submaps at the threshold, sweep the trade-off,
//! write the joined trajectories, JSON, CSV and figures, and print a summary.

use std::path::Path;

use anyhow::{Context, Result, bail};
use submerge_core::error::plural;
use submerge_core::input::descriptors::{DescriptorFile, read_descriptor_file, rows_for_frames};
use submerge_core::input::ground_truth::read_ground_truth;
use submerge_core::input::trajectory::read_multimap;
use submerge_core::join::{
    JoinContext, JoinInput, JoinOptions, Joining, TradeoffPoint, join_at, tradeoff,
    tradeoff_thresholds,
};
use submerge_core::progress::{Progress, timed};
use submerge_core::report::join::{JoinJson, component_tum, tradeoff_csv, trajectory_file_name};
use submerge_core::report::join_figures::{joined_map_figure, tradeoff_figure};
use submerge_core::report::write_atomic;
use submerge_core::rules::Rule;

use super::args::JoinArgs;
use super::evaluate::{ground_truth_params, parse_named};
use super::progress::Bar;

/// Runs `join`.
pub fn run(a: &JoinArgs) -> Result<()> {
    let rules = Rule::parse_list(&a.rule).map_err(anyhow::Error::msg)?;
    let [rule] = rules[..] else {
        bail!(
            "--rule {:?}: expected one rule, found {}",
            a.rule,
            rules.len()
        );
    };
    if !a.threshold.is_finite() {
        bail!(
            "--threshold: expected a finite number, found {}",
            a.threshold
        );
    }
    let (adjacency, association) = ground_truth_params(&a.ground_truth)?;
    let named = match (&a.descriptors, rule.uses_descriptors()) {
        (Some(spec), true) => Some(parse_named(spec)?),
        (None, true) => bail!("the rule {rule} needs descriptors: give --descriptors NAME=PATH"),
        (Some(_), false) => {
            eprintln!("warning: the time rule does not use descriptors; --descriptors is ignored");
            None
        }
        (None, false) => None,
    };
    let started = std::time::Instant::now();
    let bar = Bar::new(a.quiet);
    let trajectory = timed(&bar, "read trajectory", || {
        read_multimap(&a.slam, a.slam_time_unit)
    })?;
    let mut warnings: Vec<String> = trajectory.repeated.iter().map(|r| r.warning()).collect();
    let file: Option<DescriptorFile> = match &named {
        Some((_, path)) => Some(timed(&bar, "read descriptors", || {
            read_descriptor_file(path)
        })?),
        None => None,
    };
    if let (Some((_, path)), Some(f)) = (&named, &file) {
        warnings.extend(submerge_core::descriptors::zero_rows_warning(
            path, &f.matrix,
        ));
    }
    let input = match &a.gt {
        Some(gt_path) => {
            let (gt, _) = timed(&bar, "read ground truth", || {
                let g = &a.ground_truth;
                read_ground_truth(gt_path, g.gt_format, g.gt_times.as_deref())
            })?;
            warnings.extend(gt.warnings(gt_path));
            let files: Vec<&DescriptorFile> = file.iter().collect();
            let label = gt_path.display().to_string();
            let prepared =
                submerge_core::evaluate::prepare(&trajectory, &gt, &label, &files, &association)?;
            warnings.extend(prepared.frames_without_gt_warning(&gt, &trajectory, &association));
            JoinInput {
                timestamps: prepared.run.timestamps,
                submap_labels: prepared.run.submap_labels,
                slam_poses: prepared.slam_poses,
                gt_poses: Some(prepared.run.gt_poses),
                descriptors: file
                    .as_ref()
                    .zip(prepared.rows.into_iter().next())
                    .map(|(f, rows)| (&f.matrix, rows)),
            }
        }
        None => {
            let times = trajectory.timestamps();
            let descriptors = match &file {
                Some(f) => Some((&f.matrix, rows_for_frames(f, &times)?)),
                None => None,
            };
            JoinInput {
                submap_labels: trajectory.frames.iter().map(|f| f.submap).collect(),
                slam_poses: trajectory.frames.iter().map(|f| f.pose).collect(),
                timestamps: times,
                gt_poses: None,
                descriptors,
            }
        }
    };
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let options = JoinOptions {
        rule,
        metric: a.metric,
        relative_pose: a.relative_pose,
        adjacency,
        screening: Default::default(),
    };
    let ctx = JoinContext::new(input, options, &bar)?;
    let joining = timed(&bar, "join", || join_at(&ctx, a.threshold));
    let points = if a.tradeoff_points > 0 {
        // The chosen threshold's point is the joining already made.
        let mut thresholds = tradeoff_thresholds(&ctx, a.tradeoff_points);
        thresholds.retain(|&t| t != a.threshold);
        let mut points = timed(&bar, "trade-off", || tradeoff(&ctx, &thresholds, &bar));
        points.push(TradeoffPoint::of(&joining));
        points.sort_by(|x, y| x.threshold.total_cmp(&y.threshold));
        points
    } else {
        Vec::new()
    };
    let writing = std::time::Instant::now();
    let descriptor = named.as_ref().map(|(n, _)| n.as_str());
    let doc = JoinJson::new(&ctx, descriptor, &joining, &points).to_text();
    let mut figures = vec![joined_map_figure(&ctx, descriptor, &joining)?];
    if !points.is_empty() {
        figures.push(tradeoff_figure(&ctx, descriptor, &joining, &points)?);
    }
    // Everything is computed: now write, each file complete or not at all.
    let dir = &a.out;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
    for (k, c) in joining.components.iter().enumerate() {
        write_atomic(
            &dir.join(trajectory_file_name(k)),
            component_tum(&ctx, c).as_bytes(),
        )?;
    }
    remove_stale_trajectories(dir, joining.components.len())?;
    write_atomic(&dir.join("join.json"), doc.as_bytes())?;
    if !points.is_empty() {
        write_atomic(&dir.join("tradeoff.csv"), tradeoff_csv(&points).as_bytes())?;
    }
    for f in &figures {
        write_atomic(&dir.join(format!("{}.svg", f.name)), f.svg.as_bytes())?;
        write_atomic(&dir.join(format!("{}.png", f.name)), &f.png)?;
    }
    if let Some(path) = &a.json {
        write_atomic(path, doc.as_bytes())?;
    }
    print!("{}", summary(&ctx, &joining));
    if let Some(path) = &a.timings {
        bar.timed("figures and outputs", writing.elapsed().as_secs_f64());
        bar.write_timings(path, started)?;
    }
    Ok(())
}

/// Removes `joined_<k>.tum` files left by an earlier run with more components.
fn remove_stale_trajectories(dir: &Path, count: usize) -> Result<()> {
    for k in count.. {
        let p = dir.join(trajectory_file_name(k));
        if !p.exists() {
            break;
        }
        std::fs::remove_file(&p).with_context(|| format!("{}: cannot remove", p.display()))?;
    }
    Ok(())
}

fn summary(ctx: &JoinContext<'_>, j: &Joining) -> String {
    let ate = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.3} m"));
    let checked = match j.false_edges() {
        Some(f) => format!(" ({f} false)"),
        None => String::new(),
    };
    let mut s = format!(
        "{} at threshold {}: {} joined into {} by {}{checked}\n",
        ctx.options.rule,
        j.threshold,
        plural(ctx.submaps.len(), "submap"),
        plural(j.components.len(), "component"),
        plural(j.edges.len(), "edge"),
    );
    s.push_str(&format!(
        "largest component: {:.1} % of {}, ATE {}\n",
        100.0 * j.largest_component_fraction,
        plural(ctx.submaps.frame_count(), "frame"),
        ate(j.components.first().and_then(|c| c.ate.map(|a| a.0)))
    ));
    s.push_str(&format!(
        "ATE of all components {}, of the unjoined submaps {}\n",
        ate(j.joined_ate_rmse),
        ate(j.unjoined_ate_rmse)
    ));
    s
}
