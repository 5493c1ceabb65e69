//! `vpr-eval --predictions FILE.npz`: each query's first predictions, as NumPy reads them
//! (`np.load`), to look at the failures of a benchmark run.
//!
//! Arrays, one row per query: `predictions` (`queries x K` int64 database indices, best
//! first, K = the largest N of R@N), `distances` (`queries x K` float64: L2 distances, not
//! squared, under the Euclidean metric, cosine distances `1 - similarity` under the cosine
//! one),
//! `positives` (int64, the number of database images within the radius) and
//! `first_positive_rank` (int64, the rank from 1 of the best-ranked positive among all
//! database images, 0 for a query without any). With several methods every name is
//! prefixed by the method's, `NAME/predictions`.

use std::path::Path;

use super::benchmark::Predictions;
use super::files::VprEvalReport;

use crate::atomic::Outputs;
use crate::error::{Error, Result};
use crate::input::npy::{npy_bytes, npy_vector, npz_bytes};

impl Predictions {
    /// The `.npy` members of the predictions, named with `prefix`.
    fn members(&self, prefix: &str) -> Vec<(String, Vec<u8>)> {
        let queries = self.positives.len();
        let shape = format!("({queries}, {})", self.k);
        let i64s = |v: &[i64]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
        let f64s: Vec<u8> = self
            .distances
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        vec![
            (
                format!("{prefix}predictions"),
                npy_bytes("<i8", false, &shape, &i64s(&self.indices)),
            ),
            (
                format!("{prefix}distances"),
                npy_bytes("<f8", false, &shape, &f64s),
            ),
            (
                format!("{prefix}positives"),
                npy_vector("<i8", &self.positives, |x: i64| x.to_le_bytes().to_vec()),
            ),
            (
                format!("{prefix}first_positive_rank"),
                npy_vector("<i8", &self.first_positive_rank, |x: i64| {
                    x.to_le_bytes().to_vec()
                }),
            ),
        ]
    }
}

impl VprEvalReport {
    /// Writes every method's predictions to `path` (atomically); fails unless the report is
    /// of the benchmark form.
    pub fn write_predictions(&self, path: &Path) -> Result<()> {
        let mut out = Outputs::new();
        self.stage_predictions(&mut out, path)?;
        out.commit()
    }

    /// [`VprEvalReport::write_predictions`] as one of the outputs of a run.
    pub fn stage_predictions(&self, out: &mut Outputs, path: &Path) -> Result<()> {
        let several = self.methods.len() > 1;
        let mut members = Vec::new();
        for (name, r) in &self.methods {
            let b = r.benchmark.as_ref().ok_or_else(|| {
                Error::parameter(
                    "predictions",
                    "predictions are written for database and query descriptors with positions",
                )
            })?;
            let prefix = if several {
                format!("{name}/")
            } else {
                String::new()
            };
            members.extend(b.predictions.members(&prefix));
        }
        let (names, arrays): (Vec<String>, Vec<Vec<u8>>) = members.into_iter().unzip();
        let named: Vec<(&str, Vec<u8>)> = names.iter().map(String::as_str).zip(arrays).collect();
        let bytes = npz_bytes(&named).map_err(|e| Error::io(path, "write", e))?;
        out.stage(path, |w| w.write_all(&bytes))
    }
}
