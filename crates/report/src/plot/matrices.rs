//! The matrices of the pipeline at one threshold (the paper's Fig. 4): `S`, `A`, `R`
//! (right and wrong joins) and `R_gt`.

use ndarray::Array2;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::legend::{Legend, Swatch};
use super::style::{
    FALSE_RED, LABEL_PT, TEXT_PT, TRUE_GREEN, TWO_COLUMN, font, pt, stroke, tick_label, titled,
};
use super::{Draw, Drawn, Figure, err};
use submerge_core::error::Result;
use submerge_core::evaluate::RuleResult;
use submerge_core::submaps::Submaps;
use submerge_core::sweep::CurvePoint;

/// The four panels, rows and columns in time order.
struct Matrices {
    title: String,
    /// Below the panels: which descriptor is drawn, and why.
    note: String,
    /// The submap ids in time order (the axes' labels).
    ids: Vec<i64>,
    s: Vec<Vec<f64>>,
    /// What `s` holds, with its unit: the colour bar's description.
    s_desc: String,
    a: Vec<Vec<bool>>,
    r: Vec<Vec<bool>>,
    r_gt: Vec<Vec<bool>>,
}

/// The width of the colour bar's strip, in points.
const BAR_STRIP_PT: f64 = 44.0;

/// The height of the strip of keys and notes below the panels, in points.
const KEY_PT: f64 = 32.0;

/// The ends of the colour scale: the least and largest distance off the diagonal.
fn scale(s: &[Vec<f64>]) -> (f64, f64) {
    let (lo, hi) = s
        .iter()
        .enumerate()
        .flat_map(|(i, row)| row.iter().enumerate().filter(move |(j, _)| *j != i))
        .filter(|(_, v)| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, &v)| {
            (a.min(v), b.max(v))
        });
    if lo.is_finite() && hi > lo {
        (lo, hi)
    } else if lo.is_finite() {
        (lo, lo + 1.0)
    } else {
        (0.0, 1.0)
    }
}

/// The colour of distance `v` on the scale `lo..hi` (viridis: dark is similar; light grey
/// when it is not a number).
fn shade(v: f64, (lo, hi): (f64, f64)) -> RGBColor {
    if !v.is_finite() {
        return RGBColor(235, 235, 235);
    }
    let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
    ViridisRGB.get_color(t as f32)
}

/// One axis of an `m x m` matrix: values `0..m`, a key point at the centre of every
/// `step`-th cell (counted from the top when `flip`).
#[derive(Debug, Clone, Copy)]
struct Cells {
    m: usize,
    step: usize,
    flip: bool,
}

impl Ranged for Cells {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.range()).map(value, limit)
    }

    fn key_points<H: KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        let m = self.m;
        (0..m)
            .step_by(self.step.max(1))
            .map(|c| if self.flip { (m - 1 - c) as f64 } else { c as f64 } + 0.5)
            .collect()
    }

    fn range(&self) -> std::ops::Range<f64> {
        0.0..self.m.max(1) as f64
    }
}

impl Matrices {
    /// The fill of cell `(i, j)` of panel `k`.
    fn fill(&self, k: usize, i: usize, j: usize, range: (f64, f64)) -> RGBColor {
        match k {
            0 if i == j => WHITE,
            0 => shade(self.s[i][j], range),
            1 if self.a[i][j] => BLACK,
            2 if self.r[i][j] && self.r_gt[i][j] => TRUE_GREEN,
            2 if self.r[i][j] => FALSE_RED,
            3 if self.r_gt[i][j] => BLACK,
            _ => WHITE,
        }
    }

