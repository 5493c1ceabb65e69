//! bf16 tile products on Intel AMX (Advanced Matrix Extensions), in stable Rust.
//!
//! The AMX intrinsics are unstable, so the kernel is inline assembly: one `asm!` block per
//! micro-kernel (there is no tile register class, so tiles never live across blocks). A
//! micro-kernel multiplies 32 rows of A by 32 rows of B (2 x 2 tiles of 16 x 16 f32 in
//! `tmm0`..`tmm3`), 32 dimensions per step (`tmm4`, `tmm5` for A, `tmm6`, `tmm7` for B in
//! the pair-interleaved layout of [`super::bf16::pack_pairs`]), and stores the tiles into a
//! 32 x 32 scratch block.
//!
//! AMX runs only where three things hold, checked once per process ([`available`]):
//! - the CPU has it: CPUID leaf 7, EDX bits 22 (AMX-BF16) and 24 (AMX-TILE);
//! - the OS saves the tile state: XCR0 bits 17 and 18 (`xgetbv`, with OSXSAVE);
//! - Linux grants this process the tile data: `arch_prctl(ARCH_REQ_XCOMP_PERM,
//!   XFEATURE_XTILEDATA)`, checked with `ARCH_GET_XCOMP_PERM`. Without it the first tile
//!   instruction is SIGILL.
//!
//! Then a self-test compares the kernel with the exact products of the same bf16 values on
//! random tiles that cross every tile edge; a kernel that fails it is not used (`auto`
//! runs f32). `SUBMERGE_NO_AMX=1` turns AMX off. Each call of [`products`] loads the tile
//! configuration (palette 1, 16 rows of 64 bytes, in every worker thread) and releases the
//! tiles at its end.

use std::sync::OnceLock;

use super::bf16::{K_STEP, MN_STEP, padded_rows};
use super::float::BLOCK;
use super::{U32, U64};

/// Whether the AMX bf16 kernel runs on this machine (see the module documentation).
pub fn available() -> bool {
    status().is_ok()
}

/// Why the AMX kernel does not run on this machine.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Unavailable {
    /// `SUBMERGE_NO_AMX` is set.
    #[error("AMX turned off by SUBMERGE_NO_AMX")]
    TurnedOff,
    /// Not an x86-64 Linux build.
    #[error("AMX is used on x86-64 Linux only")]
    Platform,
    /// CPUID reports no AMX-BF16 (or no AMX tiles).
    #[error("this CPU has no AMX-BF16")]
    Cpu,
    /// CPUID reports no OSXSAVE.
    #[error("the OS has not enabled XSAVE")]
    Xsave,
    /// XCR0 lacks the tile state components.
    #[error("the OS does not save the AMX tile state (XCR0)")]
    TileState,
    /// `arch_prctl(ARCH_REQ_XCOMP_PERM)` failed.
    #[error("Linux refused this process the AMX tile state (arch_prctl)")]
    Refused,
    /// `arch_prctl(ARCH_GET_XCOMP_PERM)` does not list the tile data.
    #[error("Linux did not grant the AMX tile state (arch_prctl)")]
    NotGranted,
    /// The kernel's products left the accumulation bound on a test shape.
    #[error(
        "the AMX kernel failed its self-test ({} x {} x {}, entry {},{}: {got} against {exact})",
        shape.0, shape.1, shape.2, entry.0, entry.1
    )]
    SelfTest {
        /// Rows of A, rows of B, dimensions.
        shape: Shape,
        /// The entry (row of A, row of B).
        entry: (usize, usize),
        /// The kernel's value.
        got: f64,
        /// The exact product.
        exact: f64,
    },
}

/// Why AMX does or does not run here: `Ok` with the kernel's name, or `Err` with the reason
/// (for `--timings`, `submerge bench` and the notes of tests that skip).
pub fn status() -> &'static Result<&'static str, Unavailable> {
    static STATUS: OnceLock<Result<&'static str, Unavailable>> = OnceLock::new();
    STATUS.get_or_init(|| {
        if std::env::var_os("SUBMERGE_NO_AMX").is_some_and(|v| !v.is_empty() && v != "0") {
            return Err(Unavailable::TurnedOff);
        }
        detect()?;
        self_test()?;
        Ok("bf16-amx")
    })
}

