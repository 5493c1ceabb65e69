//! Integer tile products for the screening: rows quantised to 8 or 16 bits with a scale of
//! their own, multiplied exactly in 32-bit integers (AVX-512 VNNI, AVX-VNNI or AVX2,
//! detected at run time, or portable Rust; all give the same integers).
//!
//! **Quantisation.** A row `a` (double precision, scaled for the metric) is stored as
//! integers `q_i = round(a_i / s)` with `|q_i| ≤ Q` (127 for 8 bits, 32767 for 16) and the
//! scale
//!
//! ```text
//! s = max( max_i |a_i| / Q ,  ‖a‖ / L ),   L = 46340 − √D / 2 − 1
//! ```
//!
//! (zero for an all-zero row). The row the kernel multiplies is `ã = s q`; its residual
//! `‖a − ã‖` and norm `‖ã‖` are measured from the same `q` and `s`
//! (`distances::tiles::row_bounds`), so the bound of [`crate::distances::screening`] holds for it.
//!
//! **Exactness.** Each kernel computes `Σ_i q_a,i q_b,i` modulo 2^32: every partial product
//! and pairwise sum it forms before the 32-bit additions is exact (`vpmaddwd` of values of
//! at most 32767, `vpmaddubsw` of at most 127 by at most 127, `vpdpbusd`/`vpdpwssd`), and
//! 32-bit additions wrap. The true sum is below 2^31 in magnitude: by Cauchy–Schwarz
//! `|Σ q_a q_b| ≤ ‖q_a‖ ‖q_b‖`, and `‖q‖ ≤ ‖a / s‖ + ‖q − a / s‖ ≤ L + √D / 2 < 46340`
//! (each value rounds by at most 1/2, and clamping to `Q` only shrinks it, as
//! `|a_i / s| ≤ Q`), so `‖q_a‖ ‖q_b‖ < 46340² < 2^31`. The 32-bit result is therefore the
//! exact integer, for any `D`, and the screened product `s_a s_b Σ q_a q_b`, two roundings
//! in double precision, errs only by the quantisation of the rows.
//!
//! **Layouts.** Four bytes of a row form one step (four 8-bit or two 16-bit values). The
//! left side is row-major, [`MR`] rows padded, each row `steps` dwords. The right side is
//! packed in panels of 16 rows, step-major: dword `16 s + n` of a panel holds step `s` of
//! its row `n`, so one 64-byte load gives one step of 16 columns. The 8-bit VNNI kernel
//! multiplies unsigned bytes by signed ones: its right side is stored as `q + 128`, and
//! `128 Σ_i q_a,i` of every left row is subtracted at the end.

use std::sync::OnceLock;

/// Rows of the left side per micro-kernel call.
pub const MR: usize = 8;
/// Columns (right-side rows) per micro-kernel call: two panels of 16.
pub const NR: usize = 32;
/// Rows per panel of the right side.
const PANEL: usize = 16;

/// The bits of the quantised values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Bits {
    /// 8-bit values, `|q| ≤ 127`.
    Eight,
    /// 16-bit values, `|q| ≤ 32767`.
    Sixteen,
}

impl Bits {
    /// The largest magnitude of a quantised value.
    pub fn max_value(self) -> i32 {
        match self {
            Bits::Eight => 127,
            Bits::Sixteen => 32767,
        }
    }

    /// Values per 4-byte step.
    pub fn per_step(self) -> usize {
        match self {
            Bits::Eight => 4,
            Bits::Sixteen => 2,
        }
    }

    /// Steps per row of `dim` values.
    pub fn steps(self, dim: usize) -> usize {
        dim.div_ceil(self.per_step()).max(1)
    }
}

/// The instructions an integer kernel runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Isa {
    /// Plain Rust (any CPU).
    Portable,
    /// AVX2: `vpmaddwd`, and `vpsignb` + `vpmaddubsw` + `vpmaddwd` for 8 bits.
    Avx2,
    /// AVX-VNNI (256 bits): `vpdpwssd`, `vpdpbusd`.
    AvxVnni,
    /// AVX-512 VNNI (512 bits): `vpdpwssd`, `vpdpbusd`.
    Avx512Vnni,
}

