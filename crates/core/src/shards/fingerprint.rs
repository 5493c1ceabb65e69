//! What a partial was computed from: the version, the request (command, files, options)
//! and a digest of every input file, so that partials of different inputs or options are
//! never merged, and a merge refuses inputs changed since the shards read them.

use std::path::{Path, PathBuf};

use xxhash_rust::xxh3::xxh3_128;

use crate::error::{Error, Result};

/// One input file as a shard read it: its path, size and content hash.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Digest {
    /// The path, as the request names it (a folder's files each have their own digest).
    pub path: PathBuf,
    /// The size in bytes.
    pub size: u64,
    /// The XXH3-128 hash of the contents, in hexadecimal.
    pub hash: String,
}

/// Files above this size are hashed from a memory map rather than read into memory.
const MAPPED: u64 = 1 << 20;

/// The digest of `path`: one for a file, one per file (in name order) of a folder.
pub fn digest(path: &Path) -> Result<Vec<Digest>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, "read", e))?;
    if !meta.is_dir() {
        return Ok(vec![file_digest(path, meta.len())?]);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| Error::io(path, "read", e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
        .iter()
        .map(|f| {
            let size = std::fs::metadata(f)
                .map_err(|e| Error::io(f, "read", e))?
                .len();
            file_digest(f, size)
        })
        .collect()
}

/// The digests of every path of `paths`, in order.
pub fn digests<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Result<Vec<Digest>> {
    let mut all = Vec::new();
    for p in paths {
        all.extend(digest(p)?);
    }
    Ok(all)
}

fn file_digest(path: &Path, size: u64) -> Result<Digest> {
    let hash = match size < MAPPED {
        true => xxh3_128(&std::fs::read(path).map_err(|e| Error::io(path, "read", e))?),
        false => {
            let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
            // SAFETY: the map is read once, here; a file truncated meanwhile by another
            // process is the one hazard of every memory map of input files.
            let map =
                unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, "map", e))?;
            chunked_hash(&map)
        }
    };
    Ok(Digest {
        path: path.to_path_buf(),
        size,
        hash: format!("{hash:032x}"),
    })
}

/// Bytes per piece of a large file's hash.
const PIECE: usize = 64 << 20;

/// The hash of a large file: XXH3-128 of the XXH3-128 of each piece of [`PIECE`] bytes,
/// the pieces hashed in parallel (the same value on any number of threads).
fn chunked_hash(bytes: &[u8]) -> u128 {
    use rayon::prelude::*;
    let pieces: Vec<u8> = bytes
        .par_chunks(PIECE)
        .map(|p| xxh3_128(p).to_le_bytes())
        .collect::<Vec<_>>()
        .concat();
    xxh3_128(&pieces)
}

/// Where two fingerprints' inputs differ, in words (`None` when they agree).
pub fn inputs_difference(a: &[Digest], b: &[Digest]) -> Option<String> {
    for (x, y) in a.iter().zip(b) {
        if x != y {
            return Some(match x.path == y.path {
                true => format!(
                    "{} differs ({} bytes, hash {} against {} bytes, hash {})",
                    x.path.display(),
                    x.size,
                    short(&x.hash),
                    y.size,
                    short(&y.hash)
                ),
                false => format!(
                    "the inputs differ ({} against {})",
                    x.path.display(),
                    y.path.display()
                ),
            });
        }
    }
    (a.len() != b.len()).then(|| format!("{} input files against {}", a.len(), b.len()))
}

/// The first 12 digits of a hash.
fn short(hash: &str) -> &str {
    hash.get(..12).unwrap_or(hash)
}

/// The first field where two serialisable values differ (`None` when they agree), named
/// by its path (`options.mode: "Multi" against "Single"`).
pub fn first_difference(a: &serde_json::Value, b: &serde_json::Value, at: &str) -> Option<String> {
    use serde_json::Value::{Array, Object};
    match (a, b) {
        _ if a == b => None,
        (Object(x), Object(y)) => x
            .iter()
            .find_map(|(k, v)| {
                let w = y.get(k).unwrap_or(&serde_json::Value::Null);
                first_difference(v, w, &format!("{at}.{k}"))
            })
            .or_else(|| Some(format!("{}: {a} against {b}", at.trim_start_matches('.')))),
        (Array(x), Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(k, (v, w))| first_difference(v, w, &format!("{at}[{k}]"))),
        _ => Some(format!("{}: {a} against {b}", at.trim_start_matches('.'))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digests_follow_the_contents() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.txt"), dir.path().join("b.txt"));
        std::fs::write(&a, "1 2 3\n").unwrap();
        std::fs::write(&b, "1 2 3\n").unwrap();
        let (da, db) = (digest(&a).unwrap(), digest(&b).unwrap());
        assert_eq!(da[0].hash, db[0].hash);
        assert_eq!(da[0].size, 6);
        std::fs::write(&b, "1 2 4\n").unwrap();
        let db2 = digest(&b).unwrap();
        assert_ne!(db[0].hash, db2[0].hash);
        let d = inputs_difference(&db, &db2).unwrap();
        assert!(d.contains("b.txt differs (6 bytes"), "{d}");
        // a large file's hash is the same on any number of threads
        let big = dir.path().join("big.bin");
        let data: Vec<u8> = (0..(PIECE + 12345)).map(|i| (i * 7 % 251) as u8).collect();
        std::fs::write(&big, &data).unwrap();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let h1 = one.install(|| digest(&big).unwrap());
        let h2 = digest(&big).unwrap();
        assert_eq!(h1, h2);
        let mut other = data.clone();
        other[PIECE + 5] ^= 1;
        std::fs::write(&big, &other).unwrap();
        assert_ne!(digest(&big).unwrap()[0].hash, h2[0].hash);
        std::fs::remove_file(&big).unwrap();
        // a folder: its files in name order
        let all = digest(dir.path()).unwrap();
        assert_eq!(all.len(), 2);
        assert!(all[0].path.ends_with("a.txt") && all[1].path.ends_with("b.txt"));
        let e = digest(&dir.path().join("missing")).unwrap_err().to_string();
        assert!(e.contains("missing: cannot read"), "{e}");
    }

    #[test]
    fn the_first_difference_is_named_by_its_field() {
        let a = serde_json::json!({"options": {"mode": "Multi", "k": [1, 5]}});
        let b = serde_json::json!({"options": {"mode": "Single", "k": [1, 5]}});
        let c = serde_json::json!({"options": {"mode": "Multi", "k": [1, 6]}});
        assert_eq!(first_difference(&a, &a, ""), None);
        assert_eq!(
            first_difference(&a, &b, "").unwrap(),
            "options.mode: \"Multi\" against \"Single\""
        );
        assert_eq!(
            first_difference(&a, &c, "").unwrap(),
            "options.k[1]: 5 against 6"
        );
    }
}
