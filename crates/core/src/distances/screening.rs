//! The precision of the products that screen frame pairs, and the rigorous bound on their
//! error that makes the screening exact.
//!
//! A screening product is the dot product of two rows after rounding them to the
//! screening's precision (`ã`, `b̃`), computed in that precision. Against the dot product of
//! the double-precision rows (`a`, `b`: the descriptors, scaled for the metric),
//!
//! ```text
//! |a·b − fl(ã·b̃)| ≤ |(a − ã)·b| + |ã·(b − b̃)| + |ã·b̃ − fl(ã·b̃)|
//!                 ≤ ‖a − ã‖ ‖b‖ + ‖ã‖ ‖b − b̃‖ + γ_k ‖ã‖ ‖b̃‖
//! ```
//!
//! (Cauchy–Schwarz twice; γ_k = k u / (1 − k u) for sums of k products accumulated with
//! unit roundoff u, in any order). Each row's residual norm `‖a − ã‖` and rounded norm
//! `‖ã‖` are measured as it is loaded ([`RowBound`]), so the window of every frame pair is
//! its own bound, never a guess. bf16 rounds to 8 significant bits (residuals about 1e-3
//! of the norm), f32 to 24, f64 not at all.
//!
//! Integer screenings ([`crate::kernels::integer`]) round each row once, to 8 or 16 bits with a
//! scale of its own, and multiply the integers exactly: their bound has the residual terms
//! only (γ covers the two roundings of `s_a s_b Σ q_a q_b` in double precision).
//!
//! [`Screening`] is what the user asks for; [`Kernel`] is what runs: `auto` is bf16 on Intel
//! AMX where the CPU and the kernel allow it ([`crate::kernels::amx`]), else 16-bit integer products
//! where they are measured faster than f32 ones on this CPU ([`integer_pays`]), else single
//! precision.

use std::fmt;
use std::str::FromStr;
use std::sync::OnceLock;

use crate::kernels::amx;
use crate::kernels::float::BLOCK;
use crate::kernels::integer::{Bits, Isa};
use crate::kernels::{U32, U64, gamma};

/// The precision of the matrix products that screen the frame pairs. The result is the
/// same whatever the choice: every frame pair within its rounding bound of the best is
/// measured exactly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Screening {
    /// The fastest the CPU has: bf16 on Intel AMX, else 16-bit integers where they are
    /// measured faster than f32, else f32 (the default).
    #[default]
    Auto,
    /// bf16 products: on AMX tiles where the CPU has them, else emulated (as slow as f32,
    /// for tests and comparisons).
    Bf16,
    /// 8-bit integer products (AVX-512 VNNI, AVX-VNNI, AVX2 or portable); crowded submap
    /// pairs are screened again with 16-bit ones.
    Int8,
    /// 16-bit integer products (AVX-512 VNNI, AVX-VNNI, AVX2 or portable).
    Int16,
    /// Single-precision products.
    F32,
    /// Double-precision products.
    F64,
}

impl FromStr for Screening {
    type Err = crate::Error;
    fn from_str(s: &str) -> Result<Self, crate::Error> {
        match s {
            "auto" => Ok(Screening::Auto),
            "bf16" => Ok(Screening::Bf16),
            "int8" => Ok(Screening::Int8),
            "int16" => Ok(Screening::Int16),
            "f32" => Ok(Screening::F32),
            "f64" => Ok(Screening::F64),
            _ => Err(crate::Error::Value(format!(
                "unknown screening precision {s:?}: expected auto, bf16, int8, int16, f32 or f64"
            ))),
        }
    }
}

impl fmt::Display for Screening {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Screening::Auto => "auto",
            Screening::Bf16 => "bf16",
            Screening::Int8 => "int8",
            Screening::Int16 => "int16",
            Screening::F32 => "f32",
            Screening::F64 => "f64",
        })
    }
}

impl Screening {
    /// The kernel that runs for this choice on this machine (only `auto` and `bf16` look
    /// for AMX; the integer kernels run the best instructions the CPU has).
    pub fn kernel(self) -> Kernel {
        match self {
            Screening::Auto if amx::available() => Kernel::Bf16Amx,
            Screening::Auto if integer_pays() => Kernel::Int16(Isa::detected()),
            Screening::Auto | Screening::F32 => Kernel::F32,
            Screening::Bf16 if amx::available() => Kernel::Bf16Amx,
            Screening::Bf16 => Kernel::Bf16,
            Screening::Int8 => Kernel::Int8(Isa::detected()),
            Screening::Int16 => Kernel::Int16(Isa::detected()),
            Screening::F64 => Kernel::F64,
        }
    }
}

