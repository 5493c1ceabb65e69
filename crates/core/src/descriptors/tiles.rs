//! Tiles of descriptor rows, as the kernels read them.
//!
//! [`TileLoader`] gathers dense rows into one row-major buffer, scaled for the metric: under
//! the cosine metric row `x` is multiplied by `1 / |x|` ([`unit_scale`]; `|x|` the square
//! root of [`metric::squared_norm`](super::metric::squared_norm)), an all-zero row by 0 so
//! that it stays zero; under the Euclidean metric rows are multiplied by 1 (kept as
//! stored). In single precision each value is converted to `f64`, scaled and rounded once
//! to `f32`. [`TileLoader::load_divided_f64`] divides by the norm summed in row order
//! instead, as NumPy's `x / norm(x)` does (the dense similarity matrix of two sequences).
//!
//! [`TileScores`] gives the tile of similarities of two lists of rows, for dense rows
//! ([`DenseScores`]) and bags of words ([`BowMatrix`]) alike:
//! - dense, cosine: the dot product of the scaled rows, in double precision;
//! - dense, Euclidean: minus the distance, `-sqrt(max(0, |a|^2 + |b|^2 - 2 a.b))`, from the
//!   double-precision dot product and the rows' norms;
//! - bags of words: DBoW2's L1 score, through an inverted index of the tile's columns
//!   (terms in ascending word order, as [`l1_score`](super::bow::l1_score) adds them, so
//!   the values are equal to the bit), whatever the metric.
//!
//! The similarities are not rounded; `vpr-eval` rounds them with
//! [`snap`](crate::vpr_eval::snap).

use super::bow::BowVector;
use super::{BowMatrix, DenseMatrix, Metric};
use crate::kernels::float::tile_dots_into;

/// The factor a row of Euclidean norm `norm` is loaded with under `metric`: `1 / norm` for
/// the cosine metric (0 for an all-zero row, which stays zero), 1 for the Euclidean one.
pub fn unit_scale(metric: Metric, norm: f64) -> f64 {
    match metric {
        Metric::Cosine if norm > 0.0 => 1.0 / norm,
        Metric::Cosine => 0.0,
        Metric::Euclidean => 1.0,
    }
}

/// Gathers rows of a dense matrix into row-major tiles (see the module documentation).
#[derive(Clone, Copy)]
pub struct TileLoader<'a> {
    matrix: &'a DenseMatrix,
}

impl<'a> TileLoader<'a> {
    /// A loader of the rows of `matrix`.
    pub fn new(matrix: &'a DenseMatrix) -> Self {
        TileLoader { matrix }
    }

    /// Values per row.
    pub fn dim(&self) -> usize {
        self.matrix.dim()
    }

    /// Writes each `(row, scale)` of `rows` (`count` of them) into `out`, one after the
    /// other, as `f32`: every value converted to `f64`, times `scale`, rounded once.
    pub fn load_f32(
        &self,
        rows: impl IntoIterator<Item = (usize, f64)>,
        count: usize,
        out: &mut Vec<f32>,
    ) {
        let dim = self.matrix.dim();
        out.clear();
        out.resize(count * dim, 0.0);
        for (row, (r, scale)) in out.chunks_exact_mut(dim.max(1)).zip(rows) {
            self.matrix.row_into_f32(r, scale, row);
        }
    }

    /// Writes each `(row, scale)` of `rows` (`count` of them) into `out` as `f64`, times
    /// `scale`.
    pub fn load_f64(
        &self,
        rows: impl IntoIterator<Item = (usize, f64)>,
        count: usize,
        out: &mut Vec<f64>,
    ) {
        let dim = self.matrix.dim();
        out.clear();
        out.resize(count * dim, 0.0);
        for (row, (r, scale)) in out.chunks_exact_mut(dim.max(1)).zip(rows) {
            self.row_scaled_f64(r, scale, row);
        }
    }

    /// Writes row `r` times `scale` into `out` (`dim` values, f64): the values of
    /// [`TileLoader::load_f64`].
    pub fn row_scaled_f64(&self, r: usize, scale: f64, out: &mut [f64]) {
        self.matrix.row_into(r, out);
        out.iter_mut().for_each(|x| *x *= scale);
    }

    /// Writes `rows` into `out` as `f64`; with `unit`, each divided by its Euclidean norm
    /// summed in row order (an all-zero row stays zero).
    pub fn load_divided_f64(&self, rows: &[usize], unit: bool, out: &mut Vec<f64>) {
        self.load_f64(rows.iter().map(|&r| (r, 1.0)), rows.len(), out);
        if !unit {
            return;
        }
        for row in out.chunks_exact_mut(self.matrix.dim().max(1)) {
            let n = row.iter().map(|x| x * x).sum::<f64>().sqrt();
            if n > 0.0 {
                row.iter_mut().for_each(|x| *x /= n);
            }
        }
    }
}

/// The tile of similarities (higher = more similar) of two lists of descriptor rows.
pub trait TileScores: Sync {
    /// What a worker keeps from tile to tile (see [`crate::scratch`]).
    type Buffers: Default + Send;

    /// The similarities of rows `a` against rows `b`, row-major (`a.len() x b.len()`),
    /// computed in `buf`.
    fn similarities<'b>(&self, a: &[usize], b: &[usize], buf: &'b mut Self::Buffers) -> &'b [f64];
}

