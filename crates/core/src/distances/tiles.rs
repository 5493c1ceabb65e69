//! The tiles of a screening: rows loaded in the precision of a [`Kernel`], their products,
//! and the [`RowBound`] of every row, measured from exactly the values the kernel reads.
//!
//! Rows are loaded as `TileLoader::load_f32` rounds them (each value in f64, scaled,
//! rounded once to f32), then, for bf16, rounded again to bf16 (`bf16::to_bf16`); f64 rows are
//! scaled only. `row_bounds` measures the residual of bf16 rows by repeating that
//! rounding, so the bound of a row is that of the values in its tile; f32 rows, rounded
//! once, are within the unit roundoff of every value ([`RowBound::rounded`]), f64 rows
//! are what the exact reference is made of. Integer rows are quantised from the scaled f64
//! rows by [`integer::quantise`], and their bounds measured from the same integers and
//! scale.

use super::screening::{Kernel, RowBound};
use crate::descriptors::DenseMatrix;
use crate::descriptors::tiles::TileLoader;
use crate::kernels::bf16::{pack_pairs, pad_rows, padded_dim, round_bf16};
use crate::kernels::float::{tile_dots_into, tile_products_blocked};
use crate::kernels::integer::{self, Bits, IntRows};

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
    TileLoader::new(matrix).row_scaled_f64(r, scale, tmp);
    if let Some((bits, _)) = kernel.integer() {
        return integer_row_bound(tmp, bits);
    }
    tmp32.resize(dim, 0.0);
    matrix.row_into_f32(r, scale, tmp32);
    let bf16 = matches!(kernel, Kernel::Bf16 | Kernel::Bf16Amx);
    let rounded = tmp32
        .iter()
        .map(|&x| f64::from(if bf16 { round_bf16(x) } else { x }));
    RowBound::measure(tmp, rounded)
}

/// The bound of the scaled row `exact` quantised to `bits` ([`integer::quantise`]). The
/// values `s q_i` are taken as rounded to f64; the residual's error from that rounding is
/// at most `u ‖ã‖`, inside the double-precision slack of [`super::screening::KeyBound`].
fn integer_row_bound(exact: &[f64], bits: Bits) -> RowBound {
    let mut q = vec![0i32; exact.len()];
    let s = integer::quantise(exact, bits, &mut q);
    RowBound::measure(exact, q.iter().map(|&v| f64::from(v) * s))
}

