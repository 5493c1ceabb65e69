//! The fixed, seeded parts of the aggregation: the orthonormal random projection and the
//! attractor vectors of the position encoding, and how a coordinate is encoded.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::HdcParams;
use submerge_core::error::{Error, Result};
use submerge_core::input::npy::{npy_bytes, npz_bytes, read_array_f64};

/// Seed offset of the x attractors (the projection uses the seed itself).
const X_STREAM: u64 = 0x5eed_0001;
/// The largest number of dimensions (and attractors) drawn: far beyond any descriptor in use,
/// and small enough that the projection fits in memory.
const MAX_DIMS: usize = 1 << 16;
/// Seed offset of the y attractors.
const Y_STREAM: u64 = 0x5eed_0002;

/// A `dims x input` matrix (row-major) with orthonormal columns: standard Gaussian entries
/// (ChaCha8 seeded with `seed`, drawn column by column) made orthonormal by modified
/// Gram-Schmidt. Needs `input <= dims`.
pub fn orthonormal_projection(input: usize, dims: usize, seed: u64) -> Vec<f64> {
    assert!(input <= dims, "the projection needs input <= dims");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cols: Vec<Vec<f64>> = (0..input)
        .map(|_| (0..dims).map(|_| rng.sample(StandardNormal)).collect())
        .collect();
    for j in 0..input {
        let (done, rest) = cols.split_at_mut(j);
        let c = &mut rest[0];
        for q in done.iter() {
            let d = dot(q, c);
            c.iter_mut().zip(q).for_each(|(x, q)| *x -= d * q);
        }
        let norm = dot(c, c).sqrt();
        c.iter_mut().for_each(|x| *x /= norm);
    }
    let mut out = vec![0.0; dims * input];
    for (j, c) in cols.iter().enumerate() {
        for (i, &v) in c.iter().enumerate() {
            out[i * input + j] = v;
        }
    }
    out
}

/// The dot product, summed in eight fixed lanes (deterministic, and vectorised).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut lanes = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            lanes[l] += x[l] * y[l];
        }
    }
    lanes.iter().sum::<f64>() + tail
}

/// `count` bipolar (+1/-1) attractors of `dims` dimensions, each element a fair coin
/// (ChaCha8 seeded with `seed`).
pub fn attractors(count: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            (0..dims)
                .map(|_| if rng.gen_bool(0.5) { 1.0 } else { -1.0 })
                .collect()
        })
        .collect()
}

/// Writes into `out` the encoding of a normalised coordinate `t` (clamped to `[0, 1]`)
/// along an axis whose attractors sit at `i / (n - 1)`: between attractors `i` and `i + 1`
/// at fraction `f`, the first `round((1 - f) D)` dimensions from attractor `i` and the rest
/// from attractor `i + 1`.
pub fn encode_axis_into(t: f64, attractors: &[Vec<f64>], out: &mut [f64]) {
    let n = attractors.len();
    if n == 1 {
        out.copy_from_slice(&attractors[0]);
        return;
    }
    let dims = out.len();
    let p = t.clamp(0.0, 1.0) * (n - 1) as f64;
    let i = (p.floor() as usize).min(n - 2);
    let f = p - i as f64;
    let split = ((1.0 - f) * dims as f64).round() as usize;
    out[..split].copy_from_slice(&attractors[i][..split]);
    out[split..].copy_from_slice(&attractors[i + 1][split..]);
}

/// The encoding of `t` along an axis with these attractors (see [`encode_axis_into`]).
pub fn encode_axis(t: f64, attractors: &[Vec<f64>]) -> Vec<f64> {
    let mut out = vec![0.0; attractors[0].len()];
    encode_axis_into(t, attractors, &mut out);
    out
}

/// The projection and the attractors for local descriptors of `input` dimensions.
#[derive(Debug, Clone, PartialEq)]
pub struct Basis {
    /// The parameters (the seed is meaningless for a basis read from a file).
    pub params: HdcParams,
    /// Dimensions of a local descriptor.
    pub input: usize,
    /// `dims x input`, row-major, orthonormal columns.
    pub projection: Vec<f64>,
    /// The attractors along x, left to right.
    pub x_attractors: Vec<Vec<f64>>,
    /// The attractors along y, top to bottom.
    pub y_attractors: Vec<Vec<f64>>,
    /// The projection in float32, as the products use it.
    projection_f32: Vec<f32>,
}

