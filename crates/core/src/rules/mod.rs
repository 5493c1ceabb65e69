//! Rules that turn the submap distances into an adjacency matrix `A` at a threshold `tau`
//! (diagonal always 1), and the activation threshold of every edge: the smallest `tau` at
//! which the rule has it (`-inf` for an edge the rule always has). With strict `<` in every
//! rule, an edge is present exactly for `tau > activation`.
//!
//! - `time`: `S_time < tau`;
//! - `vpr`: `S_vpr < tau`;
//! - `comb(tau_time, f_time, f_vpr)`: `S_vpr < tau` or `S_time < tau_time` or
//!   (`S_time < f_time * tau_time` and `S_vpr < f_vpr * tau`);
//!   `comb1` = (2 s, 10, 2), `comb2` = (0.5 s, 10, 4).

use std::cmp::Ordering;
use std::fmt;
use std::str::FromStr;

use ndarray::Array2;

use crate::timestamp::{Decimal, Factor, Nanos, TimeUnit};

/// A joining rule.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum Rule {
    /// Join submaps whose time intervals are closer than `tau` seconds.
    Time,
    /// Join submaps whose closest descriptors are closer than `tau`.
    Vpr,
    /// The combined rule with its three parameters.
    Combined(Combined),
}

/// The parameters of a combined rule. The time parameters are exact, so that `S_time` is
/// compared with them in integer nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Combined {
    /// Submaps closer in time than this are always joined.
    pub tau_time: Nanos,
    /// Within `f_time * tau_time` ...
    pub f_time: Factor,
    /// ... the VPR threshold is relaxed to `f_vpr * tau`.
    pub f_vpr: f64,
    /// The paper's name for these parameters (`comb1`, `comb2`), when given by that name.
    pub preset: Option<&'static str>,
}

impl Combined {
    /// Whether `s_time < tau_time`: the time clause, which joins whatever the descriptors.
    pub fn within_tau_time(&self, s_time: Nanos) -> bool {
        s_time < self.tau_time
    }

    /// Whether `s_time < f_time * tau_time`, where the VPR threshold is relaxed.
    pub fn within_relaxed(&self, s_time: Nanos) -> bool {
        self.f_time.below_product(s_time, self.tau_time)
    }
}

/// `comb1` of the paper: (2 s, 10, 2).
pub const COMB1: Combined = Combined {
    tau_time: Nanos::from_seconds(2),
    f_time: Factor::integer(10),
    f_vpr: 2.0,
    preset: Some("comb1"),
};

/// `comb2` of the paper: (0.5 s, 10, 4).
pub const COMB2: Combined = Combined {
    tau_time: Nanos::from_millis(500),
    f_time: Factor::integer(10),
    f_vpr: 4.0,
    preset: Some("comb2"),
};

/// The rules evaluated when none are named: `time,vpr,comb1,comb2`.
pub const DEFAULT_RULES: [Rule; 4] = [
    Rule::Time,
    Rule::Vpr,
    Rule::Combined(COMB1),
    Rule::Combined(COMB2),
];

/// The activation threshold of an edge: the edge is present for every `tau` above it.
/// Time gaps stay integer nanoseconds, so that equal gaps activate together.
#[derive(Debug, Clone, Copy)]
pub enum Activation {
    /// Always present (`-inf`).
    Always,
    /// A time gap (the `time` rule).
    Gap(Nanos),
    /// A descriptor distance (the `vpr` and combined rules).
    Distance(f64),
}

impl Activation {
    /// The threshold as a number: `-inf`, the gap in seconds, or the distance.
    pub fn value(self) -> f64 {
        match self {
            Activation::Always => f64::NEG_INFINITY,
            Activation::Gap(t) => t.seconds(),
            Activation::Distance(d) => d,
        }
    }

    /// True for a distance that is NaN (which no threshold orders).
    pub fn is_nan(self) -> bool {
        matches!(self, Activation::Distance(d) if d.is_nan())
    }

    fn rank(self) -> u8 {
        match self {
            Activation::Always => 0,
            Activation::Gap(_) => 1,
            Activation::Distance(_) => 2,
        }
    }
}

