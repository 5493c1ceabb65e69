//! The arithmetic kernels of the distances, a leaf that imports nothing of the crate: f32
//! and f64 tile products ([`float`]), bf16 values and layouts ([`bf16`]), bf16 products on
//! Intel AMX ([`amx`]), and exact integer products of quantised rows ([`integer`]), each
//! detected at run time. What their results are bounded by lives here too ([`gamma`]);
//! the screenings that use them are [`crate::distances::screening`].

pub mod amx;
pub mod bf16;
pub mod float;
pub mod integer;

/// Unit roundoff of f32.
pub const U32: f64 = f32::EPSILON as f64 / 2.0;
/// Unit roundoff of f64.
pub const U64: f64 = f64::EPSILON / 2.0;

/// γ_k = k u / (1 − k u), the bound on the relative error of a sum of k products.
pub fn gamma(k: usize, u: f64) -> f64 {
    let ku = k as f64 * u;
    assert!(ku < 0.5, "{k} terms: too many for the precision");
    ku / (1.0 - ku)
}
