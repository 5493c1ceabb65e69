//! Descriptors: one row per frame for each VPR method, a [`DescriptorMatrix`] that is either
//! dense ([`DenseMatrix`]: holistic vectors stored in the precision they were given in, in
//! memory or memory-mapped from the `.npy` file, read out row by row for the distance
//! kernels) or bags of words ([`BowMatrix`], ORB-BOW, compared by DBoW2's L1 score).
//! `tiles` (internal) loads dense rows into tiles and gives the tiles of similarities of both kinds.

pub mod bow;
pub mod metric;
pub(crate) mod tiles;

pub use metric::Metric;

use std::borrow::Cow;
use std::sync::Arc;

use half::f16;
use half::slice::HalfFloatSliceExt;
use rayon::prelude::*;

use crate::error::{Error, Result};

/// An element type a descriptor file may hold (float16, float32, float64).
pub trait Element: Copy + Send + Sync + 'static + sealed::Sealed {
    /// The value as `f64` (exact).
    fn to_f64(self) -> f64;
    /// Whether the value is finite.
    fn finite(self) -> bool;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for half::f16 {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

impl Element for f16 {
    fn to_f64(self) -> f64 {
        f16::to_f64(self)
    }
    fn finite(self) -> bool {
        self.is_finite()
    }
}

impl Element for f32 {
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    fn finite(self) -> bool {
        self.is_finite()
    }
}

impl Element for f64 {
    fn to_f64(self) -> f64 {
        self
    }
    fn finite(self) -> bool {
        self.is_finite()
    }
}

/// Bytes that a matrix reads in place, kept alive as long as the matrix: a memory-mapped
/// file, or an array that a host language owns (a NumPy array passed from Python).
pub trait ByteSource: Send + Sync + std::fmt::Debug {
    /// The bytes. They must not change while any matrix holds the source.
    fn bytes(&self) -> &[u8];
}

impl ByteSource for memmap2::Mmap {
    fn bytes(&self) -> &[u8] {
        self
    }
}

/// The elements of a matrix: owned, or read in place from bytes held elsewhere, such as a
/// read-only memory map of the file that holds them (pages are read from disk as the
/// kernels touch them, and can be dropped again by the operating system, so a descriptor
/// file larger than memory still works) or a NumPy array.
#[derive(Debug, Clone)]
pub enum Elements<T> {
    /// In memory.
    Owned(Vec<T>),
    /// `len` elements at byte `offset` of bytes held elsewhere (a mapped file, an array).
    Mapped {
        /// The bytes (a mapped file, an array).
        map: Arc<dyn ByteSource>,
        /// Byte offset of the first element (a multiple of the element size).
        offset: usize,
        /// Number of elements.
        len: usize,
        /// The element type.
        element: std::marker::PhantomData<T>,
    },
}

impl<T: Element> Elements<T> {
    /// `len` little-endian elements at byte `offset` of `map`; `None` when they run past
    /// the end of the map or the machine is big-endian.
    pub fn mapped(map: Arc<dyn ByteSource>, offset: usize, len: usize) -> Option<Self> {
        let size = std::mem::size_of::<T>();
        let end = len.checked_mul(size)?.checked_add(offset)?;
        (cfg!(target_endian = "little") && end <= map.bytes().len()).then_some(Elements::Mapped {
            map,
            offset,
            len,
            element: std::marker::PhantomData,
        })
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        match self {
            Elements::Owned(v) => v.len(),
            Elements::Mapped { len, .. } => *len,
        }
    }

    /// Whether there are no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The elements in `range`: borrowed where they are aligned in memory, copied where a
    /// mapped file places them at an odd offset (as `.npz` members often are).
    pub fn get(&self, range: std::ops::Range<usize>) -> Cow<'_, [T]> {
        match self {
            Elements::Owned(v) => Cow::Borrowed(&v[range]),
            Elements::Mapped {
                map, offset, len, ..
            } => {
                assert!(
                    range.start <= range.end && range.end <= *len,
                    "element range"
                );
                let size = std::mem::size_of::<T>();
                // SAFETY: `Elements::mapped` checked that all `len` elements lie inside the
                // map; f16/f32/f64 accept every bit pattern, the machine is little-endian
                // as the file is, and the map is read-only and lives as long as `self`.
                unsafe {
                    let start = map.bytes().as_ptr().add(offset + range.start * size);
                    if (start as usize).is_multiple_of(std::mem::align_of::<T>()) {
                        Cow::Borrowed(std::slice::from_raw_parts(start.cast::<T>(), range.len()))
                    } else {
                        let mut v = Vec::<T>::with_capacity(range.len());
                        std::ptr::copy_nonoverlapping(
                            start,
                            v.as_mut_ptr().cast::<u8>(),
                            range.len() * size,
                        );
                        v.set_len(range.len());
                        Cow::Owned(v)
                    }
                }
            }
        }
    }
}