impl Isa {
    /// The name in kernel names (`int8-avx2`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::AvxVnni => "avx-vnni",
            Isa::Avx512Vnni => "avx512-vnni",
        }
    }

    /// Whether this CPU runs these instructions.
    pub fn supported(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            use std::is_x86_feature_detected as has;
            match self {
                Isa::Portable => true,
                Isa::Avx2 => has!("avx2"),
                Isa::AvxVnni => has!("avx2") && has!("avxvnni"),
                Isa::Avx512Vnni => has!("avx512f") && has!("avx512bw") && has!("avx512vnni"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self == Isa::Portable
        }
    }

    /// The best instructions this CPU has, at most `SUBMERGE_INT_ISA` (`portable`, `avx2`,
    /// `avx-vnni`, `avx512-vnni`) when that is set: detected once per process.
    pub fn detected() -> Isa {
        static ISA: OnceLock<Isa> = OnceLock::new();
        *ISA.get_or_init(|| {
            let cap = std::env::var("SUBMERGE_INT_ISA").ok();
            let all = [Isa::Avx512Vnni, Isa::AvxVnni, Isa::Avx2, Isa::Portable];
            all.into_iter()
                .find(|&isa| isa.supported() && cap_allows(cap.as_deref(), isa))
                .unwrap_or(Isa::Portable)
        })
    }
}

/// Whether `SUBMERGE_INT_ISA=cap` allows `isa` (no cap: all; an unknown name: portable only).
fn cap_allows(cap: Option<&str>, isa: Isa) -> bool {
    let rank = |name: &str| {
        [Isa::Portable, Isa::Avx2, Isa::AvxVnni, Isa::Avx512Vnni]
            .into_iter()
            .find(|i| i.name() == name)
    };
    match cap.filter(|c| !c.is_empty()) {
        None => true,
        Some(c) => rank(c).is_some_and(|limit| isa <= limit) || isa == Isa::Portable,
    }
}

/// The scale `s` of a row (see the module documentation): `max |a_i| / Q` or `‖a‖ / L`,
/// whichever is larger; 0 for an all-zero row. (The norm, summed in 8 lanes, serves only
/// this choice: the margin of 1 in `L` covers its rounding.)
pub fn scale_of(row: &[f64], bits: Bits) -> f64 {
    let (mut max, mut sum) = ([0.0f64; 8], [0.0f64; 8]);
    let chunks = row.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..8 {
            let a = c[k].abs();
            max[k] = if a > max[k] { a } else { max[k] };
            sum[k] += c[k] * c[k];
        }
    }
    for (k, &x) in rest.iter().enumerate() {
        max[k] = if x.abs() > max[k] { x.abs() } else { max[k] };
        sum[k] += x * x;
    }
    let max = max.iter().fold(0.0f64, |m, &x| m.max(x));
    if max == 0.0 {
        return 0.0;
    }
    let norm = sum.iter().sum::<f64>().sqrt();
    let limit = 46340.0 - (row.len() as f64).sqrt() / 2.0 - 1.0;
    (max / f64::from(bits.max_value())).max(norm / limit)
}

/// Quantises `row` into `q` (one integer per value) and returns its scale: the only
/// rounding of the integer screening, used both for the tiles and for the rows' bounds.
pub fn quantise(row: &[f64], bits: Bits, q: &mut [i32]) -> f64 {
    let s = scale_of(row, bits);
    let limit = bits.max_value();
    let inv = if s > 0.0 { 1.0 / s } else { 0.0 };
    for (d, &x) in q.iter_mut().zip(row) {
        *d = round_to_even(x * inv).clamp(-limit, limit);
    }
    s
}

/// `y` rounded to the nearest integer, ties to even, for `|y| < 2^31`: `y + 1.5 × 2^52`
/// lies in `[2^52, 2^53)`, where IEEE addition rounds to the nearest even integer, and the
/// low 32 bits of its significand are that integer in two's complement (what
/// `f64::round_ties_even` gives, without a call to the C library, and in vector lanes).
#[inline]
fn round_to_even(y: f64) -> i32 {
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    (y + SHIFT).to_bits() as u32 as i32
}

