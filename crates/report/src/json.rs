//! The `--json` document of `evaluate`:
//! `{"frames": N, "submaps": M, ..., "results": [{"rule", "descriptor", "auc",
//! "coverage_at_precision": {"1", "0.95", "0.9"}, "threshold_at_precision": {...}, "curve":
//! [{"threshold", "coverage", "precision"}]}], "slam_merging": {...}, "slam_log": {...}}`,
//! with a `-inf` threshold written as `null`, and the last two only when given.

use serde::Serialize;

use submerge_core::evaluate::{EvaluateOptions, Evaluation};
use submerge_core::input::slam_log::SlamLogCounts;
use submerge_core::run::LoadedRun;
use submerge_core::sweep::SlamMerging;
use submerge_core::sweep::{AtPrecision, Curve};

/// The whole document.
#[derive(Debug, Clone, Serialize)]
pub struct EvaluationJson {
    /// Frames evaluated (those with ground truth).
    pub frames: usize,
    /// Submaps evaluated.
    pub submaps: usize,
    /// Frames in the trajectory.
    pub frames_total: usize,
    /// Frames left out for lack of ground truth.
    pub frames_without_gt: usize,
    /// Fraction of images tracked, when the image timestamps were given.
    pub tracked_fraction: Option<f64>,
    /// The SLAM ids of the submaps, in index order.
    pub submap_ids: Vec<i64>,
    /// `w_j` of each submap.
    pub submap_frames: Vec<u64>,
    /// The parameters used.
    pub parameters: ParametersJson,
    /// One entry per rule and descriptor.
    pub results: Vec<ResultJson>,
    /// The SLAM system's own merging, when its merges were given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slam_merging: Option<SlamMergingJson>,
    /// The counts of the SLAM system's console output, when its log was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slam_log: Option<SlamLogCounts>,
}

/// The point of the SLAM system's own merging.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SlamMergingJson {
    /// Weighted coverage of its final maps.
    pub coverage: f64,
    /// Weighted precision of its final maps.
    pub precision: f64,
    /// How many maps the evaluated submaps end in.
    pub maps: usize,
}

impl From<SlamMerging> for SlamMergingJson {
    fn from(m: SlamMerging) -> Self {
        SlamMergingJson {
            coverage: m.coverage,
            precision: m.precision,
            maps: m.maps,
        }
    }
}

/// The parameters of the evaluation.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ParametersJson {
    /// Descriptor metric.
    pub metric: String,
    /// `eps_dist` in metres.
    pub eps_dist: f64,
    /// `eps_rot` in degrees.
    pub eps_rot: f64,
    /// Nearest-sample tolerance of the ground-truth association, seconds.
    pub t_max_diff: f64,
    /// Interpolation gap of the ground-truth association, seconds.
    pub gt_max_gap: f64,
}

impl ParametersJson {
    /// The parameters of `options`.
    pub fn of(options: &EvaluateOptions) -> Self {
        ParametersJson {
            metric: options.metric.to_string(),
            eps_dist: options.adjacency.eps_dist,
            eps_rot: options.adjacency.eps_rot_deg,
            t_max_diff: options.association.max_diff,
            gt_max_gap: options.association.max_gap,
        }
    }
}

/// One rule with one descriptor.
#[derive(Debug, Clone, Serialize)]
pub struct ResultJson {
    /// The rule's name (`time`, `vpr`, `comb1`, `comb2`, `comb:T,F,F`).
    pub rule: String,
    /// The descriptor's name, `null` for `time`.
    pub descriptor: Option<String>,
    /// Area under the curve.
    pub auc: f64,
    /// The largest coverage among the points of precision at least 1, 0.95 and 0.9.
    pub coverage_at_precision: ByPrecision<f64>,
    /// The thresholds of those points (`null`: the always-present state, or none).
    pub threshold_at_precision: ByPrecision<Option<f64>>,
    /// The points of the curve.
    pub curve: Vec<PointJson>,
}

/// One value per least precision, under the keys `"1"`, `"0.95"` and `"0.9"`.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct ByPrecision<T> {
    /// At precision 1 (C@100P).
    #[serde(rename = "1")]
    pub p100: T,
    /// At precision 0.95.
    #[serde(rename = "0.95")]
    pub p95: T,
    /// At precision 0.9.
    #[serde(rename = "0.9")]
    pub p90: T,
}

impl<T> ByPrecision<T> {
    /// The values of a curve's operating points at [`submerge_core::sweep::PRECISION_LEVELS`].
    pub fn of(curve: &Curve, value: impl Fn(&AtPrecision) -> T) -> Self {
        let [p100, p95, p90] = curve.operating_points();
        ByPrecision {
            p100: value(&p100),
            p95: value(&p95),
            p90: value(&p90),
        }
    }
}

