//! Composition along the forest: every submap's transform into its component's frame (the
//! frame of the component's first submap), the joined trajectory of each component, and
//! with ground truth the ATE of each component and of the unjoined submaps.

use std::collections::VecDeque;

use super::context::{JoinContext, align};
use super::edges::{JoinedEdge, edge_transforms};
use super::forest::spanning_forest;
use crate::geometry::{Ate, Pose, Sim3};

/// One component of the joined map.
#[derive(Debug, Clone)]
pub struct JoinedComponent {
    /// Its submaps (indices into the run's submaps) in the order of their first frames; the
    /// first is the reference.
    pub submaps: Vec<usize>,
    /// The transform of each of those submaps into the reference submap's frame.
    pub transforms: Vec<Sim3>,
    /// Its frames, in time order.
    pub frames: Vec<usize>,
    /// The joined pose of each of those frames.
    pub poses: Vec<Pose>,
    /// ATE RMSE after a Sim(3) alignment to the ground truth, with that alignment (`None`
    /// without ground truth or for fewer than three or collinear frames).
    pub ate: Option<Ate>,
}

/// The joined map at one threshold.
#[derive(Debug, Clone)]
pub struct Joining {
    /// The threshold.
    pub threshold: f64,
    /// The forest's edges with their transforms, most confident first.
    pub edges: Vec<JoinedEdge>,
    /// The components, the one with the most frames first (ties: the earlier first frame).
    pub components: Vec<JoinedComponent>,
    /// Frames of the largest component over all frames.
    pub largest_component_fraction: f64,
    /// RMSE over the frames of all components that could be aligned, each component
    /// aligned on its own.
    pub joined_ate_rmse: Option<f64>,
    /// The same for the submaps without joining (each submap aligned on its own).
    pub unjoined_ate_rmse: Option<f64>,
}

impl Joining {
    /// The forest edges that the ground truth does not confirm (`None` without it).
    pub fn false_edges(&self) -> Option<usize> {
        let known: Option<Vec<bool>> = self.edges.iter().map(|e| e.gt_adjacent).collect();
        known.map(|adjacent| adjacent.iter().filter(|&&a| !a).count())
    }
}

/// Joins the submaps at threshold `tau`.
pub fn join_at(ctx: &JoinContext, tau: f64) -> Joining {
    let m = ctx.submaps.len();
    let (forest, component_of) = spanning_forest(
        &ctx.options.rule,
        &ctx.s_time,
        ctx.s_vpr.as_ref().map(|v| &v.distances),
        tau,
        &ctx.rank,
    );
    let edges = edge_transforms(ctx, &forest, tau);
    let transforms = compose(&ctx.rank, &edges);
    let count = component_of.iter().max().map_or(0, |c| c + 1);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); count];
    let mut by_rank: Vec<usize> = (0..m).collect();
    by_rank.sort_by_key(|&j| ctx.rank[j]);
    for j in by_rank {
        members[component_of[j]].push(j);
    }
    let mut components: Vec<JoinedComponent> = members
        .into_iter()
        .map(|submaps| component(ctx, submaps, &transforms))
        .collect();
    components.sort_by(|x, y| {
        y.frames
            .len()
            .cmp(&x.frames.len())
            .then(x.frames[0].cmp(&y.frames[0]))
    });
    let n = ctx.submaps.frame_count().max(1) as f64;
    let largest_component_fraction = components.first().map_or(0.0, |c| c.frames.len() as f64) / n;
    let joined_ate_rmse = pooled(components.iter().filter_map(|c| {
        let rmse = c.ate?.rmse;
        Some((rmse * rmse * c.frames.len() as f64, c.frames.len()))
    }));
    let unjoined_ate_rmse =
        pooled(ctx.alignments.iter().enumerate().filter_map(|(j, a)| {
            Some((a.as_ref()?.squared_errors, ctx.submaps.frames_of(j).len()))
        }));
    Joining {
        threshold: tau,
        edges,
        components,
        largest_component_fraction,
        joined_ate_rmse,
        unjoined_ate_rmse,
    }
}

/// The RMSE of pooled (squared error sum, count) parts; `None` when there are none.
fn pooled(parts: impl Iterator<Item = (f64, usize)>) -> Option<f64> {
    let (sse, n) = parts.fold((0.0, 0usize), |(s, k), (e, c)| (s + e, k + c));
    (n > 0).then(|| (sse / n as f64).sqrt())
}

/// Every submap's transform into the frame of its component's first submap (the lowest
/// `rank`: the first in time), by a breadth-first walk of the forest from there: an edge
/// `(a, b)` with transform `S` (b into a) gives `T_b = T_a S`, or `T_a = T_b S^-1` walked
/// the other way.
pub fn compose(rank: &[usize], edges: &[JoinedEdge]) -> Vec<Sim3> {
    let m = rank.len();
    let mut neighbours: Vec<Vec<(usize, Sim3)>> = vec![Vec::new(); m];
    for e in edges {
        neighbours[e.edge.a].push((e.edge.b, e.transform));
        neighbours[e.edge.b].push((e.edge.a, e.transform.inverse()));
    }
    let mut transform: Vec<Option<Sim3>> = vec![None; m];
    let mut roots: Vec<usize> = (0..m).collect();
    roots.sort_by_key(|&j| rank[j]);
    for root in roots {
        if transform[root].is_some() {
            continue;
        }
        transform[root] = Some(Sim3::identity());
        let mut queue = VecDeque::from([root]);
        while let Some(j) = queue.pop_front() {
            let tj = transform[j].expect("visited");
            for &(k, s) in &neighbours[j] {
                if transform[k].is_none() {
                    transform[k] = Some(tj.compose(&s));
                    queue.push_back(k);
                }
            }
        }
    }
    transform
        .into_iter()
        .map(|t| t.expect("all visited"))
        .collect()
}

fn component(ctx: &JoinContext, submaps: Vec<usize>, transforms: &[Sim3]) -> JoinedComponent {
    let mut frames: Vec<usize> = submaps
        .iter()
        .flat_map(|&j| ctx.submaps.frames_of(j).iter().copied())
        .collect();
    frames.sort_unstable();
    let poses: Vec<Pose> = frames
        .iter()
        .map(|&f| transforms[ctx.submaps.of_frame[f]].apply_pose(&ctx.input.slam_poses[f]))
        .collect();
    let ate = ctx.input.gt_poses.as_ref().and_then(|gt| {
        let a = align(
            poses.iter().map(|p| p.translation),
            frames.iter().map(|&f| gt[f].translation),
        )?;
        Some(Ate {
            rmse: (a.squared_errors / frames.len() as f64).sqrt(),
            alignment: a.transform,
        })
    });
    JoinedComponent {
        transforms: submaps.iter().map(|&j| transforms[j]).collect(),
        submaps,
        frames,
        poses,
        ate,
    }
}
