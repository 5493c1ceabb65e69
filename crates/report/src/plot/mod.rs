//! Rendering of figures for papers, as SVG, PNG and PDF with the same embedded font
//! (DejaVu Sans, no system fonts), from data already computed: [`curves`]
//! (precision-coverage and precision-recall curves, the paper's Fig. 5 and Fig. 2),
//! [`trajectory`] (the ground truth coloured by submap beside the disjoint submaps, Fig. 1
//! a-b), [`matrices`] (the matrices of the pipeline at one threshold, Fig. 4), [`bars`]
//! (tracked fraction and submaps per dataset, Table 1), [`join`] (the joined map and the
//! trade-off over the threshold), in the house [`style`] with the categorical [`palette`]
//! and legends (`legend.rs`).
//!
//! plotters draws the SVG; resvg renders it to the PNG at [`Dpi`], svg2pdf converts it to
//! the PDF, both with the same font, so the three files look the same.

pub mod bars;
pub mod curves;
pub mod join;
pub(crate) mod legend;
pub mod matrices;
pub mod palette;
pub mod style;
pub mod trajectory;

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use plotters::coord::Shift;
use plotters::prelude::*;

use submerge_core::error::{Error, Result};

pub use style::register_fonts;

/// The resolution of PNG figures, in dots per inch (checked: 50 to 1200).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dpi(u32);

impl Dpi {
    /// Print resolution, the default.
    pub const PRINT: Dpi = Dpi(300);

    /// A resolution of `dpi`, from 50 to 1200.
    pub fn new(dpi: u32) -> Result<Dpi> {
        if (50..=1200).contains(&dpi) {
            Ok(Dpi(dpi))
        } else {
            Err(Error::parameter(
                "dpi",
                format!("expected 50 to 1200 dots per inch, found {dpi}"),
            ))
        }
    }

    /// A resolution of `dpi` given as any integer (e.g. from Python), from 50 to 1200.
    pub fn from_i64(dpi: i64) -> Result<Dpi> {
        match u32::try_from(dpi) {
            Ok(d) => Dpi::new(d),
            Err(_) => Err(Error::parameter(
                "dpi",
                format!("expected 50 to 1200 dots per inch, found {dpi}"),
            )),
        }
    }

    /// The dots per inch.
    pub fn get(self) -> u32 {
        self.0
    }
}

impl Default for Dpi {
    fn default() -> Self {
        Dpi::PRINT
    }
}

/// The file formats of every figure, by extension.
pub const FORMATS: [&str; 3] = ["svg", "png", "pdf"];

/// A rendered figure.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File stem, e.g. `curves_session-1`.
    pub name: String,
    /// One-line caption.
    pub caption: String,
    /// The SVG document (width and height in inches).
    pub svg: String,
    /// The PDF document, fonts embedded.
    pub pdf: Vec<u8>,
}

impl Figure {
    /// The PNG file's bytes at `dpi`.
    pub fn png(&self, dpi: Dpi) -> Result<Vec<u8>> {
        let failed = |e: DrawError| Error::Plot {
            figure: self.name.clone(),
            message: e.0,
        };
        let tree = parse_svg(&self.svg).map_err(failed)?;
        let scale = dpi.get() as f32 / SVG_DPI;
        let size = tree.size();
        let (w, h) = (
            (size.width() * scale).round() as u32,
            (size.height() * scale).round() as u32,
        );
        let mut pixmap = resvg::tiny_skia::Pixmap::new(w.max(1), h.max(1))
            .ok_or_else(|| failed(DrawError(format!("cannot make a {w} x {h} image"))))?;
        pixmap.fill(resvg::tiny_skia::Color::WHITE);
        resvg::render(
            &tree,
            resvg::tiny_skia::Transform::from_scale(scale, scale),
            &mut pixmap.as_mut(),
        );
        // opaque white underneath, so the premultiplied pixels are the colours
        let rgb: Vec<u8> = pixmap
            .data()
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        let mut png = Vec::new();
        use image::ImageEncoder;
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&rgb, w.max(1), h.max(1), image::ExtendedColorType::Rgb8)
            .map_err(|e| failed(DrawError(format!("cannot encode the PNG: {e}"))))?;
        Ok(png)
    }

    /// The bytes of the figure as `format` (`svg`, `png` at `dpi`, or `pdf`).
    pub fn bytes(&self, format: &str, dpi: Dpi) -> Result<Vec<u8>> {
        match format {
            "svg" => Ok(self.svg.as_bytes().to_vec()),
            "pdf" => Ok(self.pdf.clone()),
            "png" => self.png(dpi),
            other => Err(Error::Value(format!(
                "a figure is written as .svg, .png or .pdf, not .{other}"
            ))),
        }
    }

    /// Writes `dir/<name>.svg|png|pdf` (each atomically) and returns the file names.
    pub fn write_into(&self, dir: &Path, dpi: Dpi) -> Result<Vec<PathBuf>> {
        let mut files = Vec::new();
        for format in FORMATS {
            let file = PathBuf::from(format!("{}.{format}", self.name));
            submerge_core::atomic::write_atomic(&dir.join(&file), &self.bytes(format, dpi)?)?;
            files.push(file);
        }
        Ok(files)
    }
}

