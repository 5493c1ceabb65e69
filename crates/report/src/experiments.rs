//! `experiments.toml`: the datasets (trajectory, ground truth, descriptors) and the rules a
//! report evaluates. Paths are relative to the file's folder.
//!
//! ```toml
//! rules = ["time", "vpr", "comb1", "comb2"]   # optional, this is the default
//! metric = "cosine"                           # optional
//! eps_dist = 10.0                             # optional
//! eps_rot = 20.0                              # optional
//! matrices = "netvlad"                        # optional: the matrices figure's descriptor
//!                                             # (default: the best mean AUC of `vpr`)
//! target_precision = 1.0                      # optional: of the threshold transfer
//!
//! [[dataset]]
//! name = "2012-01-08"
//! slam = "nclt/2012-01-08/orbslam3_maps/"
//! gt = "nclt/groundtruth_2012-01-08.csv"
//! gt_format = "nclt"                          # optional: detected
//! frame_times = "nclt/2012-01-08/times.txt"   # optional: tracked fraction
//! slam_merges = "nclt/2012-01-08/merges.txt"  # optional: the SLAM system's own merging
//! slam_log = "nclt/2012-01-08/orbslam3.log"   # optional: its maps, merges and loops
//! [dataset.descriptors]
//! netvlad = "nclt/2012-01-08/netvlad.npy"
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use submerge_core::descriptors::Metric;
use submerge_core::error::{Error, Result};
use submerge_core::evaluate::EvaluateOptions;
use submerge_core::input::text::read_text;
use submerge_core::rules::{DEFAULT_RULES, Rule};
use submerge_core::run::RunFiles;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentsFile {
    rules: Option<Vec<String>>,
    metric: Option<String>,
    eps_dist: Option<f64>,
    eps_rot: Option<f64>,
    t_max_diff: Option<f64>,
    gt_max_gap: Option<f64>,
    matrices: Option<String>,
    target_precision: Option<f64>,
    #[serde(default, rename = "dataset")]
    datasets: Vec<DatasetFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DatasetFile {
    name: String,
    slam: String,
    gt: String,
    gt_format: Option<String>,
    gt_times: Option<String>,
    slam_time_unit: Option<String>,
    frame_times: Option<String>,
    slam_merges: Option<String>,
    slam_log: Option<String>,
    #[serde(default)]
    descriptors: InOrder,
}

/// A table of names and paths, in the order of the file.
#[derive(Debug, Default)]
struct InOrder(Vec<(String, String)>);

impl<'de> Deserialize<'de> for InOrder {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Pairs;
        impl<'de> serde::de::Visitor<'de> for Pairs {
            type Value = InOrder;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table of descriptor names and paths")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<InOrder, A::Error> {
                let mut pairs = Vec::new();
                while let Some(pair) = map.next_entry::<String, String>()? {
                    pairs.push(pair);
                }
                Ok(InOrder(pairs))
            }
        }
        d.deserialize_map(Pairs)
    }
}

pub use submerge_core::evaluate::{Dataset, Experiments};

/// Reads and checks an `experiments.toml`.
pub fn read_experiments(path: &Path) -> Result<Experiments> {
    let text = read_text(path)?;
    let file: ExperimentsFile = toml::from_str(&text).map_err(|e| {
        let msg = e.message().to_string();
        // An unknown key is reported against its whole table: find the key's own line.
        let key_line = msg
            .strip_prefix("unknown field `")
            .and_then(|rest| rest.split('`').next())
            .and_then(|key| {
                text.lines().position(|l| {
                    l.trim_start()
                        .strip_prefix(key)
                        .is_some_and(|r| r.trim_start().starts_with('='))
                })
            })
            .map(|k| k + 1);
        let line = key_line.or_else(|| {
            e.span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1))
        });
        match line {
            Some(l) => Error::line(path, l, msg),
            None => Error::file(path, msg),
        }
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    let resolve = |p: &str| -> PathBuf { base.join(p) };
    let bad = |what: String| Error::file(path, what);
    let mut options = EvaluateOptions::default();
    if let Some(rules) = &file.rules {
        options.rules = rules
            .iter()
            .map(|r| r.parse::<Rule>())
            .collect::<std::result::Result<_, _>>()
            .map_err(bad)?;
        if options.rules.is_empty() {
            options.rules = DEFAULT_RULES.to_vec();
        }
    }
    if let Some(m) = &file.metric {
        options.metric = m.parse::<Metric>().map_err(bad)?;
    }
    for (name, value, slot) in [
        ("eps_dist", file.eps_dist, &mut options.adjacency.eps_dist),
        ("eps_rot", file.eps_rot, &mut options.adjacency.eps_rot_deg),
        (
            "t_max_diff",
            file.t_max_diff,
            &mut options.association.max_diff,
        ),
        (
            "gt_max_gap",
            file.gt_max_gap,
            &mut options.association.max_gap,
        ),
    ] {
        if let Some(v) = value {
            // The place radii must be positive (as `AdjacencyParams::validate` checks),
            // the time tolerances non-negative.
            let positive = name.starts_with("eps_");
            if !(v.is_finite() && (v > 0.0 || (!positive && v == 0.0))) {
                let expected = if positive {
                    "a positive"
                } else {
                    "a non-negative"
                };
                return Err(bad(format!(
                    "{name}: expected {expected} number, found {v}"
                )));
            }
            *slot = v;
        }
    }
    let target_precision = file
        .target_precision
        .unwrap_or(super::transfer::DEFAULT_TARGET_PRECISION);
    if !(target_precision > 0.0 && target_precision <= 1.0) {
        return Err(bad(format!(
            "target_precision: expected a number in (0, 1], found {target_precision}"
        )));
    }
    if file.datasets.is_empty() {
        return Err(bad(
            "expected at least one [[dataset]] with name, slam, gt and descriptors".into(),
        ));
    }
    let mut datasets = Vec::new();
    for d in &file.datasets {
        if datasets.iter().any(|x: &Dataset| x.name == d.name) {
            return Err(bad(format!("dataset name {:?} is used twice", d.name)));
        }
        let mut files = RunFiles::new(resolve(&d.slam), Some(resolve(&d.gt)));
        files.slam_time_unit = d
            .slam_time_unit
            .as_deref()
            .map(str::parse)
            .transpose()
            .map_err(bad)?;
        files.gt_format = d
            .gt_format
            .as_deref()
            .map(str::parse)
            .transpose()
            .map_err(bad)?;
        files.gt_times = d.gt_times.as_deref().map(resolve);
        files.descriptors = d
            .descriptors
            .0
            .iter()
            .map(|(k, v)| (k.clone(), resolve(v)))
            .collect();
        files.frame_times = d.frame_times.as_deref().map(resolve);
        files.slam_merges = d.slam_merges.as_deref().map(resolve);
        files.slam_log = d.slam_log.as_deref().map(resolve);
        datasets.push(Dataset {
            name: d.name.clone(),
            files,
        });
    }
    if let Some(m) = &file.matrices
        && !file
            .datasets
            .iter()
            .any(|d| d.descriptors.0.iter().any(|(k, _)| k == m))
    {
        return Err(bad(format!(
            "matrices: {m:?} is not a descriptor of any dataset"
        )));
    }
    Ok(Experiments {
        options,
        datasets,
        matrices: file.matrices.clone(),
        target_precision,
    })
}
