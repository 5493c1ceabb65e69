//! Curves in the unit square: precision over coverage of every rule of a dataset (the
//! paper's Fig. 5) and precision over recall of frame-level VPR methods (Fig. 2).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::style::{color, draw_legend};
use super::{Draw, Figure, err, render};
use crate::error::Result;
use crate::evaluate::RuleResult;
use crate::rules::{COMB1, COMB2, Rule};
use crate::sweep::SlamMerging;

/// One curve: label, points (coverage, precision) with (0, 1) first, colour, dash pattern.
type CurveLine = (String, Vec<(f64, f64)>, RGBColor, Option<(u32, u32)>);

/// A labelled point drawn over the curves: the SLAM system's own merging (Fig. 5).
type Marker = (String, (f64, f64));

/// Curves over one unit square.
struct Curves {
    title: String,
    lines: Vec<CurveLine>,
    x_desc: &'static str,
    marker: Option<Marker>,
}

impl Draw for Curves {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(58)
            .build_cartesian_2d(0f64..1f64, 0f64..1.02f64)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(self.x_desc)
            .y_desc("precision")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(err)?;
        for (label, pts, c, dash) in &self.lines {
            let style = c.stroke_width(2);
            let series = match dash {
                None => chart.draw_series(LineSeries::new(pts.iter().copied(), style)),
                Some((size, gap)) => chart.draw_series(DashedLineSeries::new(
                    pts.iter().copied(),
                    *size,
                    *gap,
                    style,
                )),
            }
            .map_err(err)?;
            // two strokes in the legend, so that dashed rules look dashed there too
            let (a, b) = match dash {
                None => ((0, 11), (11, 22)),
                Some((size, _)) if *size >= 8 => ((0, 9), (13, 22)),
                Some(_) => ((0, 4), (9, 13)),
            };
            series.label(label.as_str()).legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(a.0, 0), (a.1, 0)], style)
                    + PathElement::new(vec![(b.0, 0), (b.1, 0)], style)
            });
        }
        if let Some((label, (x, y))) = &self.marker {
            // a gold triangle edged in black, in the plot and in the legend
            let gold = RGBColor(255, 200, 0);
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((*x, *y))
                        + TriangleMarker::new((0, 0), 9, BLACK.filled())
                        + TriangleMarker::new((0, 0), 6, gold.filled()),
                ))
                .map_err(err)?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    EmptyElement::at((x + 11, y))
                        + TriangleMarker::new((0, 0), 7, BLACK.filled())
                        + TriangleMarker::new((0, 0), 4, gold.filled())
                });
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerLeft, 13)
    }
}

/// The dash pattern of a rule: solid for `time` and `vpr`, dashed for the combined rules.
fn dash_of(rule: &Rule) -> Option<(u32, u32)> {
    match rule {
        Rule::Time | Rule::Vpr => None,
        Rule::Combined(c) if *c == COMB1 => Some((10, 5)),
        Rule::Combined(c) if *c == COMB2 => Some((3, 4)),
        Rule::Combined(_) => Some((14, 4)),
    }
}

/// Precision-coverage curves of every rule and descriptor of one dataset (Fig. 5), with
/// the point of the SLAM system's own merging when it is known.
pub fn curves_figure(
    dataset: &str,
    results: &[RuleResult],
    slam_merging: Option<&SlamMerging>,
) -> Result<Figure> {
    let mut descriptors: Vec<String> = Vec::new();
    for r in results {
        if let Some(d) = &r.descriptor
            && !descriptors.contains(d)
        {
            descriptors.push(d.clone());
        }
    }
    let lines = results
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
    render(
        &Curves {
            title: format!("{dataset}: precision over coverage"),
            lines,
            x_desc: "coverage",
            marker: slam_merging.map(|m| {
                (
                    format!(
                        "SLAM's own merging (c {:.3}, p {:.3})",
                        m.coverage, m.precision
                    ),
                    (m.coverage, m.precision),
                )
            }),
        },
        (900, 650),
        format!("curves_{dataset}"),
        format!(
            "{dataset}: precision-coverage curves of all rules (colour: descriptor; line: rule)"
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
    let mut fig = render(
        &Curves {
            title: title.to_string(),
            lines,
            x_desc: "recall",
            marker: None,
        },
        (900, 650),
        "pr".into(),
        title.to_string(),
    )?;
    fig.caption = format!("{title}: precision over recall");
    Ok(fig)
}
