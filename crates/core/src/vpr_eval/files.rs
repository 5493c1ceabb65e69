//! `vpr-eval` as one call on files, in its three forms: similarity matrices with a
//! ground-truth matrix; a database and a query descriptor file (cosine similarities); or a
//! SLAM sequence with its ground truth and descriptors, against itself or against a query
//! sequence. [`vpr_eval_files`] returns a [`VprEvalReport`] of every method, which writes
//! its JSON document and table.

use std::collections::VecDeque;
use std::ops::Range;
use std::path::{Path, PathBuf};

use ndarray::Array2;

use super::benchmark::pass::Sums;
use super::benchmark::{Positives, Prepared, Truth};
use super::ground_truth::read_vpr_ground_truth;
use super::sequence::{
    Acc, check_shape, evaluate_sequence_planned, similarity_matrix, two_sequences,
};
use super::{Layout, Mode, Thresholds, VprResult, evaluate_matrix};
use crate::descriptors::{DenseMatrix, Metric, zero_rows_message, zero_rows_warning};
use crate::error::{Error, Result, ResultExt};
use crate::ground_truth::{AdjacencyParams, AssociationParams};
use crate::input::TimeUnit;
use crate::input::descriptors::{
    DescriptorFile, read_descriptor_file, read_descriptor_file_unchecked,
};
use crate::input::ground_truth::GtFormat;
use crate::input::npy::{read_matrix, row_layout};
use crate::input::positions::{Positions, read_positions, read_positions_npz};
use crate::progress::{Progress, Warnings, timed};
use crate::run::{LoadedRun, RunFiles, RunInputs};
use crate::shards::{Plan, Shard};

/// Where the inputs of `vpr-eval` are: any of the three forms, all judged against `gt`.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct VprEvalFiles {
    /// The ground truth: a matrix for the first two forms, a trajectory's for the third.
    pub gt: PathBuf,
    /// A soft ground-truth matrix (first two forms).
    pub gt_soft: Option<PathBuf>,
    /// Similarity (or distance) matrices, by method name.
    pub similarity: Vec<(String, PathBuf)>,
    /// How the matrix files are laid out.
    pub layout: Layout,
    /// The matrices hold distances (lower = more similar), not similarities.
    pub distance: bool,
    /// Database descriptor files, by method name, each with the query file of `queries`.
    pub database: Vec<(String, PathBuf)>,
    /// The query descriptor file of each database file.
    pub queries: Vec<PathBuf>,
    /// A SLAM trajectory whose frames are matched against each other.
    pub slam: Option<PathBuf>,
    /// Overrides the detection of the trajectories' time unit.
    pub slam_time_unit: Option<TimeUnit>,
    /// The descriptors of the trajectory's frames, by method name.
    pub descriptors: Vec<(String, PathBuf)>,
    /// The format of the trajectory's ground truth (detected when `None`).
    pub gt_format: Option<GtFormat>,
    /// The KITTI times file of the trajectory's ground truth.
    pub gt_times: Option<PathBuf>,
    /// A query trajectory, matched against `slam` instead of `slam` against itself.
    pub query_slam: Option<PathBuf>,
    /// The query trajectory's ground truth.
    pub query_gt: Option<PathBuf>,
    /// The query trajectory's descriptor file of each method of `descriptors`.
    pub query_descriptors: Vec<PathBuf>,
    /// The benchmark form's ground truth: an `.npz` with the positions of both sets
    /// (`utmDb`, `utmQ`, optionally `posDistThr`).
    pub positions: Option<PathBuf>,
    /// The benchmark form's ground truth: the database images' positions.
    pub db_positions: Option<PathBuf>,
    /// The benchmark form's ground truth: the queries' positions.
    pub query_positions: Option<PathBuf>,
}

/// The parameters of `vpr-eval`; `Default` gives the command line's.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct VprEvalOptions {
    /// Every entry a decision (`multi`) or each query's best (`single`).
    pub mode: Mode,
    /// Every distinct value, or N linearly spaced thresholds.
    pub thresholds: Thresholds,
    /// The K of Recall@K, each positive.
    pub k: Vec<usize>,
    /// Precision and recall at this threshold too.
    pub at: Option<f64>,
    /// Sequence pairs closer in time than this (seconds) are left out.
    pub exclude_window: f64,
    /// `eps_dist` and `eps_rot` of a true match between sequence frames.
    pub adjacency: AdjacencyParams,
    /// The descriptor metric of the sequence forms and of the benchmark form.
    pub metric: Metric,
    /// The N of R@N (the benchmark form), each positive.
    pub recall_values: Vec<usize>,
    /// The radius of a positive in the benchmark form (`None`: the positions archive's
    /// `posDistThr`, else 25).
    pub radius: Option<f64>,
}

