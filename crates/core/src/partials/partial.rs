//! Partial results as files: what a shard computed, with the [`Fingerprint`] of what it was
//! computed from, and the checks that a set of partials is one whole run.

use std::path::{Path, PathBuf};

use xxhash_rust::xxh3::xxh3_128;

use super::fingerprint::{Digest, digests, first_difference, inputs_difference};
use crate::distances::PartialDistances;
use crate::error::{Error, Result};
use crate::evaluate::{EvaluateOptions, Experiments};
use crate::run::RunFiles;
use crate::shards::Shard;
use crate::vpr_eval::{VprEvalFiles, VprEvalOptions, VprEvalPart};

/// The version of submerge that writes partials; a merge takes only its own.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The layout of a partial's contents: raised whenever a type inside [`Partial`] changes,
/// so that a partial of an older build of the same version is named as such rather than
/// read wrongly.
pub const FORMAT: u32 = 5;

/// The first line of every partial file.
fn magic() -> String {
    format!("submerge partial {VERSION} format {FORMAT}\n")
}

/// A command with its files and options, as a shard runs it and a merge runs it again.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Request {
    /// `vpr-eval`.
    VprEval {
        /// Its files.
        files: Box<VprEvalFiles>,
        /// Its options.
        options: VprEvalOptions,
    },
    /// `evaluate`.
    Evaluate {
        /// Its files.
        files: RunFiles,
        /// Its options.
        options: EvaluateOptions,
    },
    /// `report`.
    Report {
        /// Its `experiments.toml`.
        config: PathBuf,
        /// The title of its `report.html`.
        title: String,
        /// What `config` holds, as read when the request was made.
        experiments: Box<Experiments>,
        /// `config` as it was when the request was made (hashed before it was read): a
        /// shard or a merge refuses a file that has changed since.
        config_digest: Vec<Digest>,
    },
}

impl Request {
    /// The command's name.
    pub fn command(&self) -> &'static str {
        match self {
            Request::VprEval { .. } => "vpr-eval",
            Request::Evaluate { .. } => "evaluate",
            Request::Report { .. } => "report",
        }
    }

    /// Every input file (or folder) the command reads, in a fixed order (`report`: its
    /// `experiments.toml` and every file that it names).
    pub fn inputs(&self) -> Result<Vec<PathBuf>> {
        let own = |p: &[&Path]| p.iter().map(|x| x.to_path_buf()).collect();
        Ok(match self {
            Request::VprEval { files: f, .. } => {
                let mut p: Vec<&Path> = Vec::new();
                p.extend((!f.gt.as_os_str().is_empty()).then_some(f.gt.as_path()));
                p.extend(f.gt_soft.as_deref());
                p.extend(f.similarity.iter().map(|(_, x)| x.as_path()));
                p.extend(f.database.iter().map(|(_, x)| x.as_path()));
                p.extend(f.queries.iter().map(PathBuf::as_path));
                p.extend(f.slam.as_deref());
                p.extend(f.descriptors.iter().map(|(_, x)| x.as_path()));
                p.extend(f.gt_times.as_deref());
                p.extend(f.query_slam.as_deref());
                p.extend(f.query_gt.as_deref());
                p.extend(f.query_descriptors.iter().map(PathBuf::as_path));
                p.extend(f.positions.as_deref());
                p.extend(f.db_positions.as_deref());
                p.extend(f.query_positions.as_deref());
                own(&p)
            }
            Request::Evaluate { files, .. } => own(&run_inputs(files)),
            Request::Report {
                config,
                experiments,
                ..
            } => {
                let mut all = vec![config.clone()];
                for d in &experiments.datasets {
                    all.extend(own(&run_inputs(&d.files)));
                }
                all
            }
        })
    }
}

impl Request {
    /// The files that `shard` reads only in part, with the byte ranges it reads: the
    /// database `.npy` files of `vpr-eval`'s descriptor forms (its header and its rows;
    /// the rows of the positives that every shard also reads are checked through the
    /// positives' digest, see [`crate::vpr_eval::BenchmarkPart`]). Every other file of
    /// `inputs` (the request's [`Request::inputs`]) is read whole.
    pub fn partial_reads(
        &self,
        shard: Shard,
        inputs: &[PathBuf],
    ) -> Vec<(PathBuf, Vec<std::ops::Range<u64>>)> {
        let reads = match self {
            Request::VprEval { files, .. } => crate::vpr_eval::database_reads(files, shard),
            _ => Vec::new(),
        };
        // a file named twice (a database that is also the queries) is read whole
        let once = |p: &PathBuf| inputs.iter().filter(|&q| q == p).count() == 1;
        reads.into_iter().filter(|(p, _)| once(p)).collect()
    }
}

/// The input files of one run.
fn run_inputs(f: &RunFiles) -> Vec<&Path> {
    let mut p: Vec<&Path> = vec![f.slam.as_path()];
    p.extend(f.gt.as_deref());
    p.extend(f.gt_times.as_deref());
    p.extend(f.descriptors.iter().map(|(_, x)| x.as_path()));
    p.extend(f.frame_times.as_deref());
    p.extend(f.slam_merges.as_deref());
    p.extend(f.slam_log.as_deref());
    p
}

