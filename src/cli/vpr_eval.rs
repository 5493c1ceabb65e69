//! `submerge vpr-eval`: the VPR tutorial's metrics for similarity matrices or descriptors.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use ndarray::Array2;
use serde_json::{Map, Value, json};
use submerge::input::descriptors::read_descriptor_file;
use submerge::input::npy::read_matrix;
use submerge::report::figures::{PrLine, pr_figure};
use submerge::report::write_atomic;
use submerge::vpr_eval::ground_truth::read_vpr_ground_truth;
use submerge::vpr_eval::{Layout, VprResult, evaluate_matrix};

use super::args::VprEvalArgs;
use super::evaluate::parse_named;

/// A similarity matrix `s[db, query]`.
fn read_similarity(path: &PathBuf, layout: Layout, distance: bool) -> Result<Array2<f64>> {
    let file =
        std::fs::File::open(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let m = read_matrix(
        &mut std::io::BufReader::new(file),
        &path.display().to_string(),
    )?;
    let (rows, cols) = (m.rows(), m.dim());
    let sign = if distance { -1.0 } else { 1.0 };
    let mut s = match layout {
        Layout::QueryByDb => Array2::zeros((cols, rows)),
        Layout::DbByQuery => Array2::zeros((rows, cols)),
    };
    let mut buf = vec![0.0; cols];
    for r in 0..rows {
        m.row_into(r, &mut buf);
        for (c, &v) in buf.iter().enumerate() {
            match layout {
                Layout::QueryByDb => s[[c, r]] = sign * v,
                Layout::DbByQuery => s[[r, c]] = sign * v,
            }
        }
    }
    Ok(s)
}

/// Cosine similarities `s[db, query]` of two descriptor files.
fn descriptor_similarity(db: &PathBuf, queries: &PathBuf) -> Result<Array2<f64>> {
    let d = read_descriptor_file(db)?;
    let q = read_descriptor_file(queries)?;
    if d.matrix.dim() != q.matrix.dim() {
        bail!(
            "{} has {}-D descriptors but {} has {}-D",
            db.display(),
            d.matrix.dim(),
            queries.display(),
            q.matrix.dim()
        );
    }
    let unit = |m: &submerge::descriptors::DescriptorMatrix, p: &PathBuf| -> Result<Array2<f64>> {
        let mut a = Array2::zeros((m.rows(), m.dim()));
        for r in 0..m.rows() {
            let row = m.row_f64(r);
            let n = row.iter().map(|x| x * x).sum::<f64>().sqrt();
            if n == 0.0 {
                bail!(
                    "{}: row {r} is all zeros: its cosine similarity is undefined",
                    p.display()
                );
            }
            for (c, v) in row.iter().enumerate() {
                a[[r, c]] = v / n;
            }
        }
        Ok(a)
    };
    let a = unit(&d.matrix, db)?;
    let b = unit(&q.matrix, queries)?;
    Ok(a.dot(&b.t()))
}

fn result_json(name: &str, r: &VprResult) -> Value {
    let mut rk = Map::new();
    for (k, v) in &r.recall_at_k {
        rk.insert(k.to_string(), v.map_or(Value::Null, |x| json!(x)));
    }
    let mut out = json!({
        "name": name,
        "auc": r.auc,
        "r_at_100p": r.r_at_100p,
        "recall_at_k": Value::Object(rk),
        "curve": r.curve.iter().map(|p| json!({
            "threshold": p.threshold, "precision": p.precision, "recall": p.recall
        })).collect::<Vec<_>>(),
    });
    if let Some(p) = r.at_threshold {
        out["at_threshold"] =
            json!({"threshold": p.threshold, "precision": p.precision, "recall": p.recall});
    }
    out
}

/// Runs `vpr-eval`.
pub fn run(a: &VprEvalArgs) -> Result<()> {
    if a.k.contains(&0) {
        bail!("--k: expected positive integers");
    }
    if let Some(p) = &a.plot
        && !matches!(p.extension().and_then(|e| e.to_str()), Some("png" | "svg"))
    {
        bail!("--plot {}: expected a .png or .svg file name", p.display());
    }
    let mut matrices: Vec<(String, Array2<f64>)> = Vec::new();
    for spec in &a.similarity {
        let (name, path) = parse_named(spec)?;
        matrices.push((name, read_similarity(&path, a.layout, a.distance)?));
    }
    if !a.database.is_empty() && a.database.len() != a.queries.len() {
        bail!(
            "--database and --queries: expected one query file per database file, found {} and {}",
            a.database.len(),
            a.queries.len()
        );
    }
    for (spec, q) in a.database.iter().zip(&a.queries) {
        let (name, path) = parse_named(spec)?;
        matrices.push((name, descriptor_similarity(&path, q)?));
    }
    if matrices.is_empty() {
        bail!("give --similarity NAME=PATH or --database NAME=PATH --queries PATH");
    }
    // descriptor matrices are computed db x query already
    let layout_of = |k: usize| {
        if k < a.similarity.len() {
            a.layout
        } else {
            Layout::DbByQuery
        }
    };
    let mut results = Vec::new();
    for (k, (name, s)) in matrices.iter().enumerate() {
        let (n_db, n_q) = s.dim();
        let gt = read_vpr_ground_truth(&a.gt, layout_of(k), n_db, n_q)?;
        let soft = match &a.gt_soft {
            Some(p) => Some(read_vpr_ground_truth(p, layout_of(k), n_db, n_q)?),
            None => None,
        };
        let r = evaluate_matrix(s, &gt, soft.as_ref(), a.mode, a.thresholds, &a.k, a.at)
            .with_context(|| name.to_string())?;
        results.push((name.clone(), r));
    }
    println!(
        "{:<16} {:>8} {:>8} {}",
        "method",
        "AUC",
        "R@100P",
        a.k.iter()
            .map(|k| format!("{:>8}", format!("R@{k}")))
            .collect::<String>()
    );
    for (name, r) in &results {
        let rk: String = r
            .recall_at_k
            .iter()
            .map(|(_, v)| v.map_or(format!("{:>8}", "-"), |x| format!("{x:>8.4}")))
            .collect();
        println!("{name:<16} {:>8.4} {:>8.4} {rk}", r.auc, r.r_at_100p);
    }
    if let Some(path) = &a.json {
        let mut doc = result_json(&results[0].0, &results[0].1);
        doc["mode"] = json!(a.mode.to_string());
        doc["methods"] = Value::Array(results.iter().map(|(n, r)| result_json(n, r)).collect());
        let mut text = serde_json::to_string_pretty(&doc)?;
        text.push('\n');
        write_atomic(path, text.as_bytes())?;
    }
    if let Some(path) = &a.plot {
        let methods: Vec<PrLine> = results
            .iter()
            .map(|(n, r)| {
                (
                    n.clone(),
                    r.auc,
                    r.curve.iter().map(|p| (p.recall, p.precision)).collect(),
                )
            })
            .collect();
        let fig = pr_figure(&format!("precision-recall ({} mode)", a.mode), &methods)?;
        if path.extension().and_then(|e| e.to_str()) == Some("svg") {
            write_atomic(path, fig.svg.as_bytes())?;
        } else {
            write_atomic(path, &fig.png)?;
        }
    }
    Ok(())
}