impl Default for VprEvalOptions {
    fn default() -> Self {
        VprEvalOptions {
            mode: Mode::Multi,
            thresholds: Thresholds::Exact,
            k: vec![1, 5, 10],
            at: None,
            exclude_window: 30.0,
            adjacency: AdjacencyParams::default(),
            metric: Metric::Cosine,
            recall_values: vec![1, 5, 10, 20],
            radius: None,
        }
    }
}

impl VprEvalOptions {
    /// Fails, naming the field, when a parameter is outside its range.
    pub fn validate(&self) -> Result<()> {
        if self.k.contains(&0) {
            return Err(Error::parameter("k", "expected positive integers"));
        }
        if self.recall_values.is_empty() || self.recall_values.contains(&0) {
            return Err(Error::parameter(
                "recall_values",
                "expected one or more positive integers",
            ));
        }
        if let Some(r) = self.radius
            && !(r.is_finite() && r > 0.0)
        {
            return Err(Error::parameter(
                "radius",
                format!("expected a positive distance, found {r}"),
            ));
        }
        if self.at.is_some_and(|t| !t.is_finite()) {
            return Err(Error::parameter("at", "expected a finite threshold"));
        }
        if let Thresholds::Linear(n) = self.thresholds
            && n < 2
        {
            return Err(Error::parameter(
                "thresholds",
                format!("expected at least 2 linearly spaced thresholds, found {n}"),
            ));
        }
        Ok(())
    }

    /// The metrics of one similarity matrix.
    fn matrix(
        &self,
        s: &Array2<f64>,
        gt: &Array2<bool>,
        soft: Option<&Array2<bool>>,
    ) -> Result<VprResult> {
        evaluate_matrix(s, gt, soft, self.mode, self.thresholds, &self.k, self.at)
    }
}

/// The results of every method, in the order given (sequences, matrices, descriptor
/// pairs), with the parameters that made them.
#[derive(Debug, Clone)]
pub struct VprEvalReport {
    /// Each method's name and results.
    pub methods: Vec<(String, VprResult)>,
    /// The parameters.
    pub options: VprEvalOptions,
    /// Warnings for the user (blank images, frames without ground truth).
    pub warnings: Vec<String>,
}

/// The inputs of `vpr-eval` once read from files, or given as arrays in memory (Python).
#[derive(Debug, Clone, Default)]
#[non_exhaustive]
pub struct VprEvalInputs {
    /// A sequence with ground truth and descriptors, matched against itself, or against the
    /// query sequence (whose descriptors are the same methods, in the same order).
    pub sequence: Option<(RunInputs, Option<RunInputs>)>,
    /// Similarity matrices `s[db, query]` (distances already negated), by method name.
    pub similarity: Vec<(String, Array2<f64>)>,
    /// Database and query descriptors, by method name (cosine similarities).
    pub descriptor_pairs: Vec<(String, DescriptorFile, DescriptorFile)>,
    /// The ground truth of the matrices.
    pub gt: Option<MatrixGroundTruth>,
    /// The soft ground truth of the matrices.
    pub gt_soft: Option<MatrixGroundTruth>,
    /// The positions of the database and the queries (the benchmark form).
    pub positions: Option<BenchmarkPositions>,
}

/// The ground truth of the benchmark form: the positions of the database images and of the
/// queries, and the radius their file gives (`posDistThr`).
#[derive(Debug, Clone, Default)]
#[non_exhaustive]
pub struct BenchmarkPositions {
    /// The database images' positions, in descriptor row order.
    pub database: Positions,
    /// The queries' positions, in descriptor row order.
    pub queries: Positions,
    /// The radius of the positions file, if it has one.
    pub radius: Option<f64>,
}

impl BenchmarkPositions {
    /// Reads `positions` (both sets in one `.npz`) or `db_positions` and `query_positions`.
    pub fn read(files: &VprEvalFiles) -> Result<Option<BenchmarkPositions>> {
        let read = |p: &Option<PathBuf>| p.as_deref().map(read_positions).transpose();
        let (db, queries) = (read(&files.db_positions)?, read(&files.query_positions)?);
        BenchmarkPositions::from_parts(files.positions.as_deref(), db, queries)
    }

    /// The positions of an archive (`positions`, both sets in one `.npz`), or of the two sets
    /// read already; any other combination is refused.
    pub fn from_parts(
        archive: Option<&Path>,
        database: Option<Positions>,
        queries: Option<Positions>,
    ) -> Result<Option<BenchmarkPositions>> {
        match (archive, database, queries) {
            (None, None, None) => Ok(None),
            (Some(npz), None, None) => {
                let a = read_positions_npz(npz)?;
                Ok(Some(BenchmarkPositions {
                    database: a.database,
                    queries: a.queries,
                    radius: a.radius,
                }))
            }
            (None, Some(database), Some(queries)) => Ok(Some(BenchmarkPositions {
                database,
                queries,
                radius: None,
            })),
            (Some(_), _, _) => Err(Error::parameters(&["positions", "db_positions", "query_positions"], 
                "give `positions` (one .npz with utmDb and utmQ) or `db_positions` and `query_positions`, not both".into(),
            )),
            _ => Err(Error::parameters(&["db_positions", "query_positions"], 
                "`db_positions` and `query_positions` go together: give both".into(),
            )),
        }
    }

