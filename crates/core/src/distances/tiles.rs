//! The tiles of a screening: rows loaded in the precision of a [`Kernel`], their products,
//! and the [`RowBound`] of every row, measured from exactly the values the kernel reads.
//!
//! Rows are loaded as `TileLoader::load_f32` rounds them (each value in f64, scaled,
//! rounded once to f32), then, for bf16, rounded again to bf16 (`bf16::to_bf16`); f64 rows are
//! scaled only. `row_bounds` measures the residual of bf16 rows by repeating that
//! rounding, so the bound of a row is that of the values in its tile; f32 rows, rounded
//! once, are within the unit roundoff of every value ([`RowBound::rounded`]), f64 rows
//! are what the exact reference is made of.

use super::bf16::{pack_pairs, pad_rows, padded_dim, round_bf16};
use super::kernel::{tile_dots_into, tile_products_blocked};
use super::screening::{Kernel, RowBound};
use crate::descriptors::DenseMatrix;
use crate::descriptors::tiles::TileLoader;

/// The bound of row `r` of `matrix` scaled by `scale` and screened by `kernel`; `tmp`
/// holds `dim` values (f64) and `tmp32` `dim` (f32) between calls.
fn row_bound(
    matrix: &DenseMatrix,
    (r, scale): (usize, f64),
    kernel: Kernel,
    tmp: &mut Vec<f64>,
    tmp32: &mut Vec<f32>,
) -> RowBound {
    let dim = matrix.dim();
    tmp.resize(dim, 0.0);
    matrix.row_into(r, tmp);
    tmp.iter_mut().for_each(|x| *x *= scale);
    tmp32.resize(dim, 0.0);
    matrix.row_into_f32(r, scale, tmp32);
    let bf16 = matches!(kernel, Kernel::Bf16 | Kernel::Bf16Amx);
    let rounded = tmp32
        .iter()
        .map(|&x| f64::from(if bf16 { round_bf16(x) } else { x }));
    RowBound::measure(tmp, rounded)
}

/// The bounds of `rows` (`(row, scale, norm)`: `norm` the Euclidean norm of the scaled
/// row) as `kernel` screens them, in order: measured for bf16 ([`row_bound`]), from the
/// rounding's bound for f32, none for f64.
pub(crate) fn row_bounds(
    matrix: &DenseMatrix,
    rows: impl Iterator<Item = (usize, f64, f64)>,
    kernel: Kernel,
) -> Vec<RowBound> {
    let dim = matrix.dim();
    let (mut tmp, mut tmp32) = (Vec::new(), Vec::new());
    rows.map(|(r, scale, norm)| match kernel {
        Kernel::F64 => RowBound::rounded(norm, 0.0, dim),
        Kernel::F32 => RowBound::rounded(norm, super::screening::U32, dim),
        Kernel::Bf16 | Kernel::Bf16Amx => {
            row_bound(matrix, (r, scale), kernel, &mut tmp, &mut tmp32)
        }
    })
    .collect()
}

/// One side of a tile product in the precision of a kernel.
#[derive(Default)]
struct Side {
    f32: Vec<f32>,
    f64: Vec<f64>,
    /// bf16 rows padded for AMX (and, on the right, packed).
    bf16: Vec<u16>,
    packed: Vec<u16>,
}

impl Side {
    /// Loads `rows` (`count` of them) for `kernel`; `right`: the right-hand side of the
    /// product (packed for AMX).
    fn load(
        &mut self,
        loader: &TileLoader,
        kernel: Kernel,
        rows: impl IntoIterator<Item = (usize, f64)>,
        count: usize,
        right: bool,
    ) {
        match kernel {
            Kernel::F64 => loader.load_f64(rows, count, &mut self.f64),
            Kernel::F32 => loader.load_f32(rows, count, &mut self.f32),
            Kernel::Bf16 => {
                loader.load_f32(rows, count, &mut self.f32);
                self.f32.iter_mut().for_each(|x| *x = round_bf16(*x));
            }
            Kernel::Bf16Amx => {
                loader.load_f32(rows, count, &mut self.f32);
                let dim = loader.dim();
                pad_rows(&self.f32, dim, &mut self.bf16);
                let kp = padded_dim(dim.max(1));
                if right {
                    pack_pairs(&self.bf16, kp, &mut self.packed);
                }
            }
        }
    }
}