/// Rows quantised for the integer kernels, as one side of a product (see the module
/// documentation): the dwords, each row's scale and, for 8-bit rows, `128 Σ q`.
#[derive(Debug, Default, Clone)]
pub struct IntRows {
    dwords: Vec<u32>,
    /// The scale of each row.
    pub scales: Vec<f64>,
    sums: Vec<i32>,
    steps: usize,
    /// One quantised row (scratch).
    q: Vec<i32>,
    /// One row's dwords (scratch).
    row: Vec<u32>,
    /// One row's values (scratch).
    values: Vec<f64>,
    /// What the rows were loaded for: bits, instructions, and whether as the right side.
    layout: Option<(Bits, Isa, bool)>,
}

impl IntRows {
    /// Quantises `count` rows of `dim` values from `values` (row-major, f64) for `isa`:
    /// the right side of a product (`right`) packed in panels, the left one row-major.
    pub fn load(&mut self, values: &[f64], dim: usize, how: (Bits, Isa), right: bool) {
        let count = values.len().checked_div(dim).unwrap_or(0);
        let fill = |r: usize, row: &mut [f64]| row.copy_from_slice(&values[r * dim..(r + 1) * dim]);
        self.load_with(count, dim, how, right, fill);
    }

    /// [`IntRows::load`] of `count` rows that `fill(r, row)` writes one at a time.
    pub fn load_with(
        &mut self,
        count: usize,
        dim: usize,
        (bits, isa): (Bits, Isa),
        right: bool,
        mut fill: impl FnMut(usize, &mut [f64]),
    ) {
        let steps = bits.steps(dim);
        let block = if right { NR } else { MR };
        self.steps = steps;
        self.layout = Some((bits, isa, right));
        self.dwords.clear();
        self.dwords.resize(count.div_ceil(block) * block * steps, 0);
        self.scales.clear();
        self.sums.clear();
        self.q.resize(dim, 0);
        self.values.resize(dim, 0.0);
        self.row.resize(steps, 0);
        let unsigned = right && offset_right(bits, isa);
        for r in 0..count.div_ceil(block) * block {
            self.row.fill(if unsigned { 0x8080_8080 } else { 0 });
            if r < count {
                fill(r, &mut self.values);
                let s = quantise(&self.values, bits, &mut self.q);
                self.scales.push(s);
                if bits == Bits::Eight {
                    // (modulo 2^32, as the products: `128 Σ q` exceeds 32 bits from about
                    // 132,000 dimensions)
                    let sum = self.q.iter().fold(0i32, |s, &x| s.wrapping_add(x));
                    self.sums.push(sum.wrapping_mul(128));
                }
                pack_row(&self.q, bits, unsigned, &mut self.row);
            }
            if right {
                let panel = &mut self.dwords[(r / PANEL) * PANEL * steps..];
                for (s, &w) in self.row.iter().enumerate() {
                    panel[s * PANEL + r % PANEL] = w;
                }
            } else {
                self.dwords[r * steps..(r + 1) * steps].copy_from_slice(&self.row);
            }
        }
    }
}

/// Whether the right side is stored as `q + 128` (the unsigned bytes of `vpdpbusd`: 8 bits
/// on the VNNI kernels), with `128 Σ q_a` of each left row subtracted from the products.
fn offset_right(bits: Bits, isa: Isa) -> bool {
    bits == Bits::Eight && isa >= Isa::AvxVnni
}

/// Writes the integers `q` as the dwords of one row (4 values of 8 bits or 2 of 16 per
/// dword, little-endian, the padding zero; 8-bit values as `q + 128` when `unsigned`).
fn pack_row(q: &[i32], bits: Bits, unsigned: bool, row: &mut [u32]) {
    let per = bits.per_step();
    let mut last = [0i32; 4];
    let tail = q.len() % per;
    last[..tail].copy_from_slice(&q[q.len() - tail..]);
    let full = q.chunks_exact(per);
    let words = row.iter_mut();
    match bits {
        Bits::Eight => {
            let flip = if unsigned { 0x8080_8080 } else { 0 };
            let word = |c: &[i32]| {
                u32::from_le_bytes([c[0] as u8, c[1] as u8, c[2] as u8, c[3] as u8]) ^ flip
            };
            for (w, c) in words.zip(full.chain((tail > 0).then_some(&last[..]))) {
                *w = word(c);
            }
        }
        Bits::Sixteen => {
            let word = |c: &[i32]| u32::from(c[0] as u16) | (u32::from(c[1] as u16) << 16);
            for (w, c) in words.zip(full.chain((tail > 0).then_some(&last[..]))) {
                *w = word(c);
            }
        }
    }
}

