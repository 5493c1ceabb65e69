//! Dot products in single precision in one fixed order, so that every product has the same
//! bits on every CPU, whatever the tiling, the threads or the instruction set.
//!
//! The product of rows `x` and `y` of `D` single-precision values is defined as
//!
//! ```text
//! p = c_0 + c_1 + ... (in double precision, from 0.0, in this order)
//! c_b = fma(x_e, y_e, ... fma(x_{s+1}, y_{s+1}, fma(x_s, y_s, +0.0)))   (in single precision)
//! ```
//!
//! for the blocks `b` of [`CHAIN`] dimensions `[s, e]` (the last one shorter): one fused
//! multiply-add chain per block, in index order, the chains summed in double precision. It
//! is what [`pair_product`] computes term by term, and what the tile kernel computes with
//! one chain per vector lane: the AVX2 + FMA micro-kernel where the CPU has it (detected at
//! run time), a portable one with [`f32::mul_add`] elsewhere, both giving the same bits
//! (IEEE fused multiply-add rounds once; tested). A chain of at most 256 terms errs by at
//! most `256 u sum |x_i y_i|` (u = 2^-24), a few 1e-7 for unit rows in practice, and
//! summing the blocks in double precision keeps that bound for any `D`.
//!
//! This is the similarity of `vpr-eval`'s benchmark form (database and queries with
//! positions): faiss' `IndexFlatL2` and every similarity matrix saved from PyTorch are
//! single precision too, and a fixed order makes the result exact and reproducible: the
//! same inputs give the same bits on one core or many, on AMD and Intel, in one process or
//! split over machines.
//!
//! Rows are packed before the products ([`Packed`]): the left side in panels of [`MR`]
//! rows, the right side in panels of [`NR`], each block of [`CHAIN`] dimensions k-major, so
//! the micro-kernel reads both sides sequentially. The micro-kernel computes an `MR x NR`
//! block of products with its 12 accumulators in registers.

/// Dimensions per fused multiply-add chain (and per packed block).
pub const CHAIN: usize = 256;
/// Rows per panel of the left side (the micro-kernel's rows).
pub const MR: usize = 6;
/// Rows per panel of the right side (the micro-kernel's columns: two vectors of 8).
pub const NR: usize = 16;

/// The product of `x` and `y` in the fixed order (see the module documentation).
pub fn pair_product(x: &[f32], y: &[f32]) -> f64 {
    debug_assert_eq!(x.len(), y.len());
    let mut total = 0.0f64;
    for (bx, by) in x.chunks(CHAIN).zip(y.chunks(CHAIN)) {
        let mut chain = 0.0f32;
        for (a, b) in bx.iter().zip(by) {
            chain = a.mul_add(*b, chain);
        }
        total += f64::from(chain);
    }
    total
}

/// The products of one row `x` with eight rows at once (`ys`), each in the fixed order:
/// eight independent chains, so the processor overlaps them (as fast as one chain per row
/// is slow). The same bits as [`pair_product`].
pub fn pair_products8(x: &[f32], ys: [&[f32]; 8]) -> [f64; 8] {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the CPU has FMA (`has_avx2_fma`).
        return unsafe { pair_products8_fma(x, ys) };
    }
    chains8(x, ys)
}

/// [`pair_products8`] compiled for FMA: `f32::mul_add` is then one instruction instead of
/// a call to the C library's `fmaf` (the same rounding).
///
/// # Safety
/// The CPU has FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
unsafe fn pair_products8_fma(x: &[f32], ys: [&[f32]; 8]) -> [f64; 8] {
    chains8(x, ys)
}

