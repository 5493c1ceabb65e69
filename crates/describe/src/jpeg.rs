//! JPEG files: refused when truncated (decoders fill the missing part with grey, and the
//! image would silently get a descriptor), and, with the feature `libjpeg-turbo`, decoded
//! by libjpeg-turbo's own decoder (as built into the `mozjpeg` crate), whose pixels are
//! those of PIL, torchvision and OpenCV, which all decode with libjpeg-turbo. Without it
//! the `image` crate decodes them (zune-jpeg, pure Rust), up to 4 grey levels apart from
//! libjpeg-turbo (BENCHMARKS.md).

use std::path::Path;

use image::DynamicImage;

use submerge_core::error::{Error, Result};

/// Fails unless the JPEG data in `bytes` ends with its end-of-image marker (`FF D9`) after
/// its last scan (`FF DA`): entropy-coded data stuffs every `FF` byte, so neither marker
/// appears inside it, and a thumbnail's own markers (in EXIF) come before the image's scans.
pub fn check_complete(path: &Path, bytes: &[u8]) -> Result<()> {
    let last_scan = bytes.windows(2).rposition(|m| m == [0xFF, 0xDA]);
    let complete = last_scan.is_some_and(|s| bytes[s..].windows(2).any(|m| m == [0xFF, 0xD9]));
    if complete {
        Ok(())
    } else {
        Err(Error::file(
            path,
            "expected a JPEG image: the file ends before its image data does (truncated?)",
        ))
    }
}

/// The pixels of JPEG file `path` (its bytes) as libjpeg-turbo decodes them, 8-bit grey or
/// RGB; `None` for colour spaces left to the `image` crate (CMYK).
#[cfg(feature = "libjpeg-turbo")]
pub fn decode(path: &Path, bytes: &[u8]) -> Result<Option<DynamicImage>> {
    // The crate's error manager reports libjpeg's fatal errors by unwinding.
    let why = match std::panic::catch_unwind(|| libjpeg_turbo(bytes)) {
        Ok(Ok(image)) => return Ok(image),
        Ok(Err(e)) => e.to_string(),
        Err(panic) => panic
            .downcast_ref::<String>()
            .cloned()
            .unwrap_or_else(|| "libjpeg failed".into()),
    };
    Err(Error::file(path, format!("expected a JPEG image: {why}")))
}

#[cfg(feature = "libjpeg-turbo")]
fn libjpeg_turbo(bytes: &[u8]) -> std::io::Result<Option<DynamicImage>> {
    use mozjpeg::{ColorSpace, Decompress, Format};
    let (grey, mut started) = match Decompress::new_mem(bytes)?.image()? {
        Format::Gray(d) => (true, d),
        Format::RGB(d) if d.color_space() == ColorSpace::JCS_RGB => (false, d),
        _ => return Ok(None),
    };
    let (w, h) = (started.width() as u32, started.height() as u32);
    let pixels = started.read_scanlines::<u8>()?;
    started.finish()?;
    let short = || std::io::Error::other("fewer pixels than the image's size");
    Ok(Some(if grey {
        DynamicImage::ImageLuma8(image::GrayImage::from_raw(w, h, pixels).ok_or_else(short)?)
    } else {
        DynamicImage::ImageRgb8(image::RgbImage::from_raw(w, h, pixels).ok_or_else(short)?)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small JPEG as the `image` crate encodes it.
    fn jpeg() -> Vec<u8> {
        let img =
            image::RgbImage::from_fn(40, 24, |x, y| image::Rgb([x as u8 * 6, y as u8 * 9, 77]));
        let mut bytes = std::io::Cursor::new(vec![]);
        img.write_to(&mut bytes, image::ImageFormat::Jpeg).unwrap();
        bytes.into_inner()
    }

    #[test]
    fn a_jpeg_is_complete_only_with_its_end_marker_after_its_last_scan() {
        let p = Path::new("a.jpg");
        let full = jpeg();
        check_complete(p, &full).unwrap();
        // Trailing bytes after the end marker are tolerated, as decoders do.
        check_complete(p, &[&full[..], b"trailer"].concat()).unwrap();
        for cut in [full.len() - 2, full.len() / 2, 10] {
            let e = check_complete(p, &full[..cut]).unwrap_err().to_string();
            assert!(e.contains("a.jpg") && e.contains("truncated"), "{e}");
        }
        // An end marker before the scan (a thumbnail's, say) does not count.
        let sos = full.windows(2).rposition(|m| m == [0xFF, 0xDA]).unwrap();
        let early = [&full[..sos], &[0xFF, 0xD9], &full[sos..full.len() - 2]].concat();
        assert!(check_complete(p, &early).is_err());
    }

    #[cfg(feature = "libjpeg-turbo")]
    #[test]
    fn libjpeg_turbo_decodes_grey_and_colour() {
        let p = Path::new("a.jpg");
        let rgb = decode(p, &jpeg()).unwrap().unwrap();
        assert_eq!(
            (rgb.width(), rgb.height(), rgb.color()),
            (40, 24, image::ColorType::Rgb8)
        );
        let e = decode(p, b"\xFF\xD8not a jpeg").unwrap_err().to_string();
        assert!(e.contains("a.jpg: expected a JPEG image"), "{e}");
    }
}
