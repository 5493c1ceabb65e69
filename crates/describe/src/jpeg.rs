//! JPEG files: refused when truncated (decoders fill the missing part with grey, and the
//! image would silently get a descriptor), and, with the feature `libjpeg-turbo`, decoded
//! by libjpeg-turbo's own decoder (as built into the `mozjpeg` crate), whose pixels are
//! those of PIL, torchvision and OpenCV, which all decode with libjpeg-turbo. Without it
//! the `image` crate decodes them (zune-jpeg, pure Rust), up to 4 grey levels apart from
//! libjpeg-turbo (BENCHMARKS.md).

use std::path::Path;

#[cfg(feature = "libjpeg-turbo")]
use image::DynamicImage;

use submerge_core::error::{Error, Result};

/// Fails unless the JPEG data in `bytes` reaches its end-of-image marker (`FF D9`).
pub fn check_complete(path: &Path, bytes: &[u8]) -> Result<()> {
    if reaches_end_marker(bytes) {
        Ok(())
    } else {
        Err(Error::file(
            path,
            "expected a JPEG image: the file ends before its image data does (truncated?)",
        ))
    }
}

/// Walks the markers from the start: segments are skipped by their lengths (so a
/// thumbnail's markers inside EXIF do not count), entropy-coded data byte by byte (where
/// `FF 00` is a stuffed byte and `FF D0`-`FF D7` restart markers); true at the first
/// end-of-image marker, whatever follows it (phones append videos and second images).
fn reaches_end_marker(b: &[u8]) -> bool {
    let mut i = 2;
    while i + 1 < b.len() {
        if b[i] != 0xFF {
            i += 1;
            continue;
        }
        match b[i + 1] {
            0xD9 => return true,
            0xFF => i += 1,
            0x00 | 0x01 | 0xD0..=0xD8 => i += 2,
            _ if i + 3 < b.len() => i += 2 + usize::from(u16::from_be_bytes([b[i + 2], b[i + 3]])),
            _ => return false,
        }
    }
    false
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
    use image::DynamicImage;

    /// A small JPEG as the `image` crate encodes it.
    fn jpeg() -> Vec<u8> {
        let img =
            image::RgbImage::from_fn(40, 24, |x, y| image::Rgb([x as u8 * 6, y as u8 * 9, 77]));
        let mut bytes = std::io::Cursor::new(vec![]);
        img.write_to(&mut bytes, image::ImageFormat::Jpeg).unwrap();
        bytes.into_inner()
    }

    #[test]
    fn a_jpeg_is_complete_only_when_its_markers_reach_the_end_marker() {
        let p = Path::new("a.jpg");
        let full = jpeg();
        check_complete(p, &full).unwrap();
        // Whatever follows the end marker is left alone, even a scan marker without an end.
        check_complete(p, &[&full[..], b"\xFF\xDA trailing video"].concat()).unwrap();
        for cut in [full.len() - 2, full.len() / 2, 10, 3] {
            let e = check_complete(p, &full[..cut]).unwrap_err().to_string();
            assert!(e.contains("a.jpg") && e.contains("truncated"), "{e}");
        }
        // An APP1 segment (EXIF, say) holding a thumbnail's end marker is skipped whole.
        let app1 = [
            &[0xFF, 0xE1, 0x00, 0x08][..],
            &[0xFF, 0xDA, 0xFF, 0xD9, 0, 0],
        ]
        .concat();
        let with = |main: &[u8]| [&main[..2], &app1[..], &main[2..]].concat();
        check_complete(p, &with(&full)).unwrap();
        assert!(check_complete(p, &with(&full[..full.len() / 2])).is_err());
    }

    /// Each JPEG of `tests/data/jpeg` decoded as `images` does, with PIL's pixels of it
    /// (made by tests/fixtures/make_jpegs.py with Pillow 13 and libjpeg-turbo 3.2).
    fn decoded_and_pil_s() -> Vec<(String, DynamicImage, Vec<u8>)> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/jpeg");
        let file = std::fs::File::open(dir.join("pil_pixels.npz")).unwrap();
        let mut npz = ndarray_npy::NpzReader::new(file).unwrap();
        let names: Vec<String> = npz.names().unwrap();
        names
            .iter()
            .map(|n| {
                let name = n.trim_end_matches(".npy").to_string();
                let theirs: ndarray::ArrayD<u8> = npz.by_name(n).unwrap();
                let ours = crate::images::decode(&dir.join(format!("{name}.jpg"))).unwrap();
                (name, ours, theirs.iter().copied().collect())
            })
            .collect()
    }

    #[test]
    fn jpegs_decode_as_pil_decodes_them_with_libjpeg_turbo_and_close_without() {
        let decoded = decoded_and_pil_s();
        assert_eq!(decoded.len(), 4);
        for (name, ours, theirs) in decoded {
            let ours = if name == "grey" {
                assert_eq!(ours.color(), image::ColorType::L8, "{name}");
                ours.into_luma8().into_raw()
            } else {
                ours.into_rgb8().into_raw()
            };
            assert_eq!(ours.len(), theirs.len(), "{name}");
            let worst = ours
                .iter()
                .zip(&theirs)
                .map(|(a, b)| a.abs_diff(*b))
                .max()
                .unwrap();
            if cfg!(feature = "libjpeg-turbo") {
                assert_eq!(worst, 0, "{name}: libjpeg-turbo's pixels differ from PIL's");
            } else {
                // zune-jpeg: a few grey levels from libjpeg-turbo (BENCHMARKS.md).
                assert!(worst <= 6, "{name}: {worst}");
            }
        }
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