impl Basis {
    /// The seeded basis for local descriptors of `input` dimensions. Needs
    /// `1 <= input <= dims` and at least one attractor per axis.
    pub fn new(input: usize, params: HdcParams) -> Result<Self> {
        if input == 0 || input > params.dims {
            return Err(Error::parameter(
                "dims",
                format!(
                    "the projection needs at least as many dimensions as the local descriptors ({input}), found {}",
                    params.dims
                ),
            ));
        }
        if params.dims > MAX_DIMS || params.grid_x.max(params.grid_y) > MAX_DIMS {
            return Err(Error::parameters(
                &["dims", "grid_x", "grid_y"],
                format!(
                    "`dims`, `grid_x`, `grid_y`: expected at most {MAX_DIMS}, found {}, {}, {}",
                    params.dims, params.grid_x, params.grid_y
                ),
            ));
        }
        if params.grid_x == 0 || params.grid_y == 0 {
            return Err(Error::parameters(
                &["grid_x", "grid_y"],
                "`grid_x` and `grid_y`: expected at least one attractor along each axis".into(),
            ));
        }
        Ok(Basis::from_parts(
            params,
            input,
            orthonormal_projection(input, params.dims, params.seed),
            attractors(params.grid_x, params.dims, params.seed ^ X_STREAM),
            attractors(params.grid_y, params.dims, params.seed ^ Y_STREAM),
        ))
    }

    /// A basis of these parts: a `dims x input` projection (row-major) and attractors of
    /// `dims` each (at least one per axis).
    pub fn from_parts(
        params: HdcParams,
        input: usize,
        projection: Vec<f64>,
        x_attractors: Vec<Vec<f64>>,
        y_attractors: Vec<Vec<f64>>,
    ) -> Self {
        assert_eq!(projection.len(), params.dims * input);
        assert!(!x_attractors.is_empty() && !y_attractors.is_empty());
        let projection_f32 = projection.iter().map(|&v| v as f32).collect();
        Basis {
            params,
            input,
            projection,
            x_attractors,
            y_attractors,
            projection_f32,
        }
    }

    /// The projection in float32 (`dims x input`, row-major).
    pub fn projection_f32(&self) -> &[f32] {
        &self.projection_f32
    }

    /// The `.npz` bytes of the basis: `projection` (dims x input), `x_attractors`
    /// (grid_x x dims) and `y_attractors` (grid_y x dims), float64.
    pub fn npz_bytes(&self) -> std::io::Result<Vec<u8>> {
        let dims = self.params.dims;
        let matrix = |rows: usize, cols: usize, values: Vec<f64>| {
            let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            npy_bytes("<f8", false, &format!("({rows}, {cols})"), &data)
        };
        npz_bytes(&[
            (
                "projection",
                matrix(dims, self.input, self.projection.clone()),
            ),
            (
                "x_attractors",
                matrix(self.x_attractors.len(), dims, self.x_attractors.concat()),
            ),
            (
                "y_attractors",
                matrix(self.y_attractors.len(), dims, self.y_attractors.concat()),
            ),
        ])
    }