/// What a partial was computed from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fingerprint {
    /// The version of submerge that computed it.
    pub version: String,
    /// The command, its files and options.
    pub request: Request,
    /// Every input file as it was read.
    pub inputs: Vec<Digest>,
}

impl Fingerprint {
    /// The fingerprint of `request` as `shard` reads it: its input files hashed now (of a
    /// file it reads only in part, the pieces that hold what it reads).
    pub fn of(request: Request, shard: Shard) -> Result<Fingerprint> {
        let paths = request.inputs()?;
        let reads = request.partial_reads(shard, &paths);
        let inputs = digests(paths.iter().map(PathBuf::as_path), &reads)?;
        if let Request::Report {
            config,
            config_digest,
            ..
        } = &request
        {
            let now = &inputs[..config_digest.len().min(inputs.len())];
            if let Some(what) = inputs_difference(config_digest, now) {
                return Err(Error::file(
                    config,
                    format!(
                        "has changed since the report's request was made ({what}); its datasets were read then: make the request again"
                    ),
                ));
            }
        }
        Ok(Fingerprint {
            version: VERSION.to_string(),
            request,
            inputs,
        })
    }

    /// Where `self` and `other` differ, in words (`None` when they agree).
    pub fn difference(&self, other: &Fingerprint) -> Option<String> {
        if self.version != other.version {
            return Some(format!(
                "version {} against {}",
                self.version, other.version
            ));
        }
        if self.request != other.request {
            // (the request's fields, without the enum's tag around them)
            let json = |r: &Request| match serde_json::to_value(r).unwrap_or_default() {
                serde_json::Value::Object(m) if m.len() == 1 => {
                    m.into_iter().next().map(|(_, v)| v).unwrap_or_default()
                }
                v => v,
            };
            let d = first_difference(&json(&self.request), &json(&other.request), "");
            return Some(d.unwrap_or_else(|| "the requests differ".into()));
        }
        inputs_difference(&self.inputs, &other.inputs)
    }
}

/// The heavy stage of one shard.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub enum Body {
    /// `vpr-eval`: per method, the sums of the shard's database rows (benchmark form), their
    /// rows of the similarity matrix (a ground-truth matrix) or the sums of its tile pairs
    /// (a sequence against itself).
    VprEval(Vec<VprEvalPart>),
    /// `evaluate`: the smallest distances of the submap pairs the shard touched, per
    /// descriptor.
    Evaluate(Vec<PartialDistances>),
    /// `report`: `S_vpr` of every descriptor of the shard's datasets, in order.
    Report(Vec<PartialDistances>),
}

/// A shard's partial result.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Partial {
    /// What it was computed from.
    pub fingerprint: Fingerprint,
    /// Which shard it is.
    pub shard: Shard,
    /// What it computed.
    pub body: Body,
}

impl Partial {
    /// The partial as the bytes of its file: the magic line, the XXH3-128 checksum of the
    /// contents (16 bytes, little-endian), the contents.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let body = postcard::to_stdvec(self)
            .map_err(|e| Error::Internal(format!("cannot encode the partial: {e}")))?;
        let mut bytes = magic().into_bytes();
        bytes.extend_from_slice(&xxh3_128(&body).to_le_bytes());
        bytes.extend_from_slice(&body);
        Ok(bytes)
    }

    /// Writes the partial to `path` (through a temporary file).
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::atomic::write_atomic(path, &self.to_bytes()?)
    }

    /// Reads the partial of `path`.
    pub fn read(path: &Path) -> Result<Partial> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, "read", e))?;
        Partial::from_bytes(path, &bytes)
    }

    /// The partial of file `path` whose bytes are `bytes`.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Partial> {
        let magic = magic();
        if !bytes.starts_with(magic.as_bytes()) {
            let first = bytes.split(|&b| b == b'\n').next().unwrap_or_default();
            let message = match first.strip_prefix(b"submerge partial ") {
                Some(v) => format!(
                    "a partial of submerge {}, not of this submerge {VERSION} format {FORMAT}: merge it with the build that computed it, or compute it again",
                    String::from_utf8_lossy(v)
                ),
                None => "expected a partial result written by `--shard I/N --partial FILE`".into(),
            };
            return Err(Error::file(path, message));
        }
        let damaged = |why: String| {
            Error::file(
                path,
                format!("a truncated or damaged partial ({why}): compute this shard again"),
            )
        };
        let rest = &bytes[magic.len()..];
        let (sum, body) = rest
            .split_at_checked(16)
            .ok_or_else(|| damaged("no checksum".into()))?;
        let expected = u128::from_le_bytes(sum.try_into().expect("16 bytes"));
        if xxh3_128(body) != expected {
            return Err(damaged("its checksum does not match its contents".into()));
        }
        postcard::from_bytes(body).map_err(|e| damaged(e.to_string()))
    }
}

