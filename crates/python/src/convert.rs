//! Python values into the library's inputs, and results into NumPy arrays. The Python
//! layer (`python/submerge`) normalises what users pass: a path is a `str`; a trajectory a
//! tuple `(times, positions, quaternions, submaps)` of arrays (times `int64` ns or
//! `float64`, positions `N x 3` and quaternions `N x 4` `float64`, submaps `int64` or
//! `None`); descriptors an `N x D` float array, or `("bow", indptr, indices, data)`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use half::f16;
use numpy::ndarray::Array2;
use numpy::{
    Element, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use submerge_core::descriptors::{ByteSource, DenseMatrix, DescriptorMatrix, Elements, Storage};
use submerge_core::input::TimeUnit;
use submerge_core::input::arrays::{
    PoseColumns, TimeColumn, ground_truth_from_columns, trajectory_from_columns,
};
use submerge_core::input::descriptors::{DescriptorFile, bow_rows, read_descriptor_file};
use submerge_core::input::frame_times::read_with_unit;
use submerge_core::input::ground_truth::{GroundTruth, GtFormat, read_ground_truth};
use submerge_core::input::slam_merges::{SlamMerges, read_slam_merges};
use submerge_core::input::trajectory::{MultimapTrajectory, read_multimap};
use submerge_core::timestamp::Nanos;

use crate::error::{invalid, keyword, to_py};

/// The bytes of a C-contiguous NumPy array, read in place: the array is kept alive by the
/// reference held here. The caller must not write to it while a call reads it (another
/// Python thread could, since the GIL is released: the docs of the Python functions say so).
#[derive(Debug)]
struct ArrayBytes {
    _array: Py<PyAny>,
    ptr: *const u8,
    len: usize,
}

// SAFETY: the bytes belong to the array held by `_array`, which lives as long as this value;
// submerge only reads them (writes by the user's other threads during a call are the user's
// data race, as with any NumPy function that releases the GIL).
unsafe impl Send for ArrayBytes {}
// SAFETY: as for `Send`: shared reads of memory that does not change.
unsafe impl Sync for ArrayBytes {}

impl ByteSource for ArrayBytes {
    fn bytes(&self) -> &[u8] {
        // SAFETY: `ptr` and `len` describe the array's buffer, alive while `_array` is.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

/// A dense matrix of a 2-D float array (in the machine's byte order: rust-numpy's type
/// check refuses others, and the Python layer swaps them): read in place when
/// C-contiguous (unaligned rows are copied tile by tile as they are read); otherwise copied
/// once into C order, in its own precision, as a Fortran-order `.npy` file is.
fn dense_of<T: Element + submerge_core::descriptors::Element>(
    array: &Bound<'_, PyArray2<T>>,
    storage: fn(Elements<T>) -> Storage,
) -> PyResult<DenseMatrix> {
    let (rows, dim) = (array.shape()[0], array.shape()[1]);
    let count = rows * dim;
    let elements = if array.is_c_contiguous() && count > 0 {
        let bytes = ArrayBytes {
            _array: array.clone().into_any().unbind(),
            ptr: array.data() as *const u8,
            len: count * std::mem::size_of::<T>(),
        };
        Elements::mapped(Arc::new(bytes), 0, count)
    } else {
        None
    };
    let elements = match elements {
        Some(e) => e,
        None => {
            let view = array.readonly();
            Elements::Owned(view.as_array().iter().copied().collect())
        }
    };
    DenseMatrix::new(rows, dim, storage(elements)).map_err(to_py)
}

/// The descriptors of one method: a path, an `N x D` float array, or bags of words.
pub fn descriptors(name: &str, value: &Bound<'_, PyAny>) -> PyResult<DescriptorFile> {
    if let Ok(path) = value.extract::<PathBuf>() {
        return read_descriptor_file(&path).map_err(to_py);
    }
    let label = Path::new(name);
    if let Ok(t) = value.cast::<PyTuple>() {
        return bow(label, t);
    }
    let array = value.cast::<PyUntypedArray>().map_err(|_| {
        invalid(format!(
            "`descriptors` {name}: expected a path, an N x D array or bags of words, found {}",
            type_name(value)
        ))
    })?;
    if array.ndim() != 2 {
        return Err(invalid(format!(
            "`descriptors` {name}: expected an N x D array, found shape {:?}",
            array.shape()
        )));
    }
    let matrix = if let Ok(a) = value.cast::<PyArray2<f32>>() {
        dense_of(a, Storage::F32)?
    } else if let Ok(a) = value.cast::<PyArray2<f64>>() {
        dense_of(a, Storage::F64)?
    } else if let Ok(a) = value.cast::<PyArray2<f16>>() {
        dense_of(a, Storage::F16)?
    } else {
        return Err(invalid(format!(
            "`descriptors` {name}: expected float16, float32 or float64 values, found {}",
            array.dtype()
        )));
    };
    DescriptorFile::checked(label, matrix.into(), None).map_err(to_py)
}

/// Bags of words as CSR arrays `("bow", indptr, indices, data, words)`, checked as the
/// `.npz` files of ORB-BOW are.
fn bow(label: &Path, t: &Bound<'_, PyTuple>) -> PyResult<DescriptorFile> {
    let bad = || {
        invalid(format!(
            "`descriptors` {}: expected (\"bow\", indptr, indices, data, words) as int64, int64, float64 arrays and an int",
            label.display()
        ))
    };
    type Csr<'py> = (
        String,
        PyReadonlyArray1<'py, i64>,
        PyReadonlyArray1<'py, i64>,
        PyReadonlyArray1<'py, f64>,
        u64,
    );
    let (kind, indptr, indices, data, words): Csr<'_> = t.extract().map_err(|_| bad())?;
    if kind != "bow" {
        return Err(bad());
    }
    let floats =
        |a: &PyReadonlyArray1<'_, i64>| a.as_array().iter().map(|&v| v as f64).collect::<Vec<_>>();
    let (indptr, indices) = (floats(&indptr), floats(&indices));
    let data = data.as_array().to_vec();
    let shape = [indptr.len().saturating_sub(1) as f64, words as f64];
    let rows = bow_rows(label, &indptr, &indices, &data, &shape).map_err(to_py)?;
    DescriptorFile::checked(label, DescriptorMatrix::from_bow(rows), None).map_err(to_py)
}

/// A timestamp array: `int64` nanoseconds or `float64` (seconds unless any exceeds 1e10).
pub fn time_column(label: &str, value: &Bound<'_, PyAny>) -> PyResult<TimeColumn> {
    if let Ok(a) = value.extract::<PyReadonlyArray1<'_, i64>>() {
        return Ok(TimeColumn::Nanos(a.as_array().to_vec()));
    }
    if let Ok(a) = value.extract::<PyReadonlyArray1<'_, f64>>() {
        return Ok(TimeColumn::Floats(a.as_array().to_vec()));
    }
    Err(keyword(
        label,
        format!(
            "expected timestamps as a 1-D int64 (ns) or float64 array, found {}",
            type_name(value)
        ),
    ))
}