/// The bounds of `rows` (`(row, scale, norm)`: `norm` the Euclidean norm of the scaled
/// row) as `kernel` screens them, in order: measured for bf16 and integers
/// ([`row_bound`]), from the rounding's bound for f32, none for f64.
pub(crate) fn row_bounds(
    matrix: &DenseMatrix,
    rows: impl Iterator<Item = (usize, f64, f64)>,
    kernel: Kernel,
) -> Vec<RowBound> {
    let dim = matrix.dim();
    let (mut tmp, mut tmp32) = (Vec::new(), Vec::new());
    rows.map(|(r, scale, norm)| match kernel {
        Kernel::F64 => RowBound::rounded(norm, 0.0, dim),
        Kernel::F32 => RowBound::rounded(norm, crate::kernels::U32, dim),
        Kernel::Bf16 | Kernel::Bf16Amx | Kernel::Int8(_) | Kernel::Int16(_) => {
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
    /// Integer rows (packed on the right).
    int: IntRows,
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
            Kernel::Int8(_) | Kernel::Int16(_) => {
                let how = kernel.integer().expect("an integer kernel");
                let mut rows = rows.into_iter();
                let fill = |_, row: &mut [f64]| {
                    let (r, scale) = rows.next().expect("`count` rows");
                    loader.row_scaled_f64(r, scale, row);
                };
                self.int.load_with(count, loader.dim(), how, right, fill);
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
    scratch: Scratch,
    out: Vec<f64>,
}

/// The products of a kernel before they are widened to f64.
#[derive(Default)]
struct Scratch {
    f32: Vec<f32>,
    i32: Vec<i32>,
}

impl ScreenTiles {
    /// Empty tiles for `kernel`.
    pub fn new(kernel: Kernel) -> Self {
        ScreenTiles {
            kernel,
            left: Side::default(),
            right: Side::default(),
            scratch: Scratch::default(),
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

    /// `rows` (`count` of them, each with its scale) quantised as a column tile of an
    /// integer `kernel`, to be kept ([`ScreenTiles::products_with`]).
    pub fn quantised_column(
        loader: &TileLoader,
        kernel: Kernel,
        rows: impl IntoIterator<Item = (usize, f64)>,
        count: usize,
    ) -> IntRows {
        let mut side = Side::default();
        side.load(loader, kernel, rows, count, true);
        side.int
    }

    /// The products (`ma x mb`, row-major) of the first `ma` rows of the band and the
    /// column tile `right` of `mb` rows made by [`ScreenTiles::quantised_column`] for this
    /// integer kernel.
    pub fn products_with(&mut self, right: &IntRows, ma: usize, mb: usize) -> &[f64] {
        let sides = (&self.left.int, right);
        integer_products(
            self.kernel,
            sides,
            (ma, mb),
            &mut self.scratch,
            &mut self.out,
        );
        &self.out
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
/// into `out` (f64, row-major), through `scratch`.
fn side_products(
    kernel: Kernel,
    (l, r): (&Side, &Side),
    (ma, mb, dim): (usize, usize, usize),
    scratch: &mut Scratch,
    out: &mut Vec<f64>,
) {
    match kernel {
        Kernel::F32 | Kernel::Bf16 => {
            tile_products_blocked(&l.f32, &r.f32, ma, mb, dim, &mut scratch.f32, out);
        }
        Kernel::F64 => tile_dots_into(&l.f64, &r.f64, ma, mb, dim, out),
        Kernel::Bf16Amx => {
            let kp = padded_dim(dim);
            crate::kernels::amx::products(&l.bf16, &r.packed, ma, mb, kp, &mut scratch.f32);
            out.clear();
            out.extend(scratch.f32.iter().map(|&x| f64::from(x)));
        }
        Kernel::Int8(_) | Kernel::Int16(_) => {
            integer_products(kernel, (&l.int, &r.int), (ma, mb), scratch, out);
        }
    }
}

/// The screened products of the first `ma` rows of `left` and the `mb` rows of `right`
/// by the integer `kernel` into `out`: the exact integers, widened by
/// [`widen_integers`].
fn integer_products(
    kernel: Kernel,
    (left, right): (&IntRows, &IntRows),
    (ma, mb): (usize, usize),
    scratch: &mut Scratch,
    out: &mut Vec<f64>,
) {
    let how = kernel.integer().expect("an integer kernel");
    integer::products(how, left, right, (ma, mb), &mut scratch.i32);
    let scales = (&left.scales[..ma], &right.scales[..mb]);
    widen_integers(&scratch.i32, scales, out);
}

/// `out[r, c] = p[r, c] s_a[r] s_b[c]` (the screened products of integer rows: the exact
/// integer, then two roundings).
fn widen_integers(p: &[i32], (sa, sb): (&[f64], &[f64]), out: &mut Vec<f64>) {
    out.clear();
    out.resize(sa.len() * sb.len(), 0.0);
    if sb.is_empty() {
        return;
    }
    for ((dst, src), &a) in out
        .chunks_exact_mut(sb.len())
        .zip(p.chunks_exact(sb.len()))
        .zip(sa)
    {
        for ((d, &x), &b) in dst.iter_mut().zip(src).zip(sb) {
            *d = f64::from(x) * a * b;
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
            || (Scratch::default(), Vec::new()),
            |(scratch, out), &(i, j)| {
                side_products(kernel, (&left[i], &right[j]), (T, T, dim), scratch, out);
            },
        );
    };
    gflops(2.0 * (ROWS * ROWS * dim) as f64, seconds, once)
}

/// The rate (GFLOP/s) of `kernel`'s products of two random 256 x 1024 tiles on the
/// current thread, loaded beforehand: the best of 3 after one to warm up (for `auto`'s
/// choice, [`super::screening::integer_pays`]).
pub(crate) fn single_thread_rate(kernel: Kernel) -> f64 {
    use rand::{Rng, SeedableRng};
    const T: usize = 256;
    const DIM: usize = 1024;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
    let rows: Vec<Vec<f64>> = (0..2 * T)
        .map(|_| (0..DIM).map(|_| rng.gen_range(-1.0..1.0)).collect())
        .collect();
    let m = DenseMatrix::from_rows_f64(&rows).expect("random rows");
    let loader = TileLoader::new(&m);
    let (mut left, mut right) = (Side::default(), Side::default());
    left.load(&loader, kernel, (0..T).map(|r| (r, 1.0)), T, false);
    right.load(&loader, kernel, (T..2 * T).map(|r| (r, 1.0)), T, true);
    let (mut scratch, mut out) = (Scratch::default(), Vec::new());
    let mut best = f64::INFINITY;
    for k in 0..4 {
        let start = std::time::Instant::now();
        side_products(kernel, (&left, &right), (T, T, DIM), &mut scratch, &mut out);
        if k > 0 {
            best = best.min(start.elapsed().as_secs_f64());
        }
    }
    2.0 * (T * T * DIM) as f64 / best.max(1e-9) / 1e9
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
        let kernels = all_kernels();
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
            for &kernel in &kernels {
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
        // 8-bit integers: the largest value 1 sets the scale 1/127, every other value lies
        // just under half a step above 50 steps (16 bits: constant rows, whose scale is set
        // by the norm, round the same way).
        let below_half_step = (50.5 - 1e-3) / 127.0;
        for _ in 0..2 {
            rows.push(
                std::iter::once(1.0)
                    .chain(vec![below_half_step; dim - 1])
                    .collect(),
            );
        }
        let n = rows.len();
        let matrix = DenseMatrix::from_rows_f64(&rows).unwrap();
        let loader = TileLoader::new(&matrix);
        let squared: Vec<f64> = rows.iter().map(|r| r.iter().map(|x| x * x).sum()).collect();
        for metric in [Metric::Cosine, Metric::Euclidean] {
            let scale = |r: usize| crate::descriptors::tiles::unit_scale(metric, squared[r].sqrt());
            let max_squared = squared.iter().fold(0.0f64, |a, &b| a.max(b));
            for kernel in all_kernels() {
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
                if kernel.is_coarse() && metric == Metric::Euclidean {
                    assert!(
                        attained > 0.5,
                        "{kernel} {metric}: the bound is loose ({attained})"
                    );
                }
            }
        }
    }

    /// Every kernel this CPU runs: f64, f32, bf16 (emulated, and on AMX where it runs),
    /// 8- and 16-bit integers on every instruction set the CPU has.
    fn all_kernels() -> Vec<Kernel> {
        use crate::kernels::integer::Isa;
        let mut kernels = vec![Kernel::F64, Kernel::F32, Kernel::Bf16];
        if crate::kernels::amx::available() {
            kernels.push(Kernel::Bf16Amx);
        } else {
            eprintln!(
                "note: bf16-amx skipped: {:?}",
                crate::kernels::amx::status()
            );
        }
        for isa in [Isa::Portable, Isa::Avx2, Isa::AvxVnni, Isa::Avx512Vnni] {
            if isa.supported() {
                kernels.extend([Kernel::Int8(isa), Kernel::Int16(isa)]);
            } else {
                eprintln!(
                    "note: the {} integer kernels skipped: not on this CPU",
                    isa.name()
                );
            }
        }
        kernels
    }

    /// A bound without the term of either row's residual, or that forgets that the two
    /// rows are both quantised, fails on the adversarial rows of the test above: each term
    /// is about half of the error there.
    #[test]
    fn each_term_of_the_integer_bound_is_needed() {
        use crate::kernels::integer::{Bits, quantise};
        let dim = 300;
        let row: Vec<f64> = std::iter::once(1.0)
            .chain(vec![(50.5 - 1e-3) / 127.0; dim - 1])
            .collect();
        let mut q = vec![0; dim];
        let s = quantise(&row, Bits::Eight, &mut q);
        let rounded: Vec<f64> = q.iter().map(|&v| f64::from(v) * s).collect();
        let b = RowBound::measure(&row, rounded.iter().copied());
        let exact: f64 = row.iter().map(|x| x * x).sum();
        let screened: f64 = rounded.iter().map(|x| x * x).sum();
        let err = (exact - screened).abs();
        assert!(err <= b.dot_error(&b, 0.0), "{err}");
        let first = b.residual * b.exact_norm;
        let second = b.norm * b.residual;
        assert!(err > first && err > second, "{err} {first} {second}");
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
