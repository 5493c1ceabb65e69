//! Images for the native descriptors: a folder's image files in the lexicographic order of
//! their names, or a list file (one path per line, relative to the list), decoded (PNG,
//! JPEG, TIFF; grey or colour, 8 or 16 bits) to 8-bit grey as OpenCV's `cvtColor` does, so
//! that features match ORB-SLAM3's, which reads images with OpenCV.

use std::path::{Path, PathBuf};

use image::DynamicImage;

use submerge_core::error::{Error, Result};
use submerge_core::input::text::read_text;
use submerge_core::timestamp::{Decimal, Nanos, TimeUnit};

/// Images to describe, in order: files, or images already decoded (arrays from Python),
/// each with the label that messages name it by.
#[derive(Debug, Clone, PartialEq)]
pub enum ImageSource {
    /// Image files, decoded as they are needed.
    Files(Vec<PathBuf>),
    /// Decoded images and their labels.
    Decoded(Vec<(String, DynamicImage)>),
}

impl ImageSource {
    /// Number of images.
    pub fn len(&self) -> usize {
        match self {
            ImageSource::Files(f) => f.len(),
            ImageSource::Decoded(d) => d.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The path, or label, of image `i`.
    pub fn name(&self, i: usize) -> PathBuf {
        match self {
            ImageSource::Files(f) => f[i].clone(),
            ImageSource::Decoded(d) => PathBuf::from(&d[i].0),
        }
    }

    /// Image `i` in 8-bit grey, as [`read_grey`] decodes files.
    pub fn grey(&self, i: usize) -> Result<GreyImage> {
        match self {
            ImageSource::Files(f) => read_grey(&f[i]),
            ImageSource::Decoded(d) => Ok(to_grey(&d[i].1)),
        }
    }

    /// Image `i` in 8-bit RGB, as [`read_rgb`] decodes files.
    pub fn rgb(&self, i: usize) -> Result<image::RgbImage> {
        match self {
            ImageSource::Files(f) => read_rgb(&f[i]),
            ImageSource::Decoded(d) => Ok(d[i].1.to_rgb8()),
        }
    }

    /// The timestamps in the file names ([`timestamps_of`]); none for decoded images.
    pub fn timestamps(&self) -> Option<Vec<Nanos>> {
        match self {
            ImageSource::Files(f) => timestamps_of(f),
            ImageSource::Decoded(_) => None,
        }
    }
}

/// An 8-bit grey image, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GreyImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` intensities, row after row.
    pub pixels: Vec<u8>,
}

impl GreyImage {
    /// An image of the given size filled with `value`.
    pub fn filled(width: usize, height: usize, value: u8) -> Self {
        GreyImage {
            width,
            height,
            pixels: vec![value; width * height],
        }
    }

    /// The intensity at column `x`, row `y`.
    pub fn at(&self, x: usize, y: usize) -> u8 {
        self.pixels[y * self.width + x]
    }
}

/// File extensions read as images (lower case).
pub const IMAGE_EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "tif", "tiff", "pgm"];

/// The image files of a folder (by extension), in the lexicographic order of their names.
pub fn list_images(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| Error::file(dir, format!("cannot read the folder: {e}")))?;
    let mut files = Vec::new();
    for entry in entries {
        let path = entry
            .map_err(|e| Error::file(dir, format!("cannot read the folder: {e}")))?
            .path();
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .unwrap_or_default();
        if path.is_file() && IMAGE_EXTENSIONS.contains(&ext.as_str()) {
            files.push(path);
        }
    }
    files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    if files.is_empty() {
        return Err(Error::file(
            dir,
            format!(
                "expected image files ({}), found none",
                IMAGE_EXTENSIONS.join(", ")
            ),
        ));
    }
    Ok(files)
}

/// The images named by a list file: one path per line, relative to the list's folder
/// unless absolute (`#` comments; TUM's `rgb.txt` lines `t path` give the path after the
/// timestamp, taken when the line's first field is a number).
pub fn read_image_list(list: &Path) -> Result<Vec<PathBuf>> {
    let text = read_text(list)?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let base = list.parent().unwrap_or(Path::new("."));
    let mut files = Vec::new();
    for raw in text.lines() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        // `t path` (TUM) gives the path after the timestamp; otherwise the whole line is
        // the path (spaces and commas included).
        let mut parts = line.splitn(2, char::is_whitespace);
        let first = parts.next().unwrap_or("");
        let name = match parts.next().map(str::trim) {
            Some(rest) if !rest.is_empty() && first.parse::<f64>().is_ok() => rest,
            _ => line,
        };
        let p = Path::new(name);
        files.push(if p.is_absolute() {
            p.to_path_buf()
        } else {
            base.join(p)
        });
    }
    if files.is_empty() {
        return Err(Error::file(
            list,
            "expected one image path per line, found none",
        ));
    }
    Ok(files)
}

/// The timestamps of the files from their names, when every stem is a number, read
/// exactly: nanoseconds when any exceeds 1e10 (EuRoC's `1403636579763555584.png`), else
/// seconds; `None` otherwise.
pub fn timestamps_of(files: &[PathBuf]) -> Option<Vec<Nanos>> {
    let numbers: Vec<Decimal> = files
        .iter()
        .map(|p| Decimal::parse(p.file_stem()?.to_str()?))
        .collect::<Option<_>>()?;
    let unit = TimeUnit::detect(&numbers);
    numbers.iter().map(|d| d.to_nanos(unit)).collect()
}