/// An `N x k` float64 array as row-major values.
fn float_rows(label: &str, value: &Bound<'_, PyAny>, k: usize) -> PyResult<Vec<f64>> {
    let a = value
        .extract::<PyReadonlyArray2<'_, f64>>()
        .map_err(|_| keyword(label, format!("expected an N x {k} float64 array")))?;
    if a.shape()[1] != k {
        return Err(keyword(
            label,
            format!("expected an N x {k} array, found shape {:?}", a.shape()),
        ));
    }
    Ok(a.as_array().iter().copied().collect())
}

/// The columns of an in-memory trajectory.
struct Columns {
    times: TimeColumn,
    positions: Vec<f64>,
    quaternions: Vec<f64>,
    submaps: Option<Vec<i64>>,
}

fn columns(label: &str, t: &Bound<'_, PyTuple>) -> PyResult<Columns> {
    if t.len() != 4 {
        return Err(keyword(
            label,
            "expected (timestamps, positions, quaternions, submaps)",
        ));
    }
    let submaps = t.get_item(3)?;
    let submaps = match submaps.is_none() {
        true => None,
        false => Some(
            submaps
                .extract::<PyReadonlyArray1<'_, i64>>()
                .map_err(|_| keyword(label, "expected submap ids as int64"))?
                .as_array()
                .to_vec(),
        ),
    };
    Ok(Columns {
        times: time_column(label, &t.get_item(0)?)?,
        positions: float_rows(&format!("{label}.positions"), &t.get_item(1)?, 3)?,
        quaternions: float_rows(&format!("{label}.quaternions"), &t.get_item(2)?, 4)?,
        submaps,
    })
}

/// The multimap trajectory: a file or folder, or arrays with submap ids.
pub fn trajectory(
    value: &Bound<'_, PyAny>,
    unit: Option<TimeUnit>,
) -> PyResult<(PathBuf, MultimapTrajectory)> {
    if let Ok(path) = value.extract::<PathBuf>() {
        let t = read_multimap(&path, unit).map_err(to_py)?;
        return Ok((path, t));
    }
    let t = value.cast::<PyTuple>().map_err(|_| {
        keyword(
            "slam",
            format!(
                "expected a path or a submerge.Trajectory, found {}",
                type_name(value)
            ),
        )
    })?;
    let c = columns("slam", t)?;
    let submaps = c.submaps.ok_or_else(|| {
        keyword(
            "slam",
            "a multimap trajectory needs the submap id of every frame (`submaps`)",
        )
    })?;
    let poses = PoseColumns {
        positions: &c.positions,
        quaternions: &c.quaternions,
    };
    let t = trajectory_from_columns("slam", &c.times, unit, poses, &submaps).map_err(to_py)?;
    Ok((PathBuf::from("slam"), t))
}

