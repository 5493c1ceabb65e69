//! The ground-truth trajectory coloured by submap beside the disjoint submaps as the SLAM
//! system sees them (the paper's Fig. 1 a-b), and the map panels' layout.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::palette::color;
use super::style::{GT_GREY, LABEL_PT, TEXT_PT, TWO_COLUMN, draw_mesh, font, pt, stroke, titled};
use super::{Draw, Drawn, Figure, err, render};
use submerge_core::error::Result;
use submerge_core::geometry::{Pose, projection};
use submerge_core::submaps::Submaps;

/// The two panels of the trajectory figure, projected.
struct Trajectories {
    title: String,
    /// every ground-truth position (grey background)
    all: Vec<(f64, f64)>,
    /// per submap: id and ground-truth positions of its frames
    submaps_gt: Vec<(i64, Vec<(f64, f64)>)>,
    /// per submap: its own positions (in its own frame, projected)
    submaps_slam: Vec<(i64, Vec<(f64, f64)>)>,
}

/// The bounding box `(x0, x1, y0, y1)` of points (the unit square for none).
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
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let root = titled(root, &self.title)?;
        let (w, h) = root.dim_in_pixel();
        let (left, right) = root.split_horizontally(w / 2);
        // (a) ground truth coloured by submap
        let (label_x, label_y) = (pt(25.0), pt(34.0));
        let b = equal_aspect(
            bounds(self.all.iter().copied()),
            (w / 2 - label_y - pt(12.0)) as f64,
            (h - label_x - pt(26.0)) as f64,
        );
        let mut chart = ChartBuilder::on(&left)
            .caption("(a) ground truth, coloured by submap", font(LABEL_PT))
            .margin(pt(5.0))
            .x_label_area_size(label_x)
            .y_label_area_size(label_y)
            .build_cartesian_2d(b.0..b.1, b.2..b.3)
            .map_err(err)?;
        draw_mesh(&mut chart, "x (m)", "y (m)", false)?;
        chart
            .draw_series(LineSeries::new(
                self.all.iter().copied(),
                stroke(GT_GREY, 0.75),
            ))
            .map_err(err)?;
        for (k, (_, pts)) in self.submaps_gt.iter().enumerate() {
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), stroke(color(k), 1.25)))
                .map_err(err)?;
        }
        // (b) the submaps as the SLAM system sees them, each in its own frame
        let m = self.submaps_slam.len().max(1);
        let cols = ((m as f64 * 1.3).sqrt().ceil() as usize).max(1);
        let rows = m.div_ceil(cols);
        let mut chart = ChartBuilder::on(&right)
            .caption(
                "(b) the submaps, each in its own frame and scale",
                font(LABEL_PT),
            )
            .margin(pt(5.0))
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
                    stroke(color(k), 1.25),
                ))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("#{id}"),
                    (cx + 0.06, cy + 0.97),
                    font(TEXT_PT).color(&RGBColor(90, 90, 90)),
                )))
                .map_err(err)?;
        }
        Ok(())
    }
}

/// The positions of poses projected by `project`, as plot coordinates.
pub(crate) fn project_poses(
    poses: &[Pose],
    project: fn(&[nalgebra::Vector3<f64>]) -> Vec<[f64; 2]>,
) -> Vec<(f64, f64)> {
    let positions: Vec<_> = poses.iter().map(|p| p.translation).collect();
    project(&positions)
        .into_iter()
        .map(|[x, y]| (x, y))
        .collect()
}

/// The poses of a run's evaluated frames, with the whole ground truth.
#[derive(Debug, Clone, Copy)]
pub struct Tracks<'a> {
    /// The submaps of the frames.
    pub submaps: &'a Submaps,
    /// Every ground-truth pose as read (the grey background).
    pub gt: &'a [Pose],
    /// The ground-truth pose of each frame.
    pub frame_gt: &'a [Pose],
    /// The SLAM pose of each frame, in its submap's frame.
    pub slam: &'a [Pose],
}

/// The ground truth coloured by submap beside the disjoint submaps (Fig. 1 a-b).
pub fn trajectory_figure(dataset: &str, tracks: &Tracks<'_>) -> Result<Figure> {
    let s = tracks.submaps;
    // one projection for all ground-truth positions, so the frames line up with the grey path
    let mut all_poses = tracks.gt.to_vec();
    all_poses.extend(tracks.frame_gt.iter().copied());
    let projected = project_poses(&all_poses, projection::axis_plane);
    let (all, frames) = projected.split_at(tracks.gt.len());
    let order = s.in_time_order();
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
            let poses: Vec<_> = s.frames_of(j).iter().map(|&f| tracks.slam[f]).collect();
            (s.ids[j], project_poses(&poses, projection::principal_plane))
        })
        .collect();
    render(
        &Trajectories {
            title: format!("{dataset}: {} submaps", s.len()),
            all: all.to_vec(),
            submaps_gt,
            submaps_slam,
        },
        (TWO_COLUMN, 3.4),
        format!("trajectory_{dataset}"),
        format!(
            "{dataset}: (a) ground truth coloured by submap (grey: not tracked), (b) the submaps as the SLAM system sees them"
        ),
    )
}