/// γ of one product of `dim` dimensions on AMX, which sums all of them in f32 and its
/// blocks of `float::BLOCK` in f64 (the bound of `crate::distances::screening`).
pub fn gamma(dim: usize) -> f64 {
    super::gamma(dim, U32) + super::gamma(dim.div_ceil(BLOCK) + 1, U64)
}

/// `out = A B^T` (row-major `ma x mb`, f32) with AMX: `a` holds [`super::bf16::padded_rows`]
/// rows of `kp` bf16 values (`kp` a multiple of 32), `b` the same for B, packed by
/// [`super::bf16::pack_pairs`].
///
/// # Panics
/// Where AMX is not [`available`], or the buffers are shorter than their shapes.
pub fn products(a: &[u16], b: &[u16], ma: usize, mb: usize, kp: usize, out: &mut Vec<f32>) {
    assert!(available(), "AMX is not available: {:?}", status());
    // SAFETY: AMX is available (checked above); `products_unchecked` checks the shapes.
    unsafe { products_unchecked(a, b, ma, mb, kp, out) }
}

/// [`products`] without the check that AMX is available.
///
/// # Safety
/// The CPU must have AMX-BF16 and the OS must have granted this process the tile state.
#[cfg(target_arch = "x86_64")]
unsafe fn products_unchecked(
    a: &[u16],
    b: &[u16],
    ma: usize,
    mb: usize,
    kp: usize,
    out: &mut Vec<f32>,
) {
    let config = TileConfig::new();
    // SAFETY: the configuration is a valid palette-1 configuration (the caller guarantees
    // AMX); `products_with` hands `micro_kernel` 32 rows of `kp` values on both sides and
    // a block of 32 x 32.
    unsafe {
        std::arch::asm!("ldtilecfg [{}]", in(reg) config.0.as_ptr(), options(nostack));
        products_with(micro_kernel, a, b, (ma, mb, kp), out);
        std::arch::asm!("tilerelease", options(nostack));
    }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn products_unchecked(_: &[u16], _: &[u16], _: usize, _: usize, _: usize, _: &mut Vec<f32>) {
    unreachable!("AMX is x86-64 only");
}

/// A micro-kernel: 32 rows of A (`left`, rows of `kp` bf16) times 32 packed rows of B
/// (`right`, [`super::bf16::pack_pairs`]) into `block` (32 x 32 f32, row-major).
type MicroKernel = unsafe extern "C" fn(*const u16, *const u16, usize, *mut f32);

/// `out = A B^T` (see [`products`]) one 32 x 32 block at a time by `micro`.
///
/// # Safety
/// `micro` must be safe to call with 32 rows of `kp` values on each side (the buffers are
/// checked here).
unsafe fn products_with(
    micro: MicroKernel,
    a: &[u16],
    b: &[u16],
    (ma, mb, kp): (usize, usize, usize),
    out: &mut Vec<f32>,
) {
    let (pa, pb) = (padded_rows(ma), padded_rows(mb));
    assert!(kp.is_multiple_of(K_STEP) && kp > 0, "padded dimensions");
    let fits = |buf: &[u16], rows: usize| rows.checked_mul(kp).is_some_and(|n| buf.len() >= n);
    assert!(fits(a, pa) && fits(b, pb), "tile buffers");
    out.clear();
    out.resize(ma * mb, 0.0);
    let mut block = [0f32; MN_STEP * MN_STEP];
    for r0 in (0..pa).step_by(MN_STEP) {
        for c0 in (0..pb).step_by(MN_STEP) {
            // SAFETY: rows r0..r0 + 32 of A and c0..c0 + 32 of B lie inside the buffers
            // (asserted above); `block` holds 32 x 32 values.
            unsafe {
                let (left, right) = (a.as_ptr().add(r0 * kp), b.as_ptr().add(c0 * kp));
                micro(left, right, kp, block.as_mut_ptr());
            }
            scatter(&block, r0, c0, ma, mb, out);
        }
    }
}

/// Copies the rows and columns of a 32 x 32 block at `(r0, c0)` that lie inside the
/// `ma x mb` result.
fn scatter(block: &[f32], r0: usize, c0: usize, ma: usize, mb: usize, out: &mut [f32]) {
    let cols = MN_STEP.min(mb.saturating_sub(c0));
    for r in 0..MN_STEP.min(ma.saturating_sub(r0)) {
        let src = &block[r * MN_STEP..r * MN_STEP + cols];
        out[(r0 + r) * mb + c0..(r0 + r) * mb + c0 + cols].copy_from_slice(src);
    }
}

/// The AMX micro-kernel (see [`MicroKernel`]): four C tiles in `tmm0`..`tmm3`, A's two
/// tiles of 16 rows in `tmm4`, `tmm5`, B's two blocks of 16 rows in `tmm6`, `tmm7`, 32
/// dimensions per step. A leaf function of its own, so that its machine code can be run
/// in an emulator (`dev/amx-emulator/README.md`).
///
/// # Safety
/// Tiles configured by [`TileConfig`]; `left` and `right` address 32 rows of `kp` values
/// (`kp` a positive multiple of 32), `block` 32 x 32 values.
#[cfg(target_arch = "x86_64")]
#[inline(never)]
unsafe extern "C" fn micro_kernel(left: *const u16, right: *const u16, kp: usize, block: *mut f32) {
    // SAFETY: see the function's contract; tmm4/5 read A rows 0-15 and 16-31 at the
    // current 32 dimensions (rows `2 kp` bytes apart), tmm6/7 16 lines of 64 bytes of B's
    // two blocks (`16 kp` values apart); the stores write 4 tiles of 16 rows of 64 bytes
    // into the 4096 bytes of `block` (rows 128 bytes apart).
    unsafe {
        std::arch::asm!(
            "tilezero tmm0",
            "tilezero tmm1",
            "tilezero tmm2",
            "tilezero tmm3",
            "2:",
            "tileloadd tmm4, [{a0} + {sa}*1]",
            "tileloadd tmm5, [{a1} + {sa}*1]",
            "tileloadd tmm6, [{b0} + {sb}*1]",
            "tileloadd tmm7, [{b1} + {sb}*1]",
            "tdpbf16ps tmm0, tmm4, tmm6",
            "tdpbf16ps tmm1, tmm4, tmm7",
            "tdpbf16ps tmm2, tmm5, tmm6",
            "tdpbf16ps tmm3, tmm5, tmm7",
            "add {a0}, 64",
            "add {a1}, 64",
            "add {b0}, 1024",
            "add {b1}, 1024",
            "dec {k}",
            "jnz 2b",
            "tilestored [{c0} + {sc}*1], tmm0",
            "tilestored [{c1} + {sc}*1], tmm1",
            "tilestored [{c2} + {sc}*1], tmm2",
            "tilestored [{c3} + {sc}*1], tmm3",
            a0 = inout(reg) left => _,
            a1 = inout(reg) left.add(16 * kp) => _,
            b0 = inout(reg) right => _,
            b1 = inout(reg) right.add(16 * kp) => _,
            k = inout(reg) kp / K_STEP => _,
            sa = in(reg) kp * 2,
            sb = in(reg) 64usize,
            sc = in(reg) MN_STEP * 4,
            c0 = in(reg) block,
            c1 = in(reg) block.add(16),
            c2 = in(reg) block.add(16 * MN_STEP),
            c3 = in(reg) block.add(16 * MN_STEP + 16),
            options(nostack),
        );
    }
}

/// What [`micro_kernel`] computes, in Rust from the same layouts: the reference the AMX
/// kernel is checked against (in tests, and in the emulator).
///
/// # Safety
/// As [`MicroKernel`]: `left` and `right` address 32 rows of `kp` values, `block` 32 x 32.
#[cfg(test)]
unsafe extern "C" fn reference_micro_kernel(
    left: *const u16,
    right: *const u16,
    kp: usize,
    block: *mut f32,
) {
    use super::bf16::from_bf16;
    // SAFETY: the function's contract.
    let (a, b, c) = unsafe {
        (
            std::slice::from_raw_parts(left, 32 * kp),
            std::slice::from_raw_parts(right, 32 * kp),
            std::slice::from_raw_parts_mut(block, 1024),
        )
    };
    for m in 0..32 {
        for n in 0..32 {
            let (blk, col) = (n / 16, n % 16);
            let mut acc = 0f32;
            for l in 0..kp / 2 {
                for j in 0..2 {
                    let x = from_bf16(a[m * kp + 2 * l + j]);
                    let y = from_bf16(b[blk * 16 * kp + l * 32 + col * 2 + j]);
                    acc += x * y;
                }
            }
            c[m * 32 + n] = acc;
        }
    }
}

/// The 64-byte tile configuration: palette 1, tiles 0-7 of 16 rows of 64 bytes.
#[repr(C, align(64))]
struct TileConfig([u8; 64]);

impl TileConfig {
    fn new() -> Self {
        let mut c = [0u8; 64];
        c[0] = 1; // palette
        for t in 0..8 {
            c[16 + 2 * t] = 64; // bytes per row (u16, little-endian)
            c[48 + t] = 16; // rows
        }
        TileConfig(c)
    }
}

/// The CPU and OS checks of the module documentation.
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
fn detect() -> Result<(), Unavailable> {
    use std::arch::x86_64::__cpuid_count;
    let max_leaf = __cpuid_count(0, 0).eax;
    let leaf7 = if max_leaf >= 7 {
        __cpuid_count(7, 0).edx
    } else {
        0
    };
    if leaf7 & (1 << 22) == 0 || leaf7 & (1 << 24) == 0 {
        return Err(Unavailable::Cpu);
    }
    if __cpuid_count(1, 0).ecx & (1 << 27) == 0 {
        return Err(Unavailable::Xsave);
    }
    let xcr0 = xgetbv0();
    if xcr0 & (3 << 17) != 3 << 17 {
        return Err(Unavailable::TileState);
    }
    const ARCH_GET_XCOMP_PERM: u64 = 0x1022;
    const ARCH_REQ_XCOMP_PERM: u64 = 0x1023;
    const XFEATURE_XTILEDATA: u64 = 18;
    // SAFETY: arch_prctl with these codes reads its second argument as a number (REQ) or
    // writes one u64 through it (GET); `granted` lives across the call.
    let granted = unsafe {
        if arch_prctl(ARCH_REQ_XCOMP_PERM, XFEATURE_XTILEDATA) != 0 {
            return Err(Unavailable::Refused);
        }
        let mut mask = 0u64;
        let ok = arch_prctl(ARCH_GET_XCOMP_PERM, &mut mask as *mut u64 as u64) == 0;
        ok && mask & (1 << XFEATURE_XTILEDATA) != 0
    };
    match granted {
        true => Ok(()),
        false => Err(Unavailable::NotGranted),
    }
}

#[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
fn detect() -> Result<(), Unavailable> {
    Err(Unavailable::Platform)
}

/// XCR0, the state components the OS saves.
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
fn xgetbv0() -> u64 {
    let (lo, hi): (u32, u32);
    // SAFETY: called only after CPUID reported OSXSAVE, so `xgetbv` is enabled.
    unsafe {
        std::arch::asm!("xgetbv", in("ecx") 0u32, out("eax") lo, out("edx") hi,
            options(nomem, nostack, preserves_flags));
    }
    (u64::from(hi) << 32) | u64::from(lo)
}

/// The `arch_prctl` system call (158 on x86-64 Linux).
///
/// # Safety
/// `addr` must be what `code` expects (a number, or a pointer to a writable u64).
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
unsafe fn arch_prctl(code: u64, addr: u64) -> i64 {
    let ret: i64;
    // SAFETY: a system call; the kernel clobbers rcx and r11 only.
    unsafe {
        std::arch::asm!("syscall", inlateout("rax") 158i64 => ret, in("rdi") code,
            in("rsi") addr, lateout("rcx") _, lateout("r11") _, options(nostack));
    }
    ret
}

/// Compares the kernel with the exact products of its bf16 inputs on random shapes that
/// cross every tile edge (16, 32 rows; 32 dimensions).
fn self_test() -> Result<(), Unavailable> {
    // SAFETY: called from `status` after `detect` succeeded.
    check_products(|a, b, shape, out| unsafe {
        products_unchecked(a, b, shape.0, shape.1, shape.2, out)
    })
}

/// The shape of a padded product: rows of A, rows of B, padded dimensions.
pub type Shape = (usize, usize, usize);

/// Checks `run` (a product of padded bf16 rows, as [`products`]) against the exact
/// products of random bf16 values, within the accumulation bound the screening assumes
/// (γ_dim in f32: round to nearest).
fn check_products(
    mut run: impl FnMut(&[u16], &[u16], Shape, &mut Vec<f32>),
) -> Result<(), Unavailable> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
    for &(ma, mb, dim) in &[(1, 1, 1), (17, 33, 31), (48, 40, 80), (64, 70, 300)] {
        let mut random = |rows: usize| -> Vec<f32> {
            (0..rows * dim)
                .map(|_| super::bf16::round_bf16(rng.gen_range(-1.0..1.0)))
                .collect()
        };
        let (a, b) = (random(ma), random(mb));
        let got = padded_product(&a, &b, (ma, mb, dim), &mut run);
        for r in 0..ma {
            for c in 0..mb {
                let (x, y) = (&a[r * dim..(r + 1) * dim], &b[c * dim..(c + 1) * dim]);
                let exact: f64 = x
                    .iter()
                    .zip(y)
                    .map(|(&p, &q)| f64::from(p) * f64::from(q))
                    .sum();
                let abs: f64 = x.iter().zip(y).map(|(&p, &q)| f64::from(p * q).abs()).sum();
                let bound = gamma(dim) * abs + 1e-30;
                let g = f64::from(got[r * mb + c]);
                if (g - exact).abs() > bound {
                    return Err(Unavailable::SelfTest {
                        shape: (ma, mb, dim),
                        entry: (r, c),
                        got: g,
                        exact,
                    });
                }
            }
        }
    }
    Ok(())
}