/// The ground truth: a file (in `format`, KITTI with `times`), or arrays.
pub fn ground_truth(
    label: &str,
    value: &Bound<'_, PyAny>,
    format: Option<GtFormat>,
    times: Option<&Path>,
) -> PyResult<(PathBuf, GroundTruth)> {
    if let Ok(path) = value.extract::<PathBuf>() {
        let (gt, _) = read_ground_truth(&path, format, times).map_err(to_py)?;
        return Ok((path, gt));
    }
    let t = value.cast::<PyTuple>().map_err(|_| {
        keyword(
            label,
            format!(
                "expected a path or a submerge.Trajectory, found {}",
                type_name(value)
            ),
        )
    })?;
    let c = columns(label, t)?;
    let poses = PoseColumns {
        positions: &c.positions,
        quaternions: &c.quaternions,
    };
    let gt = ground_truth_from_columns(label, &c.times, poses).map_err(to_py)?;
    Ok((PathBuf::from(label), gt))
}

/// Image timestamps: a file, or an array.
pub fn frame_times(value: &Bound<'_, PyAny>) -> PyResult<(PathBuf, Vec<Nanos>, TimeUnit)> {
    if let Ok(path) = value.extract::<PathBuf>() {
        let (t, unit) = read_with_unit(&path).map_err(to_py)?;
        return Ok((path, t, unit));
    }
    let column = time_column("frame_times", value)?;
    let (mut t, unit) = column.to_nanos("frame_times", None).map_err(to_py)?;
    t.sort_unstable();
    Ok((PathBuf::from("frame_times"), t, unit))
}

/// The SLAM system's own merging: a file of `SUBMAP MAP` lines, or a mapping
/// `{submap: map}`.
pub fn slam_merges(value: &Bound<'_, PyAny>) -> PyResult<SlamMerges> {
    if let Ok(path) = value.extract::<PathBuf>() {
        return read_slam_merges(&path).map_err(to_py);
    }
    let pairs: Vec<(i64, i64)> = value
        .extract::<std::collections::BTreeMap<i64, i64>>()
        .map_err(|_| {
            keyword(
                "slam_merges",
                format!(
                    "expected a path or a dict {{submap id: map id}} of integers, found {}",
                    type_name(value)
                ),
            )
        })?
        .into_iter()
        .collect();
    SlamMerges::from_pairs("slam_merges", &pairs).map_err(to_py)
}

/// A boolean (or 0/1) matrix.
pub fn bool_matrix(label: &str, value: &Bound<'_, PyAny>) -> PyResult<Array2<bool>> {
    if let Ok(a) = value.extract::<PyReadonlyArray2<'_, bool>>() {
        return Ok(a.as_array().to_owned());
    }
    Err(keyword(
        label,
        format!(
            "expected a path or a 2-D boolean array, found {}",
            type_name(value)
        ),
    ))
}

/// A 2-D float array as a dense matrix (similarities), read in place where it can be,
/// unchecked (the library names non-finite similarities itself).
pub fn float_matrix(label: &str, value: &Bound<'_, PyAny>) -> PyResult<DenseMatrix> {
    let bad = || {
        keyword(
            label,
            format!(
                "expected a path or a 2-D float array, found {}",
                type_name(value)
            ),
        )
    };
    let array = value.cast::<PyUntypedArray>().map_err(|_| bad())?;
    if array.ndim() != 2 {
        return Err(keyword(
            label,
            format!("expected a 2-D array, found shape {:?}", array.shape()),
        ));
    }
    if let Ok(a) = value.cast::<PyArray2<f32>>() {
        dense_of(a, Storage::F32)
    } else if let Ok(a) = value.cast::<PyArray2<f64>>() {
        dense_of(a, Storage::F64)
    } else if let Ok(a) = value.cast::<PyArray2<f16>>() {
        dense_of(a, Storage::F16)
    } else {
        Err(bad())
    }
}

/// The Python type's name of a value, for messages.
pub fn type_name(value: &Bound<'_, PyAny>) -> String {
    value
        .get_type()
        .name()
        .map_or_else(|_| "an unknown type".into(), |n| n.to_string())
}
