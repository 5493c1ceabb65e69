//! The aggregation of one image's local features: project, standardise, bind with the
//! position, bundle, normalise.

use std::cmp::Ordering;

use super::basis::encode_axis_into;
use super::{Basis, ImageFeatures};

/// The features in a canonical order (by x, then y, then descriptor), so the bundle's sum
/// runs in the same order whatever order the features came in; into `order`.
fn canonical_order(f: &ImageFeatures, order: &mut Vec<usize>) {
    order.clear();
    order.extend(0..f.len());
    order.sort_by(|&a, &b| {
        let (pa, pb) = (f.keypoints[a], f.keypoints[b]);
        pa.0.total_cmp(&pb.0)
            .then(pa.1.total_cmp(&pb.1))
            .then_with(|| {
                f.descriptor(a)
                    .iter()
                    .zip(f.descriptor(b))
                    .map(|(x, y)| x.total_cmp(y))
                    .find(|o| o.is_ne())
                    .unwrap_or(Ordering::Equal)
            })
    });
}

/// `features (n x input) * projection^T`: the projected descriptors, `n x dims`, by a
/// float32 matrix product (the descriptors are written as float32), into `out`.
fn project(basis: &Basis, features: &[f32], n: usize, out: &mut Vec<f32>) {
    let (input, dims) = (basis.input, basis.params.dims);
    out.clear();
    out.resize(n * dims, 0.0);
    if n == 0 {
        return;
    }
    // SAFETY: the slices hold n x input, dims x input and n x dims elements, which the
    // dimensions and strides below describe exactly.
    unsafe {
        matrixmultiply::sgemm(
            n,
            input,
            dims,
            1.0,
            features.as_ptr(),
            input as isize,
            1,
            basis.projection_f32().as_ptr(),
            1,
            input as isize,
            0.0,
            out.as_mut_ptr(),
            dims as isize,
            1,
        );
    }
}

/// The buffers of [`aggregate_in`], kept from image to image by each worker (the
/// projected features alone are `features x dims` values; see [`submerge_core::scratch`]).
#[derive(Debug, Default)]
pub struct Workspace {
    order: Vec<usize>,
    sorted: Vec<f32>,
    projected: Vec<f32>,
    mean: Vec<f64>,
    scale: Vec<f64>,
    ex: Vec<f64>,
    ey: Vec<f64>,
    out: Vec<f64>,
}

/// The holistic descriptor of an image's features (L2-normalised; all zeros when the image
/// has no features or none of them differ). The order of the features does not matter.
/// The projection is a float32 product; standardising, binding and bundling are in
/// float64.
pub fn aggregate(basis: &Basis, features: &ImageFeatures) -> Vec<f64> {
    aggregate_in(basis, features, &mut Workspace::default()).to_vec()
}

/// [`aggregate`] in the buffers of `w`: the same values, without allocating once the
/// buffers have grown to the largest image.
pub fn aggregate_in<'w>(
    basis: &Basis,
    features: &ImageFeatures,
    w: &'w mut Workspace,
) -> &'w [f64] {
    assert_eq!(
        features.dim, basis.input,
        "the basis is for descriptors of another dimension"
    );
    let dims = basis.params.dims;
    let n = features.len();
    canonical_order(features, &mut w.order);
    w.sorted.clear();
    for &k in &w.order {
        w.sorted
            .extend(features.descriptor(k).iter().map(|&v| v as f32));
    }
    project(basis, &w.sorted, n, &mut w.projected);
    let out = &mut w.out;
    out.clear();
    out.resize(dims, 0.0);
    if n == 0 {
        return out;
    }
    standardisation(&w.projected, dims, n, &mut w.mean, &mut w.scale);
    let (mean, scale) = (&w.mean, &w.scale);
    // Bind each feature with its position, bundle.
    let (width, height) = features.size;
    let (ex, ey) = (&mut w.ex, &mut w.ey);
    ex.resize(dims, 0.0);
    ey.resize(dims, 0.0);
    for (v, &k) in w.projected.chunks_exact(dims).zip(&w.order) {
        let (x, y) = features.keypoints[k];
        encode_axis_into(x / width, &basis.x_attractors, ex);
        encode_axis_into(y / height, &basis.y_attractors, ey);
        // (zipped, so that no index is checked and the loop vectorises)
        let terms = v.iter().zip(mean.iter().zip(scale.iter()));
        let position = ex.iter().zip(ey.iter());
        for ((o, (&x, (&m, &s))), (&a, &b)) in out.iter_mut().zip(terms).zip(position) {
            *o += (f64::from(x) - m) * s * a * b;
        }
    }
    let norm = out.iter().map(|x| x * x).sum::<f64>().sqrt();
    if norm > 0.0 {
        out.iter_mut().for_each(|x| *x /= norm);
    }
    out
}