    /// The positives within the options' radius (else the file's, else 25).
    fn positives(&self, options: &VprEvalOptions) -> Result<Positives> {
        let radius = options.radius.or(self.radius).unwrap_or(25.0);
        Positives::search(&self.database, &self.queries, radius)
    }
}

/// The ground truth of similarity matrices: a file (VPR-Bench CSV or boolean `.npy`) in a
/// layout, or a boolean matrix.
#[derive(Debug, Clone)]
pub enum MatrixGroundTruth {
    /// A file, laid out as the similarity files are.
    File(PathBuf, Layout),
    /// A matrix in `layout`, named by the label for messages.
    Matrix(String, Array2<bool>, Layout),
}

impl MatrixGroundTruth {
    /// The ground truth as `gt[db, query]` for a matrix of `n_db` x `n_query`.
    pub fn for_matrix(&self, n_db: usize, n_query: usize) -> Result<Array2<bool>> {
        match self {
            MatrixGroundTruth::File(path, layout) => {
                read_vpr_ground_truth(path, *layout, n_db, n_query)
            }
            MatrixGroundTruth::Matrix(label, m, layout) => {
                let m = match layout {
                    Layout::QueryByDb => m.t().to_owned(),
                    Layout::DbByQuery => m.clone(),
                };
                if m.dim() != (n_db, n_query) {
                    return Err(Error::Mismatch(format!(
                        "`{label}`: expected a ground truth of {n_db} database images x {n_query} queries, found {} x {}",
                        m.nrows(),
                        m.ncols()
                    )));
                }
                Ok(m)
            }
        }
    }
}

impl VprEvalInputs {
    /// Reads every file of `files`.
    pub fn read(files: &VprEvalFiles, progress: &dyn Progress) -> Result<VprEvalInputs> {
        let mut inputs = VprEvalInputs::default();
        check_database_queries(files.database.len(), files.queries.len())?;
        // the form first, so that a wrong combination is named before any file is read
        let with_positions = files.positions.is_some()
            || files.db_positions.is_some()
            || files.query_positions.is_some();
        if with_positions {
            let others = !files.gt.as_os_str().is_empty()
                || files.gt_soft.is_some()
                || files.slam.is_some()
                || !files.similarity.is_empty();
            check_positions_form(files.database.is_empty(), others)?;
        }
        inputs.positions = BenchmarkPositions::read(files)?;
        if let Some(slam) = &files.slam {
            inputs.sequence = Some(read_sequences(files, slam, progress)?);
        }
        for (name, path) in &files.similarity {
            let s = read_similarity(path, files.layout, files.distance)?;
            inputs.similarity.push((name.clone(), s));
        }
        for ((name, db), queries) in files.database.iter().zip(&files.queries) {
            // the benchmark form checks the database rows it reads (a shard: its own)
            let database = match with_positions {
                true => read_descriptor_file_unchecked(db),
                false => read_descriptor_file(db),
            };
            let (d, q) = timed(progress, "read descriptors", || {
                Ok::<_, Error>((database?, read_descriptor_file(queries)?))
            })?;
            inputs.descriptor_pairs.push((name.clone(), d, q));
        }
        let has_matrices = !inputs.similarity.is_empty() || !inputs.descriptor_pairs.is_empty();
        if has_matrices && inputs.positions.is_none() && !files.gt.as_os_str().is_empty() {
            inputs.gt = Some(MatrixGroundTruth::File(files.gt.clone(), files.layout));
        }
        inputs.gt_soft = files
            .gt_soft
            .clone()
            .map(|p| MatrixGroundTruth::File(p, files.layout));
        Ok(inputs)
    }
}

/// Fails unless positions come with database and query descriptors (`no_pairs` false) and
/// no other ground truth or form (`others` false).
fn check_positions_form(no_pairs: bool, others: bool) -> Result<()> {
    match (no_pairs, others) {
        (false, false) => Ok(()),
        (true, false) => Err(Error::parameters(&["database", "queries"], 
            "positions need `database` NAME=PATH and `queries` PATH".into(),
        )),
        (_, true) => Err(Error::parameters(&["gt", "gt_soft", "similarity", "slam"], 
            "positions are the ground truth of `database` NAME=PATH and `queries` PATH alone: give them without `gt`, `gt_soft`, `similarity` or `slam`".into(),
        )),
    }
}

/// Fails unless every database has its query set.
pub fn check_database_queries(databases: usize, queries: usize) -> Result<()> {
    match databases == queries {
        true => Ok(()),
        false => Err(Error::parameters(
            &["database", "queries"],
            format!(
                "`database` and `queries`: expected one query file per database file, found {databases} and {queries}"
            ),
        )),
    }
}

