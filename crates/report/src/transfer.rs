//! The threshold-transfer table of a report (SPEC step 10) as cells and words; its rows and
//! the threshold a new run would be joined at are [`submerge_core::sweep::transfer`](mod@submerge_core::sweep::transfer).

pub use submerge_core::input::summary::transferred_threshold;
pub use submerge_core::sweep::transfer::{
    DEFAULT_TARGET_PRECISION, TransferRow, TransferredJson, TransferredThreshold, short,
    threshold_in, transfer_row,
};

/// A coverage and precision as one cell: `0.2410 / 1.0000`, `0.0000 / -` when nothing
/// is joined.
pub fn state_cell(t: &TransferredJson) -> String {
    match t.precision {
        Some(p) => format!("{:.4} / {p:.4}", t.coverage),
        None => format!("{:.4} / -", t.coverage),
    }
}

/// The transfer table as cells: header, then one row per rule and descriptor.
pub fn transfer_cells(
    datasets: &[String],
    rows: &[TransferRow],
) -> (Vec<String>, Vec<Vec<String>>) {
    let mut header = vec!["rule".to_string(), "descriptor".to_string()];
    header.extend(datasets.iter().cloned());
    header.extend(["mean coverage", "worst precision"].map(String::from));
    let cells = rows
        .iter()
        .map(|r| {
            let mut row = vec![
                r.rule.clone(),
                r.descriptor.clone().unwrap_or_else(|| "-".into()),
            ];
            row.extend(
                datasets
                    .iter()
                    .map(|d| r.datasets.get(d).map_or("-".into(), state_cell)),
            );
            row.push(format!("{:.4}", r.mean_coverage));
            row.push(r.worst_precision.map_or("-".into(), |p| format!("{p:.4}")));
            row
        })
        .collect();
    (header, cells)
}

/// The sentence that says what the transfer table holds, for a target precision.
pub fn transfer_caption(target: f64) -> String {
    let target = short(target);
    format!(
        "Threshold transfer at target precision {target}: each dataset joined at the \
         threshold the other datasets choose (the smallest of their largest thresholds \
         with precision >= {target}); coverage / precision, '-' where nothing is joined."
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_of_a_row() {
        let mut datasets = std::collections::BTreeMap::new();
        let at = |threshold, coverage, precision| TransferredJson {
            threshold,
            coverage,
            precision,
        };
        datasets.insert("A".to_string(), at(None, 0.0, None));
        datasets.insert("C".to_string(), at(Some(0.2), 1.0, Some(1.0 / 3.0)));
        let row = TransferRow {
            rule: "vpr".into(),
            descriptor: Some("d".into()),
            target_precision: 1.0,
            threshold_from_all: None,
            datasets,
            mean_coverage: 1.0 / 3.0,
            worst_precision: Some(1.0 / 3.0),
        };
        let (header, cells) = transfer_cells(&["A".into(), "B".into(), "C".into()], &[row]);
        assert_eq!(header.len(), 7);
        assert_eq!(cells[0][2], "0.0000 / -");
        assert_eq!(cells[0][3], "-");
        assert_eq!(cells[0][4], "1.0000 / 0.3333");
        assert_eq!(cells[0][6], "0.3333");
    }
}
