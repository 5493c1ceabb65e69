//! The dot products of two tiles of descriptors (`A B^T`, both row-major), by
//! `matrixmultiply`, and the throughput of those products on this machine: the ceiling
//! `S_vpr` is measured against.
//!
//! `matrixmultiply`'s single-precision kernel runs at the peak of the development
//! machine's cores (BENCHMARKS.md: a hand-written AVX2/FMA 6 x 16 micro-kernel and
//! OpenBLAS reached the same rate), so the products are not written by hand.

/// `A B^T` in single precision into `out` (row-major, `ma x mb`) of two row-major tiles of
/// `dim` columns. Every result is a sum of `dim` products accumulated in `f32`, within
/// `(dim + 2) * eps * |a||b|` of the exact dot product.
pub(crate) fn tile_products_f32(
    a: &[f32],
    b: &[f32],
    ma: usize,
    mb: usize,
    dim: usize,
    out: &mut Vec<f32>,
) {
    assert!(a.len() >= ma * dim && b.len() >= mb * dim, "tile buffers");
    out.clear();
    out.resize(ma * mb, 0.0);
    // SAFETY: the pointers address buffers of at least ma*dim, mb*dim and ma*mb elements
    // with the strides given (row-major A, B read as its transpose).
    unsafe {
        matrixmultiply::sgemm(
            ma,
            dim,
            mb,
            1.0,
            a.as_ptr(),
            dim as isize,
            1,
            b.as_ptr(),
            1,
            dim as isize,
            0.0,
            out.as_mut_ptr(),
            mb as isize,
            1,
        );
    }
}

/// `A B^T` (row-major, `ma x mb`) of two row-major `f64` tiles of `dim` columns.
pub(crate) fn tile_dots(a: &[f64], b: &[f64], ma: usize, mb: usize, dim: usize) -> Vec<f64> {
    assert!(a.len() >= ma * dim && b.len() >= mb * dim, "tile buffers");
    let mut dots = vec![0.0f64; ma * mb];
    // SAFETY: as in `tile_products_f32`.
    unsafe {
        matrixmultiply::dgemm(
            ma,
            dim,
            mb,
            1.0,
            a.as_ptr(),
            dim as isize,
            1,
            b.as_ptr(),
            1,
            dim as isize,
            0.0,
            dots.as_mut_ptr(),
            mb as isize,
            1,
        );
    }
    dots
}

/// The f32 throughput (GFLOP/s, on every thread of the current pool) of the full product
/// `A B^T` of two random `2048 x dim` matrices computed in 256 x 256 tiles, with no
/// reduction: the GEMM ceiling `S_vpr` is compared with. Repeats for at least `seconds`.
pub fn gemm_throughput(dim: usize, seconds: f64) -> f64 {
    use rand::{Rng, SeedableRng};
    use rayon::prelude::*;
    const ROWS: usize = 2048;
    const T: usize = 256;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut random = || -> Vec<f32> { (0..ROWS * dim).map(|_| rng.gen_range(-1.0..1.0)).collect() };
    let (a, b) = (random(), random());
    let tiles = ROWS / T;
    let pairs: Vec<(usize, usize)> = (0..tiles)
        .flat_map(|i| (0..tiles).map(move |j| (i, j)))
        .collect();
    let once = || {
        pairs.par_iter().for_each_init(Vec::new, |out, &(i, j)| {
            let (ta, tb) = (&a[i * T * dim..], &b[j * T * dim..]);
            tile_products_f32(ta, tb, T, T, dim, out);
        });
    };
    once();
    let start = std::time::Instant::now();
    let mut reps = 0u32;
    while reps == 0 || start.elapsed().as_secs_f64() < seconds {
        once();
        reps += 1;
    }
    let flop = 2.0 * (ROWS * ROWS * dim) as f64 * f64::from(reps);
    flop / start.elapsed().as_secs_f64() / 1e9
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn products_match_f64_within_the_rounding_bound() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for (ma, mb, dim) in [(1, 1, 1), (7, 17, 3), (37, 53, 300)] {
            let a: Vec<f32> = (0..ma * dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let b: Vec<f32> = (0..mb * dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let mut out = Vec::new();
            tile_products_f32(&a, &b, ma, mb, dim, &mut out);
            for r in 0..ma {
                for c in 0..mb {
                    let (x, y) = (&a[r * dim..(r + 1) * dim], &b[c * dim..(c + 1) * dim]);
                    let exact: f64 = x
                        .iter()
                        .zip(y)
                        .map(|(&p, &q)| f64::from(p) * f64::from(q))
                        .sum();
                    let abs: f64 = x
                        .iter()
                        .zip(y)
                        .map(|(&p, &q)| (f64::from(p) * f64::from(q)).abs())
                        .sum();
                    let bound = (dim as f64 + 2.0) * f64::from(f32::EPSILON) * abs;
                    let got = f64::from(out[r * mb + c]);
                    assert!(
                        (got - exact).abs() <= bound,
                        "{ma}x{mb}x{dim}: {got} vs {exact}"
                    );
                }
            }
        }
    }
}