    /// Reads a basis written by [`Basis::npz_bytes`] (or made elsewhere with the same three
    /// arrays); the projection's columns need not be orthonormal.
    pub fn read(path: &Path) -> Result<Self> {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
        let mut archive = zip::ZipArchive::new(std::io::BufReader::new(file)).map_err(|e| {
            Error::file(
                path,
                format!("expected an .npz archive of the HDC basis, found a broken zip file ({e})"),
            )
        })?;
        let mut matrix = |name: &str| -> Result<(usize, usize, Vec<f64>)> {
            let label = format!("{}[{name}]", path.display());
            let mut entry = archive.by_name(&format!("{name}.npy")).map_err(|_| {
                Error::file(
                    path,
                    format!("expected arrays projection, x_attractors and y_attractors; {name} is missing"),
                )
            })?;
            let (shape, values) = read_array_f64(&mut entry, &label)?;
            let [rows, cols] = shape[..] else {
                return Err(Error::format(
                    label,
                    format!("expected a 2-D array, found shape {shape:?}"),
                ));
            };
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(Error::format(
                    label,
                    format!(
                        "row {}, column {}: expected a finite value",
                        i / cols.max(1),
                        i % cols.max(1)
                    ),
                ));
            }
            Ok((rows, cols, values))
        };
        let (dims, input, projection) = matrix("projection")?;
        let (gx, dx, x) = matrix("x_attractors")?;
        let (gy, dy, y) = matrix("y_attractors")?;
        if dims == 0 || input == 0 || gx == 0 || gy == 0 || dx != dims || dy != dims {
            return Err(Error::file(
                path,
                format!(
                    "expected a projection of D x d and attractors of n x D, found {dims} x {input}, {gx} x {dx} and {gy} x {dy}"
                ),
            ));
        }
        let rows = |v: Vec<f64>| v.chunks(dims).map(<[f64]>::to_vec).collect();
        let params = HdcParams {
            dims,
            grid_x: gx,
            grid_y: gy,
            seed: 0,
        };
        Ok(Basis::from_parts(
            params,
            input,
            projection,
            rows(x),
            rows(y),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_projection_is_orthonormal_and_seeded() {
        let (input, dims) = (24, 256);
        let p = orthonormal_projection(input, dims, 3);
        for a in 0..input {
            for b in 0..input {
                let dot: f64 = (0..dims).map(|i| p[i * input + a] * p[i * input + b]).sum();
                let expected = if a == b { 1.0 } else { 0.0 };
                assert!((dot - expected).abs() < 1e-12, "{a} {b}: {dot}");
            }
        }
        assert_eq!(p, orthonormal_projection(input, dims, 3));
        assert_ne!(p, orthonormal_projection(input, dims, 4));
        // Gaussian: the entries of a column of a random orthonormal matrix have variance 1/D.
        let var = p.iter().map(|x| x * x).sum::<f64>() / p.len() as f64;
        assert!((var * dims as f64 - 1.0).abs() < 1e-9);
        let big = orthonormal_projection(8, 4096, 5);
        let fourth = big.iter().map(|x| x.powi(4)).sum::<f64>() / big.len() as f64;
        // E[x^4] = 3 sigma^4 for a Gaussian, 1.8 sigma^4 for a uniform.
        let kurtosis = fourth * (4096.0f64).powi(2);
        assert!((kurtosis - 3.0).abs() < 0.3, "{kurtosis}");
    }

    #[test]
    fn attractors_are_bipolar_and_nearly_orthogonal() {
        let a = attractors(5, 4096, 1);
        assert!(a.iter().flatten().all(|&v| v == 1.0 || v == -1.0));
        for i in 0..5 {
            for j in 0..i {
                let dot: f64 = a[i].iter().zip(&a[j]).map(|(x, y)| x * y).sum();
                assert!(dot.abs() < 4096.0 * 0.06, "{i} {j}: {dot}");
            }
        }
    }

    #[test]
    fn an_axis_is_encoded_by_fractional_mixing() {
        let att = attractors(3, 8, 2);
        assert_eq!(encode_axis(0.0, &att), att[0]);
        assert_eq!(encode_axis(0.5, &att), att[1]);
        assert_eq!(encode_axis(1.0, &att), att[2]);
        assert_eq!(encode_axis(1.5, &att), att[2]);
        assert_eq!(encode_axis(-1.0, &att), att[0]);
        // A quarter of the way: halfway between attractors 0 and 1.
        let half = encode_axis(0.25, &att);
        assert_eq!(half[..4], att[0][..4]);
        assert_eq!(half[4..], att[1][4..]);
        // Three eighths: 1/4 of the way from 0 to 1, so 6 of 8 dimensions from 0.
        let q = encode_axis(0.375, &att);
        assert_eq!(q[..6], att[0][..6]);
        assert_eq!(q[6..], att[1][6..]);
        let one = attractors(1, 8, 2);
        assert_eq!(encode_axis(0.7, &one), one[0]);
    }

    #[test]
    fn a_basis_reads_back_as_written() {
        let params = HdcParams {
            dims: 64,
            grid_x: 3,
            grid_y: 4,
            seed: 9,
        };
        let b = Basis::new(10, params).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("basis.npz");
        std::fs::write(&path, b.npz_bytes().unwrap()).unwrap();
        let r = Basis::read(&path).unwrap();
        assert_eq!(r.projection, b.projection);
        assert_eq!(r.x_attractors, b.x_attractors);
        assert_eq!(r.y_attractors, b.y_attractors);
        assert_eq!((r.input, r.params.dims, r.params.grid_x), (10, 64, 3));
        assert!(Basis::new(65, params).is_err());
    }
}
