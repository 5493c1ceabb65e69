//! A place-appearance model and simulated VPR methods.
//!
//! The appearance of a place is a vector of random Fourier features of the position (length
//! scale a few metres) and the viewing direction, so it varies smoothly with both, and two
//! views are alike when they are close in place and heading. A few zones are perceptual
//! aliases of others (the same relative position in the other zone looks partly the same).
//! Each session has its own condition field (weather, light), which also drifts slowly
//! within the session. A simulated method projects appearance and condition through its
//! own fixed random weights and adds per-frame noise; methods differ in how much noise,
//! condition and aliasing reach their descriptors.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

use super::path::Path2;
use super::roads::RoadNetwork;

/// Number of random Fourier features of a place.
const FEATURES: usize = 192;

/// A simulated VPR method.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodSpec {
    /// Its name (the descriptor file name).
    pub name: String,
    /// Descriptor dimension.
    pub dim: usize,
    /// Norm of the per-frame noise relative to the appearance (about 1).
    pub noise: f64,
    /// Weight of the session's condition field.
    pub condition: f64,
    /// How strongly aliased zones look like their originals (0..1).
    pub aliasing: f64,
}

/// Three methods of clearly different quality: `sim-strong`, `sim-medium`, `sim-weak`.
pub fn default_methods() -> Vec<MethodSpec> {
    vec![
        MethodSpec {
            name: "sim-strong".into(),
            dim: 256,
            noise: 0.25,
            condition: 0.25,
            aliasing: 0.35,
        },
        MethodSpec {
            name: "sim-medium".into(),
            dim: 128,
            noise: 0.45,
            condition: 0.5,
            aliasing: 0.75,
        },
        MethodSpec {
            name: "sim-weak".into(),
            dim: 64,
            noise: 0.9,
            condition: 0.8,
            aliasing: 0.95,
        },
    ]
}

/// A field of random Fourier features over (position, heading), with aliased zones.
#[derive(Debug, Clone)]
pub struct PlaceModel {
    omega: Vec<[f64; 4]>,
    phase: Vec<f64>,
    /// Length scale of appearance changes with position, metres.
    pub length_scale: f64,
    /// Weight of the heading in the feature input (larger: views turn faster).
    pub heading_scale: f64,
    /// Aliased zones: (zone, its look-alike original, radius).
    pub aliases: Vec<([f64; 2], [f64; 2], f64)>,
}

impl PlaceModel {
    /// A field with its own random features and no aliases.
    pub fn new(seed: u64, length_scale: f64, heading_scale: f64) -> Self {
        Self::with_features(seed, FEATURES, length_scale, heading_scale)
    }

    /// A field of `features` random features (the length of [`PlaceModel::features`]).
    pub fn with_features(
        seed: u64,
        features: usize,
        length_scale: f64,
        heading_scale: f64,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let omega = (0..features)
            .map(|_| {
                [
                    rng.sample(StandardNormal),
                    rng.sample(StandardNormal),
                    rng.sample(StandardNormal),
                    rng.sample(StandardNormal),
                ]
            })
            .collect();
        let phase = (0..features)
            .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
            .collect();
        PlaceModel {
            omega,
            phase,
            length_scale,
            heading_scale,
            aliases: Vec::new(),
        }
    }