/// The partials of `files` as one whole run, in shard order: refused unless they share one
/// fingerprint and one shard count, and hold every shard exactly once.
pub fn check_set(partials: Vec<(PathBuf, Partial)>) -> Result<Vec<Partial>> {
    let Some((first_path, first)) = partials.first() else {
        return Err(Error::Invalid("no partials to merge".into()));
    };
    let count = first.shard.count;
    let mut holder: Vec<Option<&Path>> = vec![None; count];
    for (path, p) in &partials {
        if let Some(d) = first.fingerprint.difference(&p.fingerprint) {
            return Err(Error::Mismatch(format!(
                "{} and {} are partials of different runs: {d}",
                first_path.display(),
                path.display()
            )));
        }
        if p.shard.count != count {
            return Err(Error::Mismatch(format!(
                "{} is shard {} but {} is shard {}: expected the shards of one split",
                first_path.display(),
                first.shard,
                path.display(),
                p.shard
            )));
        }
        if let Some(before) = holder[p.shard.index].replace(path) {
            return Err(Error::Mismatch(format!(
                "shard {} is given twice: {} and {}",
                p.shard,
                before.display(),
                path.display()
            )));
        }
    }
    let missing: Vec<String> = (0..count)
        .filter(|&i| holder[i].is_none())
        .map(|i| i.to_string())
        .collect();
    if !missing.is_empty() {
        let shown = missing
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join(", ");
        let more = if missing.len() > 20 { ", ..." } else { "" };
        return Err(Error::Mismatch(format!(
            "{} of {count} shards are missing: {shown}{more}",
            missing.len()
        )));
    }
    let mut sorted: Vec<Partial> = partials.into_iter().map(|(_, p)| p).collect();
    sorted.sort_by_key(|p| p.shard.index);
    Ok(sorted)
}

/// Fails unless the request's input files are still those the shards of `partials` (one
/// whole run, in shard order) read: every piece of every file is hashed now and checked
/// against the shard that hashed it.
pub fn check_unchanged(partials: &[Partial]) -> Result<()> {
    let Some(first) = partials.first() else {
        return Ok(());
    };
    let inputs = first.fingerprint.request.inputs()?;
    let now = digests(inputs.iter().map(PathBuf::as_path), &[])?;
    for p in partials {
        if let Some(d) = inputs_difference(&p.fingerprint.inputs, &now) {
            return Err(Error::Mismatch(format!(
                "an input changed since the shards read it (shard {}): {d}",
                p.shard
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shard_reads_a_database_in_part_unless_it_is_named_twice() {
        let dir = tempfile::tempdir().unwrap();
        let data: Vec<u8> = (0..40).flat_map(|v| (v as f32).to_le_bytes()).collect();
        let bytes = crate::input::npy::npy_bytes("<f4", false, "(10, 4)", &data);
        let (db, q) = (dir.path().join("db.npy"), dir.path().join("q.npy"));
        std::fs::write(&db, &bytes).unwrap();
        std::fs::write(&q, &bytes).unwrap();
        let request = |queries: &Path| {
            let files = VprEvalFiles {
                database: vec![("m".into(), db.clone())],
                queries: vec![queries.to_path_buf()],
                ..Default::default()
            };
            Request::VprEval {
                files: Box::new(files),
                options: VprEvalOptions::default(),
            }
        };
        let shard = Shard::new(1, 2).unwrap();
        let start = bytes.len() as u64 - 160;
        let with_queries = request(&q);
        let reads = with_queries.partial_reads(shard, &with_queries.inputs().unwrap());
        assert_eq!(
            reads,
            vec![(db.clone(), vec![0..start, start + 80..start + 160])]
        );
        let twice = request(&db);
        assert_eq!(
            twice.partial_reads(shard, &twice.inputs().unwrap()),
            Vec::new()
        );
    }

    #[test]
    fn a_partial_round_trips_through_its_bytes() {
        let request = Request::VprEval {
            files: Box::default(),
            options: VprEvalOptions::default(),
        };
        let p = Partial {
            fingerprint: Fingerprint {
                version: VERSION.into(),
                request,
                inputs: Vec::new(),
            },
            shard: Shard::new(1, 2).unwrap(),
            body: Body::Evaluate(Vec::new()),
        };
        let bytes = p.to_bytes().unwrap();
        let back = Partial::from_bytes(Path::new("x.part"), &bytes).unwrap();
        assert_eq!(back.fingerprint, p.fingerprint);
        assert_eq!(back.shard, p.shard);
        // one byte changed anywhere after the magic line is caught
        for at in [bytes.len() - 1, bytes.len() / 2, magic().len() + 3] {
            let mut bad = bytes.clone();
            bad[at] ^= 0x10;
            let e = Partial::from_bytes(Path::new("x.part"), &bad)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("x.part: a truncated or damaged partial ("),
                "{e}"
            );
        }
        let e = Partial::from_bytes(Path::new("x.part"), &bytes[..magic().len() + 5]);
        assert!(e.unwrap_err().to_string().contains("no checksum"));
    }
}
