//! Bar charts over the datasets of a report: the tracked fraction of the images and the
//! number of submaps (the paper's Table 1).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::palette::color;
use super::style::{LABEL_PT, TWO_COLUMN, font, house_mesh, pt};
use super::{Draw, Drawn, Figure, err, render};
use submerge_core::error::Result;

/// Two bar charts over the datasets.
struct Bars {
    names: Vec<String>,
    tracked: Vec<f64>,
    submaps: Vec<f64>,
}

impl Draw for Bars {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        root.fill(&WHITE).map_err(err)?;
        let root = root.margin(pt(4.0), 0, 0, 0);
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
                .caption(title, font(LABEL_PT))
                .margin(pt(6.0))
                .x_label_area_size(pt(18.0))
                .y_label_area_size(pt(26.0))
                .build_cartesian_2d(-0.5f64..n as f64 - 0.5, 0f64..top)
                .map_err(err)?;
            let name_of = move |x: &f64| {
                let k = x.round();
                if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < names.len() {
                    names[k as usize].clone()
                } else {
                    String::new()
                }
            };
            let mut mesh = chart.configure_mesh();
            house_mesh(&mut mesh)
                .disable_x_mesh()
                .x_labels(n.max(1))
                .x_label_formatter(&name_of);
            mesh.draw().map_err(err)?;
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

/// Tracked fraction (percent, `NaN` drawn as 0) and number of submaps of every dataset
/// (Table 1).
pub fn runs_figure(names: &[String], tracked: Vec<f64>, submaps: Vec<f64>) -> Result<Figure> {
    render(
        &Bars {
            names: names.to_vec(),
            tracked: tracked
                .into_iter()
                .map(|v| if v.is_finite() { v } else { 0.0 })
                .collect(),
            submaps,
        },
        (TWO_COLUMN, 2.2),
        "runs".into(),
        "Tracked fraction of the images and number of submaps per dataset".into(),
    )
}