/// Evaluates every method of `files`.
pub fn vpr_eval_files(
    files: &VprEvalFiles,
    options: &VprEvalOptions,
    progress: &dyn Progress,
) -> Result<VprEvalReport> {
    vpr_eval_files_planned(files, options, &mut Plan::Whole, progress)
}

/// [`vpr_eval_files`] by `plan`: whole, one shard (of the database rows of database and
/// queries, or of the tile pairs of a sequence against itself; each method's part goes to
/// the plan, and the report has no methods), or with the merged parts of every shard.
pub fn vpr_eval_files_planned(
    files: &VprEvalFiles,
    options: &VprEvalOptions,
    plan: &mut Plan<VprEvalPart>,
    progress: &dyn Progress,
) -> Result<VprEvalReport> {
    options.validate()?;
    if files.slam.is_some() {
        // The place thresholds judge sequence frames only.
        options.adjacency.validate()?;
    }
    let inputs = VprEvalInputs::read(files, progress)?;
    vpr_eval_inputs_planned(inputs, options, plan, progress)
}

/// Evaluates every method of inputs read or given in memory: sequences, similarity
/// matrices, descriptor pairs, in that order.
pub fn vpr_eval_inputs(
    inputs: VprEvalInputs,
    options: &VprEvalOptions,
    progress: &dyn Progress,
) -> Result<VprEvalReport> {
    vpr_eval_inputs_planned(inputs, options, &mut Plan::Whole, progress)
}

/// [`vpr_eval_inputs`] by `plan` (see [`vpr_eval_files_planned`]).
pub fn vpr_eval_inputs_planned(
    inputs: VprEvalInputs,
    options: &VprEvalOptions,
    plan: &mut Plan<VprEvalPart>,
    progress: &dyn Progress,
) -> Result<VprEvalReport> {
    options.validate()?;
    let mut report = VprEvalReport {
        methods: Vec::new(),
        options: options.clone(),
        warnings: Vec::new(),
    };
    if let Some(positions) = &inputs.positions {
        let others = !inputs.similarity.is_empty()
            || inputs.sequence.is_some()
            || inputs.gt.is_some()
            || inputs.gt_soft.is_some();
        check_positions_form(inputs.descriptor_pairs.is_empty(), others)?;
        benchmark(
            positions,
            &inputs.descriptor_pairs,
            options,
            (plan, progress),
            &mut report,
        )?;
        return Ok(report);
    }
    let two_sequences = inputs.sequence.as_ref().is_some_and(|s| s.1.is_some());
    if !matches!(plan, Plan::Whole) && (!inputs.similarity.is_empty() || two_sequences) {
        return Err(Error::parameter(
            "shard",
            "shards split database and query descriptors (with positions or a ground-truth matrix) and a sequence against itself (slam); similarity matrices given as files and two sequences run in one process",
        ));
    }
    if options.radius.is_some() {
        return Err(Error::parameter(
            "radius",
            "the radius of a positive is for database and queries with positions (`positions`, or `db_positions` and `query_positions`)",
        ));
    }
    let pairs = &inputs.descriptor_pairs;
    if inputs.similarity.is_empty() && pairs.is_empty() && inputs.sequence.is_none() {
        return Err(Error::parameters(&["similarity", "database", "queries", "slam", "descriptors"], 
            "give `similarity` NAME=PATH, `database` NAME=PATH `queries` PATH, or `slam` PATH `descriptors` NAME=PATH".into(),
        ));
    }
    if let Some((run, queries)) = inputs.sequence {
        sequences(run, queries, options, (plan, progress), &mut report)?;
    }
    let mut matrices = inputs.similarity;
    for (name, db, queries) in pairs {
        if plan.is_shard() {
            // a shard checks the ground truth that its merge will need
            ground_truths(
                (&inputs.gt, &inputs.gt_soft),
                db.matrix.rows(),
                queries.matrix.rows(),
            )?;
        }
        let mut warnings = Warnings::new(progress);
        let s = descriptor_similarity_planned(db, queries, plan, &mut warnings)?;
        report.warnings.extend(warnings.into_list());
        matrices.extend(s.map(|s| (name.clone(), s)));
    }
    if plan.is_shard() {
        return Ok(report);
    }
    for (name, s) in &matrices {
        let (n_db, n_q) = s.dim();
        let (gt, soft) = ground_truths((&inputs.gt, &inputs.gt_soft), n_db, n_q)?;
        let r = options
            .matrix(s, &gt, soft.as_ref())
            .context(|| name.clone())?;
        report.methods.push((name.clone(), r));
    }
    Ok(report)
}