/// The eight chains of [`pair_products8`].
#[inline(always)]
fn chains8(x: &[f32], ys: [&[f32]; 8]) -> [f64; 8] {
    let mut total = [0.0f64; 8];
    let d = x.len();
    for s in (0..d).step_by(CHAIN) {
        let e = (s + CHAIN).min(d);
        let mut chain = [0.0f32; 8];
        for k in s..e {
            let a = x[k];
            for (c, y) in chain.iter_mut().zip(&ys) {
                *c = a.mul_add(y[k], *c);
            }
        }
        for (t, c) in total.iter_mut().zip(chain) {
            *t += f64::from(c);
        }
    }
    total
}

/// Rows packed for the tile kernel: panels of `width` rows (the last one padded with zero
/// rows), each block of [`CHAIN`] dimensions stored k-major (`width` values per
/// dimension), block after block.
#[derive(Debug, Clone, Default)]
pub struct Packed {
    data: Vec<f32>,
    rows: usize,
    dim: usize,
    width: usize,
}

impl Packed {
    /// Packs `rows` rows of `dim` values (row `r` at `src[r * dim..]`) in panels of `width`
    /// ([`MR`] for the left side of a product, [`NR`] for the right), reusing the buffer.
    pub fn pack(&mut self, src: &[f32], rows: usize, dim: usize, width: usize) {
        assert!(src.len() >= rows * dim, "rows to pack");
        assert!(width == MR || width == NR, "panel width");
        let panels = rows.div_ceil(width);
        self.data.clear();
        self.data.resize(panels * width * dim, 0.0);
        let mut o = 0;
        for s in (0..dim).step_by(CHAIN) {
            let len = CHAIN.min(dim - s);
            for p in 0..panels {
                for k in s..s + len {
                    for i in 0..width {
                        let r = p * width + i;
                        if r < rows {
                            self.data[o] = src[r * dim + k];
                        }
                        o += 1;
                    }
                }
            }
        }
        (self.rows, self.dim, self.width) = (rows, dim, width);
    }

    /// Rows packed (without the padding).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Panels (rows padded to a multiple of the width).
    fn panels(&self) -> usize {
        self.rows.div_ceil(self.width)
    }

    /// Rows including the padding of the last panel.
    pub fn padded_rows(&self) -> usize {
        self.panels() * self.width
    }

    /// The packed block of dimensions from `start` (a multiple of [`CHAIN`]) of panel `p`.
    fn block(&self, start: usize, p: usize) -> &[f32] {
        let len = CHAIN.min(self.dim - start);
        let at = self.panels() * self.width * start + p * self.width * len;
        &self.data[at..at + self.width * len]
    }
}

/// `out[i * ldc + j] = product of left row i and right row j`, in the fixed order, for
/// every row of both (padding rows included: `left.padded_rows()` rows of `out`, the first
/// `right.padded_rows()` columns of each; `ldc >= right.padded_rows()`).
pub fn tile_products(left: &Packed, right: &Packed, out: &mut [f64], ldc: usize) {
    assert!(left.width == MR && right.width == NR, "packed sides");
    assert_eq!(left.dim, right.dim, "dimensions of both sides");
    assert!(ldc >= right.padded_rows(), "row stride of the products");
    assert!(out.len() >= left.padded_rows() * ldc, "product buffer");
    let rows = left.padded_rows();
    for row in out[..rows * ldc].chunks_exact_mut(ldc) {
        row[..right.padded_rows()].fill(0.0);
    }
    let kernel = MicroKernel::detected();
    for s in (0..left.dim).step_by(CHAIN) {
        let len = CHAIN.min(left.dim - s);
        for i in 0..left.panels() {
            let a = left.block(s, i);
            for j in 0..right.panels() {
                let b = right.block(s, j);
                let c = &mut out[i * MR * ldc + j * NR..];
                assert!(c.len() >= (MR - 1) * ldc + NR, "product block");
                micro_kernel(kernel, a, b, len, c, ldc);
            }
        }
    }
}

/// Which micro-kernel runs. Made only by [`MicroKernel::detected`] (AVX2 + FMA where the
/// CPU has them) or [`MicroKernel::portable`], so the AVX2 one never runs on a CPU without.
#[derive(Debug, Clone, Copy)]
struct MicroKernel {
    avx2: bool,
}

