//! The matrices of the pipeline at one threshold (the paper's Fig. 4): `S`, `A`, `R`
//! (right and wrong joins) and `R_gt`.

use ndarray::Array2;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Draw, Figure, err, render};
use crate::error::Result;
use crate::evaluate::RuleResult;
use crate::submaps::Submaps;
use crate::sweep::CurvePoint;

/// The four panels, rows and columns in time order.
struct Matrices {
    title: String,
    s: Vec<Vec<f64>>,
    a: Vec<Vec<bool>>,
    r: Vec<Vec<bool>>,
    r_gt: Vec<Vec<bool>>,
}

impl Draw for Matrices {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&self.title, ("sans-serif", 20)).map_err(err)?;
        let panels = root.split_evenly((1, 4));
        let m = self.s.len();
        let (lo, hi) = self
            .s
            .iter()
            .enumerate()
            .flat_map(|(i, row)| row.iter().enumerate().filter(move |(j, _)| *j != i))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, &v)| {
                (a.min(v), b.max(v))
            });
        let titles = [
            "S_vpr (dark: similar)",
            "A (black: joined)",
            "R (green: right, red: wrong)",
            "R_gt",
        ];
        for (k, panel) in panels.iter().enumerate() {
            let mut chart = ChartBuilder::on(panel)
                .caption(titles[k], ("sans-serif", 14))
                .margin(8)
                .build_cartesian_2d(0f64..m as f64, 0f64..m as f64)
                .map_err(err)?;
            let cells = (0..m).flat_map(|i| (0..m).map(move |j| (i, j)));
            chart
                .draw_series(cells.map(|(i, j)| {
                    let fill: RGBColor = match k {
                        0 if i == j => RGBColor(255, 255, 255),
                        0 => {
                            let t = if hi > lo {
                                (self.s[i][j] - lo) / (hi - lo)
                            } else {
                                0.0
                            };
                            ViridisRGB.get_color(t as f32)
                        }
                        1 if self.a[i][j] => RGBColor(0, 0, 0),
                        2 if self.r[i][j] && self.r_gt[i][j] => RGBColor(44, 160, 44),
                        2 if self.r[i][j] => RGBColor(214, 39, 40),
                        3 if self.r_gt[i][j] => RGBColor(0, 0, 0),
                        _ => RGBColor(255, 255, 255),
                    };
                    let y = (m - 1 - i) as f64;
                    Rectangle::new([(j as f64, y), (j as f64 + 1.0, y + 1.0)], fill.filled())
                }))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(0.0, 0.0), (m as f64, m as f64)],
                    RGBColor(120, 120, 120).stroke_width(1),
                )))
                .map_err(err)?;
        }
        Ok(())
    }
}

/// What the matrices figure shows: one result at one point of its curve.
#[derive(Debug, Clone, Copy)]
pub struct MatrixPanels<'a> {
    /// The rule and descriptor drawn.
    pub result: &'a RuleResult,
    /// The point of its curve drawn.
    pub point: CurvePoint,
    /// The distances of the first panel (`S_vpr`, or `S_time` in seconds).
    pub s: &'a Array2<f64>,
    /// `A` at the point's threshold.
    pub a: &'a Array2<bool>,
    /// The component of each submap under `A` (what `R` joins).
    pub reach: &'a [usize],
    /// The `R_gt` class of each submap.
    pub gt_class: &'a [usize],
}

/// The matrices `S`, `A`, `R` and `R_gt` of one result at one curve point, submaps in time
/// order (Fig. 4).
pub fn matrices_figure(
    dataset: &str,
    submaps: &Submaps,
    data: &MatrixPanels<'_>,
) -> Result<Figure> {
    let order = submaps.in_time_order();
    let pick = |f: &dyn Fn(usize, usize) -> bool| -> Vec<Vec<bool>> {
        order
            .iter()
            .map(|&i| order.iter().map(|&j| f(i, j)).collect())
            .collect()
    };
    let result = data.result;
    let label = match &result.descriptor {
        Some(d) => format!("{} / {d}", result.rule),
        None => result.rule.to_string(),
    };
    let threshold = if data.point.threshold.is_finite() {
        format!("{:.4}", data.point.threshold)
    } else {
        "-inf".into()
    };
    let fig = Matrices {
        title: format!(
            "{dataset}: {label} at tau = {threshold} (coverage {:.2}, precision {:.2})",
            data.point.coverage, data.point.precision
        ),
        s: order
            .iter()
            .map(|&i| order.iter().map(|&j| data.s[[i, j]]).collect())
            .collect(),
        a: pick(&|i, j| data.a[[i, j]]),
        r: pick(&|i, j| data.reach[i] == data.reach[j]),
        r_gt: pick(&|i, j| data.gt_class[i] == data.gt_class[j]),
    };
    render(
        &fig,
        (1400, 420),
        format!("matrices_{dataset}"),
        format!(
            "{dataset}: S, A, R and R_gt of {label} at tau = {threshold}, submaps in time order"
        ),
    )
}
