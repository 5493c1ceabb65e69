//! `submerge.describe`: descriptors of images given as paths or arrays, one library call
//! each (`submerge_describe::files`), returned as arrays instead of written.

use std::path::PathBuf;

use image::DynamicImage;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use submerge_core::timestamp::Nanos;
use submerge_describe::files::{HdcBasisFiles, HdcSource, Images, TrainParams};
use submerge_describe::hdc::HdcParams;
use submerge_describe::images::ImageSource;
use submerge_describe::orb::OrbParams;

use crate::call;
use crate::convert::type_name;
use crate::error::{invalid, keyword};

/// One image array: `H x W` grey or `H x W x 3` RGB, `uint8`.
fn decoded(k: usize, value: &Bound<'_, PyAny>) -> PyResult<(String, DynamicImage)> {
    let label = format!("images[{k}]");
    let bad = |what: String| {
        keyword(
            &label,
            format!("expected an H x W or H x W x 3 uint8 array, found {what}"),
        )
    };
    if let Ok(a) = value.extract::<PyReadonlyArray2<'_, u8>>() {
        let (h, w) = (a.shape()[0] as u32, a.shape()[1] as u32);
        let pixels = a.as_array().iter().copied().collect();
        let img =
            image::GrayImage::from_raw(w, h, pixels).ok_or_else(|| bad("an empty image".into()))?;
        return Ok((label, DynamicImage::ImageLuma8(img)));
    }
    if let Ok(a) = value.extract::<PyReadonlyArray3<'_, u8>>() {
        let s = a.shape();
        if s[2] != 3 {
            return Err(bad(format!("shape {s:?}")));
        }
        let pixels = a.as_array().iter().copied().collect();
        let img = image::RgbImage::from_raw(s[1] as u32, s[0] as u32, pixels)
            .ok_or_else(|| bad("an empty image".into()))?;
        return Ok((label, DynamicImage::ImageRgb8(img)));
    }
    Err(bad(type_name(value)))
}

/// The images: a folder, a list of paths, or a list of arrays (the Python layer makes a list
/// of an `N x H x W (x 3)` array).
fn images(value: &Bound<'_, PyAny>) -> PyResult<Images> {
    if let Ok(dir) = value.extract::<PathBuf>() {
        return Ok(Images::Folder(dir));
    }
    if let Ok(paths) = value.extract::<Vec<PathBuf>>() {
        return Ok(Images::Given(ImageSource::Files(paths)));
    }
    let items: Vec<Bound<'_, PyAny>> = value.extract().map_err(|_| {
        keyword(
            "images",
            format!(
                "expected a folder, a list of paths or of arrays, found {}",
                type_name(value)
            ),
        )
    })?;
    let list = items.iter().enumerate().map(|(k, v)| decoded(k, v));
    Ok(Images::Given(ImageSource::Decoded(
        list.collect::<PyResult<_>>()?,
    )))
}

/// Timestamps in seconds, when the file names gave them.
fn seconds<'py>(py: Python<'py>, t: Option<Vec<Nanos>>) -> Option<Bound<'py, PyArray1<f64>>> {
    t.map(|t| {
        t.iter()
            .map(|x| x.seconds())
            .collect::<Vec<_>>()
            .into_pyarray(py)
    })
}

/// Rows of `dims` values as an `N x dims` array.
fn rows<'py>(py: Python<'py>, rows: Vec<f32>, dims: usize) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let n = rows.len() / dims.max(1);
    let a = numpy::ndarray::Array2::from_shape_vec((n, dims), rows)
        .map_err(|e| crate::error::internal(format!("internal error: {e}")))?;
    Ok(a.into_pyarray(py))
}

/// ORB parameters with `features` features.
fn orb(features: usize) -> OrbParams {
    let mut p = OrbParams::default();
    p.features = features;
    p
}

/// Bags of words as CSR arrays.
type Csr<'py> = (
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<f64>>,
    usize,
    Option<Bound<'py, PyArray1<f64>>>,
);