impl MicroKernel {
    /// The fastest this CPU runs.
    fn detected() -> Self {
        MicroKernel {
            avx2: has_avx2_fma(),
        }
    }

    /// The portable one (the tests compare it with the detected one).
    #[cfg(test)]
    fn portable() -> Self {
        MicroKernel { avx2: false }
    }
}

/// Adds the `MR x NR` block of chains of `a` and `b` (`len` dimensions each, packed) to
/// `c` (rows `ldc` apart).
fn micro_kernel(kernel: MicroKernel, a: &[f32], b: &[f32], len: usize, c: &mut [f64], ldc: usize) {
    #[cfg(target_arch = "x86_64")]
    if kernel.avx2 {
        // SAFETY: `kernel.avx2` is true only when `has_avx2_fma` found AVX2 and FMA
        // (`MicroKernel::detected`); `avx2::micro_kernel` asserts the lengths it reads.
        unsafe { avx2::micro_kernel(a, b, len, c, ldc) };
        return;
    }
    let _ = kernel;
    portable_micro_kernel(a, b, len, c, ldc);
}

/// The micro-kernel with [`f32::mul_add`]: the same chains, one per entry.
fn portable_micro_kernel(a: &[f32], b: &[f32], len: usize, c: &mut [f64], ldc: usize) {
    let mut acc = [[0.0f32; NR]; MR];
    for k in 0..len {
        let (ak, bk) = (&a[k * MR..(k + 1) * MR], &b[k * NR..(k + 1) * NR]);
        for (row, &x) in acc.iter_mut().zip(ak) {
            for (v, &y) in row.iter_mut().zip(bk) {
                *v = x.mul_add(y, *v);
            }
        }
    }
    for (i, row) in acc.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            c[i * ldc + j] += f64::from(v);
        }
    }
}

