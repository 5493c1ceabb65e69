//! Curves in the unit square: precision over coverage of every rule of a dataset (the
//! paper's Fig. 5) and precision over recall of frame-level VPR methods (Fig. 2).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::legend::{Legend, Mark, Swatch, draw_mark};
use super::palette::color;
use super::style::{ONE_COLUMN, draw_mesh, inches, pt, stroke, titled};
use super::{Draw, Drawn, Figure, err, render};
use submerge_core::error::Result;
use submerge_core::evaluate::RuleResult;
use submerge_core::rules::{COMB1, COMB2, Rule};
use submerge_core::sweep::SlamMerging;

/// One curve: label, points (coverage, precision) with (0, 1) first, colour, dash pattern
/// in points.
type CurveLine = (String, Vec<(f64, f64)>, RGBColor, Option<(f64, f64)>);

/// A labelled point drawn over the curves: the SLAM system's own merging (Fig. 5).
type Marker = (String, (f64, f64));

/// Points drawn on the curves in their colours, a mark per rule, with one legend entry per
/// mark: the transferred operating points.
type Marks = (String, Mark, Vec<(RGBColor, (f64, f64))>);

/// The width of the curves, in points.
const CURVE_PT: f64 = 1.25;

/// The gold of the SLAM system's own merging.
const GOLD: RGBColor = RGBColor(255, 200, 0);

/// The height of the axes of a curves figure, in inches.
const AXES_HEIGHT: f64 = 2.9;

/// The gap between the axes and a legend below them, in points.
const LEGEND_GAP_PT: f64 = 6.0;

/// The left and bottom label areas of a curves figure, in points.
const LABEL_AREAS: (f64, f64) = (30.0, 26.0);

/// Curves over one unit square.
struct Curves {
    title: String,
    lines: Vec<CurveLine>,
    x_desc: &'static str,
    marker: Option<Marker>,
    dots: Vec<Marks>,
}

impl Curves {
    /// The legend: one entry per curve, then the marker.
    fn legend(&self) -> Legend {
        let mut legend = Legend::default();
        for (label, _, c, dash) in &self.lines {
            let swatch = Swatch::Line {
                color: *c,
                width: CURVE_PT,
                dash: *dash,
            };
            legend.push(label.clone(), swatch);
        }
        // in the order of the rules: circles (time, vpr) first
        for (label, mark, _) in self.dots.iter().rev() {
            legend.push(label.clone(), Swatch::Mark(*mark, BLACK));
        }
        if let Some((label, _)) = &self.marker {
            legend.push(label.clone(), Swatch::Triangle(GOLD));
        }
        legend
    }

    /// Where the legend goes: `None` inside the axes, else the columns of a strip below.
    fn legend_below(&self) -> Option<usize> {
        let width = inches(ONE_COLUMN, 0.0).0 - pt(LABEL_AREAS.0 + 12.0);
        let legend = self.legend();
        let plot = (width, inches(0.0, AXES_HEIGHT).1 - pt(LABEL_AREAS.1 + 20.0));
        (!legend.fits_inside(plot)).then(|| legend.columns_within(width, 2))
    }

    /// The figure's size in inches: the axes, and the legend's strip when it is below.
    fn size(&self) -> (f64, f64) {
        // the strip and its gap, so that the axes are as tall either way
        let strip = self.legend_below().map_or(0.0, |cols| {
            (self.legend().size(cols).1 + pt(LEGEND_GAP_PT)) as f64 / pt(72.0) as f64
        });
        (ONE_COLUMN, AXES_HEIGHT + strip + 0.08)
    }
}

