//! Legends in the house style: swatches drawn as their series are (the same colour, width
//! and dash pattern), a translucent background, placed inside the plotting area where they
//! cover the fewest data points ([`Legend::draw_inside`]), or in rows below the axes when
//! they would cover too much ([`Legend::draw_at`] into a reserved strip).

use super::Drawn;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::err;
use super::style::{TEXT_PT, font, pt, stroke};

/// How a legend entry shows its series.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Swatch {
    /// A line of `width` points, dashed `(dash, gap)` points when given.
    Line {
        color: RGBColor,
        width: f64,
        dash: Option<(f64, f64)>,
    },
    /// A triangle of `fill` edged in black.
    Triangle(RGBColor),
    /// A point marker, white inside, edged in a colour.
    Mark(Mark, RGBColor),
    /// A filled square (a matrix cell).
    Cell(RGBColor),
}

/// The entries of a legend, in order.
#[derive(Debug, Clone, Default)]
pub(crate) struct Legend {
    pub entries: Vec<(String, Swatch)>,
}

/// The swatch's length, the gaps and the row height, in points.
const SWATCH_PT: f64 = 16.0;
const GAP_PT: f64 = 4.0;
const PAD_PT: f64 = 3.0;
const ROW_PT: f64 = TEXT_PT * 1.4;

/// The shape of a point marker, one per joining rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Mark {
    /// The largest: drawn first, so smaller marks on the same point stay visible.
    Diamond,
    /// A square.
    Square,
    /// A triangle pointing down.
    Triangle,
    /// The smallest.
    Circle,
}

impl Mark {
    /// The outline's vertices around `(x, y)`, in SVG units.
    fn outline(self, (x, y): (i32, i32)) -> Vec<(i32, i32)> {
        let at = |r: f64, a: f64| {
            let r = pt(r) as f64;
            (
                x + (r * a.cos()).round() as i32,
                y + (r * a.sin()).round() as i32,
            )
        };
        let ring = |r: f64, n: usize, start: f64| -> Vec<(i32, i32)> {
            (0..n)
                .map(|k| at(r, start + std::f64::consts::TAU * k as f64 / n as f64))
                .collect()
        };
        use std::f64::consts::FRAC_PI_4;
        match self {
            Mark::Diamond => ring(3.6, 4, 0.0),
            Mark::Square => ring(3.3, 4, FRAC_PI_4),
            // y grows downwards: the first vertex at the bottom
            Mark::Triangle => ring(3.2, 3, std::f64::consts::FRAC_PI_2),
            Mark::Circle => ring(2.4, 4, 0.0),
        }
    }
}

/// Draws a mark centred at `at` of `area`: white inside (so that it hides what lies
/// under it, and smaller marks drawn after it stay visible) and edged in `edge`.
pub(crate) fn draw_mark<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    mark: Mark,
    edge: RGBColor,
    at: (i32, i32),
) -> Drawn {
    let line = stroke(edge, 1.1);
    if mark == Mark::Circle {
        // a true circle: a polygon this small would show its vertices
        let r = pt(2.4);
        area.draw(&Circle::new(at, r, WHITE.filled()))
            .map_err(err)?;
        return area.draw(&Circle::new(at, r, line)).map_err(err);
    }
    let outline = mark.outline(at);
    area.draw(&Polygon::new(outline.clone(), WHITE.filled()))
        .map_err(err)?;
    let mut closed = outline;
    closed.push(closed[0]);
    area.draw(&PathElement::new(closed, line)).map_err(err)
}

/// Where a legend may go inside the plotting area, in order of preference.
const SPOTS: [(f64, f64); 8] = [
    (1.0, 0.0),
    (0.0, 0.0),
    (1.0, 1.0),
    (0.0, 1.0),
    (0.5, 0.0),
    (0.5, 1.0),
    (1.0, 0.5),
    (0.0, 0.5),
];

impl Legend {
    /// Adds an entry.
    pub(crate) fn push(&mut self, label: impl Into<String>, swatch: Swatch) {
        self.entries.push((label.into(), swatch));
    }

    /// The width of one column, in SVG units.
    fn column_width(&self) -> u32 {
        let text = self
            .entries
            .iter()
            .map(|(l, _)| font(TEXT_PT).box_size(l).map_or(0, |s| s.0))
            .max()
            .unwrap_or(0);
        text + pt(SWATCH_PT + 2.0 * GAP_PT)
    }