/// Whether the AVX2 + FMA micro-kernel runs on this CPU (detected once).
pub fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::sync::OnceLock;
        static HAS: OnceLock<bool> = OnceLock::new();
        *HAS.get_or_init(|| {
            std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The name of the micro-kernel that runs: `avx2-fma` or `portable`.
pub fn kernel_name() -> &'static str {
    if has_avx2_fma() {
        "avx2-fma"
    } else {
        "portable"
    }
}

/// The throughput (GFLOP/s, on every thread of the current pool) of [`tile_products`] on
/// random rows of `dim` values, in the tiles `vpr-eval`'s benchmark pass uses (96 queries x
/// 128 database rows, packed beforehand, no visit of the products): the ceiling of that
/// pass. Repeats for at least `seconds`.
pub fn throughput(dim: usize, seconds: f64) -> f64 {
    use rand::{Rng, SeedableRng};
    use rayon::prelude::*;
    const LEFT: usize = 96;
    const RIGHT: usize = 128;
    const TILES: usize = 16;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut packed = |rows: usize, width: usize| -> Packed {
        let values: Vec<f32> = (0..rows * dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let mut p = Packed::default();
        p.pack(&values, rows, dim, width);
        p
    };
    let left: Vec<Packed> = (0..TILES).map(|_| packed(LEFT, MR)).collect();
    let right: Vec<Packed> = (0..TILES).map(|_| packed(RIGHT, NR)).collect();
    let once = || {
        (0..TILES).into_par_iter().for_each_init(
            || vec![0.0; LEFT * RIGHT],
            |out, j| {
                for l in &left {
                    tile_products(l, &right[j], out, RIGHT);
                }
            },
        );
    };
    let flop = 2.0 * (TILES * LEFT * TILES * RIGHT * dim) as f64;
    super::tiles::gflops(flop, seconds, once)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{MR, NR};
    use std::arch::x86_64::*;

    /// The AVX2 + FMA micro-kernel: 12 accumulators (6 rows x 2 vectors of 8), each lane
    /// one chain, converted to double precision and added to `c` at the end.
    ///
    /// # Safety
    /// The CPU has AVX2 and FMA; `a.len() >= MR * len`, `b.len() >= NR * len`,
    /// `c.len() >= (MR - 1) * ldc + NR`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn micro_kernel(a: &[f32], b: &[f32], len: usize, c: &mut [f64], ldc: usize) {
        assert!(a.len() >= MR * len && b.len() >= NR * len && c.len() >= (MR - 1) * ldc + NR);
        let mut acc = [_mm256_setzero_ps(); 2 * MR];
        let (pa, pb) = (a.as_ptr(), b.as_ptr());
        for k in 0..len {
            // SAFETY: k < len, so the MR values at pa + k * MR and the NR at pb + k * NR are
            // inside `a` and `b` (asserted above).
            unsafe {
                let b0 = _mm256_loadu_ps(pb.add(k * NR));
                let b1 = _mm256_loadu_ps(pb.add(k * NR + 8));
                for i in 0..MR {
                    let x = _mm256_broadcast_ss(&*pa.add(k * MR + i));
                    acc[2 * i] = _mm256_fmadd_ps(x, b0, acc[2 * i]);
                    acc[2 * i + 1] = _mm256_fmadd_ps(x, b1, acc[2 * i + 1]);
                }
            }
        }
        let pc = c.as_mut_ptr();
        for i in 0..MR {
            for h in 0..2 {
                let v = acc[2 * i + h];
                let lo = _mm256_cvtps_pd(_mm256_castps256_ps128(v));
                let hi = _mm256_cvtps_pd(_mm256_extractf128_ps(v, 1));
                // SAFETY: i * ldc + h * 8 + 8 <= (MR - 1) * ldc + NR <= c.len().
                unsafe {
                    let p = pc.add(i * ldc + h * 8);
                    _mm256_storeu_pd(p, _mm256_add_pd(_mm256_loadu_pd(p), lo));
                    _mm256_storeu_pd(p.add(4), _mm256_add_pd(_mm256_loadu_pd(p.add(4)), hi));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random_rows(rng: &mut impl Rng, rows: usize, dim: usize) -> Vec<f32> {
        (0..rows * dim)
            .map(|_| rng.gen_range(-1.0f32..1.0))
            .collect()
    }

    /// The tile products of `left` x `right` rows with the given kernel.
    fn tile(
        left: &[f32],
        nl: usize,
        right: &[f32],
        nr: usize,
        dim: usize,
        kernel: MicroKernel,
    ) -> Vec<f64> {
        let (mut a, mut b) = (Packed::default(), Packed::default());
        a.pack(left, nl, dim, MR);
        b.pack(right, nr, dim, NR);
        let ldc = b.padded_rows() + 3;
        let mut out = vec![f64::NAN; a.padded_rows() * ldc];
        for row in out.chunks_exact_mut(ldc) {
            row[..b.padded_rows()].fill(0.0);
        }
        for s in (0..dim).step_by(CHAIN) {
            let len = CHAIN.min(dim - s);
            for i in 0..a.panels() {
                for j in 0..b.panels() {
                    let c = &mut out[i * MR * ldc + j * NR..];
                    micro_kernel(kernel, a.block(s, i), b.block(s, j), len, c, ldc);
                }
            }
        }
        let mut with_dispatch = vec![0.0; a.padded_rows() * ldc];
        tile_products(&a, &b, &mut with_dispatch, ldc);
        if kernel.avx2 == has_avx2_fma() {
            for (r, (x, y)) in out.chunks(ldc).zip(with_dispatch.chunks(ldc)).enumerate() {
                let n = b.padded_rows();
                assert_eq!(x[..n], y[..n], "row {r}");
            }
        }
        (0..nl)
            .flat_map(|i| out[i * ldc..i * ldc + nr].to_vec())
            .collect()
    }

    fn assert_same_bits(got: &[f64], left: &[f32], right: &[f32], nr: usize, dim: usize) {
        for (e, g) in got.iter().enumerate() {
            let (i, j) = (e / nr, e % nr);
            let want = pair_product(
                &left[i * dim..(i + 1) * dim],
                &right[j * dim..(j + 1) * dim],
            );
            assert_eq!(
                g.to_bits(),
                want.to_bits(),
                "({i}, {j}) of dim {dim}: {g} vs {want}"
            );
        }
    }

    #[test]
    fn every_kernel_gives_the_bits_of_the_pair_product() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        // dimensions around the chain length and the panels, rows not multiples of them
        for &(nl, nr, dim) in &[
            (1, 1, 1),
            (7, 17, 3),
            (13, 33, 255),
            (6, 16, 256),
            (11, 20, 257),
            (5, 40, 700),
        ] {
            let left = random_rows(&mut rng, nl, dim);
            let right = random_rows(&mut rng, nr, dim);
            for kernel in [MicroKernel::portable(), MicroKernel::detected()] {
                let got = tile(&left, nl, &right, nr, dim, kernel);
                assert_same_bits(&got, &left, &right, nr, dim);
            }
        }
    }

    #[test]
    fn extreme_values_give_the_same_bits_on_every_kernel() {
        // subnormal products, huge values, exact cancellation, signed zeros, values that
        // round differently with and without fusing
        let specials = [
            0.0f32,
            -0.0,
            1e-38,
            -3e-39,
            1.0 + f32::EPSILON,
            1.0 - f32::EPSILON / 2.0,
            3.4e18,
            -3.4e18,
            1e-20,
            7.0,
            -7.0,
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let dim = 300;
        let mut pick = |n: usize| -> Vec<f32> {
            (0..n * dim)
                .map(|_| specials[rng.gen_range(0..specials.len())])
                .collect()
        };
        let (left, right) = (pick(9), pick(19));
        for kernel in [MicroKernel::portable(), MicroKernel::detected()] {
            let got = tile(&left, 9, &right, 19, dim, kernel);
            assert_same_bits(&got, &left, &right, 19, dim);
        }
    }

    #[test]
    fn a_chain_is_fused_and_blocks_are_summed_in_double_precision() {
        // fused: the chain adds (1 + e)(1 - e) = 1 - e^2 to -1 exactly, where a rounded
        // product (1) would give 0
        let e = f32::EPSILON;
        let x = [1.0, 1.0 + e];
        let y = [-1.0, 1.0 - e];
        assert_eq!(pair_product(&x, &y), -(2.0f64.powi(-46)));
        // 257 dimensions: a second chain of one term, added in f64, where one f32 chain
        // would have absorbed it
        let mut x = vec![0.0f32; 257];
        let mut y = vec![0.0f32; 257];
        (x[0], y[0]) = (1.0, 1.0);
        (x[256], y[256]) = (1e-9, 1.0);
        assert_eq!(pair_product(&x, &y), 1.0 + f64::from(1e-9f32));
        let in_one_chain = x.iter().zip(&y).fold(0.0f32, |c, (a, b)| a.mul_add(*b, c));
        assert_eq!(in_one_chain, 1.0);
    }

    #[test]
    fn eight_at_once_equal_one_at_a_time() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for dim in [1, 100, 256, 513] {
            let x = random_rows(&mut rng, 1, dim);
            let ys = random_rows(&mut rng, 8, dim);
            let rows: Vec<&[f32]> = ys.chunks(dim).collect();
            let ys: [&[f32]; 8] = rows.clone().try_into().unwrap();
            let (got, portable) = (pair_products8(&x, ys), chains8(&x, ys));
            for ((g, p), y) in got.iter().zip(portable).zip(rows) {
                assert_eq!(g.to_bits(), pair_product(&x, y).to_bits());
                assert_eq!(g.to_bits(), p.to_bits());
            }
        }
    }
}