    /// The campus appearance: 4 m length scale, and (up to) fourteen junction areas of
    /// radius 35 m that look like others.
    pub fn campus(seed: u64, net: &RoadNetwork) -> Self {
        let mut model = PlaceModel::new(seed ^ 0xA11A5, 4.0, 1.5);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5EED);
        for _ in 0..14 {
            let a = net.nodes[rng.gen_range(0..net.nodes.len())];
            let b = net.nodes[rng.gen_range(0..net.nodes.len())];
            if a != b {
                model.aliases.push((a, b, 35.0));
            }
        }
        model
    }

    /// The features of a view at `xy` with heading `heading` (norm about 1).
    pub fn features(&self, xy: [f64; 2], heading: f64, out: &mut [f64]) {
        let u = [
            xy[0] / self.length_scale,
            xy[1] / self.length_scale,
            heading.cos() * self.heading_scale,
            heading.sin() * self.heading_scale,
        ];
        let norm = (2.0 / self.omega.len() as f64).sqrt();
        for (k, o) in out.iter_mut().enumerate() {
            let w = &self.omega[k];
            let arg = w[0] * u[0] + w[1] * u[1] + w[2] * u[2] + w[3] * u[3] + self.phase[k];
            *o = norm * arg.cos();
        }
    }

    /// For a view in an aliased zone: the position it is mistaken for and the weight of the
    /// mistake (falling to 0 at the zone's edge).
    pub fn alias_of(&self, xy: [f64; 2]) -> Option<([f64; 2], f64)> {
        self.aliases.iter().find_map(|(zone, original, r)| {
            let d2 = (xy[0] - zone[0]).powi(2) + (xy[1] - zone[1]).powi(2);
            (d2 < r * r).then(|| {
                (
                    [original[0] + xy[0] - zone[0], original[1] + xy[1] - zone[1]],
                    1.0 - d2 / (r * r),
                )
            })
        })
    }
}

/// The descriptors (rows for `frames` of `path`, row-major `f32`) of `method`: its fixed
/// projection (seeded by its name) of the place appearance (with aliasing) and of the
/// session's condition field (drifting over the session), plus noise seeded by `seed`.
pub fn describe(
    path: &Path2,
    frames: &[usize],
    place: &PlaceModel,
    condition: &PlaceModel,
    method: &MethodSpec,
    seed: u64,
) -> Vec<f32> {
    let name_seed = method.name.bytes().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    });
    let mut wrng = ChaCha8Rng::seed_from_u64(name_seed);
    let dim = method.dim;
    let scale = 1.0 / (FEATURES as f64).sqrt();
    let weights: Vec<f64> = (0..dim * 2 * FEATURES)
        .map(|_| scale * wrng.sample::<f64, _>(StandardNormal))
        .collect();
    let bias: Vec<f64> = (0..dim)
        .map(|_| 0.6 * wrng.gen_range(0.0..1.0) / (dim as f64).sqrt())
        .collect();
    let t0 = path.times.first().copied().unwrap_or(0.0);
    let chunks: Vec<Vec<f32>> = frames
        .par_chunks(256)
        .enumerate()
        .map(|(c, chunk)| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(c as u64 * 7919));
            let mut input = vec![0.0; 2 * FEATURES];
            let mut alias = vec![0.0; FEATURES];
            let mut out = Vec::with_capacity(chunk.len() * dim);
            for &i in chunk {
                let (xy, h) = (path.xy[i], path.heading[i]);
                place.features(xy, h, &mut input[..FEATURES]);
                if let Some((orig, w)) = place.alias_of(xy) {
                    place.features(orig, h, &mut alias);
                    let a = method.aliasing * w;
                    for (x, y) in input[..FEATURES].iter_mut().zip(&alias) {
                        *x = (1.0 - a) * *x + a * y;
                    }
                }
                condition.features(xy, h, &mut input[FEATURES..]);
                let drift =
                    1.0 + 0.5 * (std::f64::consts::TAU * (path.times[i] - t0) / 2400.0).sin();
                for x in &mut input[FEATURES..] {
                    *x *= method.condition * drift;
                }
                for d in 0..dim {
                    let row = &weights[d * 2 * FEATURES..(d + 1) * 2 * FEATURES];
                    let v: f64 = row.iter().zip(&input).map(|(w, x)| w * x).sum();
                    let noise: f64 = rng.sample(StandardNormal);
                    out.push((v + bias[d] + method.noise * noise / (dim as f64).sqrt()) as f32);
                }
            }
            out
        })
        .collect();
    chunks.concat()
}
