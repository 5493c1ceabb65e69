//! The outputs of `vpr-eval`: the `--json` document (the first method's results at the top
//! level, the shape SPEC.md gives, and with several methods all of them under `methods`),
//! streamed point by point, and the table printed on stdout.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::files::VprEvalReport;
use super::{PrPoint, VprResult};
use crate::atomic::write_atomic_with;
use crate::error::Result;

/// A curve serialised point by point, without a copy.
struct CurveOut<'a>(&'a [PrPoint]);

impl Serialize for CurveOut<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(self.0.len()))?;
        for p in self.0 {
            seq.serialize_element(&PointOut::from(p))?;
        }
        seq.end()
    }
}

#[derive(Serialize)]
struct PointOut {
    threshold: f64,
    precision: f64,
    recall: f64,
}

impl From<&PrPoint> for PointOut {
    fn from(p: &PrPoint) -> Self {
        PointOut {
            threshold: p.threshold,
            precision: p.precision,
            recall: p.recall,
        }
    }
}

#[derive(Serialize)]
struct MethodOut<'a> {
    name: &'a str,
    auc: f64,
    r_at_100p: f64,
    recall_at_k: BTreeMap<String, Option<f64>>,
    curve: CurveOut<'a>,
    #[serde(skip_serializing_if = "Option::is_none")]
    at_threshold: Option<PointOut>,
}

impl<'a> MethodOut<'a> {
    fn new(name: &'a str, r: &'a VprResult) -> Self {
        MethodOut {
            name,
            auc: r.auc,
            r_at_100p: r.r_at_100p,
            recall_at_k: r
                .recall_at_k
                .iter()
                .map(|(k, v)| (k.to_string(), *v))
                .collect(),
            curve: CurveOut(&r.curve),
            at_threshold: r.at_threshold.as_ref().map(PointOut::from),
        }
    }
}

#[derive(Serialize)]
struct Doc<'a> {
    #[serde(flatten)]
    first: Option<MethodOut<'a>>,
    mode: String,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    methods: Vec<MethodOut<'a>>,
}

impl VprEvalReport {
    /// The document, serialised as it streams.
    fn doc(&self) -> Doc<'_> {
        let all = || self.methods.iter().map(|(n, r)| MethodOut::new(n, r));
        Doc {
            first: all().next(),
            mode: self.options.mode.to_string(),
            methods: match self.methods.len() {
                1 => Vec::new(),
                _ => all().collect(),
            },
        }
    }

    /// The `--json` document, pretty-printed with a final newline.
    pub fn json(&self) -> String {
        let mut s = serde_json::to_string_pretty(&self.doc()).expect("plain data serialises");
        s.push('\n');
        s
    }

    /// Writes the `--json` document to `path` (atomically), streamed: curves of millions
    /// of points are not held as text.
    pub fn write_json(&self, path: &Path) -> Result<()> {
        write_atomic_with(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &self.doc()).map_err(std::io::Error::other)?;
            w.write_all(b"\n")
        })
    }

    /// The table `vpr-eval` prints: AUC, R@100P, Recall@K and the chosen threshold's point.
    pub fn table(&self) -> String {
        let o = &self.options;
        let at_header = o.at.map_or(String::new(), |t| {
            format!(" {:>10} {:>10}", format!("P@{t}"), format!("R@{t}"))
        });
        let ks: String =
            o.k.iter()
                .map(|k| format!("{:>8}", format!("R@{k}")))
                .collect();
        let mut s = format!(
            "{:<16} {:>8} {:>8} {ks}{at_header}\n",
            "method", "AUC", "R@100P"
        );
        for (name, r) in &self.methods {
            let rk: String = r
                .recall_at_k
                .iter()
                .map(|(_, v)| v.map_or(format!("{:>8}", "-"), |x| format!("{x:>8.4}")))
                .collect();
            let at = r.at_threshold.map_or(String::new(), |p| {
                format!(" {:>10.4} {:>10.4}", p.precision, p.recall)
            });
            s.push_str(&format!(
                "{name:<16} {:>8.4} {:>8.4} {rk}{at}\n",
                r.auc, r.r_at_100p
            ));
        }
        s
    }
}
