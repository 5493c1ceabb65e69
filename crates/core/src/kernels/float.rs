//! The dot products of two tiles of descriptors (`A B^T`, both row-major) in f32 and f64,
//! by `matrixmultiply` (the throughput of every kernel is measured by
//! [`crate::distances::tiles::kernel_throughput`]).
//!
//! `matrixmultiply`'s single-precision kernel runs at the peak of the development
//! machine's cores (BENCHMARKS.md: a hand-written AVX2/FMA 6 x 16 micro-kernel and
//! OpenBLAS reached the same rate), so the products are not written by hand.

/// `out = A B^T` in single precision (row-major, `ma x mb`) for the first `k` values of
/// rows that start every `stride` values of `a` and `b`.
fn sgemm_rows(
    a: &[f32],
    b: &[f32],
    ma: usize,
    mb: usize,
    k: usize,
    stride: usize,
    out: &mut [f32],
) {
    let need = |rows: usize| {
        if rows == 0 {
            0
        } else {
            (rows - 1) * stride + k
        }
    };
    assert!(
        k <= stride && a.len() >= need(ma) && b.len() >= need(mb),
        "tile buffers"
    );
    assert!(out.len() >= ma * mb, "product buffer");
    // SAFETY: the asserts keep every element read (rows of k values, `stride` apart) inside
    // `a` and `b`, and every element written inside `out`.
    unsafe {
        matrixmultiply::sgemm(
            ma,
            k,
            mb,
            1.0,
            a.as_ptr(),
            stride as isize,
            1,
            b.as_ptr(),
            1,
            stride as isize,
            0.0,
            out.as_mut_ptr(),
            mb as isize,
            1,
        );
    }
}

#[cfg(test)]
/// `A B^T` in single precision into `out` (row-major, `ma x mb`) of two row-major tiles of
/// `dim` columns (the unblocked product, for the tests of the blocked one). Every result is a sum of `dim` products accumulated in `f32`, within
/// `(dim + 2) * u * sum |a_i b_i|` of the exact dot product (u = `f32::EPSILON / 2`).
pub(crate) fn tile_products_f32(
    a: &[f32],
    b: &[f32],
    ma: usize,
    mb: usize,
    dim: usize,
    out: &mut Vec<f32>,
) {
    out.clear();
    out.resize(ma * mb, 0.0);
    sgemm_rows(a, b, ma, mb, dim, dim, out);
}

/// Dimensions per single-precision product in [`tile_products_blocked`].
pub(crate) const BLOCK: usize = 256;

/// `A B^T` of two row-major `f32` tiles of `dim` columns into `acc` (row-major,
/// `ma x mb`, `f64`): one single-precision product per block of [`BLOCK`] dimensions,
/// the blocks' results summed in double precision. Each result is then within
/// `(min(dim, BLOCK) + 3) u sum |a_i b_i|` of the exact dot product, whatever the
/// dimension, instead of `(dim + 2) u sum |a_i b_i|` for one product over all of them;
/// `scratch` is reused between calls.
pub(crate) fn tile_products_blocked(
    a: &[f32],
    b: &[f32],
    ma: usize,
    mb: usize,
    dim: usize,
    scratch: &mut Vec<f32>,
    acc: &mut Vec<f64>,
) {
    acc.clear();
    acc.resize(ma * mb, 0.0);
    scratch.clear();
    scratch.resize(ma * mb, 0.0);
    for k0 in (0..dim).step_by(BLOCK) {
        let k = BLOCK.min(dim - k0);
        sgemm_rows(&a[k0..], &b[k0..], ma, mb, k, dim, scratch);
        for (s, &x) in acc.iter_mut().zip(scratch.iter()) {
            *s += f64::from(x);
        }
    }
}