/// `Always` first; gaps by their nanoseconds; distances by `f64::total_cmp`. (One rule
/// never mixes gaps and distances.)
impl Ord for Activation {
    fn cmp(&self, other: &Self) -> Ordering {
        match (self, other) {
            (Activation::Gap(a), Activation::Gap(b)) => a.cmp(b),
            (Activation::Distance(a), Activation::Distance(b)) => a.total_cmp(b),
            _ => self.rank().cmp(&other.rank()),
        }
    }
}

impl PartialOrd for Activation {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Activation {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Activation {}

impl Rule {
    /// True when the rule uses `S_vpr` (and so needs descriptors).
    pub fn uses_descriptors(&self) -> bool {
        !matches!(self, Rule::Time)
    }

    /// Whether two rules join alike: the same kind and parameters, whatever their names
    /// (`comb1` is `comb:2,10,2`).
    pub fn same_parameters(&self, other: &Rule) -> bool {
        match (self, other) {
            (Rule::Combined(a), Rule::Combined(b)) => {
                a.tau_time == b.tau_time && a.f_time == b.f_time && a.f_vpr == b.f_vpr
            }
            _ => self == other,
        }
    }

    /// The activation threshold of an edge with distances `s_time`, `s_vpr`.
    /// (`-0.0` counts as `0.0`.)
    pub fn activation(&self, s_time: Nanos, s_vpr: f64) -> Activation {
        let s_vpr = s_vpr + 0.0;
        match self {
            Rule::Time => Activation::Gap(s_time),
            Rule::Vpr => Activation::Distance(s_vpr),
            Rule::Combined(c) => {
                if c.within_tau_time(s_time) {
                    Activation::Always
                } else if c.within_relaxed(s_time) {
                    Activation::Distance(s_vpr.min(s_vpr / c.f_vpr) + 0.0)
                } else {
                    Activation::Distance(s_vpr)
                }
            }
        }
    }

    /// The threshold `tau` in the rule's terms: an edge is present at `tau` exactly when
    /// its activation is below this. A time rule's `tau` (seconds) is taken to the nearest
    /// nanosecond; `-inf` (and NaN) is below every edge.
    pub fn threshold(&self, tau: f64) -> Activation {
        if tau == f64::NEG_INFINITY || tau.is_nan() {
            return Activation::Always;
        }
        match self {
            Rule::Time => Activation::Gap(gap_of_seconds(tau)),
            _ => Activation::Distance(tau),
        }
    }

    /// The smallest threshold above `tau` at which an edge of activation `tau` is present:
    /// the next nanosecond for the time rule, the next float for a distance.
    pub fn just_above(&self, tau: f64) -> f64 {
        match self {
            Rule::Time => Nanos(gap_of_seconds(tau).0.saturating_add(1)).seconds(),
            _ => tau.next_up(),
        }
    }

    /// The rule itself: is the edge present at threshold `tau`?
    pub fn adjacent(&self, s_time: Nanos, s_vpr: f64, tau: f64) -> bool {
        match self {
            Rule::Time => s_time < gap_of_seconds(tau),
            Rule::Vpr => s_vpr < tau,
            Rule::Combined(c) => {
                s_vpr < tau
                    || c.within_tau_time(s_time)
                    || (c.within_relaxed(s_time) && s_vpr < c.f_vpr * tau)
            }
        }
    }

    /// `A` as a curve point at threshold `tau` shows it (the state just above `tau`):
    /// the edges whose activation is at most `tau`, and the diagonal.
    pub fn adjacency_just_above(
        &self,
        s_time: &Array2<Nanos>,
        s_vpr: Option<&Array2<f64>>,
        tau: f64,
    ) -> Array2<bool> {
        let at = self.threshold(tau);
        Array2::from_shape_fn(s_time.dim(), |(i, j)| {
            let v = s_vpr.map_or(f64::NAN, |s| s[[i, j]]);
            i == j || self.activation(s_time[[i, j]], v) <= at
        })
    }

