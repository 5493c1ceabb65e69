//! A curve as CSV: `threshold,coverage,precision`, `-inf` for the always-present edges.

use submerge_core::sweep::Curve;

/// The CSV text of a curve, with a header line.
pub fn curve_csv(curve: &Curve) -> String {
    let mut out = String::from("threshold,coverage,precision\n");
    for p in &curve.points {
        let t = if p.threshold == f64::NEG_INFINITY {
            "-inf".to_string()
        } else {
            format!("{}", p.threshold)
        };
        out.push_str(&format!("{t},{},{}\n", p.coverage, p.precision));
    }
    out
}

/// A file name for the curve of `rule` with `descriptor`: `curve_<rule>[_<descriptor>].csv`,
/// with characters other than letters, digits, `-`, `.` and `_` replaced by `_`.
pub fn curve_file_name(rule: &str, descriptor: Option<&str>) -> String {
    let clean = |s: &str| {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '.' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect::<String>()
    };
    match descriptor {
        Some(d) => format!("curve_{}_{}.csv", clean(rule), clean(d)),
        None => format!("curve_{}.csv", clean(rule)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use submerge_core::sweep::CurvePoint;

    #[test]
    fn csv_layout() {
        let c = Curve {
            points: vec![
                CurvePoint {
                    threshold: f64::NEG_INFINITY,
                    coverage: 0.25,
                    precision: 1.0,
                },
                CurvePoint {
                    threshold: 0.5,
                    coverage: 1.0,
                    precision: 0.5,
                },
            ],
        };
        assert_eq!(
            curve_csv(&c),
            "threshold,coverage,precision\n-inf,0.25,1\n0.5,1,0.5\n"
        );
        assert_eq!(
            curve_file_name("comb:2,10,2", Some("net vlad")),
            "curve_comb_2_10_2_net_vlad.csv"
        );
    }
}
