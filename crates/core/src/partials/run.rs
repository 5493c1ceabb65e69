//! A shard of a request run to its partial ([`run_shard`]), and partials merged into the
//! request's whole result ([`merge`]).

use std::path::PathBuf;

use super::partial::{Body, Fingerprint, Partial, Request, check_set, check_unchanged};
use crate::error::{Error, Result};
use crate::evaluate::{Evaluated, Experiments, evaluate_experiments};
use crate::evaluate::{FileEvaluation, evaluate_files_planned};
use crate::progress::{Progress, timed};
use crate::shards::{Plan, Shard};
use crate::vpr_eval::{VprEvalReport, benchmark_from_parts, vpr_eval_files_planned};

/// Computes shard `shard` of `request`: the partial result of its heavy stage, with the
/// fingerprint of its inputs.
pub fn run_shard(request: Request, shard: Shard, progress: &dyn Progress) -> Result<Partial> {
    let fingerprint = timed(progress, "fingerprint of the inputs", || {
        Fingerprint::of(request.clone(), shard)
    })?;
    let body = match &request {
        Request::VprEval { files, options } => {
            let mut plan = Plan::Shard(shard, Vec::new());
            vpr_eval_files_planned(files, options, &mut plan, progress)?;
            Body::VprEval(plan.into_parts())
        }
        Request::Evaluate { files, options } => {
            let mut plan = Plan::Shard(shard, Vec::new());
            evaluate_files_planned(files, options, &mut plan, progress)?;
            Body::Evaluate(plan.into_parts())
        }
        Request::Report { experiments, .. } => {
            let mut plan = Plan::Shard(shard, Vec::new());
            evaluate_experiments(experiments, &mut plan, progress)?;
            Body::Report(plan.into_parts())
        }
    };
    Ok(Partial {
        fingerprint,
        shard,
        body,
    })
}

/// The whole result of a request, from the partials of all its shards.
#[derive(Debug)]
pub enum Merged {
    /// `vpr-eval`'s report.
    VprEval(VprEvalReport),
    /// `evaluate`'s evaluation.
    Evaluate(Box<FileEvaluation>),
    /// `report`'s evaluations, before its summary and figures (`submerge-report`).
    Report {
        /// What the report's `experiments.toml` held.
        experiments: Box<Experiments>,
        /// Each dataset's name and evaluation, in the file's order.
        evaluated: Vec<Evaluated>,
        /// Warnings of the evaluations.
        warnings: Vec<String>,
        /// The title of its `report.html`.
        title: String,
    },
}

/// Reads the partial files `paths` (every shard of one request, in any order), checks that
/// they are one whole run and that its inputs are unchanged, and computes the request's
/// result with their merged heavy stage: the document of one process, byte for byte.
pub fn merge(paths: &[PathBuf], progress: &dyn Progress) -> Result<Merged> {
    let partials = timed(progress, "read the partials", || {
        paths
            .iter()
            .map(|p| Ok((p.clone(), Partial::read(p)?)))
            .collect::<Result<Vec<_>>>()
    })?;
    let partials = check_set(partials)?;
    let fingerprint = partials[0].fingerprint.clone();
    timed(progress, "fingerprint of the inputs", || {
        check_unchanged(&partials)
    })?;
    let bodies = partials.into_iter().map(|p| p.body);
    match fingerprint.request {
        Request::VprEval { files, options } => {
            let parts = merged_parts(bodies, |b| match b {
                Body::VprEval(s) => Some(s),
                _ => None,
            })?;
            let mut merged = fold_each(parts, |a, b| a.merge(b, &options))?;
            if let Some(r) = benchmark_from_parts(&files, &options, &mut merged, progress)? {
                return Ok(Merged::VprEval(r));
            }
            let mut plan = Plan::Merged(merged);
            let report = vpr_eval_files_planned(&files, &options, &mut plan, progress)?;
            plan.check_used()?;
            Ok(Merged::VprEval(report))
        }
        Request::Evaluate { files, options } => {
            let parts = merged_parts(bodies, |b| match b {
                Body::Evaluate(d) => Some(d),
                _ => None,
            })?;
            let mut plan = Plan::Merged(fold_each(parts, |a, b| Ok(a.merge(b)))?);
            let evaluation = evaluate_files_planned(&files, &options, &mut plan, progress)?;
            plan.check_used()?;
            Ok(Merged::Evaluate(Box::new(
                evaluation.expect("a merged evaluation"),
            )))
        }
        Request::Report {
            experiments, title, ..
        } => {
            // each shard holds its own datasets' distances: in shard order, they are all
            let mut all = Vec::new();
            for body in bodies {
                match body {
                    Body::Report(parts) => all.extend(parts),
                    _ => return Err(mixed()),
                }
            }
            let mut plan = Plan::Merged(all.into());
            let (evaluated, warnings) = evaluate_experiments(&experiments, &mut plan, progress)?;
            plan.check_used()?;
            Ok(Merged::Report {
                experiments,
                evaluated,
                warnings,
                title,
            })
        }
    }
}

/// Each part's values in every shard (never none: every shard holds every part), merged
/// in shard order by `merge`.
fn fold_each<T>(
    parts: Vec<Vec<T>>,
    merge: impl Fn(T, T) -> Result<T>,
) -> Result<std::collections::VecDeque<T>> {
    parts
        .into_iter()
        .map(|shards| {
            let mut all = shards.into_iter();
            let first = all.next().ok_or_else(mixed)?;
            all.try_fold(first, &merge)
        })
        .collect()
}

fn mixed() -> Error {
    Error::Mismatch("partials of one request hold different kinds of results".into())
}

/// The parts of every shard's body (`take` picks them out), regrouped: for each part (a
/// method, a descriptor), its value in every shard, in shard order.
fn merged_parts<T>(
    bodies: impl Iterator<Item = Body>,
    take: impl Fn(Body) -> Option<Vec<T>>,
) -> Result<Vec<Vec<T>>> {
    let mut parts: Option<Vec<Vec<T>>> = None;
    for body in bodies {
        let mine = take(body).ok_or_else(mixed)?;
        let Some(all) = &mut parts else {
            parts = Some(mine.into_iter().map(|p| vec![p]).collect());
            continue;
        };
        if mine.len() != all.len() {
            return Err(Error::Mismatch(
                "partials of one request hold different numbers of results".into(),
            ));
        }
        all.iter_mut().zip(mine).for_each(|(all, p)| all.push(p));
    }
    Ok(parts.unwrap_or_default())
}