/// `describe orb-bow` into CSR arrays `(indptr, indices, data, words, timestamps)`.
#[pyfunction]
#[pyo3(signature = (images, vocabulary, features, threads, progress))]
pub fn orb_bow<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    vocabulary: PathBuf,
    features: usize,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<Csr<'py>> {
    call::guard(|| {
        let images = self::images(images)?;
        let params = orb(features);
        let d = call::run(py, threads, progress, move |p| {
            submerge_describe::files::orb_bow_descriptors(&images, &vocabulary, &params, p)
        })?;
        let mut indptr = vec![0i64];
        let (mut indices, mut data) = (Vec::new(), Vec::new());
        for v in &d.vectors {
            for &(w, x) in v {
                indices.push(i64::from(w));
                data.push(x);
            }
            indptr.push(indices.len() as i64);
        }
        Ok((
            indptr.into_pyarray(py),
            indices.into_pyarray(py),
            data.into_pyarray(py),
            d.words,
            seconds(py, d.timestamps),
        ))
    })
}

/// `describe hdc` into an `N x dims` array.
#[pyfunction]
#[pyo3(signature = (images, local_features, dims, grid_x, grid_y, seed, features, basis,
    save_basis, threads, progress))]
#[allow(clippy::too_many_arguments)]
pub fn hdc<'py>(
    py: Python<'py>,
    images: Option<&Bound<'py, PyAny>>,
    local_features: Option<PathBuf>,
    dims: usize,
    grid_x: usize,
    grid_y: usize,
    seed: u64,
    features: usize,
    basis: Option<PathBuf>,
    save_basis: Option<PathBuf>,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    call::guard(|| {
        let source = match (local_features, images) {
            (Some(path), None) => HdcSource::LocalFeatures(path),
            (None, Some(images)) => HdcSource::Orb(self::images(images)?, orb(features)),
            _ => {
                return Err(invalid(
                    "give the images as `images` or the local features as `local_features`, one of the two",
                ));
            }
        };
        let params = HdcParams::new(dims, grid_x, grid_y, seed);
        let mut files = HdcBasisFiles::default();
        files.read = basis;
        files.save = save_basis;
        let (d, _) = call::run(py, threads, progress, move |p| {
            submerge_describe::files::hdc_descriptors(&source, params, &files, p)
        })?;
        rows(py, d.rows, d.dims)
    })
}

/// `describe onnx` into an `N x D` array.
#[cfg(feature = "onnx")]
#[pyfunction]
#[pyo3(signature = (images, model, size, mean, std, batch, threads, progress))]
#[allow(clippy::too_many_arguments)]
pub fn onnx<'py>(
    py: Python<'py>,
    images: &Bound<'py, PyAny>,
    model: PathBuf,
    size: Option<(usize, usize)>,
    mean: Option<[f32; 3]>,
    std: Option<[f32; 3]>,
    batch: usize,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    call::guard(|| {
        let images = self::images(images)?;
        let mut params = submerge_describe::onnx::OnnxParams::default();
        params.size = size;
        params.mean = mean.unwrap_or(params.mean);
        params.std = std.unwrap_or(params.std);
        params.batch = batch;
        let (d, _, _) = call::run(py, threads, progress, move |p| {
            submerge_describe::files::onnx_descriptors(&images, &model, &params, p)
        })?;
        rows(py, d.rows, d.dims)
    })
}

/// `vocabulary train`: writes the vocabulary to `out`; the line the command prints.
#[pyfunction]
#[pyo3(signature = (images, out, k, levels, seed, features, threads, progress))]
#[allow(clippy::too_many_arguments)]
pub fn train_vocabulary(
    py: Python<'_>,
    images: &Bound<'_, PyAny>,
    out: PathBuf,
    k: usize,
    levels: usize,
    seed: u64,
    features: usize,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<String> {
    call::guard(|| {
        let images = self::images(images)?;
        let params = TrainParams::new(k, levels, seed);
        let orb = orb(features);
        let summary = call::run(py, threads, progress, move |p| {
            submerge_describe::files::train_vocabulary(&images, &orb, &params, &out, p)
        })?;
        Ok(summary.to_string())
    })
}