/// A worker's tiles for one kernel: a band of rows (left), a column tile (right), and the
/// products of a strip of the band with the column tile (always f64), kept from task to
/// task so that each buffer is allocated once per worker.
pub(crate) struct ScreenTiles {
    kernel: Kernel,
    left: Side,
    right: Side,
    scratch: Vec<f32>,
    out: Vec<f64>,
}

impl ScreenTiles {
    /// Empty tiles for `kernel`.
    pub fn new(kernel: Kernel) -> Self {
        ScreenTiles {
            kernel,
            left: Side::default(),
            right: Side::default(),
            scratch: Vec::new(),
            out: Vec::new(),
        }
    }

    /// The kernel these tiles are loaded for.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Makes `rows` (`count` of them, each with its scale) the band.
    pub fn load_left(
        &mut self,
        loader: &TileLoader,
        rows: impl IntoIterator<Item = (usize, f64)>,
        count: usize,
    ) {
        self.left.load(loader, self.kernel, rows, count, false);
    }

    /// Makes `rows` (`count` of them, each with its scale) the column tile.
    pub fn load_right(
        &mut self,
        loader: &TileLoader,
        rows: impl IntoIterator<Item = (usize, f64)>,
        count: usize,
    ) {
        self.right.load(loader, self.kernel, rows, count, true);
    }

    /// The products (`ma x mb`, row-major) of the first `ma` rows of the band and the
    /// column tile of `mb` rows, `dim` dimensions each.
    pub fn products(&mut self, ma: usize, mb: usize, dim: usize) -> &[f64] {
        let (l, r) = (&self.left, &self.right);
        side_products(
            self.kernel,
            (l, r),
            (ma, mb, dim),
            &mut self.scratch,
            &mut self.out,
        );
        &self.out
    }
}

/// The products of the first `ma` rows of `left` and the `mb` rows of `right` by `kernel`
/// into `out` (f64, row-major), through `scratch` (f32).
fn side_products(
    kernel: Kernel,
    (l, r): (&Side, &Side),
    (ma, mb, dim): (usize, usize, usize),
    scratch: &mut Vec<f32>,
    out: &mut Vec<f64>,
) {
    match kernel {
        Kernel::F32 | Kernel::Bf16 => {
            tile_products_blocked(&l.f32, &r.f32, ma, mb, dim, scratch, out);
        }
        Kernel::F64 => tile_dots_into(&l.f64, &r.f64, ma, mb, dim, out),
        Kernel::Bf16Amx => {
            let kp = padded_dim(dim);
            super::amx::products(&l.bf16, &r.packed, ma, mb, kp, scratch);
            out.clear();
            out.extend(scratch.iter().map(|&x| f64::from(x)));
        }
    }
}

/// The throughput (GFLOP/s, on every thread of the current pool) of `kernel`'s products
/// `A B^T` of two random `2048 x dim` matrices in 256 x 256 tiles, loaded beforehand and
/// with no reduction: the ceiling `S_vpr` is compared with. Repeats for at least
/// `seconds`.
pub fn kernel_throughput(kernel: Kernel, dim: usize, seconds: f64) -> f64 {
    use rand::{Rng, SeedableRng};
    use rayon::prelude::*;
    const ROWS: usize = 2048;
    const T: usize = 256;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut random = || -> Vec<Vec<f64>> {
        (0..ROWS)
            .map(|_| (0..dim).map(|_| rng.gen_range(-1.0..1.0)).collect())
            .collect()
    };
    let (a, b) = (random(), random());
    let sides = |rows: &[Vec<f64>], right: bool| -> Vec<Side> {
        let m = DenseMatrix::from_rows_f64(rows).expect("random rows");
        let loader = TileLoader::new(&m);
        (0..ROWS / T)
            .map(|t| {
                let mut s = Side::default();
                s.load(
                    &loader,
                    kernel,
                    (t * T..(t + 1) * T).map(|r| (r, 1.0)),
                    T,
                    right,
                );
                s
            })
            .collect()
    };
    let (left, right) = (sides(&a, false), sides(&b, true));
    let pairs: Vec<(usize, usize)> = (0..left.len())
        .flat_map(|i| (0..right.len()).map(move |j| (i, j)))
        .collect();
    let once = || {
        pairs.par_iter().for_each_init(
            || (Vec::new(), Vec::new()),
            |(scratch, out), &(i, j)| {
                side_products(kernel, (&left[i], &right[j]), (T, T, dim), scratch, out);
            },
        );
    };
    gflops(2.0 * (ROWS * ROWS * dim) as f64, seconds, once)
}