/// The ground truth and the soft one (`gts`) of a matrix of `n_db` x `n_q`, read.
fn ground_truths(
    gts: (&Option<MatrixGroundTruth>, &Option<MatrixGroundTruth>),
    n_db: usize,
    n_q: usize,
) -> Result<(Array2<bool>, Option<Array2<bool>>)> {
    let gt = gts
        .0
        .as_ref()
        .ok_or_else(|| Error::parameter("gt", "the similarity matrices need a ground truth"))?
        .for_matrix(n_db, n_q)?;
    let soft = match gts.1 {
        Some(g) => Some(g.for_matrix(n_db, n_q)?),
        None => None,
    };
    Ok((gt, soft))
}

/// The benchmark form: every descriptor pair against the positives of the positions.
fn benchmark(
    positions: &BenchmarkPositions,
    pairs: &[(String, DescriptorFile, DescriptorFile)],
    options: &VprEvalOptions,
    (plan, progress): (&mut Plan<VprEvalPart>, &dyn Progress),
    report: &mut VprEvalReport,
) -> Result<()> {
    let positives = timed(progress, "positives (k-d tree)", || {
        positions.positives(options)
    })?;
    let mut warnings = Warnings::new(progress);
    warnings.extend(positives_warnings(&positives));
    let shard = match plan {
        Plan::Shard(s, _) => Some(*s),
        _ => None,
    };
    for (name, db, queries) in pairs {
        check_positions(db, &positions.database)?;
        check_positions(queries, &positions.queries)?;
        check_database_rows(db, shard, &positives)?;
        let r = match benchmark_planned(
            dense(db)?,
            dense(queries)?,
            &positives,
            options,
            (plan, progress),
        )
        .context(|| name.clone())?
        {
            Some(r) => r,
            None => continue,
        };
        warnings.extend(zero_rows_warnings(options, (&db.path, &queries.path), &r));
        report.methods.push((name.clone(), r));
    }
    report.warnings.extend(warnings.into_list());
    Ok(())
}

/// Fails unless the database rows that a pass reads are finite: every row, or a shard's
/// own and those of the positives (whose similarities every shard computes).
fn check_database_rows(
    db: &DescriptorFile,
    shard: Option<Shard>,
    positives: &Positives,
) -> Result<()> {
    let Some(shard) = shard else {
        return db.check_rows(0..db.matrix.rows());
    };
    db.check_rows(shard.part(db.matrix.rows()))?;
    let mut rows: Vec<u32> = positives.of.concat();
    rows.sort_unstable();
    rows.dedup();
    db.check_row_list(&rows)
}

/// The database files that `shard` of `files` reads only in part, with the bytes it reads
/// (see [`crate::partials::Request::partial_reads`]): in the descriptor forms
/// (positions or a ground-truth matrix), the header and the shard's rows of each database
/// `.npy` file whose rows are read in place.
pub fn database_reads(files: &VprEvalFiles, shard: Shard) -> Vec<(PathBuf, Vec<Range<u64>>)> {
    if files.slam.is_some() || !files.similarity.is_empty() {
        return Vec::new();
    }
    let layouts = files
        .database
        .iter()
        .map(|(_, path)| (path, row_layout(path)));
    layouts
        .filter_map(|(path, layout)| {
            let layout = layout?;
            Some((path.clone(), layout.reads(shard.part(layout.rows))))
        })
        .collect()
}

/// What the positives of the benchmark form warn of: positions that are not in metres,
/// queries without a positive.
fn positives_warnings(positives: &Positives) -> Vec<String> {
    let mut warnings = Vec::new();
    let crowded = positives
        .of
        .iter()
        .filter(|p| 2 * p.len() > positives.database)
        .count();
    if 2 * crowded > positives.of.len() {
        warnings.push(format!(
            "{crowded} of {} queries have more than half of the database within {} of their position: expected positions in metres (UTM east, north); latitude and longitude in degrees make nearly every image a positive",
            positives.of.len(),
            positives.radius
        ));
    }
    if positives.queries_without() > 0 {
        warnings.push(format!(
            "{} of {} queries have no database image within {} of their position: they count as misses in R@N (as VPR-methods-evaluation counts them)",
            positives.queries_without(),
            positives.of.len(),
            positives.radius
        ));
    }
    warnings
}

/// The all-zero rows of a method's database and queries (`paths`), under the cosine metric.
fn zero_rows_warnings(
    options: &VprEvalOptions,
    paths: (&Path, &Path),
    r: &VprResult,
) -> Vec<String> {
    match (options.metric, &r.benchmark) {
        (Metric::Cosine, Some(b)) => zero_rows_message(paths.0, b.zero_rows.0)
            .into_iter()
            .chain(zero_rows_message(paths.1, b.zero_rows.1))
            .collect(),
        _ => Vec::new(),
    }
}