/// The dot product of `a` and `b` in f32, 8 lanes per block of [`BLOCK`] dimensions, the
/// blocks summed in f64: within the bound of [`tile_products_blocked`] (a block's sum
/// rounds at most `BLOCK / 8 + 3` times per term).
pub(crate) fn dot_f32_blocked(a: &[f32], b: &[f32]) -> f64 {
    let mut total = 0.0f64;
    for (x, y) in a.chunks(BLOCK).zip(b.chunks(BLOCK)) {
        let mut lanes = [0f32; 8];
        let (cx, cy) = (x.chunks_exact(8), y.chunks_exact(8));
        let (rx, ry) = (cx.remainder(), cy.remainder());
        for (p, q) in cx.zip(cy) {
            for k in 0..8 {
                lanes[k] += p[k] * q[k];
            }
        }
        for (k, (p, q)) in rx.iter().zip(ry).enumerate() {
            lanes[k] += p * q;
        }
        let block = ((lanes[0] + lanes[1]) + (lanes[2] + lanes[3]))
            + ((lanes[4] + lanes[5]) + (lanes[6] + lanes[7]));
        total += f64::from(block);
    }
    total
}

/// `A B^T` (row-major, `ma x mb`) of two row-major `f64` tiles of `dim` columns, into
/// `dots`, whose allocation is reused between calls.
pub(crate) fn tile_dots_into(
    a: &[f64],
    b: &[f64],
    ma: usize,
    mb: usize,
    dim: usize,
    dots: &mut Vec<f64>,
) {
    assert!(a.len() >= ma * dim && b.len() >= mb * dim, "tile buffers");
    dots.clear();
    dots.resize(ma * mb, 0.0);
    // SAFETY: the pointers address buffers of at least ma*dim, mb*dim and ma*mb elements
    // with the strides given (row-major A, B read as its transpose).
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Random `ma x dim` and `mb x dim` tiles, and a check of `got(r, c)` against the exact
    /// dot products: within `units` unit roundoffs of `f32` times `sum |a_i b_i|`.
    fn check(
        seed: u64,
        sizes: &[(usize, usize, usize)],
        units: impl Fn(usize) -> f64,
        products: impl Fn(&[f32], &[f32], usize, usize, usize) -> Vec<f64>,
    ) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for &(ma, mb, dim) in sizes {
            let a: Vec<f32> = (0..ma * dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let b: Vec<f32> = (0..mb * dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let got = products(&a, &b, ma, mb, dim);
            for r in 0..ma {
                for c in 0..mb {
                    let (x, y) = (&a[r * dim..(r + 1) * dim], &b[c * dim..(c + 1) * dim]);
                    let terms = x.iter().zip(y).map(|(&p, &q)| f64::from(p) * f64::from(q));
                    let exact: f64 = terms.clone().sum();
                    let abs: f64 = terms.map(f64::abs).sum();
                    let bound = units(dim) * f64::from(f32::EPSILON) / 2.0 * abs;
                    let g = got[r * mb + c];
                    assert!(
                        (g - exact).abs() <= bound,
                        "{ma}x{mb}x{dim}: {g} vs {exact}"
                    );
                }
            }
        }
    }

    #[test]
    fn blocked_products_are_within_the_block_bound() {
        let sizes = [(3, 5, 1), (9, 4, 256), (7, 6, 257), (5, 8, 3000)];
        check(
            2,
            &sizes,
            |dim| dim.min(BLOCK) as f64 + 3.0,
            |a, b, ma, mb, dim| {
                let (mut scratch, mut acc) = (Vec::new(), Vec::new());
                tile_products_blocked(a, b, ma, mb, dim, &mut scratch, &mut acc);
                acc
            },
        );
    }

    #[test]
    fn products_are_within_the_rounding_bound() {
        let sizes = [(1, 1, 1), (7, 17, 3), (37, 53, 300)];
        check(
            1,
            &sizes,
            |dim| dim as f64 + 2.0,
            |a, b, ma, mb, dim| {
                let mut out = Vec::new();
                tile_products_f32(a, b, ma, mb, dim, &mut out);
                out.into_iter().map(f64::from).collect()
            },
        );
    }
}
