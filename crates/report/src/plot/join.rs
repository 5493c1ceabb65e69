//! Figures of `join`: the joined map coloured by original submap with the edges that the
//! ground truth does not confirm marked (the paper's Fig. 1 d), and the trade-off of the
//! largest component's share against the ATE over the threshold.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::legend::{Legend, Swatch};
use super::palette::color;
use super::style::{
    FALSE_RED, GT_GREY, ONE_COLUMN, TEXT_PT, TWO_COLUMN, draw_mesh, font, house_mesh, pt, stroke,
    titled,
};
use super::trajectory::{bounds, equal_aspect, project_poses};
use super::{Draw, Drawn, Figure, err, render};
use submerge_core::error::{Result, plural};
use submerge_core::geometry::{Pose, projection};
use submerge_core::join::{JoinContext, Joining, TradeoffPoint};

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
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let root = titled(root, &self.title)?;
        let (w, h) = root.dim_in_pixel();
        let all = self
            .gt
            .iter()
            .chain(self.submaps.iter().flat_map(|(_, p)| p.iter()))
            .copied();
        let (label_x, label_y) = (pt(25.0), pt(34.0));
        let b = equal_aspect(
            bounds(all),
            (w - label_y - pt(12.0)) as f64,
            (h - label_x - pt(28.0)) as f64,
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.subtitle, font(TEXT_PT))
            .margin(pt(5.0))
            .x_label_area_size(label_x)
            .y_label_area_size(label_y)
            .build_cartesian_2d(b.0..b.1, b.2..b.3)
            .map_err(err)?;
        let (x_desc, y_desc) = if self.gt.is_empty() {
            ("x (the reference submap's units)", "y")
        } else {
            ("x (m)", "y (m)")
        };
        draw_mesh(&mut chart, x_desc, y_desc, false)?;
        let mut legend = Legend::default();
        if !self.gt.is_empty() {
            chart
                .draw_series(LineSeries::new(
                    self.gt.iter().copied(),
                    stroke(GT_GREY, 2.0),
                ))
                .map_err(err)?;
            let swatch = Swatch::Line {
                color: GT_GREY,
                width: 2.0,
                dash: None,
            };
            legend.push("ground truth", swatch);
        }
        for (k, pts) in &self.submaps {
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), stroke(color(*k), 1.0)))
                .map_err(err)?;
        }
        self.draw_edges(&mut chart, &mut legend)?;
        let mut lines: Vec<&[(f64, f64)]> = vec![self.gt.as_slice()];
        lines.extend(self.submaps.iter().map(|(_, p)| p.as_slice()));
        legend.draw_inside(&chart, &lines)
    }
}

/// Edge lines as drawn: true ones thin and black, false ones thick and red.
const TRUE_EDGE: (RGBColor, f64) = (BLACK, 0.5);
/// See [`TRUE_EDGE`].
const FALSE_EDGE: (RGBColor, f64) = (FALSE_RED, 1.5);

/// A chart of metric coordinates.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

impl JoinedMap {
    /// Each edge as a segment between its two frames, with the legend of its kinds.
    fn draw_edges<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        legend: &mut Legend,
    ) -> Drawn {
        for &(p, q, false_edge) in &self.edges {
            let (c, width) = if false_edge { FALSE_EDGE } else { TRUE_EDGE };
            let mark = |at| {
                if false_edge {
                    Cross::new(at, pt(3.0), stroke(c, width)).into_dyn()
                } else {
                    Circle::new(at, pt(1.5), c.filled()).into_dyn()
                }
            };
            chart
                .draw_series([p, q].into_iter().map(mark))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![p, q],
                    stroke(c, width),
                )))
                .map_err(err)?;
        }
        for (false_edge, label) in [
            (false, "edge (the frames it rests on)"),
            (true, "edge the ground truth does not confirm"),
        ] {
            if self.edges.iter().any(|e| e.2 == false_edge) {
                let (color, width) = if false_edge { FALSE_EDGE } else { TRUE_EDGE };
                let dash = None;
                legend.push(label, Swatch::Line { color, width, dash });
            }
        }
        Ok(())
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
    let gt = ctx.input.gt_poses.as_ref();
    let drawn = drawn_components(joining, gt.is_some());
    // One projection for everything, so that the frames line up with the grey path.
    let mut all: Vec<Pose> = gt.cloned().unwrap_or_default();
    let gt_len = all.len();
    for (_, p) in &drawn {
        all.extend(p.iter().copied());
    }
    let projected = project_poses(&all, projection::axis_plane);
    let (gt_xy, mut rest) = projected.split_at(gt_len);
    let rank = colour_ranks(ctx);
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
    let hidden = joining.components.len() - drawn.len();
    let subtitle = joined_subtitle(joining, if gt.is_some() { hidden } else { 0 });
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
        (TWO_COLUMN, 5.0),
        "joined_map".into(),
        "The joined map coloured by original submap, edges the ground truth does not confirm in red".into(),
    )
}

