//! The trade-off a user picks the threshold from: the joined map at thresholds spread over
//! the range where the rule merges submaps, with the largest component's share of the frames
//! and the ATE at each.

use super::compose::{Joining, join_at};
use super::context::JoinContext;
use super::forest::spanning_forest;
use crate::progress::Progress;
use crate::rules::Activation;

/// The joined map summarised at one threshold (also its JSON form).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TradeoffPoint {
    /// The threshold.
    pub threshold: f64,
    /// Number of components.
    pub components: usize,
    /// Frames of the largest component over all frames.
    pub largest_component_fraction: f64,
    /// Pooled ATE of all components (see [`Joining::joined_ate_rmse`]).
    pub joined_ate_rmse: Option<f64>,
    /// ATE of the largest component.
    pub largest_ate_rmse: Option<f64>,
    /// Forest edges that the ground truth does not confirm (`None` without ground truth).
    pub false_edges: Option<usize>,
}

impl TradeoffPoint {
    /// The summary of a joining.
    pub fn of(j: &Joining) -> Self {
        TradeoffPoint {
            threshold: j.threshold,
            components: j.components.len(),
            largest_component_fraction: j.largest_component_fraction,
            joined_ate_rmse: j.joined_ate_rmse,
            largest_ate_rmse: j.components.first().and_then(|c| c.ate.map(|a| a.rmse)),
            false_edges: j.false_edges(),
        }
    }
}

/// `points` thresholds spread evenly from the first to the last finite threshold at which
/// the rule merges two components, each just above that value (edges are present below
/// the threshold); ascending, distinct.
pub fn tradeoff_thresholds(ctx: &JoinContext, points: usize) -> Vec<f64> {
    let (forest, _) = spanning_forest(
        &ctx.options.rule,
        &ctx.s_time,
        ctx.s_vpr.as_ref().map(|v| &v.distances),
        f64::INFINITY,
        &ctx.rank,
    );
    let merges: Vec<f64> = forest
        .iter()
        .filter(|e| e.activation != Activation::Always)
        .map(|e| e.activation.value())
        .collect();
    let rule = &ctx.options.rule;
    let mut out: Vec<f64> = Vec::new();
    if let (Some(&lo), Some(&hi), true) = (merges.first(), merges.last(), points > 0) {
        if points == 1 || lo == hi {
            out.push(rule.just_above(hi));
        } else {
            for i in 0..points {
                let v = lo + (hi - lo) * i as f64 / (points - 1) as f64;
                out.push(rule.just_above(v.min(hi)));
            }
        }
    }
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

/// The trade-off at the given thresholds.
pub fn tradeoff(
    ctx: &JoinContext,
    thresholds: &[f64],
    progress: &dyn Progress,
) -> Vec<TradeoffPoint> {
    progress.start("joining over the thresholds", thresholds.len() as u64);
    let out = thresholds
        .iter()
        .take_while(|_| !progress.cancelled())
        .map(|&t| {
            let p = TradeoffPoint::of(&join_at(ctx, t));
            progress.advance(1);
            p
        })
        .collect();
    progress.finish();
    out
}