/// `out = Q_A Q_B^T` (row-major `ma x mb`, exact integers) of the first `ma` rows of `a`
/// (left) and the `mb` rows of `b` (right), loaded with the same `bits` and `isa`.
///
/// # Panics
/// Where the sides' shapes disagree, or `isa` is not [`Isa::supported`].
pub fn products(
    (bits, isa): (Bits, Isa),
    a: &IntRows,
    b: &IntRows,
    (ma, mb): (usize, usize),
    out: &mut Vec<i32>,
) {
    let steps = a.steps;
    let (left, right) = (Some((bits, isa, false)), Some((bits, isa, true)));
    assert!(
        a.layout == left && b.layout == right,
        "sides loaded for these products"
    );
    assert!(
        steps == b.steps && steps > 0,
        "integer rows of one dimension"
    );
    assert!(
        ma <= a.scales.len() && mb <= b.scales.len(),
        "integer rows loaded"
    );
    assert!(isa.supported(), "{} is not supported here", isa.name());
    out.clear();
    out.resize(ma * mb, 0);
    let mut block = [0i32; MR * NR];
    for k0 in (0..steps).step_by(KC) {
        let kc = KC.min(steps - k0);
        for r0 in (0..ma).step_by(MR) {
            for c0 in (0..mb).step_by(NR) {
                let left = &a.dwords[r0 * steps + k0..];
                let right = &b.dwords[c0 * steps + k0 * PANEL..];
                micro((bits, isa), (left, right), (steps, kc), &mut block);
                let cols = NR.min(mb - c0);
                for m in 0..MR.min(ma - r0) {
                    let dst = &mut out[(r0 + m) * mb + c0..(r0 + m) * mb + c0 + cols];
                    for (d, &x) in dst.iter_mut().zip(&block[m * NR..]) {
                        *d = d.wrapping_add(x);
                    }
                }
            }
        }
    }
    if offset_right(bits, isa) && mb > 0 {
        for (row, &sum) in out.chunks_exact_mut(mb).zip(&a.sums) {
            row.iter_mut().for_each(|x| *x = x.wrapping_sub(sum));
        }
    }
}

/// Steps per block of the products: the right side's block (`NR` rows of `KC` steps, 32
/// KB) stays in the first-level cache, the whole tile's (256 rows, 256 KB) in the second.
const KC: usize = 256;

