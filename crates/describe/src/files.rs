//! The `vocabulary` and `describe` commands as one call each, from image files to the
//! written output: [`train_vocabulary`], [`orb_bow`], [`hdc`], and [`onnx`] (feature
//! `onnx`). Each checks its parameters, writes its file atomically, and returns a summary
//! whose `Display` is the line the command prints.

use std::fmt;
use std::path::{Path, PathBuf};

use submerge_core::atomic::write_atomic;
use submerge_core::error::{Error, Result, plural};
use submerge_core::progress::{Progress, timed};

use crate::bow::describe::{describe_images, orb_descriptors, write_bow_npz};
use crate::bow::{Vocabulary, train};
use crate::hdc::describe::{describe_local_features, describe_orb_images};
use crate::hdc::{Basis, HdcParams};
use crate::holistic_file::write_holistic_file;
use crate::images::{ImageSource, list_images, read_image_list};
use crate::local_features::LocalFeatureSource;
use crate::orb::OrbParams;

/// Where the images are.
#[derive(Debug, Clone, PartialEq)]
pub enum Images {
    /// Every image file of a folder, by name.
    Folder(PathBuf),
    /// A text file of image paths, one per line.
    List(PathBuf),
    /// Images already read (files or decoded arrays, from Python).
    Given(ImageSource),
}

impl Images {
    /// The images named by a folder or a list; exactly one must be given.
    pub fn from_options(folder: Option<&Path>, list: Option<&Path>) -> Result<Images> {
        match (folder, list) {
            (Some(dir), None) => Ok(Images::Folder(dir.to_path_buf())),
            (None, Some(list)) => Ok(Images::List(list.to_path_buf())),
            _ => Err(Error::parameters(
                &["images", "image_list"],
                "give the images as `images` DIR or `image_list` FILE".into(),
            )),
        }
    }

    /// The images, in order.
    pub fn source(&self) -> Result<ImageSource> {
        let source = match self {
            Images::Folder(dir) => ImageSource::Files(list_images(dir)?),
            Images::List(list) => ImageSource::Files(read_image_list(list)?),
            Images::Given(source) => source.clone(),
        };
        if source.is_empty() {
            return Err(Error::parameter(
                "images",
                "expected at least one image, found none",
            ));
        }
        Ok(source)
    }
}

impl OrbParams {
    /// Fails unless at least one feature is wanted.
    pub fn validate(&self) -> Result<()> {
        match self.features {
            0 => Err(Error::parameter(
                "features",
                "expected a positive number of features",
            )),
            _ => Ok(()),
        }
    }
}

/// The shape of a vocabulary tree to train.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct TrainParams {
    /// Branching factor (at least 2).
    pub k: usize,
    /// Depth (at least 1).
    pub levels: usize,
    /// Seed of the k-means++ initialisation.
    pub seed: u64,
}

impl TrainParams {
    /// A tree of `k` branches and `levels` levels, k-means seeded by `seed`.
    pub fn new(k: usize, levels: usize, seed: u64) -> Self {
        TrainParams { k, levels, seed }
    }

    /// Fails unless `k >= 2` and there is at least one level.
    pub fn validate(&self) -> Result<()> {
        if self.k < 2 || self.levels == 0 {
            return Err(Error::parameters(
                &["k", "levels"],
                format!(
                    "`k` and `levels`: expected k >= 2 and at least one level, found k = {}, levels = {}",
                    self.k, self.levels
                ),
            ));
        }
        Ok(())
    }
}

/// What [`train_vocabulary`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSummary {
    /// Words of the vocabulary.
    pub words: usize,
    /// The tree's shape.
    pub params: TrainParams,
    /// ORB features trained on.
    pub features: usize,
    /// Images they came from.
    pub images: usize,
    /// The vocabulary file.
    pub out: PathBuf,
}

impl fmt::Display for TrainSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "trained a vocabulary of {} (k = {}, L = {}) on {} of {}: {}",
            plural(self.words, "word"),
            self.params.k,
            self.params.levels,
            plural(self.features, "ORB feature"),
            plural(self.images, "image"),
            self.out.display()
        )
    }
}