/// The positions to draw per component (its index and poses): aligned to the ground truth
/// where it `has_gt` and the component could be aligned, else only the largest, as it is.
fn drawn_components(joining: &Joining, has_gt: bool) -> Vec<(usize, Vec<Pose>)> {
    let mut drawn = Vec::new();
    for (k, c) in joining.components.iter().enumerate() {
        let poses = match (has_gt, c.ate) {
            (true, Some(ate)) => c
                .poses
                .iter()
                .map(|p| ate.alignment.apply_pose(p))
                .collect(),
            (true, None) => continue,
            (false, _) if k == 0 => c.poses.clone(),
            (false, _) => continue,
        };
        drawn.push((k, poses));
    }
    drawn
}

/// The colour of each submap: its rank by first frame, as in the trajectory figure.
fn colour_ranks(ctx: &JoinContext) -> Vec<usize> {
    let mut order: Vec<usize> = (0..ctx.submaps.len()).collect();
    order.sort_by_key(|&a| ctx.submaps.first[a]);
    let mut rank = vec![0; order.len()];
    for (r, &j) in order.iter().enumerate() {
        rank[j] = r;
    }
    rank
}

/// Components, the largest, the ATEs and the edges in words; `hidden` components that
/// could not be aligned are named.
fn joined_subtitle(joining: &Joining, hidden: usize) -> String {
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
    if hidden > 0 {
        subtitle.push_str(&format!(
            " ({hidden} too small or straight to align not drawn)"
        ));
    }
    subtitle
}

struct Tradeoff {
    title: String,
    points: Vec<TradeoffPoint>,
    chosen: f64,
    unjoined: Option<f64>,
}

impl Draw for Tradeoff {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let root = titled(root, &self.title)?;
        let has_ate = self.points.iter().any(|p| p.joined_ate_rmse.is_some());
        let (w, h) = root.dim_in_pixel();
        let (top, bottom) = if has_ate {
            root.split_vertically(h / 2)
        } else {
            (root.clone(), root.shrink((0, h), (w, 0)))
        };
        let x_range = self.x_range();
        self.draw_share(&top, x_range.clone(), has_ate)?;
        if has_ate {
            self.draw_ate(&bottom, x_range)?;
        }
        Ok(())
    }
}

/// The ATE axis: linear from 0, or logarithmic in whole decades (`y0..y1` are then their
/// exponents).
struct AteAxis {
    log: bool,
    y0: f64,
    y1: f64,
}

impl AteAxis {
    /// A logarithmic axis (whole decades, at most four below the top) when the errors
    /// span more than a factor of 30, as they do once false edges join.
    fn of(ates: &[f64]) -> Self {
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
        AteAxis { log, y0, y1 }
    }

    /// Where an error is drawn on the axis.
    fn y(&self, v: f64) -> f64 {
        if self.log {
            v.max(10f64.powf(self.y0)).log10()
        } else {
            v
        }
    }

    /// The mesh: a decade per label when logarithmic.
    fn draw_mesh<DB: DrawingBackend>(&self, chart: &mut Chart<'_, DB>) -> Drawn {
        let decade = |v: &f64| {
            let x = 10f64.powf(*v);
            if x >= 1.0 {
                format!("{x:.0}")
            } else {
                format!("{x}")
            }
        };
        let mut mesh = chart.configure_mesh();
        house_mesh(&mut mesh)
            .x_desc("threshold")
            .y_desc(if self.log {
                "ATE RMSE (m, log)"
            } else {
                "ATE RMSE (m)"
            });
        if self.log {
            mesh.y_labels((self.y1 - self.y0) as usize + 1)
                .y_label_formatter(&decade);
        }
        mesh.draw().map_err(err)
    }
}

impl Tradeoff {
    /// The thresholds of the points and the chosen one, padded by 3 %.
    fn x_range(&self) -> std::ops::Range<f64> {
        let xs = self.points.iter().map(|p| p.threshold).chain([self.chosen]);
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let pad = ((hi - lo) * 0.03).max(1e-9);
        (lo - pad)..(hi + pad)
    }

