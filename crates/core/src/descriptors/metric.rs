//! The distance between two descriptors.

use std::fmt;
use std::str::FromStr;

/// How two descriptors are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Metric {
    /// `1 - <a, b> / (|a| |b|)`, in `[0, 2]`; the default. Computed as
    /// `|a/|a| - b/|b||^2 / 2`, equal in exact arithmetic and free of cancellation: identical
    /// directions give exactly 0, close ones their distance to full relative precision.
    /// An all-zero vector (squared norm 0, a blank image) has cosine similarity 0, distance
    /// exactly 1, to every vector, itself included (scikit-learn's convention).
    #[default]
    Cosine,
    /// `|a - b|`.
    Euclidean,
}

impl Metric {
    /// The distance between `a` and `b`, computed directly (the reference the blocked kernels
    /// are checked against).
    pub fn distance(self, a: &[f64], b: &[f64]) -> f64 {
        self.distance_with_norms(a, b, squared_norm(a), squared_norm(b))
    }

    /// [`Metric::distance`] given the [`squared_norm`]s of `a` and `b`: the same number,
    /// in one pass over the vectors instead of three.
    pub fn distance_with_norms(self, a: &[f64], b: &[f64], a2: f64, b2: f64) -> f64 {
        match self {
            Metric::Cosine if a2 == 0.0 || b2 == 0.0 => 1.0,
            Metric::Cosine => {
                let (ia, ib) = (1.0 / a2.sqrt(), 1.0 / b2.sqrt());
                0.5 * sum_of(a, b, |x, y| {
                    let d = x * ia - y * ib;
                    d * d
                })
            }
            Metric::Euclidean => sum_of(a, b, |x, y| (x - y) * (x - y)).sqrt(),
        }
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Cosine => "cosine",
            Metric::Euclidean => "euclidean",
        }
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Metric {
    type Err = crate::error::Error;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "cosine" => Ok(Metric::Cosine),
            "euclidean" | "l2" => Ok(Metric::Euclidean),
            _ => Err(crate::error::Error::Value(format!(
                "unknown metric {s:?}: expected cosine or euclidean"
            ))),
        }
    }
}

/// `|a|^2`, summed as [`Metric::distance`] sums it.
pub fn squared_norm(a: &[f64]) -> f64 {
    sum_of(a, a, |x, _| x * x)
}

/// The sum of `f(a[k], b[k])` over `k` in a fixed order: four running sums (term `k` goes
/// to sum `k % 4`), added as `(s0 + s1) + (s2 + s3)`. Deterministic, and several times as
/// fast as one running sum because the additions do not wait for each other.
fn sum_of(a: &[f64], b: &[f64], f: impl Fn(f64, f64) -> f64) -> f64 {
    let mut s = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            s[k] += f(x[k], y[k]);
        }
    }
    for (k, (&x, &y)) in ra.iter().zip(rb).enumerate() {
        s[k] += f(x, y);
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_distances() {
        let a = [1.0, 0.0];
        let b = [1.0, 1.0];
        assert!((Metric::Cosine.distance(&a, &b) - (1.0 - 1.0 / 2f64.sqrt())).abs() < 1e-15);
        assert_eq!(Metric::Euclidean.distance(&a, &b), 1.0);
        assert_eq!(Metric::Cosine.distance(&a, &[-2.0, 0.0]), 2.0);
        assert_eq!(
            Metric::Cosine.distance(&[0.3, 0.7, 0.1], &[0.6, 1.4, 0.2]),
            0.0
        );
        assert!((Metric::Cosine.distance(&[1.0, 2.0], &[2.0, -1.0]) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn an_all_zero_vector_is_at_cosine_distance_one_from_everything() {
        let zero = [0.0, 0.0, 0.0];
        for other in [[1.0, -2.0, 0.5], [0.0, 0.0, 0.0], [-3.0, 0.0, 0.0]] {
            assert_eq!(Metric::Cosine.distance(&zero, &other), 1.0);
            assert_eq!(Metric::Cosine.distance(&other, &zero), 1.0);
        }
        assert_eq!(Metric::Euclidean.distance(&zero, &[3.0, 4.0, 0.0]), 5.0);
        assert_eq!(Metric::Euclidean.distance(&zero, &zero), 0.0);
    }

    #[test]
    fn cosine_equals_one_minus_cos() {
        let a = [0.3, -1.2, 2.5, 0.01];
        let b = [-0.7, 0.4, 1.9, 3.0];
        let dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        let na = a.iter().map(|x| x * x).sum::<f64>().sqrt();
        let nb = b.iter().map(|x| x * x).sum::<f64>().sqrt();
        let d = Metric::Cosine.distance(&a, &b);
        assert!((d - (1.0 - dot / (na * nb))).abs() < 1e-15, "{d}");
    }
}
