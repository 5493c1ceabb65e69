//! The house style, in one place: the embedded font, figure sizes in inches, font sizes in
//! points, strokes, the light grid and tick labels without spurious decimals.
//!
//! Figures are drawn in SVG units of half a point (144 per inch), so strokes and marks
//! can be 0.5 pt apart; the SVG's `width` and `height` are in inches, and the PNG and the
//! PDF are rendered from that SVG (see [`super`]), so the three look the same.

use super::Drawn;
use std::sync::Once;

use plotters::chart::MeshStyle;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::err;

/// The font of every figure, as the SVG names it (DejaVu Sans, embedded).
pub const FAMILY: &str = "DejaVu Sans";

/// The embedded font file.
pub(crate) const FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// SVG units per point (1/72 in).
pub(crate) const UNITS_PER_PT: f64 = 2.0;

/// The width of a one-column figure of a two-column paper, in inches.
pub(crate) const ONE_COLUMN: f64 = 3.5;

/// The width of a figure across both columns, in inches.
pub(crate) const TWO_COLUMN: f64 = 7.0;

/// Font sizes in points: titles, axis descriptions, tick labels and legends.
pub(crate) const TITLE_PT: f64 = 10.0;
/// Axis descriptions and panel captions.
pub(crate) const LABEL_PT: f64 = 9.0;
/// Tick labels, legends and notes.
pub(crate) const TEXT_PT: f64 = 8.0;

/// The light grey of the grid.
pub(crate) const GRID: RGBColor = RGBColor(228, 228, 228);

/// The grey of the ground truth drawn behind the submaps (reserved).
pub(crate) const GT_GREY: RGBColor = RGBColor(200, 200, 200);

/// The colour of edges and joins the ground truth does not confirm (reserved).
pub(crate) const FALSE_RED: RGBColor = RGBColor(214, 39, 40);

/// The colour of joins the ground truth confirms (reserved, in the matrices).
pub(crate) const TRUE_GREEN: RGBColor = RGBColor(44, 160, 44);

static FONTS: Once = Once::new();

/// Registers the embedded font under [`FAMILY`] (once per process), for text layout.
pub fn register_fonts() {
    FONTS.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            let _ = plotters::style::register_font(FAMILY, style, FONT_BYTES);
        }
    });
}

/// A length of `points` in SVG units.
pub(crate) fn pt(points: f64) -> u32 {
    (points * UNITS_PER_PT).round() as u32
}

/// A figure of `width` x `height` inches, in SVG units.
pub(crate) fn inches(width: f64, height: f64) -> (u32, u32) {
    (pt(width * 72.0), pt(height * 72.0))
}

/// The house font at `points` (plotters' sizes are 1.24 times the em), registered first so
/// that text can be measured before anything is drawn.
pub(crate) fn font(points: f64) -> FontDesc<'static> {
    register_fonts();
    (FAMILY, points * UNITS_PER_PT * 1.24).into_font()
}

/// A stroke of `color`, `points` wide.
pub(crate) fn stroke(color: RGBColor, points: f64) -> ShapeStyle {
    color.stroke_width(pt(points).max(1))
}

/// A tick label: the shortest decimal that shows `v` to six places, so `5` not `5.0`,
/// `300` not `300.0`, `0.3` not `0.30000000000000004`, and never `-0`.
pub fn tick_label(v: &f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    let s = format!("{:.6}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// The house mesh settings: tick labels at [`TEXT_PT`] through [`tick_label`], axis
/// descriptions at [`LABEL_PT`], a light grid at the labelled ticks only.
pub(crate) fn house_mesh<'m, 'a, 'b, DB: DrawingBackend>(
    mesh: &'m mut MeshStyle<'a, 'b, RangedCoordf64, RangedCoordf64, DB>,
) -> &'m mut MeshStyle<'a, 'b, RangedCoordf64, RangedCoordf64, DB> {
    mesh.label_style(font(TEXT_PT))
        .axis_desc_style(font(LABEL_PT))
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .x_labels(6)
        .y_labels(6)
        .max_light_lines(0)
        .set_all_tick_mark_size(pt(3.0))
        .axis_style(stroke(RGBColor(90, 90, 90), 0.5))
        .bold_line_style(stroke(GRID, 0.5))
}

/// Draws the house mesh ([`house_mesh`]) with its axis descriptions, the grid optional.
pub(crate) fn draw_mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x_desc: &str,
    y_desc: &str,
    grid: bool,
) -> Drawn {
    let mut mesh = chart.configure_mesh();
    house_mesh(&mut mesh).x_desc(x_desc).y_desc(y_desc);
    if !grid {
        mesh.disable_mesh();
    }
    mesh.draw().map_err(err)
}

/// A titled root: white, with `title` at [`TITLE_PT`] at the top.
pub(crate) fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Drawn<DrawingArea<DB, Shift>> {
    root.fill(&WHITE).map_err(err)?;
    let area = root.margin(pt(4.0), 0, 0, 0);
    area.titled(title, font(TITLE_PT)).map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_have_no_spurious_decimals() {
        assert_eq!(tick_label(&5.0), "5");
        assert_eq!(tick_label(&300.0), "300");
        assert_eq!(tick_label(&-300.0), "-300");
        assert_eq!(tick_label(&0.30000000000000004), "0.3");
        assert_eq!(tick_label(&0.25), "0.25");
        assert_eq!(tick_label(&-0.0000001), "0");
        assert_eq!(tick_label(&1e-4), "0.0001");
        assert_eq!(tick_label(&f64::NAN), "");
    }

    #[test]
    fn sizes_are_in_half_points() {
        assert_eq!(inches(ONE_COLUMN, 1.0), (504, 144));
        assert_eq!(pt(0.5), 1);
        assert_eq!(font(8.0).get_size(), 8.0 * 2.0 * 1.24);
    }
}
