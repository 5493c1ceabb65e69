//! Holistic descriptors: one vector per frame for each VPR method, stored in the precision
//! they were given in, and read out row by row in `f64` for the distance kernels.

pub mod metric;

pub use metric::Metric;

use half::f16;

use crate::error::{Error, Result};

/// The element storage of a descriptor matrix, row-major.
#[derive(Debug, Clone)]
pub enum Storage {
    /// Half precision, as written by `numpy.float16`.
    F16(Vec<f16>),
    /// Single precision.
    F32(Vec<f32>),
    /// Double precision.
    F64(Vec<f64>),
}

/// An `rows x dim` matrix of descriptors, one row per image.
#[derive(Debug, Clone)]
pub struct DescriptorMatrix {
    rows: usize,
    dim: usize,
    storage: Storage,
}

impl DescriptorMatrix {
    /// A matrix from row-major storage; fails when the length is not `rows * dim`.
    pub fn new(rows: usize, dim: usize, storage: Storage) -> Result<Self> {
        let len = match &storage {
            Storage::F16(v) => v.len(),
            Storage::F32(v) => v.len(),
            Storage::F64(v) => v.len(),
        };
        if len != rows * dim {
            return Err(Error::Invalid(format!(
                "descriptor storage holds {len} values, expected {rows} x {dim}"
            )));
        }
        Ok(DescriptorMatrix { rows, dim, storage })
    }

    /// A matrix from `f64` rows (all of the same length).
    pub fn from_rows_f64(rows: &[Vec<f64>]) -> Result<Self> {
        let dim = rows.first().map_or(0, |r| r.len());
        if rows.iter().any(|r| r.len() != dim) {
            return Err(Error::Invalid(
                "descriptor rows have different lengths".into(),
            ));
        }
        let data = rows.iter().flatten().copied().collect();
        DescriptorMatrix::new(rows.len(), dim, Storage::F64(data))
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
            Storage::F16(v) => {
                for (o, x) in out.iter_mut().zip(&v[range]) {
                    *o = x.to_f64();
                }
            }
            Storage::F32(v) => {
                for (o, x) in out.iter_mut().zip(&v[range]) {
                    *o = f64::from(*x);
                }
            }
            Storage::F64(v) => out.copy_from_slice(&v[range]),
        }
    }

    /// Row `r` as a new `f64` vector.
    pub fn row_f64(&self, r: usize) -> Vec<f64> {
        let mut out = vec![0.0; self.dim];
        self.row_into(r, &mut out);
        out
    }

    /// The first non-finite value, as (row, column), if any.
    pub fn first_non_finite(&self) -> Option<(usize, usize)> {
        let pos = match &self.storage {
            Storage::F16(v) => v.iter().position(|x| !x.is_finite()),
            Storage::F32(v) => v.iter().position(|x| !x.is_finite()),
            Storage::F64(v) => v.iter().position(|x| !x.is_finite()),
        }?;
        Some((pos / self.dim.max(1), pos % self.dim.max(1)))
    }

    /// The Euclidean norm of every row, in `f64`.
    pub fn row_norms(&self) -> Vec<f64> {
        let mut buf = vec![0.0; self.dim];
        (0..self.rows)
            .map(|r| {
                self.row_into(r, &mut buf);
                buf.iter().map(|x| x * x).sum::<f64>().sqrt()
            })
            .collect()
    }
}