/// The benchmark form's report from the merged parts of its shards (one per method, the
/// first shard's [`Truth`] in each), without reading a descriptor; `None` when the parts
/// cannot give it (another form, or a second pass over the database that the options
/// need), for [`vpr_eval_files_planned`] to merge them.
pub fn benchmark_from_parts(
    files: &VprEvalFiles,
    options: &VprEvalOptions,
    parts: &mut VecDeque<VprEvalPart>,
    progress: &dyn Progress,
) -> Result<Option<VprEvalReport>> {
    let carried = parts
        .iter()
        .all(|p| matches!(p, VprEvalPart::Benchmark(b) if b.truth.is_some()));
    let positions = files.positions.is_some() || files.db_positions.is_some();
    let counts = !parts.is_empty() && parts.len() == files.database.len();
    if !(carried && counts && positions) || Prepared::needs_rows(options) {
        return Ok(None);
    }
    options.validate()?;
    let mut report = VprEvalReport {
        methods: Vec::new(),
        options: options.clone(),
        warnings: Vec::new(),
    };
    let mut warnings = Warnings::new(progress);
    let methods = files.database.iter().zip(&files.queries);
    for (k, ((name, db), queries)) in methods.enumerate() {
        let Some(VprEvalPart::Benchmark(part)) = parts.pop_front() else {
            unreachable!("checked above");
        };
        let BenchmarkPart { sums, truth, .. } = *part;
        let truth = truth.expect("checked above");
        if k == 0 {
            warnings.extend(positives_warnings(&truth.positives));
        }
        let r = Prepared::from_truth(truth, options)?
            .finish(sums, progress)
            .context(|| name.clone())?;
        warnings.extend(zero_rows_warnings(options, (db, queries), &r));
        report.methods.push((name.clone(), r));
    }
    report.warnings.extend(warnings.into_list());
    Ok(Some(report))
}

/// [`super::benchmark::evaluate_benchmark`] by `plan`: `None` for a shard, whose sums go to the plan.
fn benchmark_planned(
    db: &DenseMatrix,
    queries: &DenseMatrix,
    positives: &Positives,
    options: &VprEvalOptions,
    (plan, progress): (&mut Plan<VprEvalPart>, &dyn Progress),
) -> Result<Option<VprResult>> {
    let prepared = Prepared::new(db, queries, positives, options, progress)?;
    let mut mine = plan.narrow(|p| match p {
        VprEvalPart::Benchmark(s) => Some(s),
        _ => None,
    })?;
    let sums = match &mut mine {
        Plan::Whole => prepared.sums(0..db.rows(), progress)?,
        Plan::Shard(shard, parts) => {
            let sums = prepared.sums(shard.part(db.rows()), progress)?;
            // the first shard carries the truth, for a merge that reads no descriptors
            let truth = (shard.index == 0).then(|| prepared.truth().clone());
            let truth_digest = prepared.truth().digest();
            parts.push(Box::new(BenchmarkPart {
                sums,
                truth,
                truth_digest,
            }));
            plan.widen(mine, VprEvalPart::Benchmark);
            return Ok(None);
        }
        Plan::Merged(_) => mine.next_merged()?.sums,
    };
    prepared.finish(sums, progress).map(Some)
}

/// A shard's part of one method's evaluation.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub enum VprEvalPart {
    /// The benchmark form's sums over the shard's database rows.
    Benchmark(Box<BenchmarkPart>),
    /// The sequence form's sums over the shard's tile pairs.
    Sequence(Acc),
    /// Database and query descriptors with a ground-truth matrix: the similarity rows of
    /// the shard's database rows.
    Matrix(MatrixPart),
}

/// The rows of a similarity matrix `s[db, query]` that a shard computed (consecutive
/// database rows; all queries).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct MatrixPart {
    /// The number of database rows.
    pub rows: usize,
    /// Their similarities, row-major (`rows` x queries).
    pub values: Vec<f64>,
}

impl VprEvalPart {
    /// The part of `self` and `o` together (of one method, evaluated with `options`).
    pub fn merge(self, o: VprEvalPart, options: &VprEvalOptions) -> Result<VprEvalPart> {
        let k = options.k.iter().copied().max().unwrap_or(1);
        match (self, o) {
            (VprEvalPart::Benchmark(a), VprEvalPart::Benchmark(b)) => {
                check_shape(a.sums.shape() == b.sums.shape())?;
                if a.truth_digest != b.truth_digest {
                    return Err(Error::Mismatch(
                        "the shards found different positives or similarities of them: an input changed between their runs; compute every shard again".into(),
                    ));
                }
                Ok(VprEvalPart::Benchmark(Box::new(BenchmarkPart {
                    sums: a.sums.merge(&b.sums),
                    truth: a.truth.or(b.truth),
                    truth_digest: a.truth_digest,
                })))
            }
            (VprEvalPart::Sequence(a), VprEvalPart::Sequence(b)) => {
                check_shape(a.shape() == b.shape())?;
                Ok(VprEvalPart::Sequence(a.merge(b, k)))
            }
            (VprEvalPart::Matrix(mut a), VprEvalPart::Matrix(b)) => {
                // (the rows of the later shard follow)
                a.rows += b.rows;
                a.values.extend(b.values);
                Ok(VprEvalPart::Matrix(a))
            }
            _ => Err(Error::Mismatch(
                "the partials hold results of different forms".into(),
            )),
        }
    }
}

