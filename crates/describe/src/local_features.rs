//! Local features for HDC aggregation, as Python feature extractors (DELF, SuperPoint, ...)
//! save them with NumPy:
//! - a folder of `.npz` files, one per image, taken in the lexicographic order of their
//!   names, each with `keypoints` (K x 2: x, y in pixels; further columns such as scale
//!   are ignored), `descriptors` (K x d) and `image_size` (width, height); or
//! - one `.npz` with the same arrays for all images concatenated, plus `counts` (N: the
//!   features of each image, in order) and `image_size` (2 values for all images, or
//!   N x 2), and optionally `timestamps` (N).
//!
//! - hloc's local features (`feats-*.h5`, see [`submerge_core::input::hloc`]): one group per
//!   image with `keypoints` (K x 2), `descriptors` (d x K, as hloc stores them) and
//!   `image_size`.
//!
//! With one file (or group) per image, the images' timestamps come from the names when
//! every name is a number. A folder or an HDF5 file is read one image at a time, so it may
//! hold any number.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use crate::images::timestamps_of;
use submerge_core::error::{Error, Result};
use submerge_core::input::hloc::{LocalFeatureFile, is_hdf5};
use submerge_core::input::npy::{read_array_f64, read_timestamps};
use submerge_core::timestamp::Nanos;

/// The local features of one image.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImageFeatures {
    /// `(x, y)` of each feature in pixels.
    pub keypoints: Vec<(f64, f64)>,
    /// The local descriptors, one row of `dim` values per keypoint (row-major).
    pub descriptors: Vec<f64>,
    /// Dimensions of a local descriptor.
    pub dim: usize,
    /// `(width, height)` of the image in pixels.
    pub size: (f64, f64),
}

impl ImageFeatures {
    /// The number of features.
    pub fn len(&self) -> usize {
        self.keypoints.len()
    }

    /// Whether the image has no features.
    pub fn is_empty(&self) -> bool {
        self.keypoints.is_empty()
    }

    /// The local descriptor of feature `k`.
    pub fn descriptor(&self, k: usize) -> &[f64] {
        &self.descriptors[k * self.dim..(k + 1) * self.dim]
    }
}

/// Where the local features come from.
#[derive(Debug)]
pub enum LocalFeatureSource {
    /// One `.npz` per image, in this order.
    Files(Vec<PathBuf>),
    /// hloc's `feats-*.h5`: one group per image, read one image at a time.
    Hdf5(LocalFeatureFile),
    /// All images in one archive, read whole.
    Archive {
        /// The archive.
        path: PathBuf,
        /// Every image's features.
        images: Vec<ImageFeatures>,
        /// One timestamp per image, when the archive has them.
        timestamps: Option<Vec<Nanos>>,
    },
}

type Archive = zip::ZipArchive<BufReader<File>>;

fn open_archive(path: &Path) -> Result<Archive> {
    let file = File::open(path).map_err(|e| Error::io(path, "read", e))?;
    zip::ZipArchive::new(BufReader::new(file)).map_err(|e| {
        Error::file(
            path,
            format!(
                "expected a NumPy .npz archive of local features, found a broken zip file ({e})"
            ),
        )
    })
}

fn has(archive: &Archive, name: &str) -> bool {
    archive.file_names().any(|n| n == format!("{name}.npy"))
}

/// The shape and values of member `name`, which must be finite.
fn member(archive: &mut Archive, path: &Path, name: &str) -> Result<(Vec<usize>, Vec<f64>)> {
    let names: Vec<String> = archive
        .file_names()
        .map(|n| n.trim_end_matches(".npy").to_string())
        .collect();
    let mut entry = archive.by_name(&format!("{name}.npy")).map_err(|_| {
        Error::file(
            path,
            format!(
                "expected arrays keypoints, descriptors and image_size (plus counts for several images); {name} is missing, found {names:?}"
            ),
        )
    })?;
    let label = format!("{}[{name}]", path.display());
    let (shape, values) = read_array_f64(&mut entry, &label)?;
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::format(
            label,
            format!("element {i}: expected a finite value, found {}", values[i]),
        ));
    }
    Ok((shape, values))
}

/// `(rows, cols)` of a 2-D member (a 1-D member of length 0 is 0 x 0).
fn matrix_shape(path: &Path, name: &str, shape: &[usize]) -> Result<(usize, usize)> {
    match shape {
        [r, c] => Ok((*r, *c)),
        [0] => Ok((0, 0)),
        s => Err(Error::format(
            format!("{}[{name}]", path.display()),
            format!("expected a 2-D array, found shape {s:?}"),
        )),
    }
}

