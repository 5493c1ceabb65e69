//! Figures for papers, as SVG and PNG (fonts embedded: DejaVu Sans, no system fonts):
//! precision-coverage curves of all rules (the paper's Fig. 5), the ground-truth trajectory
//! coloured by submap next to the disjoint submaps as the SLAM system sees them (Fig. 1 a-b),
//! the matrices of the pipeline at one threshold (Fig. 4), and the tracked fraction and
//! number of submaps per dataset (Table 1).

use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::evaluate::FileEvaluation;
use crate::simulate::path::Path2;
use crate::sweep::components;

/// A rendered figure.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File stem, e.g. `curves_session-1`.
    pub name: String,
    /// One-line caption.
    pub caption: String,
    /// The SVG document.
    pub svg: String,
    /// The PNG file's bytes.
    pub png: Vec<u8>,
}

static FONTS: Once = Once::new();

/// Registers the embedded font as `sans-serif` (once per process).
pub fn register_fonts() {
    FONTS.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        for style in [FontStyle::Normal, FontStyle::Bold] {
            let _ = plotters::style::register_font("sans-serif", style, bytes);
        }
    });
}

/// Something drawable on any plotters backend.
pub(crate) trait Draw {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

pub(crate) fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

pub(crate) fn render<D: Draw>(
    d: &D,
    size: (u32, u32),
    name: String,
    caption: String,
) -> Result<Figure> {
    register_fonts();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        d.draw(&root).map_err(Error::Invalid)?;
        root.present().map_err(|e| Error::Invalid(err(e)))?;
    }
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        d.draw(&root).map_err(Error::Invalid)?;
        root.present().map_err(|e| Error::Invalid(err(e)))?;
    }
    let mut png = Vec::new();
    {
        use image::ImageEncoder;
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&buf, size.0, size.1, image::ExtendedColorType::Rgb8)
            .map_err(|e| Error::Invalid(format!("cannot encode {name}.png: {e}")))?;
    }
    Ok(Figure {
        name,
        caption,
        svg,
        png,
    })
}

/// The legend of a chart's labelled series, in the house style.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    position: SeriesLabelPosition,
    font_size: u32,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", font_size))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .draw()
        .map_err(err)
}

/// Ten distinguishable colours (the "tab10" palette).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub(crate) fn color(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// One curve: label, points (coverage, precision) with (0, 1) first, colour, dash pattern.
type CurveLine = (String, Vec<(f64, f64)>, RGBColor, Option<(u32, u32)>);

struct Curves {
    title: String,
    lines: Vec<CurveLine>,
    x_desc: &'static str,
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
        draw_legend(&mut chart, SeriesLabelPosition::LowerLeft, 13)
    }
}

/// The dash pattern of a rule: solid for `time` and `vpr`, dashed for the combined rules.
fn dash_of(rule: &str) -> Option<(u32, u32)> {
    match rule {
        "time" | "vpr" => None,
        "comb1" => Some((10, 5)),
        "comb2" => Some((3, 4)),
        _ => Some((14, 4)),
    }
}

/// Precision-coverage curves of every rule and descriptor of one dataset (Fig. 5).
pub fn curves_figure(dataset: &str, fe: &FileEvaluation) -> Result<Figure> {
    let mut descriptors: Vec<String> = Vec::new();
    for r in &fe.evaluation.results {
        if let Some(d) = &r.descriptor
            && !descriptors.contains(d)
        {
            descriptors.push(d.clone());
        }
    }
    let lines = fe
        .evaluation
        .results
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
            (label, pts, c, dash_of(&rule))
        })
        .collect();
    render(
        &Curves {
            title: format!("{dataset}: precision over coverage"),
            lines,
            x_desc: "coverage",
        },
        (900, 650),
        format!("curves_{dataset}"),
        format!(
            "{dataset}: precision-coverage curves of all rules (colour: descriptor; line: rule)"
        ),
    )
}

