//! bf16 values: the rounding of f32 to bf16 as Intel's conversions do it (to nearest, ties
//! to even, subnormals flushed to zero), and the layouts the AMX tiles read.
//!
//! A bf16 value is the upper half of an f32: 8 significant bits and the same exponent
//! range. Products of two of them are exact in f32 (unless they fall below its normal
//! range, where AMX flushes them to zero), so AMX and the emulated kernel (widened bf16
//! values, f32 products over blocks of 256 dimensions summed in f64) read the same values
//! and differ only in how they sum, which the bound of [`crate::distances::screening`] accounts for.

/// Dimensions per step of an AMX tile product (16 rows of 64 bytes of bf16).
pub const K_STEP: usize = 32;

/// Rows (and columns) per step of the AMX micro-kernel: 2 x 2 tiles of 16.
pub const MN_STEP: usize = 32;

/// `x` rounded to bf16 (nearest, ties to even), subnormals and their results flushed to
/// zero; the bits of the bf16 value.
pub fn to_bf16(x: f32) -> u16 {
    let bits = x.to_bits();
    if bits & 0x7f80_0000 == 0 {
        // zero or subnormal: flushed, sign kept
        return ((bits >> 16) & 0x8000) as u16;
    }
    let round = 0x7fff + ((bits >> 16) & 1);
    (bits.wrapping_add(round) >> 16) as u16
}

/// The f32 value of bf16 bits.
pub fn from_bf16(b: u16) -> f32 {
    f32::from_bits(u32::from(b) << 16)
}

/// `x` rounded to bf16 and widened back to f32.
pub fn round_bf16(x: f32) -> f32 {
    from_bf16(to_bf16(x))
}

/// Dimensions padded for the tiles: a multiple of [`K_STEP`].
pub fn padded_dim(dim: usize) -> usize {
    dim.div_ceil(K_STEP) * K_STEP
}

/// Rows padded for the micro-kernel: a multiple of [`MN_STEP`].
pub fn padded_rows(rows: usize) -> usize {
    rows.div_ceil(MN_STEP) * MN_STEP
}

/// Rounds the rows of `src` (`dim` values each, row-major) to bf16 into `out`: rows of
/// [`padded_dim`] values, [`padded_rows`] of them, the padding zero.
pub fn pad_rows(src: &[f32], dim: usize, out: &mut Vec<u16>) {
    let (dim, kp) = (dim.max(1), padded_dim(dim.max(1)));
    out.clear();
    out.resize(padded_rows(src.len() / dim) * kp, 0);
    for (row, dst) in src.chunks_exact(dim).zip(out.chunks_exact_mut(kp)) {
        for (d, &x) in dst.iter_mut().zip(row) {
            *d = to_bf16(x);
        }
    }
}

/// Packs `rows` bf16 rows of `kp` values (row-major, `kp` a multiple of [`K_STEP`], rows a
/// multiple of 16) into the layout the right-hand tile of `tdpbf16ps` reads for `A B^T`:
/// per block of 16 rows, `kp / 2` lines of 16 pairs, line `l` holding values `2l` and
/// `2l + 1` of each of the 16 rows.
pub fn pack_pairs(rows: &[u16], kp: usize, out: &mut Vec<u16>) {
    debug_assert!(kp.is_multiple_of(K_STEP) && rows.len().is_multiple_of(16 * kp));
    out.clear();
    out.resize(rows.len(), 0);
    for (block, src) in rows.chunks_exact(16 * kp).enumerate() {
        let dst = &mut out[block * 16 * kp..(block + 1) * 16 * kp];
        for n in 0..16 {
            let row = &src[n * kp..(n + 1) * kp];
            for (l, pair) in row.chunks_exact(2).enumerate() {
                let at = l * 32 + n * 2;
                dst[at] = pair[0];
                dst[at + 1] = pair[1];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn rounding_is_to_nearest_even_and_flushes_subnormals() {
        assert_eq!(round_bf16(1.0), 1.0);
        // 1 + 2^-8 lies halfway between 1 and 1 + 2^-7: ties to the even 1.
        assert_eq!(round_bf16(1.0 + 2f32.powi(-8)), 1.0);
        // 1 + 3 * 2^-8 lies halfway between 1 + 2^-7 and 1 + 2^-6: ties to 1 + 2^-6.
        assert_eq!(round_bf16(1.0 + 3.0 * 2f32.powi(-8)), 1.0 + 2f32.powi(-6));
        assert_eq!(
            round_bf16(1.0 + 2f32.powi(-8) + 2f32.powi(-20)),
            1.0 + 2f32.powi(-7)
        );
        assert_eq!(round_bf16(-0.1), f32::from_bits(0xbdcd_0000)); // -0.10009765625
        assert_eq!(round_bf16(1e-39), 0.0);
        assert_eq!(round_bf16(-1e-39).to_bits(), (-0.0f32).to_bits());
        assert_eq!(round_bf16(f32::MIN_POSITIVE), f32::MIN_POSITIVE);
        // Normal values agree with the `half` crate's conversion (also to nearest even).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..10_000 {
            let x: f32 = rng.gen_range(-4.0f32..4.0) * 10f32.powi(rng.gen_range(-30..30));
            assert_eq!(to_bf16(x), half::bf16::from_f32(x).to_bits(), "{x}");
            // within half a unit in the last of 8 significant bits
            assert!((round_bf16(x) - x).abs() <= x.abs() * 2f32.powi(-8), "{x}");
        }
    }

    #[test]
    fn pairs_are_packed_as_the_tiles_read_them() {
        let kp = 64;
        let rows: Vec<u16> = (0..32 * kp).map(|v| v as u16).collect();
        let mut packed = Vec::new();
        pack_pairs(&rows, kp, &mut packed);
        for r in 0..32 {
            for k in 0..kp {
                let (block, n) = (r / 16, r % 16);
                let at = block * 16 * kp + (k / 2) * 32 + n * 2 + k % 2;
                assert_eq!(packed[at], rows[r * kp + k]);
            }
        }
    }
}
