//! Rendering of figures for papers, as SVG and PNG (fonts embedded: DejaVu Sans, no system
//! fonts), from data already computed: [`curves`] (precision-coverage and precision-recall
//! curves, the paper's Fig. 5 and Fig. 2), [`trajectory`] (the ground truth coloured by
//! submap beside the disjoint submaps, Fig. 1 a-b), [`matrices`] (the matrices of the
//! pipeline at one threshold, Fig. 4), [`bars`] (tracked fraction and submaps per dataset,
//! Table 1), [`join`] (the joined map and the trade-off over the threshold), in the house
//! [`style`].

pub mod bars;
pub mod curves;
pub mod join;
pub mod matrices;
pub mod style;
pub mod trajectory;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};

pub use style::register_fonts;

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

/// Something drawable on any plotters backend.
pub(crate) trait Draw {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// A plotters error as text.
pub(crate) fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Draws `d` into an SVG and a PNG of `size` pixels.
pub(crate) fn render<D: Draw>(
    d: &D,
    size: (u32, u32),
    name: String,
    caption: String,
) -> Result<Figure> {
    register_fonts();
    let failed = |message: String| Error::Plot {
        figure: name.clone(),
        message,
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        d.draw(&root).map_err(failed)?;
        root.present().map_err(|e| failed(err(e)))?;
    }
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        d.draw(&root).map_err(failed)?;
        root.present().map_err(|e| failed(err(e)))?;
    }
    let mut png = Vec::new();
    {
        use image::ImageEncoder;
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&buf, size.0, size.1, image::ExtendedColorType::Rgb8)
            .map_err(|e| failed(format!("cannot encode the PNG: {e}")))?;
    }
    Ok(Figure {
        name,
        caption,
        svg,
        png,
    })
}
