//! The distance between two descriptors.

use std::fmt;
use std::str::FromStr;

/// How two descriptors are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Metric {
    /// `1 - <a, b> / (|a| |b|)`, in `[0, 2]`; the default. Computed as
    /// `|a/|a| - b/|b||^2 / 2`, equal in exact arithmetic and free of cancellation: identical
    /// directions give exactly 0, close ones their distance to full relative precision.
    #[default]
    Cosine,
    /// `|a - b|`.
    Euclidean,
}

impl Metric {
    /// The distance between `a` and `b`, computed directly (the reference the blocked kernels
    /// are checked against).
    pub fn distance(self, a: &[f64], b: &[f64]) -> f64 {
        match self {
            Metric::Cosine => {
                let na: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
                let nb: f64 = b.iter().map(|x| x * x).sum::<f64>().sqrt();
                let sq: f64 = a
                    .iter()
                    .zip(b)
                    .map(|(x, y)| {
                        let d = x / na - y / nb;
                        d * d
                    })
                    .sum();
                0.5 * sq
            }
            Metric::Euclidean => a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                .sqrt(),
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
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "cosine" => Ok(Metric::Cosine),
            "euclidean" | "l2" => Ok(Metric::Euclidean),
            _ => Err(format!(
                "unknown metric {s:?}: expected cosine or euclidean"
            )),
        }
    }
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
