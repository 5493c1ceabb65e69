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
    let file = parse(path, &text)?;
    let bad = |what: String| Error::file(path, what);
    let options = options_of(&file, path)?;
    let target_precision = file
        .target_precision
        .unwrap_or(super::transfer::DEFAULT_TARGET_PRECISION);
    if !(target_precision > 0.0 && target_precision <= 1.0) {
        return Err(bad(format!(
            "target_precision: expected a number in (0, 1], found {target_precision}"
        )));
    }
    let datasets = datasets_of(&file, path)?;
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

/// The file's TOML, its errors on the line they are about.
fn parse(path: &Path, text: &str) -> Result<ExperimentsFile> {
    toml::from_str(text).map_err(|e| {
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
    })
}

/// The options every dataset is evaluated with, checked as the library checks them (the
/// errors name the file at `path`: its keys are not the command's flags).
fn options_of(file: &ExperimentsFile, path: &Path) -> Result<EvaluateOptions> {
    let bad = |what: String| Error::file(path, what);
    let mut options = EvaluateOptions::default();
    if let Some(rules) = &file.rules {
        options.rules = rules
            .iter()
            .map(|r| r.parse::<Rule>())
            .collect::<Result<_>>()
            .map_err(|e| bad(e.to_string()))?;
        if options.rules.is_empty() {
            options.rules = DEFAULT_RULES.to_vec();
        }
    }
    if let Some(m) = &file.metric {
        options.metric = m.parse::<Metric>().map_err(|e| bad(e.to_string()))?;
    }
    let adjacency = &mut options.adjacency;
    adjacency.eps_dist = file.eps_dist.unwrap_or(adjacency.eps_dist);
    adjacency.eps_rot_deg = file.eps_rot.unwrap_or(adjacency.eps_rot_deg);
    let checked = |r: Result<()>| r.map_err(|e| bad(e.to_string()));
    checked(adjacency.validate())?;
    let association = &mut options.association;
    association.max_diff = file.t_max_diff.unwrap_or(association.max_diff);
    association.max_gap = file.gt_max_gap.unwrap_or(association.max_gap);
    checked(association.validate())?;
    Ok(options)
}

/// The datasets, their paths relative to the folder of the file at `path`.
fn datasets_of(file: &ExperimentsFile, path: &Path) -> Result<Vec<Dataset>> {
    let base = path.parent().unwrap_or(Path::new("."));
    let resolve = |p: &str| -> PathBuf { base.join(p) };
    let bad = |what: String| Error::file(path, what);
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
            .map_err(|e: Error| bad(e.to_string()))?;
        files.gt_format = d
            .gt_format
            .as_deref()
            .map(str::parse)
            .transpose()
            .map_err(|e: Error| bad(e.to_string()))?;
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
    Ok(datasets)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> String {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.toml");
        std::fs::write(&p, text).unwrap();
        read_experiments(&p)
            .map(|_| String::new())
            .unwrap_or_else(|e| e.to_string())
    }

    #[test]
    fn parameters_are_checked_as_the_library_checks_them() {
        let one = "\n[[dataset]]\nname = \"a\"\nslam = \"s\"\ngt = \"g\"\n";
        assert_eq!(read(one), "");
        for (text, expected) in [
            (
                "eps_dist = -1.0",
                "e.toml: `eps_dist`: expected a positive number, found -1",
            ),
            (
                "eps_rot = 0.0",
                "e.toml: `eps_rot`: expected a positive number, found 0",
            ),
            (
                "t_max_diff = -0.5",
                "e.toml: `t_max_diff`: expected a non-negative number of seconds",
            ),
            (
                "gt_max_gap = nan",
                "e.toml: `gt_max_gap`: expected a non-negative number of seconds",
            ),
            (
                "target_precision = 0.0",
                "e.toml: target_precision: expected a number in (0, 1]",
            ),
            ("metric = \"manhattan\"", "e.toml: "),
            (
                "matrices = \"x\"",
                "e.toml: matrices: \"x\" is not a descriptor of any dataset",
            ),
        ] {
            let e = read(&format!("{text}{one}"));
            assert!(e.contains(expected), "{text}: {e}");
        }
        // the datasets are checked before the descriptor `matrices` names
        let e = read("matrices = \"x\"\n");
        assert!(e.contains("expected at least one [[dataset]]"), "{e}");
    }
}