/// Trains a vocabulary on the ORB features of `images` and writes it to `out` in
/// ORB-SLAM's text format.
pub fn train_vocabulary(
    images: &Images,
    orb: &OrbParams,
    params: &TrainParams,
    out: &Path,
    progress: &dyn Progress,
) -> Result<TrainSummary> {
    params.validate()?;
    orb.validate()?;
    let files = images.source()?;
    let descriptors = orb_descriptors(&files, orb, progress)?;
    let features: usize = descriptors.iter().map(Vec::len).sum();
    if features == 0 {
        return Err(Error::Invalid(format!(
            "the {} {} no ORB features to train on",
            plural(files.len(), "image"),
            if files.len() == 1 { "has" } else { "have" }
        )));
    }
    let vocabulary = timed(progress, "k-means", || {
        train(&descriptors, params.k, params.levels, params.seed)
    });
    write_atomic(out, vocabulary.to_text().as_bytes())?;
    Ok(TrainSummary {
        words: vocabulary.len(),
        params: *params,
        features,
        images: files.len(),
        out: out.to_path_buf(),
    })
}

/// What [`orb_bow`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct OrbBowSummary {
    /// Descriptors (images).
    pub descriptors: usize,
    /// Words of the vocabulary.
    pub words: usize,
    /// Images without features (empty bags of words).
    pub empty: usize,
    /// Whether the file names gave timestamps.
    pub timestamps: bool,
    /// The descriptor file.
    pub out: PathBuf,
}

impl fmt::Display for OrbBowSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} over {} ({} without features){}: {}",
            plural(self.descriptors, "ORB-BOW descriptor"),
            plural(self.words, "word"),
            plural(self.empty, "image"),
            match self.timestamps {
                true => ", with timestamps from the file names",
                false => "",
            },
            self.out.display()
        )
    }
}

/// The ORB-BOW descriptor of every image with the vocabulary at `vocabulary`, written to
/// `out` (sparse, or `dense`).
pub fn orb_bow(
    images: &Images,
    vocabulary: &Path,
    orb: &OrbParams,
    dense: bool,
    out: &Path,
    progress: &dyn Progress,
) -> Result<OrbBowSummary> {
    let d = orb_bow_descriptors(images, vocabulary, orb, progress)?;
    let timestamps = d.timestamps.as_deref();
    write_bow_npz(out, &d.vectors, d.words, timestamps, dense)?;
    Ok(OrbBowSummary {
        descriptors: d.vectors.len(),
        words: d.words,
        empty: d.vectors.iter().filter(|v| v.is_empty()).count(),
        timestamps: d.timestamps.is_some(),
        out: out.to_path_buf(),
    })
}

/// The ORB-BOW descriptors of images, with the timestamps in their file names.
#[derive(Debug, Clone, PartialEq)]
pub struct BowDescriptors {
    /// The bag of words of each image.
    pub vectors: Vec<crate::bow::BowVector>,
    /// Words in the vocabulary.
    pub words: usize,
    /// Each image's timestamp, when every file name is one.
    pub timestamps: Option<Vec<submerge_core::timestamp::Nanos>>,
}

/// The ORB-BOW descriptor of every image with the vocabulary at `vocabulary`.
pub fn orb_bow_descriptors(
    images: &Images,
    vocabulary: &Path,
    orb: &OrbParams,
    progress: &dyn Progress,
) -> Result<BowDescriptors> {
    orb.validate()?;
    let files = images.source()?;
    let vocabulary = timed(progress, "read vocabulary", || Vocabulary::read(vocabulary))?;
    let vectors = describe_images(&files, &vocabulary, orb, progress)?;
    Ok(BowDescriptors {
        vectors,
        words: vocabulary.len(),
        timestamps: files.timestamps(),
    })
}

