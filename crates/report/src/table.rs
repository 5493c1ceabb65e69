//! The table printed on stdout: AUC per rule (rows) and descriptor (columns).

use submerge_core::error::plural;
use submerge_core::evaluate::{Evaluation, RuleResult};
use submerge_core::input::slam_log::SlamLogCounts;

/// The counts of a SLAM log in words, as one line.
pub fn log_line(c: &SlamLogCounts) -> String {
    format!(
        "{} created, {}, {} ({} rejected), {}, {} ({} undone), {}, {} failing the local map",
        plural(c.maps_created as usize, "map"),
        plural(c.merges as usize, "merge"),
        plural(c.loops as usize, "loop"),
        c.bad_loops,
        plural(c.map_resets as usize, "map reset"),
        plural(c.initializations as usize, "initialization"),
        c.wrong_initializations,
        plural(c.relocalizations as usize, "relocalization"),
        plural(c.local_map_failures as usize, "frame"),
    )
}

/// Facts about the run shown above the table.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// Frames in the trajectory.
    pub frames_total: usize,
    /// Frames without ground truth.
    pub frames_without_gt: usize,
    /// Tracked fraction of the images, when known.
    pub tracked_fraction: Option<f64>,
    /// The counts of the SLAM system's log, when given.
    pub slam_log: Option<SlamLogCounts>,
}

/// The readable summary: frames, submaps, tracked fraction, and the AUC table.
pub fn auc_table(evaluation: &Evaluation, summary: &RunSummary) -> String {
    let s = &evaluation.submaps;
    let mut out = format!(
        "frames: {} evaluated ({} in the trajectory, {} without ground truth)\nsubmaps: {}\n",
        s.frame_count(),
        summary.frames_total,
        summary.frames_without_gt,
        s.len()
    );
    if let Some(t) = summary.tracked_fraction {
        out.push_str(&format!("tracked: {:.1}% of the images\n", 100.0 * t));
    }
    if let Some(c) = &summary.slam_log {
        out.push_str(&format!("SLAM log: {}\n", log_line(c)));
    }
    if let Some(m) = &evaluation.slam_merging {
        out.push_str(&format!(
            "SLAM's own merging: coverage {:.4}, precision {:.4} ({} from {})\n",
            m.coverage,
            m.precision,
            plural(m.maps, "map"),
            plural(s.len(), "submap")
        ));
    }
    out.push_str(&rule_table(
        "AUC (precision over coverage)",
        evaluation,
        |r| r.auc,
    ));
    out.push_str(&rule_table(
        "C@100P (the largest coverage at precision 1)",
        evaluation,
        |r| r.curve.coverage_at_precision(1.0).coverage,
    ));
    let described = evaluation.results.iter().any(|r| r.descriptor.is_some());
    if evaluation.results.iter().any(|r| r.descriptor.is_none()) && described {
        out.push_str("(time uses no descriptors: its value is the same in every column)\n");
    }
    out
}

/// One value per result: rules in rows, descriptors in columns (one column, `value`, for
/// the time rule alone), under a title line and after a blank line.
fn rule_table(title: &str, evaluation: &Evaluation, value: impl Fn(&RuleResult) -> f64) -> String {
    let mut descriptors: Vec<&str> = Vec::new();
    let mut rules: Vec<String> = Vec::new();
    for r in &evaluation.results {
        if let Some(d) = &r.descriptor
            && !descriptors.contains(&d.as_str())
        {
            descriptors.push(d);
        }
        let name = r.rule.to_string();
        if !rules.contains(&name) {
            rules.push(name);
        }
    }
    // with no descriptor (the time rule alone) one column, named for what it holds
    let column = title.split(' ').next().unwrap_or("value");
    let columns: Vec<&str> = if descriptors.is_empty() {
        vec![column]
    } else {
        descriptors.clone()
    };
    let w0 = rules.iter().map(|r| r.len()).max().unwrap_or(4).max(4);
    let widths: Vec<usize> = columns.iter().map(|c| c.len().max(6)).collect();
    let mut out = format!("\n{title}\n{:<w0$}", "rule");
    for (c, w) in columns.iter().zip(&widths) {
        out.push_str(&format!("  {c:>w$}"));
    }
    out.push('\n');
    for rule in &rules {
        out.push_str(&format!("{rule:<w0$}"));
        for (c, w) in columns.iter().zip(&widths) {
            let found = evaluation.results.iter().find(|r| {
                r.rule.to_string() == *rule
                    && (r.descriptor.is_none() || r.descriptor.as_deref() == Some(*c))
            });
            match found {
                Some(r) => out.push_str(&format!("  {:>w$.4}", value(r))),
                None => out.push_str(&format!("  {:>w$}", "-")),
            }
        }
        out.push('\n');
    }
    out
}