struct Trajectories {
    title: String,
    /// every ground-truth position (grey background)
    all: Vec<(f64, f64)>,
    /// per submap: id and ground-truth positions of its frames
    submaps_gt: Vec<(i64, Vec<(f64, f64)>)>,
    /// per submap: its own positions (in its own frame, projected)
    submaps_slam: Vec<(i64, Vec<(f64, f64)>)>,
}

pub(crate) fn bounds(points: impl Iterator<Item = (f64, f64)>) -> (f64, f64, f64, f64) {
    let mut b = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in points {
        b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
    }
    if !b.0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    b
}

/// Expands bounds to the aspect ratio `w / h` of the panel, with a margin.
pub(crate) fn equal_aspect(b: (f64, f64, f64, f64), w: f64, h: f64) -> (f64, f64, f64, f64) {
    let (cx, cy) = ((b.0 + b.1) / 2.0, (b.2 + b.3) / 2.0);
    let (mut sx, mut sy) = ((b.1 - b.0).max(1e-9) * 1.08, (b.3 - b.2).max(1e-9) * 1.08);
    if sx / sy > w / h {
        sy = sx * h / w;
    } else {
        sx = sy * w / h;
    }
    (cx - sx / 2.0, cx + sx / 2.0, cy - sy / 2.0, cy + sy / 2.0)
}

impl Draw for Trajectories {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&self.title, ("sans-serif", 22)).map_err(err)?;
        let (w, h) = root.dim_in_pixel();
        let (left, right) = root.split_horizontally(w / 2);
        // (a) ground truth coloured by submap
        let b = equal_aspect(
            bounds(self.all.iter().copied()),
            (w / 2 - 70) as f64,
            (h - 80) as f64,
        );
        let mut chart = ChartBuilder::on(&left)
            .caption("(a) ground truth, coloured by submap", ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(32)
            .y_label_area_size(48)
            .build_cartesian_2d(b.0..b.1, b.2..b.3)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .label_style(("sans-serif", 12))
            .x_desc("m")
            .draw()
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                self.all.iter().copied(),
                RGBColor(210, 210, 210).stroke_width(1),
            ))
            .map_err(err)?;
        for (k, (_, pts)) in self.submaps_gt.iter().enumerate() {
            chart
                .draw_series(LineSeries::new(
                    pts.iter().copied(),
                    color(k).stroke_width(2),
                ))
                .map_err(err)?;
        }
        // (b) the submaps as the SLAM system sees them, each in its own frame
        let m = self.submaps_slam.len().max(1);
        let cols = ((m as f64 * 1.3).sqrt().ceil() as usize).max(1);
        let rows = m.div_ceil(cols);
        let mut chart = ChartBuilder::on(&right)
            .caption(
                "(b) the submaps, each in its own frame and scale",
                ("sans-serif", 16),
            )
            .margin(10)
            .build_cartesian_2d(0f64..cols as f64, 0f64..rows as f64)
            .map_err(err)?;
        for (k, (id, pts)) in self.submaps_slam.iter().enumerate() {
            let (cx, cy) = ((k % cols) as f64, (rows - 1 - k / cols) as f64);
            let b = equal_aspect(bounds(pts.iter().copied()), 1.0, 1.0);
            let map = |(x, y): (f64, f64)| {
                (
                    cx + 0.1 + 0.8 * (x - b.0) / (b.1 - b.0),
                    cy + 0.08 + 0.74 * (y - b.2) / (b.3 - b.2),
                )
            };
            chart
                .draw_series(LineSeries::new(
                    pts.iter().copied().map(map),
                    color(k).stroke_width(2),
                ))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("#{id}"),
                    (cx + 0.06, cy + 0.97),
                    ("sans-serif", 11).into_font().color(&RGBColor(90, 90, 90)),
                )))
                .map_err(err)?;
        }
        Ok(())
    }
}