/// One `MR x NR` block over `kc` steps by the kernel of `isa`: `left` from row 0 of `MR`
/// rows `steps` dwords apart, `right` from step 0 of two panels `PANEL * steps` apart.
fn micro(
    (bits, isa): (Bits, Isa),
    (left, right): (&[u32], &[u32]),
    (steps, kc): (usize, usize),
    block: &mut [i32; MR * NR],
) {
    assert!(kc <= steps && kc > 0, "a block of steps");
    assert!(left.len() >= (MR - 1) * steps + kc, "left rows");
    assert!(right.len() >= PANEL * (steps + kc), "right panels");
    assert!(isa.supported(), "{} is not supported here", isa.name());
    match isa {
        Isa::Portable => portable(bits, isa, (left, right), (steps, kc), block),
        #[cfg(target_arch = "x86_64")]
        _ => {
            // SAFETY: the CPU supports `isa` (asserted above), and the asserts above keep
            // every dword the kernels read inside the slices.
            unsafe { x86::micro((bits, isa), (left, right), (steps, kc), block) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("only the portable kernel outside x86-64"),
    }
}

/// The portable kernel: what every other one computes (for 8-bit rows loaded for a VNNI
/// kernel, the right side's bytes are `q + 128`, as `vpdpbusd` reads them).
fn portable(
    bits: Bits,
    isa: Isa,
    (left, right): (&[u32], &[u32]),
    (steps, kc): (usize, usize),
    block: &mut [i32],
) {
    let unsigned = offset_right(bits, isa);
    let step = |x: u32, y: u32| -> i32 {
        match bits {
            Bits::Eight => (0..4).fold(0i32, |acc, k| {
                let a = i32::from((x >> (8 * k)) as u8 as i8);
                let b = if unsigned {
                    i32::from((y >> (8 * k)) as u8)
                } else {
                    i32::from((y >> (8 * k)) as u8 as i8)
                };
                acc.wrapping_add(a * b)
            }),
            Bits::Sixteen => (0..2).fold(0i32, |acc, k| {
                let a = i32::from((x >> (16 * k)) as u16 as i16);
                let b = i32::from((y >> (16 * k)) as u16 as i16);
                acc.wrapping_add(a * b)
            }),
        }
    };
    for m in 0..MR {
        for n in 0..NR {
            let (panel, lane) = (n / PANEL, n % PANEL);
            let col = &right[panel * PANEL * steps..];
            block[m * NR + n] = (0..kc).fold(0i32, |acc, s| {
                acc.wrapping_add(step(left[m * steps + s], col[s * PANEL + lane]))
            });
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Bits, Isa, MR, NR, PANEL};
    use std::arch::x86_64::*;

    /// One block by the kernel of `isa`.
    ///
    /// # Safety
    /// The CPU supports `isa`; `left` holds at least `(MR - 1) * steps + kc` dwords (`MR`
    /// rows `steps` apart, `kc` steps read of each), `right` at least `PANEL * (steps +
    /// kc)` (two panels `PANEL * steps` apart, `kc` steps of `PANEL` dwords read of each).
    pub(super) unsafe fn micro(
        (bits, isa): (Bits, Isa),
        (left, right): (&[u32], &[u32]),
        (steps, kc): (usize, usize),
        block: &mut [i32; MR * NR],
    ) {
        let (a, b, c) = (left.as_ptr(), right.as_ptr(), block.as_mut_ptr());
        let ks = (steps, kc);
        // SAFETY: the caller guarantees the instructions and the lengths.
        unsafe {
            match (isa, bits) {
                (Isa::Avx512Vnni, Bits::Eight) => avx512::<true>(a, b, ks, c),
                (Isa::Avx512Vnni, Bits::Sixteen) => avx512::<false>(a, b, ks, c),
                (Isa::AvxVnni, Bits::Eight) => vnni256::<1>(a, b, ks, c),
                (Isa::AvxVnni, Bits::Sixteen) => vnni256::<2>(a, b, ks, c),
                (Isa::Avx2, Bits::Eight) => avx2::<3>(a, b, ks, c),
                (Isa::Avx2, Bits::Sixteen) => avx2::<4>(a, b, ks, c),
                (Isa::Portable, _) => unreachable!("the portable kernel is not x86"),
            }
        }
    }

    /// AVX-512 VNNI: 8 rows x 2 vectors of 16 columns in 16 accumulators; `vpdpbusd` (8
    /// bits: right side unsigned) or `vpdpwssd` (16 bits) per step.
    #[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
    unsafe fn avx512<const EIGHT: bool>(
        a: *const u32,
        b: *const u32,
        (steps, kc): (usize, usize),
        c: *mut i32,
    ) {
        // SAFETY: `micro`'s contract: every pointer offset below stays inside its slice.
        unsafe {
            let mut acc = [[_mm512_setzero_si512(); 2]; MR];
            let b1 = b.add(PANEL * steps);
            for s in 0..kc {
                let x0 = _mm512_loadu_si512(b.add(s * PANEL).cast());
                let x1 = _mm512_loadu_si512(b1.add(s * PANEL).cast());
                for (m, row) in acc.iter_mut().enumerate() {
                    let y = _mm512_set1_epi32(*a.add(m * steps + s) as i32);
                    if EIGHT {
                        row[0] = _mm512_dpbusd_epi32(row[0], x0, y);
                        row[1] = _mm512_dpbusd_epi32(row[1], x1, y);
                    } else {
                        row[0] = _mm512_dpwssd_epi32(row[0], x0, y);
                        row[1] = _mm512_dpwssd_epi32(row[1], x1, y);
                    }
                }
            }
            for (m, row) in acc.iter().enumerate() {
                _mm512_storeu_si512(c.add(m * NR).cast(), row[0]);
                _mm512_storeu_si512(c.add(m * NR + PANEL).cast(), row[1]);
            }
        }
    }

    /// The 256-bit kernels with AVX-VNNI (`OP` 1: `vpdpbusd`, 2: `vpdpwssd`), in blocks of
    /// 4 rows x 16 columns ([`quarter`]).
    #[target_feature(enable = "avx2,avxvnni")]
    unsafe fn vnni256<const OP: u8>(a: *const u32, b: *const u32, ks: (usize, usize), c: *mut i32) {
        // SAFETY: as `avx512`.
        unsafe { quarters::<OP>(a, b, ks, c) }
    }

    /// The AVX2 kernels (`OP` 3: 8 bits by `vpsignb`, `vpmaddubsw` of `|b|` and `vpmaddwd`
    /// by ones; 4: 16 bits by `vpmaddwd`), in blocks of 4 rows x 16 columns.
    #[target_feature(enable = "avx2")]
    unsafe fn avx2<const OP: u8>(a: *const u32, b: *const u32, ks: (usize, usize), c: *mut i32) {
        // SAFETY: as `avx512`.
        unsafe { quarters::<OP>(a, b, ks, c) }
    }

    /// The four blocks of 4 rows x 16 columns of an `MR x NR` block.
    #[inline(always)]
    unsafe fn quarters<const OP: u8>(
        a: *const u32,
        b: *const u32,
        ks: (usize, usize),
        c: *mut i32,
    ) {
        // SAFETY: as `avx512`: rows `4 h .. 4 h + 4` of the left side, panel `p` of the
        // right one, into columns `16 p ..` of the block.
        unsafe {
            for h in 0..2 {
                for p in 0..2 {
                    let (a, b) = (a.add(h * 4 * ks.0), b.add(p * PANEL * ks.0));
                    quarter::<OP>(a, b, ks, c.add(h * 4 * NR + p * PANEL));
                }
            }
        }
    }

    /// 4 rows x one panel of 16 columns (two vectors of 8) in 8 accumulators.
    #[inline(always)]
    unsafe fn quarter<const OP: u8>(a: *const u32, b: *const u32, ks: (usize, usize), c: *mut i32) {
        // SAFETY: as `avx512`; the AVX-VNNI instructions run only for OP 1 and 2, inlined
        // only into `vnni256`.
        unsafe {
            let ones = _mm256_set1_epi16(1);
            let mut acc = [[_mm256_setzero_si256(); 2]; 4];
            let (steps, kc) = ks;
            for s in 0..kc {
                let x = [
                    _mm256_loadu_si256(b.add(s * PANEL).cast()),
                    _mm256_loadu_si256(b.add(s * PANEL + 8).cast()),
                ];
                let ax = if OP == 3 {
                    [_mm256_abs_epi8(x[0]), _mm256_abs_epi8(x[1])]
                } else {
                    x
                };
                for (m, row) in acc.iter_mut().enumerate() {
                    let y = _mm256_set1_epi32(*a.add(m * steps + s) as i32);
                    for j in 0..2 {
                        row[j] = match OP {
                            1 => _mm256_dpbusd_avx_epi32(row[j], x[j], y),
                            2 => _mm256_dpwssd_avx_epi32(row[j], x[j], y),
                            3 => {
                                let t = _mm256_sign_epi8(y, x[j]);
                                let p = _mm256_maddubs_epi16(ax[j], t);
                                _mm256_add_epi32(row[j], _mm256_madd_epi16(p, ones))
                            }
                            _ => _mm256_add_epi32(row[j], _mm256_madd_epi16(x[j], y)),
                        };
                    }
                }
            }
            for (m, row) in acc.iter().enumerate() {
                for (j, v) in row.iter().enumerate() {
                    _mm256_storeu_si256(c.add(m * NR + 8 * j).cast(), *v);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Every kernel this CPU runs gives the exact integer products, on shapes that cross
    /// every block edge, with values at the extremes of their range.
    #[test]
    fn every_kernel_gives_the_exact_integers() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let isas = [Isa::Portable, Isa::Avx2, Isa::AvxVnni, Isa::Avx512Vnni];
        for &(ma, mb, dim) in &[
            (1, 1, 1),
            (9, 33, 5),
            (17, 40, 130),
            (8, 64, 1023),
            (3, 35, 2100),
            (1, 2, 140_000),
        ] {
            let rows: Vec<f64> = (0..(ma + mb) * dim)
                .map(|_| rng.gen_range(-1.0..1.0) * if rng.gen_bool(0.1) { 1.0 } else { 0.01 })
                .collect();
            let (left, right) = rows.split_at(ma * dim);
            for bits in [Bits::Eight, Bits::Sixteen] {
                let quantised = |v: &[f64]| -> Vec<Vec<i32>> {
                    v.chunks_exact(dim)
                        .map(|r| {
                            let mut q = vec![0; dim];
                            quantise(r, bits, &mut q);
                            q
                        })
                        .collect()
                };
                let (qa, qb) = (quantised(left), quantised(right));
                for isa in isas {
                    if !isa.supported() {
                        eprintln!(
                            "note: the {} kernel is not run: this CPU lacks it",
                            isa.name()
                        );
                        continue;
                    }
                    let (mut a, mut b, mut out) =
                        (IntRows::default(), IntRows::default(), Vec::new());
                    a.load(left, dim, (bits, isa), false);
                    b.load(right, dim, (bits, isa), true);
                    products((bits, isa), &a, &b, (ma, mb), &mut out);
                    for r in 0..ma {
                        for c in 0..mb {
                            let exact: i64 = qa[r]
                                .iter()
                                .zip(&qb[c])
                                .map(|(&x, &y)| i64::from(x) * i64::from(y))
                                .sum();
                            assert_eq!(
                                i64::from(out[r * mb + c]),
                                exact,
                                "{} {bits:?} {ma}x{mb}x{dim} ({r},{c})",
                                isa.name()
                            );
                        }
                    }
                }
            }
        }
    }

    /// The scale keeps `‖q‖` below 46340, so that the product of two rows fits 32 bits:
    /// the widest case, all values equal, at the largest magnitudes.
    #[test]
    fn the_norm_of_the_integers_stays_below_the_limit_of_32_bits() {
        for dim in [1usize, 2, 4096, 100_000, 140_000] {
            for bits in [Bits::Eight, Bits::Sixteen] {
                let row = vec![-3.5; dim];
                let mut q = vec![0; dim];
                quantise(&row, bits, &mut q);
                let n2: i64 = q.iter().map(|&x| i64::from(x) * i64::from(x)).sum();
                assert!(n2 < 46340 * 46340, "{bits:?} {dim}: {n2}");
                assert!(q.iter().all(|&x| x.abs() <= bits.max_value()));
                // The product of the row with itself is exact, also where `128 Σ q` of
                // the 8-bit VNNI kernels wraps (from 132,000 dimensions).
                let isa = Isa::detected();
                let (mut a, mut b, mut out) = (IntRows::default(), IntRows::default(), Vec::new());
                a.load(&row, dim, (bits, isa), false);
                b.load(&row, dim, (bits, isa), true);
                products((bits, isa), &a, &b, (1, 1), &mut out);
                assert_eq!(i64::from(out[0]), n2, "{bits:?} {dim} {}", isa.name());
            }
        }
        let mut q = vec![0; 3];
        assert_eq!(quantise(&[0.0, 0.0, 0.0], Bits::Eight, &mut q), 0.0);
        assert_eq!(q, vec![0, 0, 0]);
        // The largest value maps to 127 where the norm does not bind.
        assert_eq!(
            quantise(&[1.0, -0.5, 0.25], Bits::Eight, &mut q),
            1.0 / 127.0
        );
        assert_eq!(q, vec![127, -64, 32]);
    }

    #[test]
    fn rounding_is_to_nearest_even_as_the_standard_library_rounds() {
        let ties = [
            0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 126.5, -32766.5, 0.0, -0.0, 3.49999,
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let random = (0..10_000).map(|_| rng.gen_range(-40_000.0..40_000.0));
        for y in ties.into_iter().chain(random) {
            assert_eq!(round_to_even(y), y.round_ties_even() as i32, "{y}");
        }
    }

    #[test]
    fn the_cap_of_the_instructions_is_honoured() {
        assert!(cap_allows(None, Isa::Avx512Vnni));
        assert!(cap_allows(Some("avx2"), Isa::Avx2));
        assert!(!cap_allows(Some("avx2"), Isa::AvxVnni));
        assert!(cap_allows(Some("portable"), Isa::Portable));
        assert!(!cap_allows(Some("portable"), Isa::Avx2));
        assert!(!cap_allows(Some("sse"), Isa::Avx2));
        assert!(cap_allows(Some("sse"), Isa::Portable));
    }
}