/// The benchmark form's part of one method: the sums of a shard's database rows, and in
/// the first shard's part what every part needs beside them.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct BenchmarkPart {
    /// The sums of the pass over the shard's rows.
    pub sums: Sums,
    /// The positives and their similarities (the first shard's part only).
    pub truth: Option<Truth>,
    /// The digest of the shard's [`Truth`] ([`Truth::digest`]): every shard reads the rows
    /// of all positives, so the shards must agree on it.
    pub truth_digest: u128,
}

/// The dense rows of a descriptor file of the benchmark form.
fn dense(f: &DescriptorFile) -> Result<&DenseMatrix> {
    f.matrix.as_dense().ok_or_else(|| {
        Error::file(
            &f.path,
            "expected dense descriptors (rows of numbers) for the benchmark form, found ORB-BOW bags of words",
        )
    })
}

/// Fails unless `file` has rows, one per position.
fn check_positions(file: &DescriptorFile, positions: &Positions) -> Result<()> {
    if file.matrix.rows() == 0 {
        return Err(Error::file(
            &file.path,
            "expected descriptor rows, found none",
        ));
    }
    match file.matrix.rows() == positions.len() {
        true => Ok(()),
        false => Err(Error::Mismatch(format!(
            "{} holds {} descriptor rows but {} gives {} positions: expected one position per row, in the same order",
            file.path.display(),
            file.matrix.rows(),
            positions.source,
            positions.len()
        ))),
    }
}

/// A similarity matrix `s[db, query]` of a matrix in `layout` (negated for distances).
pub fn similarity_of(m: &DenseMatrix, layout: Layout, distance: bool) -> Array2<f64> {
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
    s
}

/// A similarity matrix `s[db, query]`, from a file in `layout` (negated for distances).
pub fn read_similarity(path: &Path, layout: Layout, distance: bool) -> Result<Array2<f64>> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
    let label = path.display().to_string();
    let m = read_matrix(&mut std::io::BufReader::new(file), &label).map_err(|e| e.in_file(path))?;
    Ok(similarity_of(&m, layout, distance))
}

/// Cosine similarities `s[db, query]` of two descriptor files.
fn descriptor_similarity_planned(
    d: &DescriptorFile,
    q: &DescriptorFile,
    plan: &mut Plan<VprEvalPart>,
    warnings: &mut Warnings<'_>,
) -> Result<Option<Array2<f64>>> {
    warnings.extend(zero_rows_warning(&d.path, &d.matrix));
    warnings.extend(zero_rows_warning(&q.path, &q.matrix));
    let (n_db, n_q) = (d.matrix.rows(), q.matrix.rows());
    let mut mine = plan.narrow(|p| match p {
        VprEvalPart::Matrix(m) => Some(m),
        _ => None,
    })?;
    let rows = match &mut mine {
        Plan::Whole => 0..n_db,
        Plan::Shard(shard, _) => shard.part(n_db),
        Plan::Merged(_) => {
            let part = mine.next_merged()?;
            let cells = n_db.checked_mul(n_q);
            check_shape(part.rows == n_db && Some(part.values.len()) == cells)?;
            let s = Array2::from_shape_vec((n_db, n_q), part.values).expect("checked shape");
            return Ok(Some(s));
        }
    };
    let dr: Vec<usize> = rows.collect();
    let qr: Vec<usize> = (0..n_q).collect();
    let s = similarity_matrix((&d.matrix, &dr), (&q.matrix, &qr), Metric::Cosine)
        .context(|| format!("{} against {}", d.path.display(), q.path.display()))?;
    let Plan::Shard(_, parts) = &mut mine else {
        return Ok(Some(s));
    };
    parts.push(MatrixPart {
        rows: dr.len(),
        values: s.iter().copied().collect(),
    });
    plan.widen(mine, VprEvalPart::Matrix);
    Ok(None)
}

/// A trajectory with its ground truth and descriptor files, read.
fn read_sequence(
    slam: &Path,
    unit: Option<TimeUnit>,
    (gt, format, times): (&Path, Option<GtFormat>, Option<&Path>),
    descriptors: Vec<(String, PathBuf)>,
    progress: &dyn Progress,
) -> Result<RunInputs> {
    let mut files = RunFiles::new(slam, Some(gt.to_path_buf()));
    files.slam_time_unit = unit;
    files.gt_format = format;
    files.gt_times = times.map(Path::to_path_buf);
    files.descriptors = descriptors;
    RunInputs::read(&files, progress)
}