    /// Parses a comma-separated list such as `time,vpr,comb1,comb2,comb:2,10,2`
    /// (the three numbers after `comb:` belong to that rule).
    ///
    /// # Examples
    ///
    /// ```
    /// use submerge_core::rules::Rule;
    ///
    /// let rules = Rule::parse_list("time,vpr,comb:2,10,2").unwrap();
    /// assert_eq!(rules.len(), 3);
    /// assert_eq!(rules[0], Rule::Time);
    /// assert!(rules[2].uses_descriptors());
    /// let e = Rule::parse_list("time,sometimes").unwrap_err();
    /// assert!(e.to_string().contains("sometimes"));
    /// ```
    pub fn parse_list(s: &str) -> crate::error::Result<Vec<Rule>> {
        use crate::Error;
        let tokens: Vec<&str> = s.split(',').map(str::trim).collect();
        let mut out = Vec::new();
        let mut k = 0;
        while k < tokens.len() {
            let tok = tokens[k];
            if let Some(first) = tok.strip_prefix("comb:") {
                if k + 2 >= tokens.len() {
                    return Err(Error::Value(format!(
                        "rule {tok:?}: expected comb:TAU_TIME,F_TIME,F_VPR (three numbers)"
                    )));
                }
                let spec = format!("comb:{first},{},{}", tokens[k + 1], tokens[k + 2]);
                out.push(spec.parse()?);
                k += 3;
            } else if tok.is_empty() {
                k += 1;
            } else {
                out.push(tok.parse()?);
                k += 1;
            }
        }
        if out.is_empty() {
            return Err(Error::value("expected at least one rule"));
        }
        Ok(out)
    }

    /// Parses exactly one rule, as `join` takes it.
    pub fn parse_one(s: &str) -> crate::error::Result<Rule> {
        let rules = Rule::parse_list(s)?;
        match rules[..] {
            [rule] => Ok(rule),
            _ => Err(crate::Error::parameters(
                &["rule"],
                format!("`rule` {s:?}: expected one rule, found {}", rules.len()),
            )),
        }
    }
}

/// A time threshold in seconds to the nearest nanosecond (`+inf` and beyond the range of
/// timestamps: above every gap; NaN: below every gap).
fn gap_of_seconds(tau: f64) -> Nanos {
    match Nanos::duration_from_seconds_f64(tau) {
        Some(t) => t,
        None if tau > 0.0 => Nanos(i64::MAX),
        None => Nanos(i64::MIN),
    }
}

impl fmt::Display for Rule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rule::Time => f.write_str("time"),
            Rule::Vpr => f.write_str("vpr"),
            Rule::Combined(Combined {
                preset: Some(name), ..
            }) => f.write_str(name),
            Rule::Combined(c) => write!(f, "comb:{},{},{}", c.tau_time, c.f_time, c.f_vpr),
        }
    }
}

impl From<Rule> for String {
    fn from(r: Rule) -> String {
        r.to_string()
    }
}

impl TryFrom<String> for Rule {
    type Error = crate::Error;
    fn try_from(s: String) -> crate::error::Result<Self> {
        s.parse()
    }
}