/// Each dimension's mean over the `n` projected features and the inverse of its population
/// standard deviation (0 for a dimension with no spread), into `mean` and `scale`.
fn standardisation(
    projected: &[f32],
    dims: usize,
    n: usize,
    mean: &mut Vec<f64>,
    scale: &mut Vec<f64>,
) {
    mean.clear();
    mean.resize(dims, 0.0);
    for v in projected.chunks_exact(dims) {
        mean.iter_mut()
            .zip(v)
            .for_each(|(m, &x)| *m += f64::from(x));
    }
    mean.iter_mut().for_each(|m| *m /= n as f64);
    scale.clear();
    scale.resize(dims, 0.0);
    for v in projected.chunks_exact(dims) {
        scale
            .iter_mut()
            .zip(v.iter().zip(mean.iter()))
            .for_each(|(s, (&x, m))| *s += (f64::from(x) - m) * (f64::from(x) - m));
    }
    scale.iter_mut().for_each(|s| {
        let std = (*s / n as f64).sqrt();
        *s = if std > 0.0 { 1.0 / std } else { 0.0 };
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hdc::HdcParams;
    use crate::hdc::basis::encode_axis;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn features(seed: u64, n: usize, d: usize) -> ImageFeatures {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        ImageFeatures {
            keypoints: (0..n)
                .map(|_| (rng.gen_range(0.0..640.0), rng.gen_range(0.0..480.0)))
                .collect(),
            descriptors: (0..n * d).map(|_| rng.gen_range(-1.0..1.0)).collect(),
            dim: d,
            size: (640.0, 480.0),
        }
    }

    fn basis(d: usize, dims: usize) -> Basis {
        Basis::new(
            d,
            HdcParams {
                dims,
                ..HdcParams::default()
            },
        )
        .unwrap()
    }

    /// The definition, literally: per-feature loops, no matrix product.
    fn literal(b: &Basis, f: &ImageFeatures) -> Vec<f64> {
        let dims = b.params.dims;
        let n = f.len();
        let y: Vec<Vec<f64>> = (0..n)
            .map(|k| {
                (0..dims)
                    .map(|i| {
                        (0..b.input)
                            .map(|j| b.projection[i * b.input + j] * f.descriptor(k)[j])
                            .sum()
                    })
                    .collect()
            })
            .collect();
        let mut out = vec![0.0; dims];
        for i in 0..dims {
            let mean = y.iter().map(|v| v[i]).sum::<f64>() / n as f64;
            let std = (y.iter().map(|v| (v[i] - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
            for (k, v) in y.iter().enumerate() {
                let ex = encode_axis(f.keypoints[k].0 / f.size.0, &b.x_attractors);
                let ey = encode_axis(f.keypoints[k].1 / f.size.1, &b.y_attractors);
                out[i] += (v[i] - mean) / std * ex[i] * ey[i];
            }
        }
        let norm = out.iter().map(|x| x * x).sum::<f64>().sqrt();
        out.iter().map(|x| x / norm).collect()
    }

    #[test]
    fn equals_the_literal_definition() {
        let b = basis(12, 96);
        let f = features(3, 30, 12);
        let fast = aggregate(&b, &f);
        let slow = literal(&b, &f);
        for (a, s) in fast.iter().zip(&slow) {
            assert!((a - s).abs() < 1e-6, "{a} {s}");
        }
        let norm: f64 = fast.iter().map(|x| x * x).sum();
        assert!((norm - 1.0).abs() < 1e-12);
    }

    #[test]
    fn order_does_not_matter_and_moving_a_feature_to_another_cell_does() {
        let b = basis(16, 512);
        let f = features(1, 40, 16);
        let a = aggregate(&b, &f);
        let mut idx: Vec<usize> = (0..40).rev().collect();
        idx.swap(3, 17);
        let shuffled = ImageFeatures {
            keypoints: idx.iter().map(|&i| f.keypoints[i]).collect(),
            descriptors: idx.iter().flat_map(|&i| f.descriptor(i).to_vec()).collect(),
            ..f.clone()
        };
        assert_eq!(aggregate(&b, &shuffled), a);
        // One feature moved by two grid cells: another descriptor.
        let mut moved = f.clone();
        moved.keypoints[5].0 = (moved.keypoints[5].0 + 320.0) % 640.0;
        let m = aggregate(&b, &moved);
        let diff: f64 = a.iter().zip(&m).map(|(x, y)| (x - y).abs()).sum();
        assert!(diff > 0.5, "{diff}");
        // Moved within its cell by a pixel: nearly the same.
        let mut nudged = f.clone();
        nudged.keypoints[5].0 += 1.0;
        let n = aggregate(&b, &nudged);
        let cos: f64 = a.iter().zip(&n).map(|(x, y)| x * y).sum();
        assert!(cos > 0.999, "{cos}");
        // Another image of the same size, other features: far from this one.
        let other = aggregate(&b, &features(2, 40, 16));
        let cos: f64 = a.iter().zip(&other).map(|(x, y)| x * y).sum();
        assert!(cos.abs() < 0.2, "{cos}");
    }

    #[test]
    fn no_features_or_one_give_zeros() {
        let b = basis(4, 32);
        let empty = ImageFeatures {
            dim: 4,
            size: (10.0, 10.0),
            ..ImageFeatures::default()
        };
        assert!(aggregate(&b, &empty).iter().all(|&x| x == 0.0));
        let one = features(1, 1, 4);
        assert!(aggregate(&b, &one).iter().all(|&x| x == 0.0));
    }
}