/// What HDC aggregates: local features from a file, or the ORB features of images.
#[derive(Debug, Clone, PartialEq)]
pub enum HdcSource {
    /// Per-image or concatenated local features in an `.npz`.
    LocalFeatures(PathBuf),
    /// The ORB features of images, bits as +1/-1.
    Orb(Images, OrbParams),
}

impl HdcSource {
    /// Local features when given, else the ORB features of the images.
    pub fn from_options(
        local_features: Option<&Path>,
        (folder, list): (Option<&Path>, Option<&Path>),
        orb: OrbParams,
    ) -> Result<HdcSource> {
        if let Some(path) = local_features {
            return Ok(HdcSource::LocalFeatures(path.to_path_buf()));
        }
        if folder.is_none() && list.is_none() {
            return Err(Error::parameters(&["local_features", "images", "image_list"], 
                "give the local features as `local_features` PATH, or images as `images` DIR or `image_list` FILE".into(),
            ));
        }
        Ok(HdcSource::Orb(Images::from_options(folder, list)?, orb))
    }
}

/// Where the projection of HDC comes from and goes.
#[derive(Debug, Clone, Default, PartialEq)]
#[non_exhaustive]
pub struct HdcBasisFiles {
    /// A saved projection to use instead of drawing one from the seed.
    pub read: Option<PathBuf>,
    /// Where to save the projection used.
    pub save: Option<PathBuf>,
}

/// What [`hdc`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct HdcSummary {
    /// Descriptors (images).
    pub descriptors: usize,
    /// Their dimensions.
    pub dims: usize,
    /// What was aggregated, in words.
    pub what: String,
    /// Whether the descriptors have timestamps.
    pub timestamps: bool,
    /// Images whose descriptor is all zeros (fewer than two distinct features).
    pub empty: usize,
    /// The descriptor file.
    pub out: PathBuf,
}

impl fmt::Display for HdcSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} of {} dimensions from {}{}",
            plural(self.descriptors, "HDC descriptor"),
            self.dims,
            self.what,
            if self.timestamps {
                ", with timestamps"
            } else {
                ""
            },
        )?;
        if self.empty > 0 {
            write!(
                f,
                " ({} with fewer than two distinct features {} all zeros)",
                plural(self.empty, "image"),
                if self.empty == 1 { "is" } else { "are" }
            )?;
        }
        write!(f, ": {}", self.out.display())
    }
}

/// The projection for local descriptors of `input` dimensions: read, or drawn from `params`.
fn basis_for(
    input: usize,
    read: Option<&Path>,
    params: HdcParams,
    progress: &dyn Progress,
) -> Result<Basis> {
    let Some(path) = read else {
        return timed(progress, "projection", || Basis::new(input, params));
    };
    let basis = Basis::read(path)?;
    if basis.input != input {
        return Err(Error::file(
            path,
            format!(
                "the projection is for local descriptors of {} dimensions, the features have {input}",
                basis.input
            ),
        ));
    }
    Ok(basis)
}

/// Holistic descriptors of images: float32 rows, with the timestamps in the file names.
#[derive(Debug, Clone, PartialEq)]
pub struct HolisticDescriptors {
    /// `images x dims` values, row-major.
    pub rows: Vec<f32>,
    /// Dimensions of each row.
    pub dims: usize,
    /// Each image's timestamp, when every file name is one.
    pub timestamps: Option<Vec<submerge_core::timestamp::Nanos>>,
}

/// The HDC descriptor of every image of `source`, written to `out`.
pub fn hdc(
    source: &HdcSource,
    params: HdcParams,
    basis: &HdcBasisFiles,
    out: &Path,
    progress: &dyn Progress,
) -> Result<HdcSummary> {
    let (d, what) = hdc_descriptors(source, params, basis, progress)?;
    let dims = d.dims;
    write_holistic_file(out, &d.rows, dims, d.timestamps.as_deref())?;
    let empty = d
        .rows
        .chunks(dims.max(1))
        .filter(|r| r.iter().all(|&x| x == 0.0))
        .count();
    Ok(HdcSummary {
        descriptors: d.rows.len() / dims.max(1),
        dims,
        what,
        timestamps: d.timestamps.is_some(),
        empty,
        out: out.to_path_buf(),
    })
}