/// Decodes an image file to 8-bit grey: colour as OpenCV's `RGB2GRAY` (BT.601 weights in
/// 14-bit fixed point, rounded), 16-bit images scaled to 8 bits with rounding.
pub fn read_grey(path: &Path) -> Result<GreyImage> {
    Ok(to_grey(&decode(path)?))
}

/// Decodes an image file to 8-bit RGB (grey replicated, 16-bit scaled, alpha dropped).
pub fn read_rgb(path: &Path) -> Result<image::RgbImage> {
    Ok(decode(path)?.to_rgb8())
}

/// The JPEG decoder of this build: `"libjpeg-turbo"` (feature `libjpeg-turbo`, the pixels of
/// OpenCV and PIL) or `"zune-jpeg"` (a few grey levels apart).
pub const JPEG_DECODER: &str = if cfg!(feature = "libjpeg-turbo") {
    "libjpeg-turbo"
} else {
    "zune-jpeg"
};

/// Decodes an image file (PNG, JPEG, TIFF), refusing JPEGs that are cut short; JPEGs by
/// libjpeg-turbo with the feature `libjpeg-turbo`.
pub(crate) fn decode(path: &Path) -> Result<DynamicImage> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, format!("cannot open: {e}")))?;
    let reader = image::ImageReader::new(std::io::Cursor::new(&bytes))
        .with_guessed_format()
        .map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    if reader.format() == Some(image::ImageFormat::Jpeg) {
        crate::jpeg::check_complete(path, &bytes)?;
        #[cfg(feature = "libjpeg-turbo")]
        if let Some(image) = crate::jpeg::decode(path, &bytes)? {
            return Ok(image);
        }
    }
    reader
        .decode()
        .map_err(|e| Error::file(path, format!("expected a PNG, JPEG or TIFF image: {e}")))
}

/// OpenCV's fixed-point BT.601 grey: `(4899 R + 9617 G + 1868 B + 8192) >> 14`.
pub fn grey_of_rgb(r: u8, g: u8, b: u8) -> u8 {
    ((4899 * u32::from(r) + 9617 * u32::from(g) + 1868 * u32::from(b) + (1 << 13)) >> 14) as u8
}

fn to_grey(img: &DynamicImage) -> GreyImage {
    let (width, height) = (img.width() as usize, img.height() as usize);
    let pixels = match img {
        DynamicImage::ImageLuma8(g) => g.as_raw().clone(),
        DynamicImage::ImageLumaA8(g) => g.pixels().map(|p| p.0[0]).collect(),
        DynamicImage::ImageLuma16(_) | DynamicImage::ImageLumaA16(_) => img
            .to_luma16()
            .as_raw()
            .iter()
            .map(|&v| ((u32::from(v) + 128) / 257) as u8)
            .collect(),
        _ => {
            let rgb = img.to_rgb8();
            rgb.pixels()
                .map(|p| grey_of_rgb(p.0[0], p.0[1], p.0[2]))
                .collect()
        }
    };
    GreyImage {
        width,
        height,
        pixels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_weights_are_opencv_s() {
        // OpenCV: white stays 255, pure channels give round(255 * w).
        assert_eq!(grey_of_rgb(255, 255, 255), 255);
        assert_eq!(grey_of_rgb(255, 0, 0), 76);
        assert_eq!(grey_of_rgb(0, 255, 0), 150);
        assert_eq!(grey_of_rgb(0, 0, 255), 29);
        assert_eq!(grey_of_rgb(0, 0, 0), 0);
    }

    #[test]
    fn colour_and_16_bit_images_become_opencv_s_grey() {
        let dir = tempfile::tempdir().unwrap();
        let rgb = image::RgbImage::from_fn(4, 3, |x, y| {
            image::Rgb([(60 * x) as u8, (80 * y) as u8, 200])
        });
        let p = dir.path().join("c.png");
        rgb.save(&p).unwrap();
        let g = read_grey(&p).unwrap();
        assert_eq!((g.width, g.height), (4, 3));
        assert_eq!(g.at(2, 1), grey_of_rgb(120, 80, 200));
        // 16 bits (as NCLT's TIFF images): scaled to 8 with rounding.
        let deep = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(3, 2, |x, _| {
            image::Luma([(x as u16) * 30000])
        });
        let p = dir.path().join("d.tiff");
        deep.save(&p).unwrap();
        let g = read_grey(&p).unwrap();
        assert_eq!(g.pixels[..3], [0, 117, 233]);
        // Not an image: one line naming the file.
        let p = dir.path().join("x.png");
        std::fs::write(&p, b"nope").unwrap();
        let e = read_grey(&p).unwrap_err().to_string();
        assert!(e.contains("x.png") && e.lines().count() == 1, "{e}");
    }

    #[test]
    fn numeric_file_names_are_timestamps() {
        let of =
            |names: &[&str]| timestamps_of(&names.iter().map(PathBuf::from).collect::<Vec<_>>());
        let euroc = of(&["a/1403636579763555584.png", "a/5.png"]).unwrap();
        assert_eq!(euroc, vec![Nanos(1_403_636_579_763_555_584), Nanos(5)]);
        let tum = of(&["1305031102.175304.png"]).unwrap();
        assert_eq!(tum, vec![Nanos(1_305_031_102_175_304_000)]);
        assert_eq!(of(&["000012.png"]), Some(vec![Nanos::from_seconds(12)]));
        assert_eq!(of(&["000012.png", "frame_12.png"]), None);
    }
}