/// The files of the sequence form: `slam`, and the query sequence when given.
fn read_sequences(
    files: &VprEvalFiles,
    slam: &Path,
    progress: &dyn Progress,
) -> Result<(RunInputs, Option<RunInputs>)> {
    if files.descriptors.is_empty() {
        return Err(Error::parameters(
            &["descriptors", "slam"],
            "`slam` needs `descriptors` NAME=PATH".into(),
        ));
    }
    let gt = (
        files.gt.as_path(),
        files.gt_format,
        files.gt_times.as_deref(),
    );
    let run = read_sequence(
        slam,
        files.slam_time_unit,
        gt,
        files.descriptors.clone(),
        progress,
    )?;
    let Some(query_slam) = &files.query_slam else {
        return Ok((run, None));
    };
    let query_gt = files.query_gt.as_deref().ok_or_else(|| {
        Error::parameters(
            &["query_gt", "query_slam"],
            "`query_slam` needs `query_gt`".into(),
        )
    })?;
    if files.query_descriptors.len() != files.descriptors.len() {
        return Err(Error::parameter(
            "query_descriptors",
            format!(
                "expected one file per `descriptors` method ({}), found {}",
                files.descriptors.len(),
                files.query_descriptors.len()
            ),
        ));
    }
    let named = files.descriptors.iter().map(|(n, _)| n.clone());
    let query_files = named.zip(files.query_descriptors.iter().cloned()).collect();
    let queries = read_sequence(
        query_slam,
        files.slam_time_unit,
        (query_gt, None, None),
        query_files,
        progress,
    )?;
    Ok((run, Some(queries)))
}

/// The sequence form: the sequence against itself, or against the query sequence.
fn sequences(
    run: RunInputs,
    queries: Option<RunInputs>,
    options: &VprEvalOptions,
    (plan, progress): (&mut Plan<VprEvalPart>, &dyn Progress),
    report: &mut VprEvalReport,
) -> Result<()> {
    if run.descriptors.is_empty() {
        return Err(Error::parameters(
            &["descriptors", "slam"],
            "`slam` needs `descriptors` NAME=PATH".into(),
        ));
    }
    if run.gt.is_none() {
        return Err(Error::parameter(
            "gt",
            "the sequence form needs the ground truth of `slam`",
        ));
    }
    // The place thresholds judge sequence frames only.
    options.adjacency.validate()?;
    let association = AssociationParams::default();
    let run = LoadedRun::from_inputs(run, &association, progress)?;
    report.warnings.extend(run.warnings.iter().cloned());
    let Some(queries) = queries else {
        return self_matches(&run, options, (plan, progress), report);
    };
    if queries.gt.is_none() {
        return Err(Error::parameters(
            &["query_gt", "query_slam"],
            "`query_slam` needs `query_gt`".into(),
        ));
    }
    if queries.descriptors.len() != run.descriptors.len() {
        return Err(Error::parameter(
            "query_descriptors",
            format!(
                "expected one per `descriptors` method ({}), found {}",
                run.descriptors.len(),
                queries.descriptors.len()
            ),
        ));
    }
    let queries = LoadedRun::from_inputs(queries, &association, progress)?;
    report.warnings.extend(queries.warnings.iter().cloned());
    for (d, q) in run.descriptors.iter().zip(&queries.descriptors) {
        let (s, gt) = two_sequences(
            (run.require_gt("vpr-eval")?, &d.matrix, &d.rows),
            (queries.require_gt("vpr-eval")?, &q.matrix, &q.rows),
            &options.adjacency,
            options.metric,
        )?;
        let r = options.matrix(&s, &gt, None).context(|| d.name.clone())?;
        report.methods.push((d.name.clone(), r));
    }
    Ok(())
}

/// The sequence against itself, outside the exclusion window, for every method.
fn self_matches(
    run: &LoadedRun,
    options: &VprEvalOptions,
    (plan, progress): (&mut Plan<VprEvalPart>, &dyn Progress),
    report: &mut VprEvalReport,
) -> Result<()> {
    for d in &run.descriptors {
        let mut mine = plan.narrow(|p| match p {
            VprEvalPart::Sequence(a) => Some(a),
            _ => None,
        })?;
        let gt = run.require_gt("vpr-eval")?;
        let frames = (&run.timestamps[..], gt, &*d.matrix, &d.rows[..]);
        let r = evaluate_sequence_planned(frames, options, &mut mine, progress)
            .context(|| d.name.clone())?;
        plan.widen(mine, VprEvalPart::Sequence);
        report.methods.extend(r.map(|r| (d.name.clone(), r)));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn benchmark_parts_of_different_positives_are_refused() {
        let part = |digest: u128| {
            VprEvalPart::Benchmark(Box::new(BenchmarkPart {
                sums: Sums::empty(3, 2, 2, Some(4)),
                truth: None,
                truth_digest: digest,
            }))
        };
        let options = VprEvalOptions::default();
        assert!(part(7).merge(part(7), &options).is_ok());
        let e = part(7).merge(part(8), &options).unwrap_err().to_string();
        assert!(e.contains("the shards found different positives"), "{e}");
    }
}
