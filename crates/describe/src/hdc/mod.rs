//! HDC aggregation of local features into one holistic descriptor per image (Neubert and
//! Schubert, "Hyperdimensional computing as a framework for systematic aggregation of
//! image descriptors", CVPR 2021; the method behind HDC-DELF).
//!
//! For each image, every local descriptor is
//! 1. projected to `D` dimensions (4096) by a seeded Gaussian random matrix with
//!    orthonormal columns ([`basis::orthonormal_projection`]),
//! 2. standardised per dimension over the image's features (mean 0, population standard
//!    deviation 1; a dimension with no spread contributes nothing),
//! 3. bound (multiplied element-wise) with the encoding of its position, and
//! 4. bundled (summed) with all others; the sum is L2-normalised.
//!
//! The position encoding ([`basis::encode_axis`]) uses bipolar (+1/-1) attractor vectors
//! spread evenly over each normalised image axis, 5 along x and 7 along y as in the
//! published HDC-DELF: between the two nearest attractors, the first `(1 - f) D`
//! dimensions come from the left one and the rest from the right one, `f` being the
//! position between them; the x and y encodings are bound by multiplication.
//!
//! The same aggregation runs over any local features: DELF or SuperPoint features from
//! Python ([`crate::local_features`]), or the project's own ORB features with each
//! bit as +1/-1 ([`describe::orb_local_features`]), which needs no deep model.

pub mod aggregate;
pub mod basis;
pub mod describe;

pub use aggregate::aggregate;
pub use basis::Basis;

/// The parameters of the aggregation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct HdcParams {
    /// Dimensions of the holistic vector.
    pub dims: usize,
    /// Attractors along x (the image's width).
    pub grid_x: usize,
    /// Attractors along y (the image's height).
    pub grid_y: usize,
    /// Seed of the projection and the attractors.
    pub seed: u64,
}

impl HdcParams {
    /// Vectors of `dims` dimensions, `grid_x` x `grid_y` attractors, drawn from `seed`.
    pub fn new(dims: usize, grid_x: usize, grid_y: usize, seed: u64) -> Self {
        HdcParams {
            dims,
            grid_x,
            grid_y,
            seed,
        }
    }
}

impl Default for HdcParams {
    fn default() -> Self {
        HdcParams {
            dims: 4096,
            grid_x: 5,
            grid_y: 7,
            seed: 1,
        }
    }
}

pub use crate::local_features::ImageFeatures;