/// Checks one image's arrays and makes its features; `what` names it in errors.
fn image_features(
    what: &str,
    keypoints: (&[f64], usize),
    descriptors: (&[f64], usize),
    size: (f64, f64),
) -> Result<ImageFeatures> {
    let (kp, kcols) = keypoints;
    let (desc, dim) = descriptors;
    let k = kp.len().checked_div(kcols).unwrap_or(0);
    let rows = desc.len().checked_div(dim).unwrap_or(0);
    if k > 0 && kcols < 2 {
        return Err(Error::format(
            what,
            format!("expected keypoints with x and y columns, found {kcols} column(s)"),
        ));
    }
    if k != rows {
        return Err(Error::format(
            what,
            format!(
                "expected one descriptor per keypoint, found {k} keypoints and {rows} descriptors"
            ),
        ));
    }
    if !(size.0 > 0.0 && size.1 > 0.0) {
        return Err(Error::format(
            what,
            format!(
                "expected image_size (width, height) in pixels, found ({}, {})",
                size.0, size.1
            ),
        ));
    }
    let points: Vec<(f64, f64)> = kp
        .chunks(kcols.max(1))
        .take(k)
        .map(|r| (r[0], r[1]))
        .collect();
    // A pixel of slack for centres given at the far edge.
    if let Some(i) = points
        .iter()
        .position(|&(x, y)| x < -1.0 || y < -1.0 || x > size.0 + 1.0 || y > size.1 + 1.0)
    {
        return Err(Error::format(
            what,
            format!(
                "keypoint {i} at ({}, {}) lies outside the {} x {} image; keypoints are (x, y) and image_size is (width, height)",
                points[i].0, points[i].1, size.0, size.1
            ),
        ));
    }
    Ok(ImageFeatures {
        keypoints: points,
        descriptors: desc.to_vec(),
        dim,
        size,
    })
}

fn size_of(path: &Path, values: &[f64]) -> Result<(f64, f64)> {
    match values {
        [w, h] => Ok((*w, *h)),
        v => Err(Error::format(
            format!("{}[image_size]", path.display()),
            format!("expected 2 values (width, height), found {}", v.len()),
        )),
    }
}

/// Reads the features of the one image in a per-image `.npz` file.
pub fn read_image_features(path: &Path) -> Result<ImageFeatures> {
    let mut archive = open_archive(path)?;
    let (ks, kp) = member(&mut archive, path, "keypoints")?;
    let (ds, desc) = member(&mut archive, path, "descriptors")?;
    let (_, size) = member(&mut archive, path, "image_size")?;
    let (_, kcols) = matrix_shape(path, "keypoints", &ks)?;
    let (_, dim) = matrix_shape(path, "descriptors", &ds)?;
    image_features(
        &path.display().to_string(),
        (&kp, kcols),
        (&desc, dim),
        size_of(path, &size)?,
    )
}