/// The HDC descriptor of every image of `source` (the projection saved where `basis` says),
/// and what was aggregated, in words.
pub fn hdc_descriptors(
    source: &HdcSource,
    params: HdcParams,
    basis: &HdcBasisFiles,
    progress: &dyn Progress,
) -> Result<(HolisticDescriptors, String)> {
    let (rows, basis_used, timestamps, what) = match source {
        HdcSource::LocalFeatures(path) => {
            let source = LocalFeatureSource::open(path)?;
            let input = source.dim()?;
            if input == 0 {
                return Err(Error::file(path, "no image has local features"));
            }
            let b = basis_for(input, basis.read.as_deref(), params, progress)?;
            let rows = describe_local_features(&source, &b, progress)?;
            (
                rows,
                b,
                source.timestamps(),
                format!("{input}-D local features"),
            )
        }
        HdcSource::Orb(images, orb) => {
            orb.validate()?;
            let files = images.source()?;
            let b = basis_for(256, basis.read.as_deref(), params, progress)?;
            let rows = describe_orb_images(&files, orb, &b, progress)?;
            let what = "ORB features (bits as +1/-1)".to_string();
            (rows, b, files.timestamps(), what)
        }
    };
    if let Some(p) = &basis.save {
        let bytes = basis_used
            .npz_bytes()
            .map_err(|e| Error::io(p, "write", e))?;
        write_atomic(p, &bytes)?;
    }
    let dims = basis_used.params.dims;
    let d = HolisticDescriptors {
        rows,
        dims,
        timestamps,
    };
    Ok((d, what))
}

/// What [`onnx`] wrote.
#[cfg(feature = "onnx")]
#[derive(Debug, Clone, PartialEq)]
pub struct OnnxSummary {
    /// Descriptors (images).
    pub descriptors: usize,
    /// Their dimensions.
    pub dims: usize,
    /// The model file.
    pub model: PathBuf,
    /// `(height, width)` of the input.
    pub size: (usize, usize),
    /// Images per inference call.
    pub batch: usize,
    /// The descriptor file.
    pub out: PathBuf,
}

#[cfg(feature = "onnx")]
impl fmt::Display for OnnxSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} of {} dimensions from {} ({} x {} input, batches of {}): {}",
            plural(self.descriptors, "descriptor"),
            self.dims,
            self.model.display(),
            self.size.0,
            self.size.1,
            self.batch,
            self.out.display()
        )
    }
}

/// The descriptor of every image by the ONNX model at `model`, written to `out`.
#[cfg(feature = "onnx")]
pub fn onnx(
    images: &Images,
    model: &Path,
    params: &crate::onnx::OnnxParams,
    out: &Path,
    progress: &dyn Progress,
) -> Result<OnnxSummary> {
    let (d, size, batch) = onnx_descriptors(images, model, params, progress)?;
    write_holistic_file(out, &d.rows, d.dims, d.timestamps.as_deref())?;
    Ok(OnnxSummary {
        descriptors: d.rows.len() / d.dims.max(1),
        dims: d.dims,
        model: model.to_path_buf(),
        size,
        batch,
        out: out.to_path_buf(),
    })
}

/// The descriptor of every image by the ONNX model at `model` (L2-normalised), with the
/// model's `(height, width)` input and batch size.
#[cfg(feature = "onnx")]
pub fn onnx_descriptors(
    images: &Images,
    model: &Path,
    params: &crate::onnx::OnnxParams,
    progress: &dyn Progress,
) -> Result<(HolisticDescriptors, (usize, usize), usize)> {
    params.validate()?;
    let files = images.source()?;
    let loaded = timed(progress, "load model", || {
        crate::onnx::OnnxModel::load(model, params)
    })?;
    let rows = loaded.describe(&files, progress)?;
    let d = HolisticDescriptors {
        rows,
        dims: loaded.dims,
        timestamps: files.timestamps(),
    };
    Ok((d, loaded.size, loaded.batch))
}
