//! `submerge vpr-eval`: the VPR tutorial's metrics for similarity matrices or descriptors.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use ndarray::Array2;
use std::collections::BTreeMap;

use serde::Serialize;
use submerge_core::descriptors::Metric;
use submerge_core::evaluate::prepare;
use submerge_core::ground_truth::{AdjacencyParams, AssociationParams};
use submerge_core::input::descriptors::read_descriptor_file;
use submerge_core::input::ground_truth::read_ground_truth;
use submerge_core::input::npy::read_matrix;
use submerge_core::input::trajectory::read_multimap;
use submerge_core::report::figures::{PrLine, pr_figure};
use submerge_core::report::{write_atomic, write_atomic_with};
use submerge_core::vpr_eval::ground_truth::read_vpr_ground_truth;
use submerge_core::vpr_eval::sequence::{
    SequenceParams, evaluate_sequence, similarity_matrix, two_sequences,
};
use submerge_core::vpr_eval::{Layout, PrPoint, VprResult, evaluate_matrix};

use super::args::VprEvalArgs;
use super::evaluate::parse_named;
use super::progress::Bar;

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
fn descriptor_similarity(db: &std::path::Path, queries: &std::path::Path) -> Result<Array2<f64>> {
    let d = read_descriptor_file(db)?;
    let q = read_descriptor_file(queries)?;
    warn_zero_rows(db, &d.matrix);
    warn_zero_rows(queries, &q.matrix);
    let (dr, qr): (Vec<usize>, Vec<usize>) = (
        (0..d.matrix.rows()).collect(),
        (0..q.matrix.rows()).collect(),
    );
    similarity_matrix((&d.matrix, &dr), (&q.matrix, &qr), Metric::Cosine)
        .with_context(|| format!("{} against {}", db.display(), queries.display()))
}

/// Prints the warning for a descriptor file with all-zero rows (blank images), if any.
fn warn_zero_rows(path: &std::path::Path, matrix: &submerge_core::descriptors::DescriptorMatrix) {
    if let Some(w) = submerge_core::descriptors::zero_rows_warning(path, matrix) {
        eprintln!("warning: {w}");
    }
}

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

/// The `--json` document: the first method's results at the top level (the shape SPEC.md
/// gives), and with several methods all of them under `methods`.
#[derive(Serialize)]
struct Doc<'a> {
    #[serde(flatten)]
    first: MethodOut<'a>,
    mode: String,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    methods: Vec<MethodOut<'a>>,
}

/// At most about 4,000 points of a curve, for drawing only: a point is kept when recall or
/// precision moved by at least 1/4,000 since the last kept one.
fn thin(curve: &[PrPoint]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (k, p) in curve.iter().enumerate() {
        let keep = match out.last() {
            None => true,
            Some(&(r, q)) => {
                k + 1 == curve.len()
                    || (p.recall - r).abs() >= 2.5e-4
                    || (p.precision - q).abs() >= 2.5e-4
            }
        };
        if keep {
            out.push((p.recall, p.precision));
        }
    }
    out
}

/// A trajectory's frames with ground truth, and its descriptor files matched to them.
fn load_sequence(
    (slam, unit): (&std::path::Path, Option<submerge_core::input::TimeUnit>),
    gt_path: &std::path::Path,
    format: Option<submerge_core::input::ground_truth::GtFormat>,
    times: Option<&std::path::Path>,
    descriptors: &[PathBuf],
) -> Result<(
    submerge_core::evaluate::Prepared,
    Vec<submerge_core::input::descriptors::DescriptorFile>,
)> {
    let trajectory = read_multimap(slam, unit)?;
    if let Some(r) = &trajectory.repeated {
        eprintln!("warning: {}", r.warning());
    }
    let (gt, _) = read_ground_truth(gt_path, format, times)?;
    for w in gt.warnings(gt_path) {
        eprintln!("warning: {w}");
    }
    let files = descriptors
        .iter()
        .map(|p| read_descriptor_file(p))
        .collect::<submerge_core::Result<Vec<_>>>()?;
    for (p, f) in descriptors.iter().zip(&files) {
        warn_zero_rows(p, &f.matrix);
    }
    let refs: Vec<_> = files.iter().collect();
    let association = AssociationParams::default();
    let prepared = prepare(
        &trajectory,
        &gt,
        &gt_path.display().to_string(),
        &refs,
        &association,
    )?;
    if let Some(w) = prepared.frames_without_gt_warning(&gt, &trajectory, &association) {
        eprintln!("warning: {}: {w}", slam.display());
    }
    Ok((prepared, files))
}

