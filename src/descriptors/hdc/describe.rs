//! From local features (read from files, or ORB features of images) to a file of HDC
//! descriptors, in parallel over images.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::{Basis, ImageFeatures, aggregate};
use crate::descriptors::orb::{OrbParams, extract};
use crate::error::{Error, Result};
use crate::input::images::read_grey;
use crate::input::local_features::LocalFeatureSource;
use crate::progress::Progress;

/// The ORB features of an image as local features for HDC: level-0 keypoint positions,
/// and each of the 256 descriptor bits as +1 (set) or -1 (clear), bit `j` being bit
/// `j % 8` of byte `j / 8` as OpenCV stores it.
pub fn orb_local_features(path: &Path, params: &OrbParams) -> Result<ImageFeatures> {
    let grey = read_grey(path)?;
    let f = extract(&grey, params);
    let descriptors = f
        .descriptors
        .iter()
        .flat_map(|d| {
            (0..256).map(move |j| {
                if d[j / 8] >> (j % 8) & 1 == 1 {
                    1.0
                } else {
                    -1.0
                }
            })
        })
        .collect();
    Ok(ImageFeatures {
        keypoints: f
            .keypoints
            .iter()
            .map(|k| (f64::from(k.x), f64::from(k.y)))
            .collect(),
        descriptors,
        dim: 256,
        size: (grey.width as f64, grey.height as f64),
    })
}

/// A descriptor as it is written (float32), so a run holds half the memory.
fn to_f32(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

/// The HDC descriptor (float32) of every image of a local-feature source, in order, in parallel.
pub fn describe_local_features(
    source: &LocalFeatureSource,
    basis: &Basis,
    progress: &dyn Progress,
) -> Result<Vec<Vec<f32>>> {
    progress.start("HDC descriptors", source.len() as u64);
    let out = (0..source.len())
        .into_par_iter()
        .map(|i| {
            let f = source.image(i)?;
            if f.is_empty() {
                progress.advance(1);
                return Ok(vec![0.0; basis.params.dims]);
            }
            if f.dim != basis.input {
                return Err(Error::Invalid(format!(
                    "{}: expected local descriptors of {} dimensions (as the basis), found {}",
                    source.label(i),
                    basis.input,
                    f.dim
                )));
            }
            let v = to_f32(&aggregate(basis, &f));
            progress.advance(1);
            Ok(v)
        })
        .collect::<Result<Vec<_>>>();
    progress.finish();
    out
}

/// The HDC descriptor (float32) of the ORB features (bits as +1/-1) of every image, in parallel.
pub fn describe_orb_images(
    images: &[PathBuf],
    params: &OrbParams,
    basis: &Basis,
    progress: &dyn Progress,
) -> Result<Vec<Vec<f32>>> {
    progress.start("ORB-HDC descriptors", images.len() as u64);
    let out = images
        .par_iter()
        .map(|p| {
            let v = to_f32(&aggregate(basis, &orb_local_features(p, params)?));
            progress.advance(1);
            Ok(v)
        })
        .collect::<Result<Vec<_>>>();
    progress.finish();
    out
}