impl<T: Element> From<Vec<T>> for Elements<T> {
    fn from(v: Vec<T>) -> Self {
        Elements::Owned(v)
    }
}

/// The element storage of a descriptor matrix, row-major.
#[derive(Debug, Clone)]
pub enum Storage {
    /// Half precision, as written by `numpy.float16`.
    F16(Elements<f16>),
    /// Single precision.
    F32(Elements<f32>),
    /// Double precision.
    F64(Elements<f64>),
}

/// The descriptors of one method, one row per image: dense vectors, or bags of words.
///
/// Dense rows are compared by a [`Metric`] through matrix products; bags of words by DBoW2's
/// L1 score (distance `1 - score`, whatever metric is asked for) through inverted indices.
/// Code that compares rows matches on the variant once and then works on the
/// [`DenseMatrix`] or [`BowMatrix`] (the kernels score tiles of both).
#[derive(Debug, Clone)]
pub enum DescriptorMatrix {
    /// Dense rows (holistic descriptors).
    Dense(DenseMatrix),
    /// Bag-of-words rows (ORB-BOW).
    Bow(BowMatrix),
}

impl From<DenseMatrix> for DescriptorMatrix {
    fn from(m: DenseMatrix) -> Self {
        DescriptorMatrix::Dense(m)
    }
}

impl From<BowMatrix> for DescriptorMatrix {
    fn from(m: BowMatrix) -> Self {
        DescriptorMatrix::Bow(m)
    }
}

impl DescriptorMatrix {
    /// A dense matrix from row-major storage; fails when the length is not `rows * dim`.
    pub fn new(rows: usize, dim: usize, storage: Storage) -> Result<Self> {
        DenseMatrix::new(rows, dim, storage).map(DescriptorMatrix::Dense)
    }

    /// A matrix of bag-of-words rows (unit L1 norm each, or empty), compared by DBoW2's L1
    /// score: distance `1 - score`, whatever metric is asked for.
    pub fn from_bow(vectors: Vec<bow::BowVector>) -> Self {
        DescriptorMatrix::Bow(BowMatrix::new(vectors))
    }

    /// A dense matrix from `f64` rows (all of the same length).
    pub fn from_rows_f64(rows: &[Vec<f64>]) -> Result<Self> {
        DenseMatrix::from_rows_f64(rows).map(DescriptorMatrix::Dense)
    }

    /// The dense rows, unless these are bags of words.
    pub fn as_dense(&self) -> Option<&DenseMatrix> {
        match self {
            DescriptorMatrix::Dense(m) => Some(m),
            DescriptorMatrix::Bow(_) => None,
        }
    }

    /// The bags of words, for an ORB-BOW matrix.
    pub fn as_bow(&self) -> Option<&BowMatrix> {
        match self {
            DescriptorMatrix::Dense(_) => None,
            DescriptorMatrix::Bow(m) => Some(m),
        }
    }

    /// Number of rows (images).
    pub fn rows(&self) -> usize {
        match self {
            DescriptorMatrix::Dense(m) => m.rows(),
            DescriptorMatrix::Bow(m) => m.rows(),
        }
    }

    /// Number of dimensions of each dense descriptor (0 for bags of words).
    pub fn dim(&self) -> usize {
        match self {
            DescriptorMatrix::Dense(m) => m.dim(),
            DescriptorMatrix::Bow(_) => 0,
        }
    }

    /// Whether the elements are read in place (memory-mapped from their file, or a host's
    /// array), not copied (never for bags of words).
    pub fn is_mapped(&self) -> bool {
        self.as_dense().is_some_and(DenseMatrix::is_mapped)
    }

    /// The first non-finite dense value, as (row, column), if any.
    pub fn first_non_finite(&self) -> Option<(usize, usize)> {
        self.as_dense()?.first_non_finite()
    }