impl FromStr for Rule {
    type Err = crate::error::Error;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "time" => Ok(Rule::Time),
            "vpr" => Ok(Rule::Vpr),
            "comb1" => Ok(Rule::Combined(COMB1)),
            "comb2" => Ok(Rule::Combined(COMB2)),
            other => {
                let bad = || {
                    crate::error::Error::Value(format!(
                        "unknown rule {other:?}: expected time, vpr, comb1, comb2 or comb:TAU_TIME,F_TIME,F_VPR"
                    ))
                };
                let params = other.strip_prefix("comb:").ok_or_else(bad)?;
                let v: Vec<&str> = params.split(',').map(str::trim).collect();
                let [tau_time, f_time, f_vpr] = v.as_slice() else {
                    return Err(bad());
                };
                let range = || {
                    crate::error::Error::Value(format!(
                        "rule {other:?}: expected a non-negative TAU_TIME (seconds, at most 1e9), a non-negative F_TIME \
                         (at most 18 significant decimals) and a positive F_VPR"
                    ))
                };
                let tau_time = Decimal::parse(tau_time)
                    .filter(|d| !d.exceeds_pow10(9))
                    .and_then(|d| d.to_nanos(TimeUnit::Seconds))
                    .filter(|t| *t >= Nanos::ZERO)
                    .ok_or_else(range)?;
                let f_time = Factor::parse(f_time).ok_or_else(range)?;
                let f_vpr: f64 = f_vpr.parse().map_err(|_| bad())?;
                if !(f_vpr.is_finite() && f_vpr > 0.0) {
                    return Err(range());
                }
                Ok(Rule::Combined(Combined {
                    tau_time,
                    f_time,
                    f_vpr,
                    preset: None,
                }))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lists_with_comb_triples() {
        let rules = Rule::parse_list("time,vpr,comb1,comb2,comb:2,10,2,comb:1.5,3,4").unwrap();
        assert_eq!(rules.len(), 6);
        assert_eq!(rules[4].to_string(), "comb:2,10,2");
        let s = Nanos::from_seconds(5);
        assert_eq!(
            rules[4].activation(s, 0.5),
            Rule::Combined(COMB1).activation(s, 0.5)
        );
        assert_eq!(rules[5].to_string(), "comb:1.5,3,4");
        assert!(Rule::parse_list("comb:1,2").is_err());
        assert!(Rule::parse_list("bogus").is_err());
        assert!("comb:1,2,0".parse::<Rule>().is_err());
    }

    #[test]
    fn activation_matches_the_rule() {
        let c = Rule::Combined(COMB1);
        let ms = Nanos::from_millis;
        // within tau_time: always on
        assert_eq!(c.activation(ms(1900), 0.7), Activation::Always);
        assert!(c.adjacent(ms(1999), 0.7, f64::NEG_INFINITY.max(-1.0)));
        assert!(!c.adjacent(ms(2000), 0.7, 0.1));
        // within f_time * tau_time: threshold relaxed by f_vpr
        assert_eq!(c.activation(ms(5000), 0.7), Activation::Distance(0.35));
        assert!(!c.adjacent(ms(5000), 0.7, 0.35) && c.adjacent(ms(5000), 0.7, 0.3500001));
        // at exactly f_time * tau_time = 20 s: not relaxed any more
        assert_eq!(
            c.activation(Nanos(19_999_999_999), 0.7),
            Activation::Distance(0.35)
        );
        assert_eq!(c.activation(ms(20_000), 0.7), Activation::Distance(0.7));
        // beyond: plain VPR
        assert!(!c.adjacent(ms(20_000), 0.7, 0.7) && c.adjacent(ms(20_000), 0.7, 0.70001));
        assert_eq!(
            Rule::Time.activation(ms(3000), 0.1),
            Activation::Gap(ms(3000))
        );
        assert_eq!(Rule::Time.activation(ms(3000), 0.1).value(), 3.0);
        // A time threshold in seconds, to the nearest nanosecond: 0.3 s is 300 ms.
        assert!(!Rule::Time.adjacent(ms(300), 0.0, 0.3) && Rule::Time.adjacent(ms(299), 0.0, 0.3));
        assert!(Rule::Time.activation(ms(300), 0.0) < Rule::Time.threshold(0.3000001));
        assert!(Rule::Time.activation(ms(300), 0.0) >= Rule::Time.threshold(0.3));
        assert!(Activation::Always < Activation::Distance(f64::NEG_INFINITY));
        assert!(Activation::Always >= Rule::Vpr.threshold(f64::NEG_INFINITY));
        assert!(Activation::Distance(0.0) >= Rule::Vpr.threshold(f64::NAN));
        assert_eq!(
            Rule::Vpr.activation(Nanos::ZERO, -0.0),
            Activation::Distance(0.0)
        );
        // A time threshold beyond the timestamps' range: gaps reach twice that.
        let far = Nanos::from_seconds(6_000_000_000);
        assert!(Rule::Time.activation(far, 0.0) >= Rule::Time.threshold(5e9));
        assert!(Rule::Time.activation(far, 0.0) < Rule::Time.threshold(6.5e9));
        assert_eq!(Rule::Time.just_above(6e9), 6_000_000_000.000_000_001);
    }

    #[test]
    fn custom_combined_rules_compare_time_exactly() {
        // 0.3 s x 3.3 = 0.99 s, exactly.
        let Rule::Combined(c) = "comb:0.3,3.3,4".parse::<Rule>().unwrap() else {
            panic!("a combined rule")
        };
        assert!(c.within_relaxed(Nanos(989_999_999)) && !c.within_relaxed(Nanos(990_000_000)));
        assert_eq!(Rule::Combined(c).to_string(), "comb:0.3,3.3,4");
        for bad in [
            "comb:-1,2,3",
            "comb:1,2,0",
            "comb:1,-2,3",
            "comb:nan,2,3",
            "comb:1e10,2,3",
            "comb:1,2",
        ] {
            assert!(bad.parse::<Rule>().is_err(), "{bad}");
        }
    }
}
