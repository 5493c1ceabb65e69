//! Figures of `join`: the joined map coloured by original submap with the edges that the
//! ground truth does not confirm marked (the paper's Fig. 1 d), and the trade-off of the
//! largest component's share against the ATE over the threshold.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::style::{color, draw_legend};
use super::trajectory::{bounds, equal_aspect, project_poses};
use super::{Draw, Figure, err, render};
use crate::error::{Result, plural};
use crate::geometry::{Pose, projection};
use crate::join::{JoinContext, Joining, TradeoffPoint};

/// A segment between the two frames of an edge, and whether it is false.
type EdgeLine = ((f64, f64), (f64, f64), bool);

struct JoinedMap {
    title: String,
    subtitle: String,
    /// Ground-truth positions (grey), projected.
    gt: Vec<(f64, f64)>,
    /// Per submap (colour index, projected positions in time order).
    submaps: Vec<(usize, Vec<(f64, f64)>)>,
    edges: Vec<EdgeLine>,
}

impl Draw for JoinedMap {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&self.title, ("sans-serif", 20)).map_err(err)?;
        let (w, h) = root.dim_in_pixel();
        let all = self
            .gt
            .iter()
            .chain(self.submaps.iter().flat_map(|(_, p)| p.iter()))
            .copied();
        let b = equal_aspect(bounds(all), (w - 70) as f64, (h - 90) as f64);
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.subtitle, ("sans-serif", 14))
            .margin(10)
            .x_label_area_size(32)
            .y_label_area_size(52)
            .build_cartesian_2d(b.0..b.1, b.2..b.3)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .label_style(("sans-serif", 12))
            .x_desc(if self.gt.is_empty() { "" } else { "m" })
            .draw()
            .map_err(err)?;
        if !self.gt.is_empty() {
            chart
                .draw_series(LineSeries::new(
                    self.gt.iter().copied(),
                    RGBColor(215, 215, 215).stroke_width(4),
                ))
                .map_err(err)?
                .label("ground truth")
                .legend(|(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + 20, y)],
                        RGBColor(215, 215, 215).stroke_width(4),
                    )
                });
        }
        for (k, pts) in &self.submaps {
            chart
                .draw_series(LineSeries::new(
                    pts.iter().copied(),
                    color(*k).stroke_width(2),
                ))
                .map_err(err)?;
        }
        let (true_style, false_style) =
            (BLACK.stroke_width(1), RGBColor(214, 39, 40).stroke_width(3));
        let mut labelled = (false, false);
        for &(p, q, false_edge) in &self.edges {
            chart
                .draw_series([p, q].into_iter().map(|c| {
                    if false_edge {
                        Cross::new(c, 6, false_style).into_dyn()
                    } else {
                        Circle::new(c, 3, BLACK.filled()).into_dyn()
                    }
                }))
                .map_err(err)?;
            let style = if false_edge { false_style } else { true_style };
            let series = chart
                .draw_series(std::iter::once(PathElement::new(vec![p, q], style)))
                .map_err(err)?;
            if false_edge && !labelled.1 {
                labelled.1 = true;
                series
                    .label("edge the ground truth does not confirm")
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], false_style));
            } else if !false_edge && !labelled.0 {
                labelled.0 = true;
                series
                    .label("edge (the frames it rests on)")
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], true_style));
            }
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 12)
    }
}

/// How a figure names the run: rule, threshold and descriptor.
fn run_label(ctx: &JoinContext, descriptor: Option<&str>, tau: f64) -> String {
    match descriptor.filter(|_| ctx.options.rule.uses_descriptors()) {
        Some(d) => format!("{} at threshold {tau:.4} ({d})", ctx.options.rule),
        None => format!("{} at threshold {tau:.4}", ctx.options.rule),
    }
}

fn ate_text(v: Option<f64>) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.3} m"))
}