/// Whether 16-bit integer products run at least 1.2 times as fast as f32 ones on this CPU:
/// measured once per process on one thread (best of 3 products of two 256 x 1024 tiles
/// each, about 10 ms), as `auto` decides. `SUBMERGE_AUTO_INTEGER=0` or `1` decides instead.
pub fn integer_pays() -> bool {
    static PAYS: OnceLock<bool> = OnceLock::new();
    *PAYS.get_or_init(|| match std::env::var("SUBMERGE_AUTO_INTEGER").as_deref() {
        Ok("0") => false,
        Ok("1") => true,
        _ => {
            let int = super::tiles::single_thread_rate(Kernel::Int16(Isa::detected()));
            int >= 1.2 * super::tiles::single_thread_rate(Kernel::F32)
        }
    })
}

/// The products that run: a precision and, for bf16 and integers, where.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// bf16 rows, products on Intel AMX tiles (`tdpbf16ps`, accumulated in f32).
    Bf16Amx,
    /// bf16 rows, products in f32 by `matrixmultiply` over blocks of 256 dimensions
    /// summed in f64 (AMX's inputs at f32 speed, for CPUs without it).
    Bf16,
    /// Rows quantised to 8-bit integers, exact integer products ([`crate::kernels::integer`]).
    Int8(Isa),
    /// Rows quantised to 16-bit integers, exact integer products.
    Int16(Isa),
    /// f32 rows and products, blocks of 256 dimensions summed in f64.
    F32,
    /// f64 rows and products.
    F64,
}

impl Kernel {
    /// The name `--timings` records (`bf16-amx`, `bf16-emulated`, `int8-avx512-vnni`,
    /// `int16-avx2`, ..., `f32`, `f64`).
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Bf16Amx => "bf16-amx",
            Kernel::Bf16 => "bf16-emulated",
            Kernel::Int8(isa) => match isa {
                Isa::Avx512Vnni => "int8-avx512-vnni",
                Isa::AvxVnni => "int8-avx-vnni",
                Isa::Avx2 => "int8-avx2",
                Isa::Portable => "int8-portable",
            },
            Kernel::Int16(isa) => match isa {
                Isa::Avx512Vnni => "int16-avx512-vnni",
                Isa::AvxVnni => "int16-avx-vnni",
                Isa::Avx2 => "int16-avx2",
                Isa::Portable => "int16-portable",
            },
            Kernel::F32 => "f32",
            Kernel::F64 => "f64",
        }
    }

    /// The bits and instructions of an integer kernel.
    pub fn integer(self) -> Option<(Bits, Isa)> {
        match self {
            Kernel::Int8(isa) => Some((Bits::Eight, isa)),
            Kernel::Int16(isa) => Some((Bits::Sixteen, isa)),
            _ => None,
        }
    }

    /// Whether the kernel rounds rows to fewer bits than f32 (bf16, integers): its
    /// candidates are narrowed by f32 dot products of the stored rows before they are
    /// measured.
    pub fn is_coarse(self) -> bool {
        !matches!(self, Kernel::F32 | Kernel::F64)
    }

    /// The kernel a crowded submap pair is screened with next (16-bit integers after 8-bit
    /// ones, f32 after bf16 and 16-bit integers, f64 after f32), or `None` after f64, whose
    /// windows are never cut.
    pub fn next(self) -> Option<Kernel> {
        match self {
            Kernel::Int8(isa) => Some(Kernel::Int16(isa)),
            Kernel::Bf16Amx | Kernel::Bf16 | Kernel::Int16(_) => Some(Kernel::F32),
            Kernel::F32 => Some(Kernel::F64),
            Kernel::F64 => None,
        }
    }

    /// γ for the accumulation of one product of `dim` dimensions: the bound on
    /// `|ã·b̃ − fl(ã·b̃)| / (‖ã‖ ‖b̃‖)`.
    pub fn gamma(self, dim: usize) -> f64 {
        // Products of two bf16 values are exact in f32; AMX sums all `dim` of them in f32,
        // the other f32 kernels blocks of 256 (whose f64 sum adds an f64 γ). Integer
        // products are exact: only `s_a s_b Σ q_a q_b` rounds, twice.
        let (k, u) = match self {
            Kernel::Int8(_) | Kernel::Int16(_) => return gamma(2, U64),
            Kernel::Bf16Amx => return crate::kernels::amx::gamma(dim),
            Kernel::Bf16 | Kernel::F32 => (dim.min(BLOCK), U32),
            Kernel::F64 => (dim, U64),
        };
        gamma(k, u) + gamma(dim.div_ceil(BLOCK) + 1, U64)
    }
}