impl Draw for Curves {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let root = titled(root, &self.title)?;
        let legend = self.legend();
        let below = self.legend_below();
        let (axes, strip) = match below {
            Some(cols) => {
                let h = root.dim_in_pixel().1 as i32
                    - legend.size(cols).1 as i32
                    - pt(LEGEND_GAP_PT) as i32;
                let (a, b) = root.split_vertically(h.max(1));
                (a, Some(b))
            }
            None => (root.clone(), None),
        };
        let mut chart = ChartBuilder::on(&axes)
            .margin(pt(6.0))
            .x_label_area_size(pt(LABEL_AREAS.1))
            .y_label_area_size(pt(LABEL_AREAS.0))
            .build_cartesian_2d(0f64..1f64, 0f64..1.02f64)
            .map_err(err)?;
        draw_mesh(&mut chart, self.x_desc, "precision", true)?;
        for (_, pts, c, dash) in &self.lines {
            let style = stroke(*c, CURVE_PT);
            match dash {
                None => chart.draw_series(LineSeries::new(pts.iter().copied(), style)),
                Some((size, gap)) => chart.draw_series(DashedLineSeries::new(
                    pts.iter().copied(),
                    pt(*size),
                    pt(*gap),
                    style,
                )),
            }
            .map_err(err)?;
        }
        // each in its curve's colour, the largest marks first
        let plot = chart.plotting_area();
        let (area, base) = (plot.strip_coord_spec(), plot.get_base_pixel());
        for (_, mark, points) in &self.dots {
            for (c, p) in points {
                let (x, y) = chart.backend_coord(p);
                draw_mark(&area, *mark, *c, (x - base.0, y - base.1))?;
            }
        }
        // the SLAM system's own point over them: one marker, the one the legend names
        if let Some((_, (x, y))) = &self.marker {
            // a gold triangle edged in black
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((*x, *y))
                        + TriangleMarker::new((0, 0), pt(5.0), BLACK.filled())
                        + TriangleMarker::new((0, 0), pt(3.5), GOLD.filled()),
                ))
                .map_err(err)?;
        }
        match (strip, below) {
            (Some(area), Some(cols)) => {
                let (w, _) = legend.size(cols);
                let x = (area.dim_in_pixel().0 as i32 - w as i32) / 2;
                legend.draw_at(&area, (x.max(0), 0), cols)
            }
            _ => {
                // the markers count as data the legend must not cover
                let mut marker: Vec<(f64, f64)> = self.marker.iter().map(|m| m.1).collect();
                marker.extend(self.dots.iter().flat_map(|d| d.2.iter().map(|p| p.1)));
                let mut lines: Vec<&[(f64, f64)]> =
                    self.lines.iter().map(|l| l.1.as_slice()).collect();
                lines.push(&marker);
                legend.draw_inside(&chart, &lines)
            }
        }
    }
}

/// The mark of a rule's transferred point: a circle for `time` and `vpr` (told apart by
/// colour), a square for `comb1`, a diamond for `comb2`, a triangle for other combined rules.
fn mark_of(rule: &Rule) -> Mark {
    match rule {
        Rule::Time | Rule::Vpr => Mark::Circle,
        r if r.same_parameters(&Rule::Combined(COMB1)) => Mark::Square,
        r if r.same_parameters(&Rule::Combined(COMB2)) => Mark::Diamond,
        Rule::Combined(_) => Mark::Triangle,
    }
}

/// The transferred points of `results` (drawn as `lines`), grouped by mark, the largest
/// marks first; each group's legend names its rules.
fn transferred_marks(
    results: &[RuleResult],
    lines: &[CurveLine],
    t: &TransferredPoints,
) -> Vec<Marks> {
    let mut groups: std::collections::BTreeMap<Mark, (Vec<String>, Vec<_>)> = Default::default();
    for ((r, line), p) in results.iter().zip(lines).zip(&t.points) {
        let Some(p) = p else { continue };
        let (rules, points) = groups.entry(mark_of(&r.rule)).or_default();
        let name = r.rule.to_string();
        if !rules.contains(&name) {
            rules.push(name);
        }
        points.push((line.2, *p));
    }
    groups
        .into_iter()
        .map(|(mark, (rules, points))| {
            // one name, or the two that share the circle; other combined rules together
            let names = match rules.len() {
                1 => rules[0].clone(),
                _ if mark == Mark::Circle => rules.join(", "),
                _ => "other combined rules".into(),
            };
            (format!("{names} at transferred threshold"), mark, points)
        })
        .collect()
}