/// One sequence against itself (or against a query sequence), for every descriptor file.
fn sequence(a: &VprEvalArgs, slam: &std::path::Path) -> Result<Vec<(String, VprResult)>> {
    if a.descriptors.is_empty() {
        bail!("--slam needs --descriptors NAME=PATH");
    }
    let named: Vec<(String, PathBuf)> = a
        .descriptors
        .iter()
        .map(|s| parse_named(s))
        .collect::<Result<_>>()?;
    let db_paths: Vec<PathBuf> = named.iter().map(|(_, p)| p.clone()).collect();
    let (prepared, files) = load_sequence(
        (slam, a.slam_time_unit),
        &a.gt,
        a.gt_format,
        a.gt_times.as_deref(),
        &db_paths,
    )?;
    let adjacency = AdjacencyParams {
        eps_dist: a.eps_dist,
        eps_rot_deg: a.eps_rot,
    };
    if let Some(qslam) = &a.query_slam {
        let qgt = a
            .query_gt
            .as_ref()
            .context("--query-slam needs --query-gt")?;
        if a.query_descriptors.len() != named.len() {
            bail!(
                "--query-descriptors: expected one file per --descriptors method ({}), found {}",
                named.len(),
                a.query_descriptors.len()
            );
        }
        let (qprep, qfiles) = load_sequence(
            (qslam, a.slam_time_unit),
            qgt,
            None,
            None,
            &a.query_descriptors,
        )?;
        let mut out = Vec::new();
        for (k, (name, _)) in named.iter().enumerate() {
            let (s, gt) = two_sequences(
                (&prepared.run.gt_poses, &files[k].matrix, &prepared.rows[k]),
                (&qprep.run.gt_poses, &qfiles[k].matrix, &qprep.rows[k]),
                &adjacency,
                a.metric,
            )?;
            let r = evaluate_matrix(&s, &gt, None, a.mode, a.thresholds, &a.k, a.at)
                .with_context(|| name.clone())?;
            out.push((name.clone(), r));
        }
        return Ok(out);
    }
    let params = SequenceParams {
        exclude_window: a.exclude_window,
        adjacency,
        metric: a.metric,
    };
    let bar = Bar::new(false);
    let mut out = Vec::new();
    for (((name, _), file), rows) in named.iter().zip(&files).zip(&prepared.rows) {
        let r = evaluate_sequence(
            &prepared.run.timestamps,
            &prepared.run.gt_poses,
            &file.matrix,
            rows,
            &params,
            a.mode,
            a.thresholds,
            &a.k,
            a.at,
            &bar,
        )
        .with_context(|| name.clone())?;
        out.push((name.clone(), r));
    }
    Ok(out)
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
    let mut results: Vec<(String, VprResult)> = Vec::new();
    if let Some(slam) = &a.slam {
        results = sequence(a, slam)?;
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
    if matrices.is_empty() && results.is_empty() {
        bail!(
            "give --similarity NAME=PATH, --database NAME=PATH --queries PATH, or --slam PATH --descriptors NAME=PATH"
        );
    }
    // descriptor matrices are computed db x query already
    let layout_of = |k: usize| {
        if k < a.similarity.len() {
            a.layout
        } else {
            Layout::DbByQuery
        }
    };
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
    let at_header = a.at.map_or(String::new(), |t| {
        format!(" {:>10} {:>10}", format!("P@{t}"), format!("R@{t}"))
    });
    println!(
        "{:<16} {:>8} {:>8} {}{at_header}",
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
        let at = r.at_threshold.map_or(String::new(), |p| {
            format!(" {:>10.4} {:>10.4}", p.precision, p.recall)
        });
        println!("{name:<16} {:>8.4} {:>8.4} {rk}{at}", r.auc, r.r_at_100p);
    }
    if let Some(path) = &a.json {
        let doc = Doc {
            first: MethodOut::new(&results[0].0, &results[0].1),
            mode: a.mode.to_string(),
            methods: if results.len() > 1 {
                results.iter().map(|(n, r)| MethodOut::new(n, r)).collect()
            } else {
                Vec::new()
            },
        };
        write_atomic_with(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &doc).map_err(std::io::Error::other)?;
            w.write_all(b"\n")
        })?;
    }
    if let Some(path) = &a.plot {
        let methods: Vec<PrLine> = results
            .iter()
            .map(|(n, r)| (n.clone(), r.auc, thin(&r.curve)))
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