pub use submerge_core::sweep::transfer::threshold_json;

/// One curve point.
#[derive(Debug, Clone, Serialize)]
pub struct PointJson {
    /// The threshold; `null` for `-inf`.
    pub threshold: Option<f64>,
    /// Coverage.
    pub coverage: f64,
    /// Precision.
    pub precision: f64,
}

/// The points of a curve as JSON values.
pub fn curve_json(curve: &Curve) -> Vec<PointJson> {
    curve
        .points
        .iter()
        .map(|p| PointJson {
            threshold: threshold_json(p.threshold),
            coverage: p.coverage,
            precision: p.precision,
        })
        .collect()
}

impl EvaluationJson {
    /// The document for an evaluation of `run`.
    pub fn new(evaluation: &Evaluation, options: &EvaluateOptions, run: &LoadedRun) -> Self {
        let s = &evaluation.submaps;
        EvaluationJson {
            frames: s.frame_count(),
            submaps: s.len(),
            frames_total: run.frames_total,
            frames_without_gt: run.frames_without_gt,
            tracked_fraction: run.tracked_fraction,
            submap_ids: s.ids.clone(),
            submap_frames: s.weights.clone(),
            parameters: ParametersJson::of(options),
            results: evaluation
                .results
                .iter()
                .map(|r| ResultJson {
                    rule: r.rule.to_string(),
                    descriptor: r.descriptor.clone(),
                    auc: r.auc,
                    coverage_at_precision: ByPrecision::of(&r.curve, |p| p.coverage),
                    threshold_at_precision: ByPrecision::of(&r.curve, |p| {
                        threshold_json(p.threshold)
                    }),
                    curve: curve_json(&r.curve),
                })
                .collect(),
            slam_merging: evaluation.slam_merging.map(SlamMergingJson::from),
            slam_log: run.slam_log.as_ref().map(|l| l.counts),
        }
    }

    /// The document as pretty-printed JSON text, ending in a newline.
    pub fn to_text(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("JSON of plain values");
        s.push('\n');
        s
    }
}

/// The outputs of `evaluate`: its document, its table and its folder.
pub trait EvaluationOutput {
    /// The `--json` document (`results.json`), pretty-printed with a final newline.
    fn json(&self) -> String;
    /// The readable summary `evaluate` prints: frames, submaps, tracked fraction, AUCs.
    fn table(&self) -> String;
    /// Writes `dir`: `results.json` and one CSV per curve, each file complete or not at all.
    fn write_dir(&self, dir: &std::path::Path) -> submerge_core::error::Result<()>;
    /// `write_dir` with the document already made by `json`.
    fn write_dir_with(&self, dir: &std::path::Path, json: &str)
    -> submerge_core::error::Result<()>;
}

impl EvaluationOutput for submerge_core::evaluate::FileEvaluation {
    /// The `--json` document (`results.json`), pretty-printed with a final newline.
    fn json(&self) -> String {
        EvaluationJson::new(&self.evaluation, &self.options, &self.run).to_text()
    }

    /// The readable summary `evaluate` prints: frames, submaps, tracked fraction, AUCs.
    fn table(&self) -> String {
        let summary = super::table::RunSummary {
            frames_total: self.run.frames_total,
            frames_without_gt: self.run.frames_without_gt,
            tracked_fraction: self.run.tracked_fraction,
            slam_log: self.run.slam_log.as_ref().map(|l| l.counts),
        };
        super::table::auc_table(&self.evaluation, &summary)
    }

    /// Writes `dir`: `results.json` and one CSV per curve, each file complete or not at all.
    fn write_dir(&self, dir: &std::path::Path) -> submerge_core::error::Result<()> {
        self.write_dir_with(dir, &self.json())
    }

    /// `write_dir` with the document already made by `json`.
    fn write_dir_with(
        &self,
        dir: &std::path::Path,
        json: &str,
    ) -> submerge_core::error::Result<()> {
        use super::csv::{curve_csv, curve_file_name};
        use super::write_atomic;
        std::fs::create_dir_all(dir)
            .map_err(|e| submerge_core::error::Error::io(dir, "create the folder", e))?;
        write_atomic(&dir.join("results.json"), json.as_bytes())?;
        for r in &self.evaluation.results {
            let name = curve_file_name(&r.rule.to_string(), r.descriptor.as_deref());
            write_atomic(&dir.join(name), curve_csv(&r.curve).as_bytes())?;
        }
        Ok(())
    }
}