/// The product by `run` of two f32 matrices of bf16 values (`ma x dim`, `mb x dim`), padded
/// and packed as the screening does it.
fn padded_product(
    a: &[f32],
    b: &[f32],
    (ma, mb, dim): Shape,
    run: &mut impl FnMut(&[u16], &[u16], Shape, &mut Vec<f32>),
) -> Vec<f32> {
    let kp = super::bf16::padded_dim(dim);
    let pad = |m: &[f32], rows: usize| -> Vec<u16> {
        let mut out = Vec::new();
        super::bf16::pad_rows(&m[..rows * dim], dim, &mut out);
        out
    };
    let (pa, rows_b) = (pad(a, ma), pad(b, mb));
    let mut pb = Vec::new();
    super::bf16::pack_pairs(&rows_b, kp, &mut pb);
    let mut out = Vec::new();
    run(&pa, &pb, (ma, mb, kp), &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tile_configuration_is_palette_one_with_16_rows_of_64_bytes() {
        let c = TileConfig::new();
        assert_eq!(c.0[0], 1);
        assert_eq!(
            &c.0[16..32],
            &[64, 0, 64, 0, 64, 0, 64, 0, 64, 0, 64, 0, 64, 0, 64, 0]
        );
        assert_eq!(&c.0[48..56], &[16; 8]);
        assert!(
            c.0[1..16]
                .iter()
                .chain(&c.0[32..48])
                .chain(&c.0[56..])
                .all(|&b| b == 0)
        );
    }

    /// The padding, packing and blocking around the micro-kernel, on any CPU: with the
    /// Rust reference in its place, the products pass the self-test.
    #[test]
    fn blocks_padding_and_packing_give_the_products() {
        let run = |a: &[u16], b: &[u16], shape: Shape, out: &mut Vec<f32>| {
            // SAFETY: the reference reads and writes only inside the buffers it is given.
            unsafe { products_with(reference_micro_kernel, a, b, shape, out) }
        };
        check_products(run).unwrap();
        // and a wrong packing is caught: B read as if unpacked
        let wrong = |a: &[u16], b: &[u16], shape: Shape, out: &mut Vec<f32>| {
            let mut unpacked = b.to_vec();
            unpacked.reverse();
            // SAFETY: as above.
            unsafe { products_with(reference_micro_kernel, a, &unpacked, shape, out) }
        };
        assert!(check_products(wrong).is_err());
    }

    #[test]
    fn amx_products_match_the_exact_products_or_skip() {
        match status() {
            Ok(_) => {
                // (the self-test ran, and passed, in `status`); exact sums of quarters:
                let a: Vec<f32> = (0..33 * 65).map(|v| ((v % 7) as f32 - 3.0) / 4.0).collect();
                let mut run = |a: &[u16], b: &[u16], s: Shape, out: &mut Vec<f32>| {
                    products(a, b, s.0, s.1, s.2, out)
                };
                let got = padded_product(&a, &a, (33, 33, 65), &mut run);
                for r in 0..33 {
                    let x = &a[r * 65..(r + 1) * 65];
                    let want: f32 = x.iter().map(|v| v * v).sum();
                    assert_eq!(got[r * 33 + r], want, "row {r}");
                }
            }
            Err(why) => eprintln!("note: the AMX kernel tests skip here: {why}"),
        }
    }
}