    /// The box of the legend in `columns` columns, in SVG units.
    pub(crate) fn size(&self, columns: usize) -> (u32, u32) {
        let rows = self.entries.len().div_ceil(columns.max(1)) as f64;
        (
            self.column_width() * columns.max(1) as u32 + pt(2.0 * PAD_PT),
            pt(rows * ROW_PT + 2.0 * PAD_PT),
        )
    }

    /// The most columns (up to `max`) that fit in `width` SVG units.
    pub(crate) fn columns_within(&self, width: u32, max: usize) -> usize {
        (1..=max.max(1))
            .rev()
            .find(|&c| self.size(c).0 <= width)
            .unwrap_or(1)
    }

    /// Draws the legend with its top left corner at `at` of `area`.
    pub(crate) fn draw_at<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        at: (i32, i32),
        columns: usize,
    ) -> Drawn {
        if self.entries.is_empty() {
            return Ok(());
        }
        let (w, h) = self.size(columns);
        let corner = (at.0 + w as i32, at.1 + h as i32);
        area.draw(&Rectangle::new([at, corner], WHITE.mix(0.8).filled()))
            .map_err(err)?;
        area.draw(&Rectangle::new(
            [at, corner],
            stroke(RGBColor(170, 170, 170), 0.5),
        ))
        .map_err(err)?;
        let rows = self.entries.len().div_ceil(columns.max(1));
        let col_w = self.column_width() as i32;
        for (k, (label, swatch)) in self.entries.iter().enumerate() {
            let (c, r) = (k / rows, k % rows);
            let x = at.0 + pt(PAD_PT) as i32 + c as i32 * col_w + pt(GAP_PT) as i32;
            let y = at.1 + pt(PAD_PT + (r as f64 + 0.5) * ROW_PT) as i32;
            draw_swatch(area, *swatch, (x, y))?;
            let style = font(TEXT_PT)
                .into_text_style(area)
                .pos(Pos::new(HPos::Left, VPos::Center));
            area.draw_text(label, &style, (x + pt(SWATCH_PT + GAP_PT) as i32, y))
                .map_err(err)?;
        }
        Ok(())
    }

    /// Draws the legend in the chart's plotting area where it covers the fewest of
    /// `lines` (data coordinates; segments count along their length).
    pub(crate) fn draw_inside<DB: DrawingBackend>(
        &self,
        chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
        lines: &[&[(f64, f64)]],
    ) -> Drawn {
        let plot = chart.plotting_area();
        let area = plot.strip_coord_spec();
        let (base_x, base_y) = plot.get_base_pixel();
        let mut samples = Vec::new();
        for line in lines {
            let px: Vec<(i32, i32)> = line
                .iter()
                .map(|p| {
                    let (x, y) = chart.backend_coord(p);
                    (x - base_x, y - base_y)
                })
                .collect();
            samples.extend(along(&px, pt(2.0) as i32));
        }
        let (aw, ah) = area.dim_in_pixel();
        let (w, h) = self.size(1);
        let at = best_spot((aw, ah), (w, h), pt(4.0), &samples);
        self.draw_at(&area, at, 1)
    }

    /// Whether the one-column legend fits inside a plotting area of `plot` SVG units: at
    /// most 85 % of its width and 40 % of its height.
    pub(crate) fn fits_inside(&self, plot: (u32, u32)) -> bool {
        let (w, h) = self.size(1);
        (w as f64) <= 0.85 * plot.0 as f64 && (h as f64) <= 0.4 * plot.1 as f64
    }
}