/// The joined map (Fig. 1 d). With ground truth every component that can be aligned is
/// drawn aligned to it (metres, the ground truth in grey); without, the largest component
/// in its reference submap's frame.
pub fn joined_map_figure(
    ctx: &JoinContext,
    descriptor: Option<&str>,
    joining: &Joining,
) -> Result<Figure> {
    // Positions to draw per component: aligned to the ground truth when possible.
    let mut drawn: Vec<(usize, Vec<Pose>)> = Vec::new();
    let gt = ctx.input.gt_poses.as_ref();
    for (k, c) in joining.components.iter().enumerate() {
        let poses = match (gt, c.ate) {
            (Some(_), Some(ate)) => c
                .poses
                .iter()
                .map(|p| ate.alignment.apply_pose(p))
                .collect(),
            (Some(_), None) => continue,
            (None, _) if k == 0 => c.poses.clone(),
            (None, _) => continue,
        };
        drawn.push((k, poses));
    }
    // One projection for everything, so that the frames line up with the grey path.
    let mut all: Vec<Pose> = gt.cloned().unwrap_or_default();
    let gt_len = all.len();
    for (_, p) in &drawn {
        all.extend(p.iter().copied());
    }
    let projected = project_poses(&all, projection::axis_plane);
    let (gt_xy, mut rest) = projected.split_at(gt_len);
    // The colour of a submap: its rank by first frame, as in the trajectory figure.
    let mut order: Vec<usize> = (0..ctx.submaps.len()).collect();
    order.sort_by_key(|&a| ctx.submaps.first[a]);
    let mut rank = vec![0; order.len()];
    for (r, &j) in order.iter().enumerate() {
        rank[j] = r;
    }
    let mut where_is = vec![None; ctx.submaps.frame_count()];
    let mut submaps = Vec::new();
    for (k, poses) in &drawn {
        let c = &joining.components[*k];
        let (xy, tail) = rest.split_at(poses.len());
        rest = tail;
        for (&f, &p) in c.frames.iter().zip(xy) {
            where_is[f] = Some(p);
        }
        for &j in &c.submaps {
            let pts: Vec<(f64, f64)> = c
                .frames
                .iter()
                .zip(xy)
                .filter(|(f, _)| ctx.submaps.of_frame[**f] == j)
                .map(|(_, p)| *p)
                .collect();
            submaps.push((rank[j], pts));
        }
    }
    let edges = joining
        .edges
        .iter()
        .filter_map(|e| {
            Some((
                where_is[e.frame_a]?,
                where_is[e.frame_b]?,
                e.gt_adjacent == Some(false),
            ))
        })
        .collect();
    let edges_text = match joining.false_edges() {
        Some(f) => format!("{f} of {} false", plural(joining.edges.len(), "edge")),
        None => format!(
            "{} (no ground truth to check them)",
            plural(joining.edges.len(), "edge")
        ),
    };
    let mut subtitle = format!(
        "{}, largest {:.1} % of the frames; ATE {} joined, {} unjoined; {edges_text}",
        plural(joining.components.len(), "component"),
        100.0 * joining.largest_component_fraction,
        ate_text(joining.joined_ate_rmse),
        ate_text(joining.unjoined_ate_rmse),
    );
    let hidden = joining.components.len() - drawn.len();
    if gt.is_some() && hidden > 0 {
        subtitle.push_str(&format!(
            " ({hidden} too small or straight to align not drawn)"
        ));
    }
    let map = JoinedMap {
        title: format!(
            "joined map: {}",
            run_label(ctx, descriptor, joining.threshold)
        ),
        subtitle,
        gt: gt_xy.to_vec(),
        submaps,
        edges,
    };
    render(
        &map,
        (1000, 800),
        "joined_map".into(),
        "The joined map coloured by original submap, edges the ground truth does not confirm in red".into(),
    )
}

struct Tradeoff {
    title: String,
    points: Vec<TradeoffPoint>,
    chosen: f64,
    unjoined: Option<f64>,
}