/// Projects ground-truth positions onto the two coordinate axes of largest spread, so that a
/// z-up world is drawn in x-y and KITTI's y-down camera world in x-z, unrotated.
pub(crate) fn axis_plane(poses: &[crate::geometry::Pose]) -> Vec<(f64, f64)> {
    let spread = |k: usize| {
        let (lo, hi) = poses
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.translation[k]), b.max(p.translation[k]))
            });
        hi - lo
    };
    let up = (0..3)
        .min_by(|&a, &b| spread(a).total_cmp(&spread(b)))
        .unwrap_or(2);
    let (u, v) = match up {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    poses
        .iter()
        .map(|p| (p.translation[u], p.translation[v]))
        .collect()
}

/// Projects 3-D positions onto their plane of largest spread.
fn plane(poses: &[crate::geometry::Pose]) -> Vec<(f64, f64)> {
    let times = vec![0.0; poses.len()];
    Path2::from_poses(&times, poses)
        .xy
        .into_iter()
        .map(|p| (p[0], p[1]))
        .collect()
}

/// The ground truth coloured by submap beside the disjoint submaps (Fig. 1 a-b).
pub fn trajectory_figure(dataset: &str, fe: &FileEvaluation) -> Result<Figure> {
    let s = &fe.evaluation.submaps;
    // one projection for all ground-truth positions, so the frames line up with the grey path
    let mut all_poses = fe.ground_truth().poses.clone();
    all_poses.extend(fe.run.require_gt("a trajectory figure")?.iter().copied());
    let projected = axis_plane(&all_poses);
    let (all, frames) = projected.split_at(fe.ground_truth().poses.len());
    let mut order: Vec<usize> = (0..s.len()).collect();
    order.sort_by_key(|&a| s.first[a]);
    let submaps_gt = order
        .iter()
        .map(|&j| {
            (
                s.ids[j],
                s.frames_of(j).iter().map(|&f| frames[f]).collect(),
            )
        })
        .collect();
    let submaps_slam = order
        .iter()
        .map(|&j| {
            let poses: Vec<_> = s
                .frames_of(j)
                .iter()
                .map(|&f| fe.run.slam_poses[f])
                .collect();
            (s.ids[j], plane(&poses))
        })
        .collect();
    render(
        &Trajectories {
            title: format!("{dataset}: {} submaps", s.len()),
            all: all.to_vec(),
            submaps_gt,
            submaps_slam,
        },
        (1300, 640),
        format!("trajectory_{dataset}"),
        format!(
            "{dataset}: (a) ground truth coloured by submap (grey: not tracked), (b) the submaps as the SLAM system sees them"
        ),
    )
}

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

