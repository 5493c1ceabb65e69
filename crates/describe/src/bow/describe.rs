//! From images to ORB-BOW descriptors, in parallel over images: each image decoded to grey,
//! its ORB features extracted as ORB-SLAM3 does, and either pooled for training a
//! vocabulary or turned into its bag of words. The `.npz` writer is
//! `submerge_core::input::bow_file`.

use rayon::prelude::*;

use super::vector::{BowVector, bow_vector};
use super::vocabulary::Vocabulary;
use crate::images::ImageSource;
use crate::orb::brief::Descriptor;
use crate::orb::{OrbParams, extract};
use submerge_core::error::Result;
use submerge_core::progress::Progress;

/// `per_image` of the ORB descriptors of every image, in order, in parallel (a progress
/// unit per image, under `label`).
fn map_images<T: Send>(
    images: &ImageSource,
    params: &OrbParams,
    label: &str,
    progress: &dyn Progress,
    per_image: impl Fn(Vec<Descriptor>) -> T + Sync,
) -> Result<Vec<T>> {
    progress.start(label, images.len() as u64);
    let out = (0..images.len())
        .into_par_iter()
        .map(|i| {
            if progress.cancelled() {
                return Err(submerge_core::Error::Cancelled);
            }
            let f = extract(&images.grey(i)?, params);
            progress.advance(1);
            Ok(per_image(f.descriptors))
        })
        .collect::<Result<Vec<_>>>();
    progress.finish();
    out
}

/// The ORB descriptors of every image, in order.
pub fn orb_descriptors(
    images: &ImageSource,
    params: &OrbParams,
    progress: &dyn Progress,
) -> Result<Vec<Vec<Descriptor>>> {
    map_images(images, params, "ORB features", progress, |d| d)
}

/// The bag of words of every image (no image's features are kept).
pub fn describe_images(
    images: &ImageSource,
    vocabulary: &Vocabulary,
    params: &OrbParams,
    progress: &dyn Progress,
) -> Result<Vec<BowVector>> {
    map_images(images, params, "ORB-BOW descriptors", progress, |d| {
        bow_vector(vocabulary, &d)
    })
}

pub use submerge_core::input::bow_file::{MAX_DENSE_ELEMENTS, bow_npz, write_bow_npz};