    /// The first dense row whose squared norm overflows a double, if any
    /// ([`DenseMatrix::first_overflowing_row`]).
    pub fn first_overflowing_row(&self) -> Option<usize> {
        self.as_dense()?.first_overflowing_row()
    }

    /// How many rows are all zeros (a blank image's descriptor; for bags of words, an
    /// image without features); see [`DenseMatrix::zero_rows`].
    pub fn zero_rows(&self) -> usize {
        match self {
            DescriptorMatrix::Dense(m) => m.zero_rows(),
            DescriptorMatrix::Bow(m) => m.zero_rows(),
        }
    }
}

/// Bag-of-words rows (ORB-BOW), shared cheaply between copies of the matrix.
#[derive(Debug, Clone)]
pub struct BowMatrix {
    vectors: Arc<Vec<bow::BowVector>>,
}

impl BowMatrix {
    /// The matrix of these rows (unit L1 norm each, or empty).
    pub fn new(vectors: Vec<bow::BowVector>) -> Self {
        BowMatrix {
            vectors: Arc::new(vectors),
        }
    }

    /// The rows.
    pub fn vectors(&self) -> &[bow::BowVector] {
        &self.vectors
    }

    /// Number of rows (images).
    pub fn rows(&self) -> usize {
        self.vectors.len()
    }

    /// How many rows are empty (images without features).
    pub fn zero_rows(&self) -> usize {
        self.vectors.iter().filter(|v| v.is_empty()).count()
    }
}

/// An `rows x dim` matrix of dense descriptors, one row per image.
#[derive(Debug, Clone)]
pub struct DenseMatrix {
    rows: usize,
    dim: usize,
    storage: Storage,
}

impl DenseMatrix {
    /// A matrix from row-major storage; fails when the length is not `rows * dim`.
    pub fn new(rows: usize, dim: usize, storage: Storage) -> Result<Self> {
        let len = match &storage {
            Storage::F16(v) => v.len(),
            Storage::F32(v) => v.len(),
            Storage::F64(v) => v.len(),
        };
        if len != rows * dim {
            return Err(Error::Mismatch(format!(
                "descriptor storage holds {len} values, expected {rows} x {dim}"
            )));
        }
        Ok(DenseMatrix { rows, dim, storage })
    }

    /// A matrix from `f64` rows (all of the same length).
    pub fn from_rows_f64(rows: &[Vec<f64>]) -> Result<Self> {
        let dim = rows.first().map_or(0, |r| r.len());
        if rows.iter().any(|r| r.len() != dim) {
            return Err(Error::Mismatch(
                "descriptor rows have different lengths".into(),
            ));
        }
        let data: Vec<f64> = rows.iter().flatten().copied().collect();
        DenseMatrix::new(rows.len(), dim, Storage::F64(data.into()))
    }