/// The matrices of the `vpr` rule of the first descriptor (or of the first result) at the
/// curve point with the largest coverage x precision among those with precision >= 0.9
/// (among all when there is none), submaps in time order (Fig. 4).
pub fn matrices_figure(dataset: &str, fe: &FileEvaluation) -> Result<Figure> {
    let ev = &fe.evaluation;
    let result = ev
        .results
        .iter()
        .find(|r| r.rule.to_string() == "vpr")
        .or(ev.results.first())
        .ok_or_else(|| Error::Invalid("no results to draw".into()))?;
    let precise = result.curve.points.iter().any(|p| p.precision >= 0.9);
    let best = result
        .curve
        .points
        .iter()
        .filter(|p| !precise || p.precision >= 0.9)
        .max_by(|a, b| {
            (a.coverage * a.precision)
                .total_cmp(&(b.coverage * b.precision))
                .then(b.threshold.total_cmp(&a.threshold))
        })
        .copied()
        .ok_or_else(|| Error::Invalid("empty curve".into()))?;
    let s_vpr = result.descriptor.as_ref().map(|d| {
        &ev.s_vpr
            .iter()
            .find(|(n, _)| n == d)
            .expect("descriptor evaluated")
            .1
            .distances
    });
    let s_mat = match s_vpr {
        Some(s) => s.clone(),
        None => ev.s_time.mapv(|t| t.seconds()),
    };
    let m = ev.submaps.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by_key(|&a| ev.submaps.first[a]);
    let at = result.rule.threshold(best.threshold);
    let mut a = ndarray::Array2::from_elem((m, m), false);
    for i in 0..m {
        for j in 0..m {
            let v = s_vpr.map_or(f64::NAN, |s| s[[i, j]]);
            a[[i, j]] = i == j || result.rule.activation(ev.s_time[[i, j]], v) <= at;
        }
    }
    let comp = components(&a);
    let pick = |f: &dyn Fn(usize, usize) -> bool| -> Vec<Vec<bool>> {
        order
            .iter()
            .map(|&i| order.iter().map(|&j| f(i, j)).collect())
            .collect()
    };
    let label = match &result.descriptor {
        Some(d) => format!("{} / {d}", result.rule),
        None => result.rule.to_string(),
    };
    let threshold = if best.threshold.is_finite() {
        format!("{:.4}", best.threshold)
    } else {
        "-inf".into()
    };
    let fig = Matrices {
        title: format!(
            "{dataset}: {label} at tau = {threshold} (coverage {:.2}, precision {:.2})",
            best.coverage, best.precision
        ),
        s: order
            .iter()
            .map(|&i| order.iter().map(|&j| s_mat[[i, j]]).collect())
            .collect(),
        a: pick(&|i, j| a[[i, j]]),
        r: pick(&|i, j| comp[i] == comp[j]),
        r_gt: pick(&|i, j| ev.gt_class[i] == ev.gt_class[j]),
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
        },
        (900, 650),
        "pr".into(),
        title.to_string(),
    )?;
    fig.caption = format!("{title}: precision over recall");
    Ok(fig)
}

struct Bars {
    names: Vec<String>,
    tracked: Vec<f64>,
    submaps: Vec<f64>,
}

impl Draw for Bars {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        let (w, _) = root.dim_in_pixel();
        let (l, r) = root.split_horizontally(w / 2);
        let n = self.names.len();
        for (panel, values, title, top) in [
            (&l, &self.tracked, "tracked images (%)", 100.0),
            (
                &r,
                &self.submaps,
                "submaps",
                self.submaps.iter().fold(1.0f64, |a, &b| a.max(b)) * 1.15,
            ),
        ] {
            let names = self.names.clone();
            let mut chart = ChartBuilder::on(panel)
                .caption(title, ("sans-serif", 18))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(48)
                .build_cartesian_2d(-0.5f64..n as f64 - 0.5, 0f64..top)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(n.max(1))
                .x_label_formatter(&move |x| {
                    let k = x.round();
                    if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < names.len() {
                        names[k as usize].clone()
                    } else {
                        String::new()
                    }
                })
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(err)?;
            chart
                .draw_series(values.iter().enumerate().map(|(k, &v)| {
                    Rectangle::new(
                        [(k as f64 - 0.35, 0.0), (k as f64 + 0.35, v)],
                        color(0).filled(),
                    )
                }))
                .map_err(err)?;
        }
        Ok(())
    }
}

/// Tracked fraction and number of submaps of every dataset (Table 1).
pub fn runs_figure(names: &[String], fes: &[&FileEvaluation]) -> Result<Figure> {
    render(
        &Bars {
            names: names.to_vec(),
            tracked: fes
                .iter()
                .map(|f| 100.0 * f.run.tracked_fraction.unwrap_or(f64::NAN))
                .map(|v| if v.is_finite() { v } else { 0.0 })
                .collect(),
            submaps: fes
                .iter()
                .map(|f| f.evaluation.submaps.len() as f64)
                .collect(),
        },
        (1000, 380),
        "runs".into(),
        "Tracked fraction of the images and number of submaps per dataset".into(),
    )
}
