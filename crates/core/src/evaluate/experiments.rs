//! A set of experiments: several datasets evaluated with the same options (what a report
//! tabulates), evaluated whole, by a shard, or from merged partials.

use super::{EvaluateOptions, FileEvaluation, evaluate_files_planned};
use crate::distances::PartialDistances;
use crate::error::{Error, Result};
use crate::progress::{Prefixed, Progress};
use crate::run::RunFiles;
use crate::shards::{Plan, Shard};

/// One dataset of an experiment.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Dataset {
    /// The dataset's name (a column of the table).
    pub name: String,
    /// Its input files.
    pub files: RunFiles,
}

/// Several datasets evaluated with the same options (a parsed `experiments.toml`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Experiments {
    /// The options every dataset is evaluated with.
    pub options: EvaluateOptions,
    /// The datasets, in file order.
    pub datasets: Vec<Dataset>,
    /// The descriptor of the matrices figure, when the file names one.
    pub matrices: Option<String>,
    /// The precision the transferred thresholds are chosen to reach, in (0, 1].
    pub target_precision: f64,
}

/// A dataset's name and its evaluation.
pub type Evaluated = (String, FileEvaluation);

/// Evaluates every dataset of `experiments` by `plan`, with the warnings of reading them:
/// all of them; a shard's datasets (a consecutive share of them), whose `S_vpr` of each
/// descriptor goes to the plan whole; or with the merged `S_vpr` of every dataset.
pub fn evaluate_experiments(
    experiments: &Experiments,
    plan: &mut Plan<PartialDistances>,
    progress: &dyn Progress,
) -> Result<(Vec<Evaluated>, Vec<String>)> {
    let mut evaluated = Vec::new();
    let mut warnings = Vec::new();
    let count = experiments.datasets.len();
    for (k, d) in experiments.datasets.iter().enumerate() {
        let named = Prefixed {
            inner: progress,
            prefix: format!("{}: ", d.name),
        };
        let context = |e: Error| e.context(format!("dataset {:?}", d.name));
        let options = &experiments.options;
        if let Plan::Shard(shard, parts) = plan {
            if shard.part(count).contains(&k) {
                let mut whole = Plan::Shard(Shard::whole(), Vec::new());
                evaluate_files_planned(&d.files, options, &mut whole, &named).map_err(context)?;
                parts.extend(whole.into_parts());
            }
            continue;
        }
        let fe = evaluate_files_planned(&d.files, options, plan, &named)
            .map_err(context)?
            .expect("an evaluation of a whole or merged plan");
        warnings.extend(fe.run.warnings.iter().map(|w| format!("{}: {w}", d.name)));
        evaluated.push((d.name.clone(), fe));
    }
    Ok((evaluated, warnings))
}