    /// Number of rows (images).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of dimensions of each descriptor.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The storage's element type, as NumPy names it.
    pub fn dtype_name(&self) -> &'static str {
        match self.storage {
            Storage::F16(_) => "float16",
            Storage::F32(_) => "float32",
            Storage::F64(_) => "float64",
        }
    }

    /// Copies row `r` into `out` (length `dim`) as `f64`; the conversion is exact.
    pub fn row_into(&self, r: usize, out: &mut [f64]) {
        let range = r * self.dim..(r + 1) * self.dim;
        match &self.storage {
            Storage::F16(v) => v.get(range).convert_to_f64_slice(out),
            Storage::F32(v) => {
                for (o, x) in out.iter_mut().zip(v.get(range).iter()) {
                    *o = f64::from(*x);
                }
            }
            Storage::F64(v) => out.copy_from_slice(&v.get(range)),
        }
    }

    /// Writes row `r` times `scale` into `out` (length `dim`) in single precision: each
    /// value is converted to `f64`, scaled, and rounded once to `f32`.
    pub fn row_into_f32(&self, r: usize, scale: f64, out: &mut [f32]) {
        let range = r * self.dim..(r + 1) * self.dim;
        fn convert<T: Element>(v: &[T], scale: f64, out: &mut [f32]) {
            for (o, x) in out.iter_mut().zip(v) {
                *o = (x.to_f64() * scale) as f32;
            }
        }
        match &self.storage {
            Storage::F16(v) => {
                // Exact, and vectorised (F16C where the CPU has it).
                v.get(range).convert_to_f32_slice(out);
                if scale != 1.0 {
                    out.iter_mut()
                        .for_each(|o| *o = (f64::from(*o) * scale) as f32);
                }
            }
            Storage::F32(v) if scale == 1.0 => out.copy_from_slice(&v.get(range)),
            Storage::F32(v) => convert(&v.get(range), scale, out),
            Storage::F64(v) => convert(&v.get(range), scale, out),
        }
    }

    /// Row `r` as a new `f64` vector.
    pub fn row_f64(&self, r: usize) -> Vec<f64> {
        let mut out = vec![0.0; self.dim];
        self.row_into(r, &mut out);
        out
    }

    /// The storage of the elements.
    pub fn storage(&self) -> &Storage {
        &self.storage
    }

    /// Whether the elements are read in place (memory-mapped from their file, or a host's
    /// array) rather than held in memory of their own.
    pub fn is_mapped(&self) -> bool {
        matches!(
            self.storage,
            Storage::F16(Elements::Mapped { .. })
                | Storage::F32(Elements::Mapped { .. })
                | Storage::F64(Elements::Mapped { .. })
        )
    }

    /// The first non-finite value, as (row, column), if any.
    pub fn first_non_finite(&self) -> Option<(usize, usize)> {
        self.first_non_finite_in(0..self.rows)
    }

    /// The first non-finite value of `rows`, as (row, column), if any.
    pub fn first_non_finite_in(&self, rows: std::ops::Range<usize>) -> Option<(usize, usize)> {
        let values = rows.start * self.dim..rows.end * self.dim;
        fn first<T: Element>(v: &Elements<T>, values: std::ops::Range<usize>) -> Option<usize> {
            // Chunks in parallel; the first chunk with a bad value gives the first position.
            const CHUNK: usize = 1 << 20;
            let starts: Vec<usize> = values.clone().step_by(CHUNK).collect();
            starts.into_par_iter().find_map_first(|k| {
                let c = v.get(k..(k + CHUNK).min(values.end));
                // a branch-free test first (vectorised), the position only in a bad chunk
                let all = c.iter().fold(true, |ok, x| ok & x.finite());
                match all {
                    true => None,
                    false => c.iter().position(|x| !x.finite()).map(|p| k + p),
                }
            })
        }
        let pos = match &self.storage {
            Storage::F16(v) => first(v, values),
            Storage::F32(v) => first(v, values),
            Storage::F64(v) => first(v, values),
        }?;
        Some((pos / self.dim.max(1), pos % self.dim.max(1)))
    }

    /// The first non-finite value of the rows `rows` (in their order), as (row, column).
    pub fn first_non_finite_of(&self, rows: &[u32]) -> Option<(usize, usize)> {
        let dim = self.dim;
        fn first<T: Element>(v: &Elements<T>, rows: &[u32], dim: usize) -> Option<(usize, usize)> {
            rows.par_iter().find_map_first(|&r| {
                let r = r as usize;
                let row = v.get(r * dim..(r + 1) * dim);
                row.iter().position(|x| !x.finite()).map(|c| (r, c))
            })
        }
        match &self.storage {
            Storage::F16(v) => first(v, rows, dim),
            Storage::F32(v) => first(v, rows, dim),
            Storage::F64(v) => first(v, rows, dim),
        }
    }

    /// The first of the rows `rows` (in their order) whose squared norm overflows a double.
    pub fn first_overflowing_of(&self, rows: &[u32]) -> Option<usize> {
        if !matches!(self.storage, Storage::F64(_)) {
            return None;
        }
        rows.par_iter()
            .map(|&r| r as usize)
            .find_first(|&r| !self.row_squared_norm(r).is_finite())
    }

    /// The first row whose squared norm overflows a double (values beyond about 1e154, which
    /// only float64 descriptors can hold), if any.
    pub fn first_overflowing_row(&self) -> Option<usize> {
        self.first_overflowing_row_in(0..self.rows)
    }

    /// The first row of `rows` whose squared norm overflows a double, if any.
    pub fn first_overflowing_row_in(&self, rows: std::ops::Range<usize>) -> Option<usize> {
        if !matches!(self.storage, Storage::F64(_)) {
            return None;
        }
        rows.into_par_iter()
            .find_first(|&r| !self.row_squared_norm(r).is_finite())
    }

    /// The squared Euclidean norm of every row, as [`metric::squared_norm`] computes it from
    /// the row in `f64` (so [`Metric::distance_with_norms`] gives [`Metric::distance`]).
    pub fn row_squared_norms(&self) -> Vec<f64> {
        (0..self.rows)
            .into_par_iter()
            .map_init(
                || vec![0.0; self.dim],
                |buf, r| {
                    self.row_into(r, buf);
                    metric::squared_norm(buf)
                },
            )
            .collect()
    }

    /// The dot product of rows `a` and `b` as they are stored, in f32 (exact inputs for
    /// f16 and f32 files) over blocks of 256 dimensions summed in f64, with `buf` for f16
    /// rows; `None` for f64 files, whose values f32 would round.
    pub fn stored_dot_f32(
        &self,
        a: usize,
        b: usize,
        buf: &mut (Vec<f32>, Vec<f32>),
    ) -> Option<f64> {
        let (ra, rb) = (
            a * self.dim..(a + 1) * self.dim,
            b * self.dim..(b + 1) * self.dim,
        );
        match &self.storage {
            Storage::F32(v) => Some(crate::kernels::float::dot_f32_blocked(
                &v.get(ra),
                &v.get(rb),
            )),
            Storage::F16(v) => {
                buf.0.resize(self.dim, 0.0);
                buf.1.resize(self.dim, 0.0);
                v.get(ra).convert_to_f32_slice(&mut buf.0);
                v.get(rb).convert_to_f32_slice(&mut buf.1);
                Some(crate::kernels::float::dot_f32_blocked(&buf.0, &buf.1))
            }
            Storage::F64(_) => None,
        }
    }

    /// The squared Euclidean norm of row `r`, as [`DenseMatrix::row_squared_norms`]
    /// gives it.
    pub fn row_squared_norm(&self, r: usize) -> f64 {
        metric::squared_norm(&self.row_f64(r))
    }

    /// How many rows are all zeros (a blank image's descriptor; for bags of words, an
    /// image without features): rows whose squared norm is 0, as the distances see them
    /// (in float64 this also takes in rows too small for their squares to be represented).
    /// Their cosine similarity to every frame is 0, their cosine distance 1
    /// ([`Metric::Cosine`]).
    pub fn zero_rows(&self) -> usize {
        let squared = self.row_squared_norms();
        squared.iter().filter(|&&x| x == 0.0).count()
    }

    /// The Euclidean norm of every row, in `f64`.
    pub fn row_norms(&self) -> Vec<f64> {
        self.row_squared_norms()
            .into_iter()
            .map(f64::sqrt)
            .collect()
    }
}