/// Dense rows compared under a metric, with every row's norm (see the module
/// documentation).
pub struct DenseScores<'a> {
    loader: TileLoader<'a>,
    dim: usize,
    metric: Metric,
    /// The Euclidean norm of every row of the matrix.
    norms: Vec<f64>,
}

impl<'a> DenseScores<'a> {
    /// The scores of the rows of `matrix` under `metric`.
    pub fn new(matrix: &'a DenseMatrix, metric: Metric) -> Self {
        DenseScores {
            loader: TileLoader::new(matrix),
            dim: matrix.dim(),
            metric,
            norms: matrix.row_norms(),
        }
    }

    /// Loads `rows` scaled for the metric into `out`.
    fn load(&self, rows: &[usize], out: &mut Vec<f64>) {
        let scaled = rows
            .iter()
            .map(|&r| (r, unit_scale(self.metric, self.norms[r])));
        self.loader.load_f64(scaled, rows.len(), out);
    }
}

/// The buffers of a dense tile: the rows of both sides and their products.
#[derive(Default)]
pub struct DenseBuffers {
    a: Vec<f64>,
    b: Vec<f64>,
    dots: Vec<f64>,
}

impl TileScores for DenseScores<'_> {
    type Buffers = DenseBuffers;

    fn similarities<'b>(&self, a: &[usize], b: &[usize], buf: &'b mut DenseBuffers) -> &'b [f64] {
        self.load(a, &mut buf.a);
        let same = a == b;
        if !same {
            self.load(b, &mut buf.b);
        }
        let right = if same { &buf.a } else { &buf.b };
        tile_dots_into(&buf.a, right, a.len(), b.len(), self.dim, &mut buf.dots);
        if self.metric == Metric::Euclidean && !b.is_empty() {
            for (row, &ra) in buf.dots.chunks_exact_mut(b.len()).zip(a) {
                let ni = self.norms[ra];
                for (s, &rb) in row.iter_mut().zip(b) {
                    let nj = self.norms[rb];
                    *s = -(ni * ni + nj * nj - 2.0 * *s).max(0.0).sqrt();
                }
            }
        }
        &buf.dots
    }
}

impl TileScores for BowMatrix {
    type Buffers = Vec<f64>;

    fn similarities<'b>(&self, a: &[usize], b: &[usize], buf: &'b mut Vec<f64>) -> &'b [f64] {
        let v = self.vectors();
        let pick = |rows: &[usize]| -> Vec<&BowVector> { rows.iter().map(|&r| &v[r]).collect() };
        *buf = crate::descriptors::bow::bow_tile(&pick(a), &pick(b));
        buf
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::descriptors::bow::l1_score;
    use crate::descriptors::metric::squared_norm;

    #[test]
    fn dense_tiles_are_the_similarities_of_their_rows() {
        let rows: Vec<Vec<f64>> = (0..7)
            .map(|k| (0..5).map(|d| ((k * 3 + d * 7) % 5) as f64 - 1.5).collect())
            .chain([vec![0.0; 5]])
            .collect();
        let m = DenseMatrix::from_rows_f64(&rows).unwrap();
        let (a, b) = ([0, 7, 3], [5, 2, 7, 1]);
        for metric in [Metric::Cosine, Metric::Euclidean] {
            let scores = DenseScores::new(&m, metric);
            let mut buf = DenseBuffers::default();
            let tile = scores.similarities(&a, &b, &mut buf).to_vec();
            for (e, s) in tile.iter().enumerate() {
                let (x, y) = (&rows[a[e / b.len()]], &rows[b[e % b.len()]]);
                let want = match metric {
                    Metric::Cosine => 1.0 - metric.distance(x, y),
                    Metric::Euclidean => -metric.distance(x, y),
                };
                // (minus the distance cancels in |a|^2 + |b|^2 - 2 a.b near 0)
                assert!((s - want).abs() < 1e-6, "{metric} {e}: {s} vs {want}");
            }
            let same = scores.similarities(&a, &a, &mut buf).to_vec();
            let mut apart = DenseBuffers::default();
            let copy = a.to_vec();
            assert_eq!(same, scores.similarities(&a, &copy, &mut apart));
        }
        // An all-zero row loads as zeros and keeps similarity 0 under the cosine metric.
        assert_eq!(
            unit_scale(Metric::Cosine, squared_norm(&rows[7]).sqrt()),
            0.0
        );
    }

    #[test]
    fn bow_tiles_are_the_l1_scores_to_the_bit() {
        let v: Vec<BowVector> = vec![
            vec![(1, 0.5), (2, 0.5)],
            vec![(2, 0.25), (3, 0.25), (4, 0.5)],
            vec![],
            vec![(1, 0.125), (4, 0.875)],
        ];
        let m = BowMatrix::new(v.clone());
        let mut buf = Vec::new();
        let (a, b) = ([3, 0, 2], [1, 3, 0]);
        let tile = m.similarities(&a, &b, &mut buf);
        for (e, s) in tile.iter().enumerate() {
            let want = l1_score(&v[a[e / 3]], &v[b[e % 3]]);
            assert_eq!(s.to_bits(), want.to_bits());
        }
    }
}