    /// One matrix panel with the submap ids on its axes (every `step`-th, at the cells'
    /// centres; row 0 at the top).
    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        k: usize,
        caption: &str,
        range: (f64, f64),
    ) -> Drawn {
        let m = self.ids.len();
        let (w, _) = area.dim_in_pixel();
        let room = (w as f64 - pt(30.0) as f64).max(1.0);
        // room for the widest id and a gap per label
        let widest = self
            .ids
            .iter()
            .map(|id| font(TEXT_PT).box_size(&id.to_string()).map_or(0, |s| s.0))
            .max()
            .unwrap_or(0);
        let per_label = (widest + pt(5.0)) as f64;
        let step = ((m as f64 * per_label) / room).ceil().max(1.0) as usize;
        let cells = |flip| Cells { m, step, flip };
        let ids = self.ids.clone();
        let label = move |v: &f64, flip: bool| {
            let c = (v - 0.5).round();
            match (c >= 0.0 && (c as usize) < ids.len(), flip) {
                (true, false) => ids[c as usize].to_string(),
                (true, true) => ids[ids.len() - 1 - c as usize].to_string(),
                (false, _) => String::new(),
            }
        };
        let (x_label, y_label) = (label.clone(), label);
        let mut chart = ChartBuilder::on(area)
            .caption(caption, font(LABEL_PT))
            .margin(pt(4.0))
            .x_label_area_size(pt(22.0))
            .y_label_area_size(pt(20.0))
            .build_cartesian_2d(cells(false), cells(true))
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_label_formatter(&|v| x_label(v, false))
            .y_label_formatter(&|v| y_label(v, true))
            .x_desc("submap")
            .label_style(font(TEXT_PT))
            .axis_desc_style(font(TEXT_PT))
            .set_all_tick_mark_size(pt(2.0))
            .axis_style(stroke(RGBColor(120, 120, 120), 0.5))
            .draw()
            .map_err(err)?;
        let cells = (0..m).flat_map(|i| (0..m).map(move |j| (i, j)));
        chart
            .draw_series(cells.map(|(i, j)| {
                let (x, y) = (j as f64, (m - 1 - i) as f64);
                Rectangle::new(
                    [(x, y), (x + 1.0, y + 1.0)],
                    self.fill(k, i, j, range).filled(),
                )
            }))
            .map_err(err)?;
        Ok(())
    }

    /// The colour bar of the first panel, with its ticks and description.
    fn colour_bar<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        (lo, hi): (f64, f64),
    ) -> Drawn {
        let mut chart = ChartBuilder::on(area)
            .margin_top(pt(LABEL_PT + 8.0))
            .margin_bottom(pt(26.0))
            .margin_left(pt(2.0))
            .right_y_label_area_size(pt(30.0))
            .build_cartesian_2d(0f64..1f64, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(5)
            .y_label_formatter(&tick_label)
            .y_desc(self.s_desc.as_str())
            .label_style(font(TEXT_PT))
            .axis_desc_style(font(TEXT_PT))
            .set_all_tick_mark_size(pt(2.0))
            .axis_style(stroke(RGBColor(120, 120, 120), 0.5))
            .draw()
            .map_err(err)?;
        let n = 64;
        chart
            .draw_series((0..n).map(|k| {
                let (a, b) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
                let (y0, y1) = (lo + a * (hi - lo), lo + b * (hi - lo));
                let c = shade((y0 + y1) / 2.0, (lo, hi));
                Rectangle::new([(0.0, y0), (1.0, y1)], c.filled())
            }))
            .map_err(err)?;
        Ok(())
    }
}

impl Draw for Matrices {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let root = titled(root, &self.title)?;
        let (w, h) = root.dim_in_pixel();
        let (body, key) = root.split_vertically(h - pt(KEY_PT));
        let panel_w = (w - pt(BAR_STRIP_PT)) / 4;
        let breaks = [
            panel_w,
            panel_w + pt(BAR_STRIP_PT),
            2 * panel_w + pt(BAR_STRIP_PT),
            3 * panel_w + pt(BAR_STRIP_PT),
        ];
        let areas = body.split_by_breakpoints(breaks.map(|b| b as i32), [] as [i32; 0]);
        let range = scale(&self.s);
        let captions = [
            "S (distance)",
            "A (joined)",
            "R (joined by A)",
            "R_gt (same place)",
        ];
        self.panel(&areas[0], 0, captions[0], range)?;
        self.colour_bar(&areas[1], range)?;
        for k in 1..4 {
            self.panel(&areas[k + 1], k, captions[k], range)?;
        }
        let mut legend = Legend::default();
        legend.push("joined, same place", Swatch::Cell(BLACK));
        legend.push("right join", Swatch::Cell(TRUE_GREEN));
        legend.push("wrong join", Swatch::Cell(FALSE_RED));
        let (_, lh) = legend.size(3);
        legend.draw_at(&key, (pt(4.0) as i32, 0), 3)?;
        let style = font(TEXT_PT)
            .color(&RGBColor(70, 70, 70))
            .pos(Pos::new(HPos::Left, VPos::Top));
        key.draw_text(
            &self.note,
            &style,
            (pt(6.0) as i32, lh as i32 + pt(3.0) as i32),
        )
        .map_err(err)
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
    /// What `s` holds, with its unit (the colour bar's description).
    pub s_desc: &'a str,
    /// Which descriptor is drawn and why, shown below the panels.
    pub note: &'a str,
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
        note: data.note.to_string(),
        ids: order.iter().map(|&i| submaps.ids[i]).collect(),
        s_desc: data.s_desc.to_string(),
        s: order
            .iter()
            .map(|&i| order.iter().map(|&j| data.s[[i, j]]).collect())
            .collect(),
        a: pick(&|i, j| data.a[[i, j]]),
        r: pick(&|i, j| data.reach[i] == data.reach[j]),
        r_gt: pick(&|i, j| data.gt_class[i] == data.gt_class[j]),
    };
    super::render_crisp(
        &fig,
        (TWO_COLUMN, 2.75),
        format!("matrices_{dataset}"),
        format!(
            "{dataset}: S, A, R and R_gt of {label} at tau = {threshold}, submaps in time order"
        ),
    )
}