impl fmt::Display for Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What the bound needs of one screened row: its residual norm `‖a − ã‖` and its rounded
/// norm `‖ã‖`, both rounded up (measured in f64, whose own error the key's slack
/// covers).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RowBound {
    /// `‖a − ã‖`.
    pub residual: f64,
    /// `‖ã‖`.
    pub norm: f64,
    /// `‖a‖`.
    pub exact_norm: f64,
}

/// The factor the measured norms are raised by, against the rounding of their own sums.
const NORM_UP: f64 = 1.0 + 1e-12;

impl RowBound {
    /// The bound of row `exact` (f64, scaled) as `rounded` (the same row in the screening's
    /// precision, widened to f64).
    pub fn measure(exact: &[f64], rounded: impl Iterator<Item = f64>) -> Self {
        let (mut r2, mut n2, mut e2) = (0.0, 0.0, 0.0);
        for (&a, t) in exact.iter().zip(rounded) {
            r2 += (a - t) * (a - t);
            n2 += t * t;
            e2 += a * a;
        }
        RowBound {
            residual: r2.sqrt() * NORM_UP,
            norm: n2.sqrt() * NORM_UP,
            exact_norm: e2.sqrt() * NORM_UP,
        }
    }

    /// The bound of a row of norm `norm` rounded once per value to nearest with unit
    /// roundoff `u` (0: not rounded), `dim` values: `|ã_i − a_i| ≤ u |a_i|`, or at most
    /// 2^-150 for results below f32's normal range, so `‖a − ã‖ ≤ u ‖a‖ + √dim 2^-150`
    /// (taken as `√dim 2^-149`).
    pub fn rounded(norm: f64, u: f64, dim: usize) -> Self {
        let tiny = if u > 0.0 {
            (dim as f64).sqrt() * 2f64.powi(-149)
        } else {
            0.0
        };
        RowBound {
            residual: (u * norm + tiny) * NORM_UP,
            norm: ((1.0 + u) * norm + tiny) * NORM_UP,
            exact_norm: norm * NORM_UP,
        }
    }

    /// The bound on the error of the screened dot product of this row and `other` with
    /// accumulation bound `gamma`.
    pub fn dot_error(&self, other: &RowBound, gamma: f64) -> f64 {
        self.residual * other.exact_norm
            + self.norm * other.residual
            + gamma * self.norm * other.norm
    }
}

/// The bound on the error of a screening key: the key's error per unit of the dot
/// product's (1 for the cosine key `1 - a·b` of unit rows, 2 for the Euclidean
/// `|a|^2 + |b|^2 - 2 a·b`), γ of the kernel, and the slack of double-precision rounding.
#[derive(Debug, Clone, Copy)]
pub struct KeyBound {
    factor: f64,
    gamma: f64,
    slack: f64,
}

impl KeyBound {
    /// The bound of keys under `metric` from `kernel`'s products of `dim` dimensions
    /// (`max_squared` the largest squared norm of the rows).
    pub fn new(
        kernel: Kernel,
        metric: crate::descriptors::Metric,
        dim: usize,
        max_squared: f64,
    ) -> Self {
        use crate::descriptors::Metric;
        let (factor, scale) = match metric {
            Metric::Cosine => (1.0, 1.0),
            Metric::Euclidean => (2.0, 2.0 * max_squared),
        };
        KeyBound {
            factor,
            gamma: kernel.gamma(dim),
            slack: rounding_slack(dim, scale) + factor * underflow(kernel, dim),
        }
    }