    /// The chosen threshold, dashed grey from `y0` to `y1`.
    fn draw_chosen<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        y0: f64,
        y1: f64,
    ) -> Drawn {
        let line = DashedLineSeries::new(
            vec![(self.chosen, y0), (self.chosen, y1)],
            pt(3.0),
            pt(2.0),
            stroke(RGBColor(120, 120, 120), 0.75),
        );
        chart.draw_series(line).map(|_| ()).map_err(err)
    }

    /// The largest component's share over the threshold (the x axis labelled when no ATE
    /// panel follows).
    fn draw_share<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        x_range: std::ops::Range<f64>,
        has_ate: bool,
    ) -> Drawn {
        let mut chart = ChartBuilder::on(area)
            .margin(pt(6.0))
            .x_label_area_size(if has_ate { pt(6.0) } else { pt(24.0) })
            .y_label_area_size(pt(34.0))
            .build_cartesian_2d(x_range, 0f64..1.02f64)
            .map_err(err)?;
        draw_mesh(
            &mut chart,
            if has_ate { "" } else { "threshold" },
            "largest component (share)",
            true,
        )?;
        let blue = color(0);
        let pts: Vec<(f64, f64)> = self
            .points
            .iter()
            .map(|p| (p.threshold, p.largest_component_fraction))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), stroke(blue, 1.25)))
            .map_err(err)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, pt(1.5), blue.filled())))
            .map_err(err)?;
        self.draw_chosen(&mut chart, 0.0, 1.02)
    }

    /// The ATE of all components, of the largest, and of the unjoined submaps over the
    /// threshold.
    fn draw_ate<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        x_range: std::ops::Range<f64>,
    ) -> Drawn {
        let ates: Vec<f64> = self
            .points
            .iter()
            .flat_map(|p| [p.joined_ate_rmse, p.largest_ate_rmse])
            .chain([self.unjoined])
            .flatten()
            .collect();
        let axis = AteAxis::of(&ates);
        let mut chart = ChartBuilder::on(area)
            .margin(pt(6.0))
            .x_label_area_size(pt(24.0))
            .y_label_area_size(pt(34.0))
            .build_cartesian_2d(x_range.clone(), axis.y0..axis.y1)
            .map_err(err)?;
        axis.draw_mesh(&mut chart)?;
        let (blue, orange) = (color(0), color(1));
        let mut legend = Legend::default();
        let over = |ate: fn(&TradeoffPoint) -> Option<f64>| -> Vec<(f64, f64)> {
            self.points
                .iter()
                .filter_map(|p| Some((p.threshold, axis.y(ate(p)?))))
                .collect()
        };
        let joined = over(|p| p.joined_ate_rmse);
        let largest = over(|p| p.largest_ate_rmse);
        chart
            .draw_series(LineSeries::new(
                joined.iter().copied(),
                stroke(orange, 1.25),
            ))
            .map_err(err)?;
        let line = |color, dash| Swatch::Line {
            color,
            width: 1.25,
            dash,
        };
        legend.push("all components", line(orange, None));
        let dash = (4.0, 2.0);
        chart
            .draw_series(DashedLineSeries::new(
                largest.iter().copied(),
                pt(dash.0),
                pt(dash.1),
                stroke(blue, 1.25),
            ))
            .map_err(err)?;
        legend.push("largest component", line(blue, Some(dash)));
        let mut lines = vec![joined, largest];
        if let Some(u) = self.unjoined {
            let grey = RGBColor(120, 120, 120);
            let flat = vec![(x_range.start, axis.y(u)), (x_range.end, axis.y(u))];
            let dots = (1.25, 1.25);
            chart
                .draw_series(DashedLineSeries::new(
                    flat.clone(),
                    pt(dots.0),
                    pt(dots.1),
                    stroke(grey, 1.25),
                ))
                .map_err(err)?;
            legend.push("unjoined submaps", line(grey, Some(dots)));
            lines.push(flat);
        }
        self.draw_chosen(&mut chart, axis.y0, axis.y1)?;
        let lines: Vec<&[(f64, f64)]> = lines.iter().map(Vec::as_slice).collect();
        legend.draw_inside(&chart, &lines)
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
        (ONE_COLUMN, 4.2),
        "tradeoff".into(),
        "The largest component's share of the frames and the ATE over the threshold".into(),
    )
}