/// The dash pattern of a rule: solid for `time` and `vpr`, dashed for the combined rules.
fn dash_of(rule: &Rule) -> Option<(f64, f64)> {
    match rule {
        Rule::Time | Rule::Vpr => None,
        r if r.same_parameters(&Rule::Combined(COMB1)) => Some((4.0, 2.0)),
        r if r.same_parameters(&Rule::Combined(COMB2)) => Some((1.25, 1.75)),
        Rule::Combined(_) => Some((6.0, 1.5)),
    }
}

/// The operating points of a dataset's curves at the thresholds transferred from the other
/// datasets: per result (in order) its `(coverage, precision)` when it joins something,
/// and the target precision.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferredPoints {
    /// One per result.
    pub points: Vec<Option<(f64, f64)>>,
    /// The target precision of the transfer.
    pub target_precision: f64,
}

/// Precision-coverage curves of every rule and descriptor of one dataset (Fig. 5), with
/// the point of the SLAM system's own merging when it is known and the points at the
/// transferred thresholds when there are some.
pub fn curves_figure(
    dataset: &str,
    results: &[RuleResult],
    slam_merging: Option<&SlamMerging>,
    transferred: Option<&TransferredPoints>,
) -> Result<Figure> {
    let mut descriptors: Vec<String> = Vec::new();
    for r in results {
        if let Some(d) = &r.descriptor
            && !descriptors.contains(d)
        {
            descriptors.push(d.clone());
        }
    }
    let lines: Vec<CurveLine> = results
        .iter()
        .map(|r| {
            let rule = r.rule.to_string();
            let c = match &r.descriptor {
                None => RGBColor(0, 0, 0),
                Some(d) => color(descriptors.iter().position(|x| x == d).unwrap_or(0)),
            };
            let label = match &r.descriptor {
                Some(d) => format!("{rule} / {d} (AUC {:.3})", r.auc),
                None => format!("{rule} (AUC {:.3})", r.auc),
            };
            let mut pts = vec![(0.0, 1.0)];
            pts.extend(r.curve.points.iter().map(|p| (p.coverage, p.precision)));
            (label, pts, c, dash_of(&r.rule))
        })
        .collect();
    let dots = transferred.map_or_else(Vec::new, |t| transferred_marks(results, &lines, t));
    let curves = Curves {
        title: format!("{dataset}: precision over coverage"),
        lines,
        x_desc: "coverage",
        dots,
        marker: slam_merging.map(|m| {
            (
                format!(
                    "SLAM's own merging (c {:.3}, p {:.3})",
                    m.coverage, m.precision
                ),
                (m.coverage, m.precision),
            )
        }),
    };
    let caption = match transferred {
        Some(t) => format!(
            "; marks: each curve at the threshold transferred from the other datasets for a \
             target precision of {} (circle: time, vpr; square: comb1; diamond: comb2; \
             triangle: other combined rules; none where nothing is joined)",
            crate::transfer::short(t.target_precision)
        ),
        None => String::new(),
    };
    render(
        &curves,
        curves.size(),
        format!("curves_{dataset}"),
        format!(
            "{dataset}: precision-coverage curves of all rules (colour: descriptor; line: rule){caption}"
        ),
    )
}

/// A method's name, AUC and (recall, precision) points.
pub type PrLine = (String, f64, Vec<(f64, f64)>);

/// Precision-recall curves of several methods in one figure (the paper's Fig. 2); each
/// curve starts at the prepended `(R = 0, P = 1)`.
pub fn pr_figure(title: &str, methods: &[PrLine]) -> Result<Figure> {
    let lines = methods
        .iter()
        .enumerate()
        .map(|(k, (name, auc, pts))| {
            let mut p = vec![(0.0, 1.0)];
            p.extend(pts.iter().copied());
            (format!("{name} (AUC {auc:.3})"), p, color(k), None)
        })
        .collect();
    let curves = Curves {
        title: title.to_string(),
        lines,
        x_desc: "recall",
        marker: None,
        dots: Vec::new(),
    };
    let mut fig = render(&curves, curves.size(), "pr".into(), title.to_string())?;
    fig.caption = format!("{title}: precision over recall");
    Ok(fig)
}