/// The swatch at `(x, y)` (its left end, vertically centred).
fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    swatch: Swatch,
    (x, y): (i32, i32),
) -> Drawn {
    let len = pt(SWATCH_PT) as i32;
    match swatch {
        Swatch::Line { color, width, dash } => {
            let style = stroke(color, width);
            let path = vec![(x, y), (x + len, y)];
            match dash {
                None => area.draw(&PathElement::new(path, style)),
                Some((d, g)) => area.draw(&DashedPathElement::new(path, pt(d), pt(g), style)),
            }
            .map_err(err)
        }
        Swatch::Triangle(fill) => {
            let c = (x + len / 2, y);
            area.draw(&TriangleMarker::new(c, pt(4.5), BLACK.filled()))
                .map_err(err)?;
            area.draw(&TriangleMarker::new(c, pt(3.0), fill.filled()))
                .map_err(err)
        }
        Swatch::Mark(mark, fill) => draw_mark(area, mark, fill, (x + len / 2, y)),
        Swatch::Cell(fill) => {
            let s = pt(3.5) as i32;
            let c = x + len / 2;
            area.draw(&Rectangle::new(
                [(c - s, y - s), (c + s, y + s)],
                fill.filled(),
            ))
            .map_err(err)?;
            area.draw(&Rectangle::new(
                [(c - s, y - s), (c + s, y + s)],
                stroke(RGBColor(120, 120, 120), 0.5),
            ))
            .map_err(err)
        }
    }
}

/// Points every `step` units along a polyline (its vertices included).
fn along(line: &[(i32, i32)], step: i32) -> Vec<(i32, i32)> {
    let mut out = Vec::new();
    for w in line.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).abs()).max((b.1 - a.1).abs());
        let n = (len / step.max(1)).clamp(1, 10_000);
        for k in 0..n {
            out.push((a.0 + (b.0 - a.0) * k / n, a.1 + (b.1 - a.1) * k / n));
        }
    }
    out.extend(line.last().copied());
    out
}

/// The top left corner, among [`SPOTS`] inset by `margin`, of a `size` box in an `area`
/// that covers the fewest `points` (ties to the earlier spot).
pub(crate) fn best_spot(
    area: (u32, u32),
    size: (u32, u32),
    margin: u32,
    points: &[(i32, i32)],
) -> (i32, i32) {
    let free = |a: u32, s: u32| (a as i32 - s as i32 - 2 * margin as i32).max(0) as f64;
    let (fx, fy) = (free(area.0, size.0), free(area.1, size.1));
    let mut best = ((margin as i32, margin as i32), usize::MAX);
    for (sx, sy) in SPOTS {
        let at = (
            margin as i32 + (sx * fx).round() as i32,
            margin as i32 + (sy * fy).round() as i32,
        );
        let covered = points
            .iter()
            .filter(|p| {
                (at.0..=at.0 + size.0 as i32).contains(&p.0)
                    && (at.1..=at.1 + size.1 as i32).contains(&p.1)
            })
            .count();
        if covered < best.1 {
            best = (at, covered);
        }
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_legend_goes_where_it_covers_least() {
        // data along the top edge and down the right side: the lower left is free
        let mut pts: Vec<(i32, i32)> = (0..100).map(|x| (x, 5)).collect();
        pts.extend((0..100).map(|y| (95, y)));
        assert_eq!(best_spot((100, 100), (30, 20), 2, &pts), (2, 78));
        // nothing drawn: the first spot, the upper right
        assert_eq!(best_spot((100, 100), (30, 20), 2, &[]), (68, 2));
        // a diagonal from lower left to upper right: upper left is free
        let diag: Vec<(i32, i32)> = (0..100).map(|t| (t, 99 - t)).collect();
        assert_eq!(best_spot((100, 100), (30, 20), 2, &diag), (2, 2));
    }

    #[test]
    fn a_long_legend_goes_below_in_as_many_columns_as_fit() {
        let entry = |k| (format!("comb1 / sim-{k} (AUC 0.667)"), Swatch::Cell(BLACK));
        let short = Legend {
            entries: (0..3).map(entry).collect(),
        };
        let long = Legend {
            entries: (0..11).map(entry).collect(),
        };
        let plot = (pt(200.0), pt(160.0));
        assert!(short.fits_inside(plot));
        assert!(!long.fits_inside(plot));
        // text is measured (the font registered before anything is drawn)
        let (w, h) = long.size(1);
        assert!(w > pt(100.0) && h > pt(11.0 * 10.0), "{w} x {h}");
        assert_eq!(long.columns_within(w, 2), 1);
        assert_eq!(long.columns_within(2 * w, 2), 2);
        assert_eq!(long.size(2).1, pt(6.0 * ROW_PT + 2.0 * PAD_PT));
    }

    #[test]
    fn segments_count_along_their_length() {
        let pts = along(&[(0, 0), (100, 0)], 4);
        assert!(pts.len() >= 25, "{}", pts.len());
        assert!(pts.iter().any(|p| (40..60).contains(&p.0)));
    }
}