/// Something drawable on any plotters backend.
pub(crate) trait Draw {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn;
}

/// A plotters error as text.
pub(crate) fn err<E: std::fmt::Debug>(e: E) -> DrawError {
    DrawError(format!("{e:?}"))
}

/// What the plotting or rendering library said when a figure could not be drawn (it
/// becomes the library's [`Error::Plot`] with the figure's name).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DrawError(pub String);

impl std::fmt::Display for DrawError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DrawError {}

/// The result of drawing into a figure.
pub type Drawn<T = ()> = std::result::Result<T, DrawError>;

/// The resolution at which usvg reads lengths in inches.
const SVG_DPI: f32 = 96.0;

/// The options of usvg: the embedded font only, no system fonts.
fn svg_options() -> &'static resvg::usvg::Options<'static> {
    static OPTIONS: OnceLock<resvg::usvg::Options<'static>> = OnceLock::new();
    OPTIONS.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_font_data(style::FONT_BYTES.to_vec());
        resvg::usvg::Options {
            dpi: SVG_DPI,
            font_family: style::FAMILY.into(),
            fontdb: Arc::new(db),
            ..resvg::usvg::Options::default()
        }
    })
}

/// Parses one of our SVGs.
fn parse_svg(svg: &str) -> Drawn<resvg::usvg::Tree> {
    resvg::usvg::Tree::from_str(svg, svg_options())
        .map_err(|e| DrawError(format!("cannot read the SVG: {e}")))
}

/// The resource dictionaries whose entries svg2pdf writes in the order of a `HashMap`.
const RESOURCE_DICTS: [&[u8]; 6] = [
    b"/ExtGState <<\n",
    b"/XObject <<\n",
    b"/Font <<\n",
    b"/Pattern <<\n",
    b"/Shading <<\n",
    b"/ColorSpace <<\n",
];

/// The PDF with the one-line entries of each resource dictionary (outside streams) in
/// sorted order, so that the same figure gives the same bytes in every process (svg2pdf
/// lists them in a `HashMap`'s order). Entries only move: every offset stays.
pub(crate) fn sorted_resources(mut pdf: Vec<u8>) -> Vec<u8> {
    let find = |hay: &[u8], needle: &[u8], from: usize| {
        hay.get(from..)
            .and_then(|h| h.windows(needle.len()).position(|w| w == needle))
            .map(|k| k + from)
    };
    let mut k = 0;
    while k < pdf.len() {
        // skip streams: their bytes are not dictionaries
        if pdf[k..].starts_with(b"stream\n") {
            k = find(&pdf, b"\nendstream\nendobj", k + 7).map_or(pdf.len(), |e| e + 17);
            continue;
        }
        match RESOURCE_DICTS.iter().find(|d| pdf[k..].starts_with(d)) {
            Some(d) => {
                let start = k + d.len();
                let Some(end) = find(&pdf, b">>", start) else {
                    break;
                };
                let body = &pdf[start..end];
                let mut lines: Vec<&[u8]> = body.split_inclusive(|&b| b == b'\n').collect();
                let closing = lines.pop().unwrap_or_default();
                let simple = lines
                    .iter()
                    .all(|l| l.ends_with(b"\n") && !l.contains(&b'<'));
                if simple && closing.iter().all(|&b| b == b' ') {
                    lines.sort();
                    let sorted: Vec<u8> = lines.concat();
                    pdf[start..start + sorted.len()].copy_from_slice(&sorted);
                }
                k = end;
            }
            None => k += 1,
        }
    }
    pdf
}

