//! From local features (read from files, or ORB features of images) to a file of HDC
//! descriptors, in parallel over images.

use std::path::Path;

use rayon::prelude::*;

use super::aggregate::{Workspace, aggregate_in};
use super::{Basis, ImageFeatures};
use crate::images::{GreyImage, ImageSource, read_grey};
use crate::local_features::LocalFeatureSource;
use crate::orb::{OrbParams, extract};
use submerge_core::error::{Error, Result};
use submerge_core::progress::Progress;
use submerge_core::scratch::try_for_each_in_order;

/// The ORB features of an image as local features for HDC: level-0 keypoint positions,
/// and each of the 256 descriptor bits as +1 (set) or -1 (clear), bit `j` being bit
/// `j % 8` of byte `j / 8` as OpenCV stores it.
pub fn orb_local_features(path: &Path, params: &OrbParams) -> Result<ImageFeatures> {
    Ok(orb_features_of(&read_grey(path)?, params))
}

/// [`orb_local_features`] of a decoded image.
pub fn orb_features_of(grey: &GreyImage, params: &OrbParams) -> ImageFeatures {
    let f = extract(grey, params);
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
    ImageFeatures {
        keypoints: f
            .keypoints
            .iter()
            .map(|k| (f64::from(k.x), f64::from(k.y)))
            .collect(),
        descriptors,
        dim: 256,
        size: (grey.width as f64, grey.height as f64),
    }
}

/// The descriptor of every image `0..count` as float32, row-major (`count x dims`), in
/// parallel: `describe` gives image `i`'s descriptor in the worker's [`Workspace`], or
/// `None` for an all-zero row. Rows are written in place in one matrix, and each worker
/// keeps its workspace from image to image, so the memory is the output and a workspace
/// per thread (see [`submerge_core::scratch`]). On failure, the error of the first failing image.
fn describe_all(
    count: usize,
    dims: usize,
    label: &str,
    progress: &dyn Progress,
    describe: impl for<'w> Fn(usize, &'w mut Workspace) -> Result<Option<&'w [f64]>> + Sync,
) -> Result<Vec<f32>> {
    progress.start(label, count as u64);
    let mut out = vec![0f32; count * dims];
    let rows = out.par_chunks_mut(dims.max(1)).enumerate();
    let done = try_for_each_in_order(rows, Workspace::default, |(i, row), w| {
        if progress.cancelled() {
            return Err(Error::Cancelled);
        }
        if let Some(v) = describe(i, w)? {
            // As it is written (float32).
            row.iter_mut().zip(v).for_each(|(o, &x)| *o = x as f32);
        }
        progress.advance(1);
        Ok(())
    });
    progress.finish();
    done.map(|()| out)
}

/// The HDC descriptor of every image of a local-feature source, in order, in parallel:
/// float32, row-major (one row of `dims` values per image).
pub fn describe_local_features(
    source: &LocalFeatureSource,
    basis: &Basis,
    progress: &dyn Progress,
) -> Result<Vec<f32>> {
    let dims = basis.params.dims;
    describe_all(source.len(), dims, "HDC descriptors", progress, |i, w| {
        let f = source.image(i)?;
        if f.is_empty() {
            return Ok(None);
        }
        if f.dim != basis.input {
            return Err(Error::Mismatch(format!(
                "{}: expected local descriptors of {} dimensions (as the basis), found {}",
                source.label(i),
                basis.input,
                f.dim
            )));
        }
        Ok(Some(aggregate_in(basis, &f, w)))
    })
}

/// The HDC descriptor of the ORB features (bits as +1/-1) of every image, in parallel:
/// float32, row-major (one row of `dims` values per image).
pub fn describe_orb_images(
    images: &ImageSource,
    params: &OrbParams,
    basis: &Basis,
    progress: &dyn Progress,
) -> Result<Vec<f32>> {
    let dims = basis.params.dims;
    describe_all(
        images.len(),
        dims,
        "ORB-HDC descriptors",
        progress,
        |i, w| {
            let f = orb_features_of(&images.grey(i)?, params);
            Ok(Some(aggregate_in(basis, &f, w)))
        },
    )
}