/// The warning for descriptor file `file` when `matrix` has all-zero rows
/// ([`DescriptorMatrix::zero_rows`]), or `None` without any: they are no error, and their
/// cosine similarity to every frame is 0.
pub fn zero_rows_warning(file: &std::path::Path, matrix: &DescriptorMatrix) -> Option<String> {
    zero_rows_message(file, matrix.zero_rows())
}

/// The text of [`zero_rows_warning`] for `count` all-zero rows.
pub fn zero_rows_message(file: &std::path::Path, count: usize) -> Option<String> {
    let rows = match count {
        0 => return None,
        1 => "1 descriptor row is".to_string(),
        n => format!("{n} descriptor rows are"),
    };
    Some(format!(
        "{}: {rows} all zeros (blank images?): their cosine similarity to every frame is 0",
        file.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn zero_rows_are_counted_and_named_in_one_warning() {
        let rows = vec![
            vec![0.0, 0.0],
            vec![1.0, 0.0],
            vec![0.0, 0.0],
            vec![0.0, -2.0],
        ];
        let m = DescriptorMatrix::from_rows_f64(&rows).unwrap();
        assert_eq!(m.zero_rows(), 2);
        assert_eq!(
            zero_rows_warning(Path::new("d.npy"), &m).unwrap(),
            "d.npy: 2 descriptor rows are all zeros (blank images?): their cosine similarity to every frame is 0"
        );
        assert_eq!(
            zero_rows_message(Path::new("x.npz"), 1).unwrap(),
            "x.npz: 1 descriptor row is all zeros (blank images?): their cosine similarity to every frame is 0"
        );
        let full = DescriptorMatrix::from_rows_f64(&rows[1..2]).unwrap();
        assert_eq!(zero_rows_warning(Path::new("d.npy"), &full), None);
        let bow = DescriptorMatrix::from_bow(vec![vec![], vec![(3, 1.0)]]);
        assert_eq!(bow.zero_rows(), 1);
    }
}