/// Gives the SVG drawn at `size` units its size in inches (the view box stays in units).
fn in_inches(svg: String, size: (u32, u32)) -> String {
    let per_inch = 72.0 * style::UNITS_PER_PT;
    let old = format!("width=\"{}\" height=\"{}\"", size.0, size.1);
    let new = format!(
        "width=\"{}in\" height=\"{}in\"",
        style::tick_label(&(size.0 as f64 / per_inch)),
        style::tick_label(&(size.1 as f64 / per_inch))
    );
    svg.replacen(&old, &new, 1)
}

/// Draws `d` into an SVG of `size` inches, and converts it to the PDF.
pub(crate) fn render<D: Draw>(
    d: &D,
    size: (f64, f64),
    name: String,
    caption: String,
) -> Result<Figure> {
    render_with(d, size, name, caption, false)
}

/// [`render`] with rectangles drawn without anti-aliasing, so that the cells of a matrix
/// meet without seams.
pub(crate) fn render_crisp<D: Draw>(
    d: &D,
    size: (f64, f64),
    name: String,
    caption: String,
) -> Result<Figure> {
    render_with(d, size, name, caption, true)
}

fn render_with<D: Draw>(
    d: &D,
    size: (f64, f64),
    name: String,
    caption: String,
    crisp: bool,
) -> Result<Figure> {
    register_fonts();
    let failed = |e: DrawError| Error::Plot {
        figure: name.clone(),
        message: e.0,
    };
    let units = style::inches(size.0, size.1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, units).into_drawing_area();
        d.draw(&root).map_err(failed)?;
        root.present().map_err(|e| failed(err(e)))?;
    }
    // round joins, so that a zigzag of a curve draws no spikes
    let mut svg =
        in_inches(svg, units).replace("<polyline ", "<polyline stroke-linejoin=\"round\" ");
    if crisp {
        svg = svg.replace("<rect ", "<rect shape-rendering=\"crispEdges\" ");
    }
    let tree = parse_svg(&svg).map_err(failed)?;
    let pdf = svg2pdf::to_pdf(
        &tree,
        svg2pdf::ConversionOptions::default(),
        svg2pdf::PageOptions { dpi: SVG_DPI },
    )
    .map_err(|e| failed(DrawError(format!("cannot convert to PDF: {e}"))))?;
    let pdf = sorted_resources(pdf);
    Ok(Figure {
        name,
        caption,
        svg,
        pdf,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_entries_are_sorted_in_place_outside_streams() {
        let pdf = b"1 0 obj\n<<\n  /Resources <<\n    /ExtGState <<\n      /gs1 9 0 R\n      \
/gs0 7 0 R\n    >>\n    /Font <<\n      /fo0 1 0 R\n    >>\n  >>\n>>\nstream\n\
/ExtGState <<\n      /b\n      /a\n    >>\nendstream\nendobj\n"
            .to_vec();
        let sorted = sorted_resources(pdf.clone());
        assert_eq!(sorted.len(), pdf.len());
        let text = String::from_utf8(sorted).unwrap();
        let (gs0, gs1) = (text.find("/gs0").unwrap(), text.find("/gs1").unwrap());
        assert!(gs0 < gs1, "{text}");
        // the bytes of a stream are left as they are
        assert!(
            text.find("/b").unwrap() < text.find("/a\n").unwrap(),
            "{text}"
        );
        // already sorted: unchanged
        assert_eq!(
            sorted_resources(text.clone().into_bytes()),
            text.into_bytes()
        );
    }

    #[test]
    fn dpi_is_checked() {
        assert_eq!(Dpi::new(300).unwrap().get(), 300);
        for bad in [0, 49, 1201] {
            assert!(
                Dpi::new(bad)
                    .unwrap_err()
                    .to_string()
                    .contains("50 to 1200")
            );
        }
        assert!(
            Dpi::from_i64(-1)
                .unwrap_err()
                .to_string()
                .contains("found -1")
        );
        assert_eq!(Dpi::from_i64(72).unwrap().get(), 72);
    }
}
