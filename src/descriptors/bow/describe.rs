//! From images to ORB-BOW descriptors, in parallel over images: each image decoded to grey,
//! its ORB features extracted as ORB-SLAM3 does, and either pooled for training a
//! vocabulary or turned into its bag of words; the result written as an `.npz` that SciPy
//! reads (`scipy.sparse.load_npz`: CSR arrays `data`, `indices`, `indptr`, `shape`,
//! `format`), with `timestamps` when every file name is a number, or dense (a `descriptors`
//! matrix marked by a `scoring` member, read back as bags of words).

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::vector::{BowVector, bow_vector};
use super::vocabulary::Vocabulary;
use crate::descriptors::orb::brief::Descriptor;
use crate::descriptors::orb::{OrbParams, extract};
use crate::error::{Error, Result};
use crate::input::images::read_grey;
use crate::input::npy::{npy_bytes, npy_vector, npz_bytes, timestamps_npy};
use crate::progress::Progress;
use crate::timestamp::Nanos;

/// `per_image` of the ORB descriptors of every image, in order, in parallel (a progress
/// unit per image, under `label`).
fn map_images<T: Send>(
    images: &[PathBuf],
    params: &OrbParams,
    label: &str,
    progress: &dyn Progress,
    per_image: impl Fn(Vec<Descriptor>) -> T + Sync,
) -> Result<Vec<T>> {
    progress.start(label, images.len() as u64);
    let out = images
        .par_iter()
        .map(|p| {
            let f = extract(&read_grey(p)?, params);
            progress.advance(1);
            Ok(per_image(f.descriptors))
        })
        .collect::<Result<Vec<_>>>();
    progress.finish();
    out
}

/// The ORB descriptors of every image, in order.
pub fn orb_descriptors(
    images: &[PathBuf],
    params: &OrbParams,
    progress: &dyn Progress,
) -> Result<Vec<Vec<Descriptor>>> {
    map_images(images, params, "ORB features", progress, |d| d)
}

/// The bag of words of every image (no image's features are kept).
pub fn describe_images(
    images: &[PathBuf],
    vocabulary: &Vocabulary,
    params: &OrbParams,
    progress: &dyn Progress,
) -> Result<Vec<BowVector>> {
    map_images(images, params, "ORB-BOW descriptors", progress, |d| {
        bow_vector(vocabulary, &d)
    })
}

/// Largest dense matrix written with `dense` (elements), beyond which only sparse is
/// sensible.
pub const MAX_DENSE_ELEMENTS: usize = 200_000_000;

/// The `.npz` bytes of bag-of-words vectors over `words` words: sparse CSR as SciPy writes
/// it, or with `dense` a float32 `descriptors` matrix; `timestamps` when given.
pub fn bow_npz(
    path: &Path,
    vectors: &[BowVector],
    words: usize,
    timestamps: Option<&[Nanos]>,
    dense: bool,
) -> Result<Vec<u8>> {
    let n = vectors.len();
    let mut members: Vec<(&str, Vec<u8>)> = Vec::new();
    if dense {
        if n.saturating_mul(words) > MAX_DENSE_ELEMENTS {
            return Err(Error::file(
                path,
                format!(
                    "a dense {n} x {words} matrix is too large; write the sparse form (without --dense)"
                ),
            ));
        }
        let mut data = vec![0f32; n * words];
        for (i, v) in vectors.iter().enumerate() {
            for &(w, x) in v {
                data[i * words + w as usize] = x as f32;
            }
        }
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        // Marks the matrix as bags of words, compared by the L1 score (a 0-d "L1").
        let l1: Vec<u8> = "L1"
            .chars()
            .flat_map(|c| (c as u32).to_le_bytes())
            .collect();
        members.push(("scoring", npy_bytes("<U2", false, "()", &l1)));
        members.push((
            "descriptors",
            npy_bytes("<f4", false, &format!("({n}, {words})"), &bytes),
        ));
    } else {
        let mut indptr = vec![0i64];
        let (mut indices, mut data) = (Vec::new(), Vec::new());
        for v in vectors {
            for &(w, x) in v {
                indices.push(i64::from(w));
                data.push(x);
            }
            indptr.push(indices.len() as i64);
        }
        members.push((
            "indices",
            npy_vector("<i8", &indices, |v: i64| v.to_le_bytes().to_vec()),
        ));
        members.push((
            "indptr",
            npy_vector("<i8", &indptr, |v: i64| v.to_le_bytes().to_vec()),
        ));
        // A 0-d array of the string "csr" (NumPy's <U3: four bytes a character).
        let csr: Vec<u8> = "csr"
            .chars()
            .flat_map(|c| (c as u32).to_le_bytes())
            .collect();
        members.push(("format", npy_bytes("<U3", false, "()", &csr)));
        let shape = [n as i64, words as i64];
        members.push((
            "shape",
            npy_vector("<i8", &shape, |v: i64| v.to_le_bytes().to_vec()),
        ));
        members.push((
            "data",
            npy_vector("<f8", &data, |v: f64| v.to_le_bytes().to_vec()),
        ));
    }
    if let Some(t) = timestamps {
        members.push(("timestamps", timestamps_npy(t)));
    }
    npz_bytes(&members).map_err(|e| Error::file(path, format!("cannot write the archive: {e}")))
}