/// The rate (GFLOP/s) of `once`, which does `flop` floating-point operations: run once to
/// warm up, then repeated for at least `seconds`.
pub(crate) fn gflops(flop: f64, seconds: f64, once: impl Fn()) -> f64 {
    once();
    let start = std::time::Instant::now();
    let mut reps = 0u32;
    while reps == 0 || start.elapsed().as_secs_f64() < seconds {
        once();
        reps += 1;
    }
    flop * f64::from(reps) / start.elapsed().as_secs_f64() / 1e9
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distances::screening::Kernel;
    use rand::{Rng, SeedableRng};

    /// Every kernel's products against the f64 products of the unrounded rows, within the
    /// per-pair bound of the rows' residuals, on shapes that cross every tile edge (16 and
    /// 32 rows, 32 and 256 dimensions), with values of very different magnitudes.
    #[test]
    fn products_lie_within_the_bound_of_their_rows() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let kernels = [Kernel::F64, Kernel::F32, Kernel::Bf16, Kernel::Bf16Amx];
        for &(ma, mb, dim) in &[
            (1, 1, 1),
            (15, 17, 31),
            (33, 47, 33),
            (64, 40, 257),
            (20, 9, 1000),
        ] {
            let rows: Vec<Vec<f64>> = (0..ma + mb)
                .map(|_| {
                    (0..dim)
                        .map(|_| rng.gen_range(-1.0..1.0) * 10f64.powi(rng.gen_range(-3..3)))
                        .collect()
                })
                .collect();
            let matrix = DenseMatrix::from_rows_f64(&rows).unwrap();
            let loader = TileLoader::new(&matrix);
            let scale = |r: usize| (r, 1.0 / 3.0);
            let norm = |r: usize| rows[r].iter().map(|x| x * x).sum::<f64>().sqrt() / 3.0;
            let with_norm = |r: usize| (r, 1.0 / 3.0, norm(r));
            for kernel in kernels {
                if kernel == Kernel::Bf16Amx && !super::super::amx::available() {
                    eprintln!("note: bf16-amx skipped: {:?}", super::super::amx::status());
                    continue;
                }
                let mut tiles = ScreenTiles::new(kernel);
                tiles.load_left(&loader, (0..ma).map(scale), ma);
                tiles.load_right(&loader, (ma..ma + mb).map(scale), mb);
                let dots = tiles.products(ma, mb, dim).to_vec();
                let left = row_bounds(&matrix, (0..ma).map(with_norm), kernel);
                let right = row_bounds(&matrix, (ma..ma + mb).map(with_norm), kernel);
                for r in 0..ma {
                    for c in 0..mb {
                        let exact: f64 = rows[r]
                            .iter()
                            .zip(&rows[ma + c])
                            .map(|(x, y)| x * y / 9.0)
                            .sum();
                        let bound = left[r].dot_error(&right[c], kernel.gamma(dim)) + 1e-13;
                        let err = (dots[r * mb + c] - exact).abs();
                        assert!(
                            err <= bound,
                            "{kernel} {ma}x{mb}x{dim} ({r},{c}): {err} > {bound}"
                        );
                    }
                }
            }
        }
    }

    /// The screened key (`1 - dot` of unit rows, `|a|^2 + |b|^2 - 2 dot`) against the
    /// exact distance (squared for the Euclidean metric) of every pair, for every kernel
    /// and metric: within [`KeyBound::error`]. Random rows, and constant rows that every
    /// kernel rounds down by just under half a unit in the last place, all in the same
    /// direction, where the bf16 bound is attained within a factor of 2: a bound that
    /// forgot a term (or the Euclidean factor 2) fails here.
    #[test]
    fn keys_lie_within_their_bound_of_the_exact_distance() {
        use crate::descriptors::Metric;
        use crate::distances::screening::KeyBound;
        use crate::distances::vpr::screening_key;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let dim = 300;
        let mut rows: Vec<Vec<f64>> = (0..40)
            .map(|_| (0..dim).map(|_| rng.gen_range(-1.0..1.0)).collect())
            .collect();
        let below_half_ulp = [
            1.0 + 2f64.powi(-8) - 2f64.powi(-16),
            1.0 + 2f64.powi(-24) - 2f64.powi(-40),
        ];
        for v in below_half_ulp {
            rows.push(vec![v; dim]);
            rows.push(vec![v; dim]);
        }
        let n = rows.len();
        let matrix = DenseMatrix::from_rows_f64(&rows).unwrap();
        let loader = TileLoader::new(&matrix);
        let squared: Vec<f64> = rows.iter().map(|r| r.iter().map(|x| x * x).sum()).collect();
        for metric in [Metric::Cosine, Metric::Euclidean] {
            let scale = |r: usize| crate::descriptors::tiles::unit_scale(metric, squared[r].sqrt());
            let max_squared = squared.iter().fold(0.0f64, |a, &b| a.max(b));
            for kernel in [Kernel::F64, Kernel::F32, Kernel::Bf16, Kernel::Bf16Amx] {
                if kernel == Kernel::Bf16Amx && !super::super::amx::available() {
                    continue;
                }
                let mut tiles = ScreenTiles::new(kernel);
                tiles.load_left(&loader, (0..n).map(|r| (r, scale(r))), n);
                tiles.load_right(&loader, (0..n).map(|r| (r, scale(r))), n);
                let dots = tiles.products(n, n, dim).to_vec();
                let with_norms = (0..n).map(|r| (r, scale(r), scale(r) * squared[r].sqrt()));
                let bounds = row_bounds(&matrix, with_norms, kernel);
                let key_bound = KeyBound::new(kernel, metric, dim, max_squared);
                let mut attained = 0.0f64;
                for a in 0..n {
                    for b in 0..n {
                        let key = screening_key(metric, dots[a * n + b], squared[a], squared[b]);
                        let d = metric.distance(&rows[a], &rows[b]);
                        let exact = if metric == Metric::Cosine { d } else { d * d };
                        let (err, bound) =
                            ((key - exact).abs(), key_bound.error(&bounds[a], &bounds[b]));
                        assert!(err <= bound, "{kernel} {metric} ({a},{b}): {err} > {bound}");
                        attained = attained.max(err / bound);
                    }
                }
                if matches!(kernel, Kernel::Bf16 | Kernel::Bf16Amx) && metric == Metric::Euclidean {
                    assert!(
                        attained > 0.5,
                        "{kernel} {metric}: the bound is loose ({attained})"
                    );
                }
            }
        }
    }

    #[test]
    fn bf16_bounds_are_about_the_rounding_of_8_bits() {
        let rows = vec![vec![0.1f64, -0.7, 0.3, 1.9]];
        let m = DenseMatrix::from_rows_f64(&rows).unwrap();
        let norm = rows[0].iter().map(|x| x * x).sum::<f64>().sqrt();
        let b = row_bounds(&m, [(0, 1.0, norm)].into_iter(), Kernel::Bf16)[0];
        assert!(
            b.residual > 0.0 && b.residual < norm * 2f64.powi(-8),
            "{b:?}"
        );
        assert!((b.exact_norm - norm).abs() < 1e-9);
        let exact = row_bounds(&m, [(0, 1.0, norm)].into_iter(), Kernel::F64)[0];
        assert_eq!(exact.residual, 0.0);
    }
}