/// Reads an archive that holds several images (with `counts`).
fn read_archive(path: &Path, mut archive: Archive) -> Result<LocalFeatureSource> {
    let (ks, kp) = member(&mut archive, path, "keypoints")?;
    let (ds, desc) = member(&mut archive, path, "descriptors")?;
    let (ss, sizes) = member(&mut archive, path, "image_size")?;
    let (_, counts) = member(&mut archive, path, "counts")?;
    let timestamps = if has(&archive, "timestamps") {
        let mut entry = archive
            .by_name("timestamps.npy")
            .map_err(|e| Error::file(path, format!("cannot open timestamps: {e}")))?;
        Some(read_timestamps(
            &mut entry,
            &format!("{}[timestamps]", path.display()),
        )?)
    } else {
        None
    };
    let (krows, kcols) = matrix_shape(path, "keypoints", &ks)?;
    let (_, dim) = matrix_shape(path, "descriptors", &ds)?;
    let n = counts.len();
    if let Some(i) = counts.iter().position(|c| *c < 0.0 || c.fract() != 0.0) {
        return Err(Error::format(
            format!("{}[counts]", path.display()),
            format!(
                "element {i}: expected a whole number of features, found {}",
                counts[i]
            ),
        ));
    }
    let total: f64 = counts.iter().sum();
    if total != krows as f64 {
        return Err(Error::format(
            format!("{}[counts]", path.display()),
            format!("the counts add up to {total}, but there are {krows} keypoints"),
        ));
    }
    let size = |i: usize| -> Result<(f64, f64)> {
        match ss.as_slice() {
            [2] => Ok((sizes[0], sizes[1])),
            [m, 2] if *m == n => Ok((sizes[2 * i], sizes[2 * i + 1])),
            s => Err(Error::format(
                format!("{}[image_size]", path.display()),
                format!("expected 2 values (width, height) or {n} x 2, found shape {s:?}"),
            )),
        }
    };
    if let Some(t) = &timestamps
        && t.len() != n
    {
        return Err(Error::format(
            format!("{}[timestamps]", path.display()),
            format!("expected one timestamp per image ({n}), found {}", t.len()),
        ));
    }
    let mut images = Vec::with_capacity(n);
    let mut start = 0usize;
    for (i, &c) in counts.iter().enumerate() {
        let end = start + c as usize;
        images.push(image_features(
            &format!("{} image {i}", path.display()),
            (&kp[start * kcols..end * kcols], kcols),
            (&desc[start * dim..end * dim], dim),
            size(i)?,
        )?);
        start = end;
    }
    Ok(LocalFeatureSource::Archive {
        path: path.to_path_buf(),
        images,
        timestamps,
    })
}

impl LocalFeatureSource {
    /// Opens a folder of per-image `.npz` files or one archive (see the module).
    pub fn open(path: &Path) -> Result<Self> {
        if path.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|e| Error::io(path, "read", e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "npz"))
                .collect();
            files.sort();
            if files.is_empty() {
                return Err(Error::file(
                    path,
                    "expected .npz files of local features (one per image), found none",
                ));
            }
            return Ok(LocalFeatureSource::Files(files));
        }
        if is_hdf5(path) || path.extension().is_some_and(|e| e == "h5" || e == "hdf5") {
            return Ok(LocalFeatureSource::Hdf5(LocalFeatureFile::open(path)?));
        }
        let archive = open_archive(path)?;
        if has(&archive, "counts") {
            read_archive(path, archive)
        } else {
            drop(archive);
            Ok(LocalFeatureSource::Archive {
                path: path.to_path_buf(),
                images: vec![read_image_features(path)?],
                timestamps: None,
            })
        }
    }

    /// The number of images.
    pub fn len(&self) -> usize {
        match self {
            LocalFeatureSource::Files(f) => f.len(),
            LocalFeatureSource::Hdf5(h) => h.names().len(),
            LocalFeatureSource::Archive { images, .. } => images.len(),
        }
    }

    /// Whether there are no images.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The features of image `i` (read from its file for a folder).
    pub fn image(&self, i: usize) -> Result<ImageFeatures> {
        match self {
            LocalFeatureSource::Files(f) => read_image_features(&f[i]),
            LocalFeatureSource::Hdf5(h) => {
                let f = h.image(i)?;
                let kp: Vec<f64> = f.keypoints.iter().flat_map(|&(x, y)| [x, y]).collect();
                image_features(&h.label(i), (&kp, 2), (&f.descriptors, f.dim), f.image_size)
            }
            LocalFeatureSource::Archive { images, .. } => Ok(images[i].clone()),
        }
    }

    /// The dimension of the local descriptors: that of the first image with a non-empty
    /// descriptor shape (0 when no image has features).
    pub fn dim(&self) -> Result<usize> {
        for i in 0..self.len() {
            let f = self.image(i)?;
            if f.dim > 0 {
                return Ok(f.dim);
            }
        }
        Ok(0)
    }

    /// Image `i` as error messages name it.
    pub fn label(&self, i: usize) -> String {
        match self {
            LocalFeatureSource::Files(f) => f[i].display().to_string(),
            LocalFeatureSource::Hdf5(h) => h.label(i),
            LocalFeatureSource::Archive { path, .. } => format!("{} image {i}", path.display()),
        }
    }

    /// One timestamp per image: the archive's, or the file names' when all are numbers.
    pub fn timestamps(&self) -> Option<Vec<Nanos>> {
        match self {
            LocalFeatureSource::Files(f) => timestamps_of(f),
            LocalFeatureSource::Hdf5(h) => h.timestamps(),
            LocalFeatureSource::Archive { timestamps, .. } => timestamps.clone(),
        }
    }
}
