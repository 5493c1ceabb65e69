//! The outputs of `vpr-eval`: the `--json` document (the first method's results at the top
//! level, the shape SPEC.md gives, and with several methods all of them under `methods`),
//! streamed point by point, and the table printed on stdout.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::benchmark::BenchmarkRecall;
use super::files::VprEvalReport;
use super::{PrPoint, VprResult};
use crate::atomic::Outputs;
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

/// `(N, value)` pairs as a JSON object in their order (`{"1": .., "5": .., "10": ..}`).
struct InOrder<'a>(&'a [(usize, f64)]);

impl Serialize for InOrder<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (n, v) in self.0 {
            map.serialize_entry(&n.to_string(), v)?;
        }
        map.end()
    }
}

#[derive(Serialize)]
struct MethodOut<'a> {
    name: &'a str,
    auc: f64,
    r_at_100p: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    recall_at_n: Option<InOrder<'a>>,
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
            recall_at_n: r.benchmark.as_ref().map(|b| InOrder(&b.recall_at_n)),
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
    #[serde(flatten)]
    benchmark: Option<BenchmarkOut>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    methods: Vec<MethodOut<'a>>,
}

/// The benchmark form's fields of the whole document (the same for every method).
#[derive(Serialize)]
struct BenchmarkOut {
    radius: f64,
    queries: usize,
    queries_without_positive: usize,
}

impl VprEvalReport {
    /// The document, serialised as it streams.
    fn doc(&self) -> Doc<'_> {
        let all = || self.methods.iter().map(|(n, r)| MethodOut::new(n, r));
        let benchmark = self.methods.first().and_then(|(_, r)| r.benchmark.as_ref());
        Doc {
            first: all().next(),
            mode: self.options.mode.to_string(),
            benchmark: benchmark.map(|b| BenchmarkOut {
                radius: b.radius,
                queries: b.queries,
                queries_without_positive: b.queries_without_positive,
            }),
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
        let mut out = Outputs::new();
        self.stage_json(&mut out, path)?;
        out.commit()
    }

    /// [`VprEvalReport::write_json`] as one of the outputs of a run.
    pub fn stage_json(&self, out: &mut Outputs, path: &Path) -> Result<()> {
        out.stage(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &self.doc()).map_err(std::io::Error::other)?;
            w.write_all(b"\n")
        })
    }

    /// The table `vpr-eval` prints: AUC, R@100P, Recall@K and the chosen threshold's point;
    /// for the benchmark form R@N over all queries (in percent, one decimal, as the papers
    /// give it), AUC and R@100P.
    pub fn table(&self) -> String {
        if let Some((_, r)) = self.methods.first()
            && let Some(b) = &r.benchmark
        {
            return self.benchmark_table(b);
        }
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

    /// The table of the benchmark form.
    fn benchmark_table(&self, b: &BenchmarkRecall) -> String {
        let ns: String = b
            .recall_at_n
            .iter()
            .map(|(n, _)| format!("{:>7}", format!("R@{n}")))
            .collect();
        let mut s = format!("{:<16}{ns} {:>8} {:>8}\n", "method", "AUC", "R@100P");
        for (name, r) in &self.methods {
            let rn: String = r
                .benchmark
                .iter()
                .flat_map(|b| &b.recall_at_n)
                .map(|(_, v)| format!("{:>7.1}", 100.0 * v))
                .collect();
            s.push_str(&format!(
                "{name:<16}{rn} {:>8.4} {:>8.4}\n",
                r.auc, r.r_at_100p
            ));
        }
        s.push_str(&format!(
            "R@N in percent of all {} queries ({} without a database image within {}); AUC and R@100P over {}\n",
            b.queries,
            b.queries_without_positive,
            b.radius,
            match self.options.mode {
                super::Mode::Multi => "every database x query pair",
                super::Mode::Single => "each query's best match",
            }
        ));
        s
    }
}