    /// The bound on the error of the key of two rows bounded by `a` and `b`: the exact
    /// key lies within it of the screened one.
    pub fn error(&self, a: &RowBound, b: &RowBound) -> f64 {
        self.factor * a.dot_error(b, self.gamma) + self.slack
    }
}

/// The part of the window that covers double-precision rounding: of the scaling and norms
/// of the rows, and of the exact measurement itself. `scale` is 1 for the cosine key of
/// unit vectors and `2 max |a|^2` for the Euclidean one.
fn rounding_slack(dim: usize, scale: f64) -> f64 {
    8.0 * (dim as f64 + 8.0) * f64::EPSILON * scale
}

/// The absolute error of a dot product of `dim` dimensions from results below the normal
/// range of the kernel's precision, which γ (relative) does not cover: gradual underflow
/// errs by at most half the smallest subnormal per rounding (2 `dim` of them), AMX flushes
/// every product and sum below 2^-126 to zero.
fn underflow(kernel: Kernel, dim: usize) -> f64 {
    let per_dimension = match kernel {
        Kernel::Bf16Amx => 2f64.powi(-124),
        Kernel::Bf16 | Kernel::F32 => 2f64.powi(-148),
        Kernel::F64 | Kernel::Int8(_) | Kernel::Int16(_) => 2f64.powi(-1073),
    };
    dim as f64 * per_dimension
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_print() {
        for s in ["auto", "bf16", "int8", "int16", "f32", "f64"] {
            assert_eq!(s.parse::<Screening>().unwrap().to_string(), s);
        }
        let e = "fp16".parse::<Screening>().unwrap_err().to_string();
        assert!(
            e.contains("expected auto, bf16, int8, int16, f32 or f64"),
            "{e}"
        );
        assert_eq!(Screening::default(), Screening::Auto);
    }

    #[test]
    fn auto_is_amx_int16_or_f32_and_f64_is_f64() {
        let k = Screening::Auto.kernel();
        assert_eq!(k == Kernel::Bf16Amx, amx::available());
        let int16 = Kernel::Int16(Isa::detected());
        assert!(k == Kernel::Bf16Amx || k == int16 || k == Kernel::F32);
        assert_eq!(k == int16, !amx::available() && integer_pays());
        assert_eq!(
            Kernel::Int8(Isa::Avx2).next(),
            Some(Kernel::Int16(Isa::Avx2))
        );
        assert_eq!(Kernel::Int16(Isa::Avx2).next(), Some(Kernel::F32));
        assert_eq!(Screening::F64.kernel(), Kernel::F64);
        assert_eq!(Screening::F32.kernel(), Kernel::F32);
        assert_eq!(Kernel::Bf16.next(), Some(Kernel::F32));
        assert_eq!(Kernel::F32.next(), Some(Kernel::F64));
        assert_eq!(Kernel::F64.next(), None);
    }

    #[test]
    fn the_dot_error_bounds_a_hand_computed_case() {
        // a = (1, 1), ã = (1, 0.5); b = (0, 1), b̃ = b: the error of ã·b̃ is 0.5.
        let a = RowBound::measure(&[1.0, 1.0], [1.0, 0.5].into_iter());
        let b = RowBound::measure(&[0.0, 1.0], [0.0, 1.0].into_iter());
        assert!((a.residual - 0.5).abs() < 1e-9 && b.residual == 0.0);
        let e = a.dot_error(&b, 0.0);
        assert!((0.5..0.5 + 1e-9).contains(&e), "{e}");
        // The accumulation term: γ ‖ã‖ ‖b̃‖.
        let g = a.dot_error(&b, 0.1) - e;
        assert!((g - 0.1 * 1.25f64.sqrt()).abs() < 1e-9, "{g}");
    }

    #[test]
    fn gamma_grows_with_the_terms_and_shrinks_with_the_precision() {
        assert!(Kernel::Bf16Amx.gamma(4096) > Kernel::F32.gamma(4096));
        assert!(Kernel::F32.gamma(4096) > Kernel::F64.gamma(4096));
        let blocks = Kernel::F32.gamma(256) + gamma(17, U64) - gamma(2, U64);
        assert!((Kernel::F32.gamma(4096) - blocks).abs() < 1e-20);
        assert!((gamma(1, 0.25) - 1.0 / 3.0).abs() < 1e-15);
    }
}