impl Draw for Tradeoff {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&self.title, ("sans-serif", 20)).map_err(err)?;
        let has_ate = self.points.iter().any(|p| p.joined_ate_rmse.is_some());
        let (w, h) = root.dim_in_pixel();
        let (top, bottom) = if has_ate {
            root.split_vertically(h / 2)
        } else {
            (root.clone(), root.shrink((0, h), (w, 0)))
        };
        let xs = self.points.iter().map(|p| p.threshold).chain([self.chosen]);
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let pad = ((hi - lo) * 0.03).max(1e-9);
        let x_range = (lo - pad)..(hi + pad);
        let vline = |y0: f64, y1: f64| {
            DashedLineSeries::new(
                vec![(self.chosen, y0), (self.chosen, y1)],
                6,
                4,
                RGBColor(120, 120, 120).stroke_width(1),
            )
        };
        let mut chart = ChartBuilder::on(&top)
            .margin(12)
            .x_label_area_size(if has_ate { 10 } else { 40 })
            .y_label_area_size(60)
            .build_cartesian_2d(x_range.clone(), 0f64..1.02f64)
            .map_err(err)?;
        chart
            .configure_mesh()
            .y_desc("largest component (share of frames)")
            .x_desc(if has_ate { "" } else { "threshold" })
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(err)?;
        let blue = RGBColor(31, 119, 180);
        let pts: Vec<(f64, f64)> = self
            .points
            .iter()
            .map(|p| (p.threshold, p.largest_component_fraction))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), blue.stroke_width(2)))
            .map_err(err)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, blue.filled())))
            .map_err(err)?;
        chart.draw_series(vline(0.0, 1.02)).map_err(err)?;
        if !has_ate {
            return Ok(());
        }
        let ates: Vec<f64> = self
            .points
            .iter()
            .flat_map(|p| [p.joined_ate_rmse, p.largest_ate_rmse])
            .chain([self.unjoined])
            .flatten()
            .collect();
        // A logarithmic axis (whole decades, at most four below the top) when the errors
        // span more than a factor of 30, as they do once false edges join.
        let hi = ates.iter().fold(0.0f64, |a, &b| a.max(b)).max(1e-9);
        let lo = ates.iter().copied().filter(|&v| v > 0.0).fold(hi, f64::min);
        let log = hi / lo > 30.0;
        let (y0, y1) = if log {
            (
                lo.max(hi * 1e-4).log10().floor(),
                hi.log10().ceil().max(lo.log10().floor() + 1.0),
            )
        } else {
            (0.0, hi * 1.08)
        };
        let y = move |v: f64| {
            if log {
                v.max(10f64.powf(y0)).log10()
            } else {
                v
            }
        };
        let top_y = y1;
        let mut chart = ChartBuilder::on(&bottom)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x_range.clone(), y0..y1)
            .map_err(err)?;
        let decade = |v: &f64| {
            let x = 10f64.powf(*v);
            if x >= 1.0 {
                format!("{x:.0}")
            } else {
                format!("{x}")
            }
        };
        let mut mesh = chart.configure_mesh();
        mesh.x_desc("threshold")
            .y_desc(if log {
                "ATE RMSE (m, log scale)"
            } else {
                "ATE RMSE (m)"
            })
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215));
        if log {
            mesh.y_labels((y1 - y0) as usize + 1)
                .y_label_formatter(&decade);
        }
        mesh.draw().map_err(err)?;
        let orange = RGBColor(255, 127, 14);
        let joined: Vec<(f64, f64)> = self
            .points
            .iter()
            .filter_map(|p| Some((p.threshold, y(p.joined_ate_rmse?))))
            .collect();
        let largest: Vec<(f64, f64)> = self
            .points
            .iter()
            .filter_map(|p| Some((p.threshold, y(p.largest_ate_rmse?))))
            .collect();
        chart
            .draw_series(LineSeries::new(
                joined.iter().copied(),
                orange.stroke_width(2),
            ))
            .map_err(err)?
            .label("all components")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], orange.stroke_width(2))
            });
        chart
            .draw_series(DashedLineSeries::new(
                largest.iter().copied(),
                8,
                4,
                blue.stroke_width(2),
            ))
            .map_err(err)?
            .label("largest component")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2))
            });
        if let Some(u) = self.unjoined {
            let grey = RGBColor(120, 120, 120);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(x_range.start, y(u)), (x_range.end, y(u))],
                    3,
                    3,
                    grey.stroke_width(2),
                ))
                .map_err(err)?
                .label("unjoined submaps")
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(2))
                });
        }
        chart.draw_series(vline(y0, top_y)).map_err(err)?;
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 12)
    }
}

/// The largest component's share of the frames and the ATE over the threshold, the chosen
/// threshold dashed.
pub fn tradeoff_figure(
    ctx: &JoinContext,
    descriptor: Option<&str>,
    joining: &Joining,
    points: &[TradeoffPoint],
) -> Result<Figure> {
    let rule = match descriptor.filter(|_| ctx.options.rule.uses_descriptors()) {
        Some(d) => format!("{} ({d})", ctx.options.rule),
        None => ctx.options.rule.to_string(),
    };
    let t = Tradeoff {
        title: format!("joining over the threshold: {rule}"),
        points: points.to_vec(),
        chosen: joining.threshold,
        unjoined: joining.unjoined_ate_rmse,
    };
    render(
        &t,
        (900, 700),
        "tradeoff".into(),
        "The largest component's share of the frames and the ATE over the threshold".into(),
    )
}
