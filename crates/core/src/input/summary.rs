//! A report's `summary.json` read back: the threshold it transfers to a rule and
//! descriptor, for `join --from-summary`.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::rules::Rule;
use crate::sweep::transfer::{TransferRow, TransferredThreshold, threshold_in};

/// The part of `summary.json` that [`transferred_threshold`] reads.
#[derive(Debug, Deserialize)]
struct SummaryTransfer {
    #[serde(default)]
    datasets: Vec<String>,
    parameters: Option<SummaryMetric>,
    transfer: Option<Vec<TransferRow>>,
}

/// The descriptor metric of a summary's parameters.
#[derive(Debug, Deserialize)]
struct SummaryMetric {
    metric: String,
}

/// The threshold `summary` (a report's `summary.json`) transfers to `rule` and
/// `descriptor`: to the dataset `held_out` (chosen by the others), or with none named to
/// a new run (chosen by all of them).
pub fn transferred_threshold(
    summary: &Path,
    rule: &Rule,
    descriptor: Option<&str>,
    held_out: Option<&str>,
) -> Result<TransferredThreshold> {
    let text = crate::input::text::read_text(summary)?;
    let doc: SummaryTransfer = serde_json::from_str(&text).map_err(|e| {
        Error::line(
            summary,
            e.line(),
            format!("expected a report's summary.json: {e}"),
        )
    })?;
    let rows = doc.transfer.ok_or_else(|| {
        Error::file(
            summary,
            "has no \"transfer\": make it with `submerge report` of this version",
        )
    })?;
    let mut found = threshold_in(&rows, doc.datasets.len(), rule, descriptor, held_out)
        .map_err(|e| Error::file(summary, e.to_string()))?;
    found.origin = format!("{} in {}", found.origin, summary.display());
    found.summary = Some(summary.to_path_buf());
    found.metric = match doc.parameters {
        Some(p) => Some(
            p.metric
                .parse()
                .map_err(|e: Error| Error::file(summary, e.to_string()))?,
        ),
        None => None,
    };
    Ok(found)
}
