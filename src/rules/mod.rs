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

use std::fmt;
use std::str::FromStr;

/// A joining rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// Join submaps whose time intervals are closer than `tau` seconds.
    Time,
    /// Join submaps whose closest descriptors are closer than `tau`.
    Vpr,
    /// The combined rule with its three parameters.
    Combined(Combined),
}

/// The parameters of a combined rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Combined {
    /// Submaps closer in time than this (seconds) are always joined.
    pub tau_time: f64,
    /// Within `f_time * tau_time` seconds ...
    pub f_time: f64,
    /// ... the VPR threshold is relaxed to `f_vpr * tau`.
    pub f_vpr: f64,
    /// The paper's name for these parameters (`comb1`, `comb2`), when given by that name.
    pub preset: Option<&'static str>,
}

/// `comb1` of the paper: (2 s, 10, 2).
pub const COMB1: Combined = Combined {
    tau_time: 2.0,
    f_time: 10.0,
    f_vpr: 2.0,
    preset: Some("comb1"),
};

/// `comb2` of the paper: (0.5 s, 10, 4).
pub const COMB2: Combined = Combined {
    tau_time: 0.5,
    f_time: 10.0,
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

impl Rule {
    /// True when the rule uses `S_vpr` (and so needs descriptors).
    pub fn uses_descriptors(&self) -> bool {
        !matches!(self, Rule::Time)
    }

    /// The activation threshold of an edge with distances `s_time`, `s_vpr`.
    pub fn activation(&self, s_time: f64, s_vpr: f64) -> f64 {
        match self {
            Rule::Time => s_time,
            Rule::Vpr => s_vpr,
            Rule::Combined(c) => {
                if s_time < c.tau_time {
                    f64::NEG_INFINITY
                } else if s_time < c.f_time * c.tau_time {
                    s_vpr.min(s_vpr / c.f_vpr)
                } else {
                    s_vpr
                }
            }
        }
    }

    /// The rule itself: is the edge present at threshold `tau`?
    pub fn adjacent(&self, s_time: f64, s_vpr: f64, tau: f64) -> bool {
        match self {
            Rule::Time => s_time < tau,
            Rule::Vpr => s_vpr < tau,
            Rule::Combined(c) => {
                s_vpr < tau
                    || s_time < c.tau_time
                    || (s_time < c.f_time * c.tau_time && s_vpr < c.f_vpr * tau)
            }
        }
    }

    /// Parses a comma-separated list such as `time,vpr,comb1,comb2,comb:2,10,2`
    /// (the three numbers after `comb:` belong to that rule).
    pub fn parse_list(s: &str) -> Result<Vec<Rule>, String> {
        let tokens: Vec<&str> = s.split(',').map(str::trim).collect();
        let mut out = Vec::new();
        let mut k = 0;
        while k < tokens.len() {
            let tok = tokens[k];
            if let Some(first) = tok.strip_prefix("comb:") {
                if k + 2 >= tokens.len() {
                    return Err(format!(
                        "rule {tok:?}: expected comb:TAU_TIME,F_TIME,F_VPR (three numbers)"
                    ));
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
            return Err("expected at least one rule".into());
        }
        Ok(out)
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

impl FromStr for Rule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "time" => Ok(Rule::Time),
            "vpr" => Ok(Rule::Vpr),
            "comb1" => Ok(Rule::Combined(COMB1)),
            "comb2" => Ok(Rule::Combined(COMB2)),
            other => {
                let bad = || {
                    format!(
                        "unknown rule {other:?}: expected time, vpr, comb1, comb2 or comb:TAU_TIME,F_TIME,F_VPR"
                    )
                };
                let params = other.strip_prefix("comb:").ok_or_else(bad)?;
                let v: Vec<f64> = params
                    .split(',')
                    .map(|x| x.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| bad())?;
                if v.len() != 3 {
                    return Err(bad());
                }
                if v.iter().any(|x| !x.is_finite() || *x < 0.0) || v[2] <= 0.0 {
                    return Err(format!(
                        "rule {other:?}: expected finite, non-negative TAU_TIME and F_TIME and a positive F_VPR"
                    ));
                }
                Ok(Rule::Combined(Combined {
                    tau_time: v[0],
                    f_time: v[1],
                    f_vpr: v[2],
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
        assert_eq!(
            rules[4].activation(5.0, 0.5),
            Rule::Combined(COMB1).activation(5.0, 0.5)
        );
        assert_eq!(rules[5].to_string(), "comb:1.5,3,4");
        assert!(Rule::parse_list("comb:1,2").is_err());
        assert!(Rule::parse_list("bogus").is_err());
        assert!("comb:1,2,0".parse::<Rule>().is_err());
    }

    #[test]
    fn activation_matches_the_rule() {
        let c = Rule::Combined(COMB1);
        // within tau_time: always on
        assert_eq!(c.activation(1.9, 0.7), f64::NEG_INFINITY);
        // within f_time * tau_time: threshold relaxed by f_vpr
        assert_eq!(c.activation(5.0, 0.7), 0.35);
        assert!(!c.adjacent(5.0, 0.7, 0.35) && c.adjacent(5.0, 0.7, 0.3500001));
        // beyond: plain VPR
        assert_eq!(c.activation(20.0, 0.7), 0.7);
        assert!(!c.adjacent(20.0, 0.7, 0.7) && c.adjacent(20.0, 0.7, 0.70001));
        assert_eq!(Rule::Time.activation(3.0, 0.1), 3.0);
    }
}
