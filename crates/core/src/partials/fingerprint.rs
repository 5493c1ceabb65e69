//! What a partial was computed from: the version, the request (command, files, options)
//! and a digest of every input file, so that partials of different inputs or options are
//! never merged, and a merge refuses inputs changed since the shards read them.
//!
//! A file is hashed in pieces of [`PIECE`] bytes. A shard hashes every piece of the files
//! it reads whole, and of a file it reads only in part (a database's rows: see
//! [`crate::partials::Request::partial_reads`]) the pieces that hold the bytes it
//! reads, so that N shards hash a large database about once between them rather than N
//! times. Two shards that hashed the same piece must agree, and the merge hashes every
//! piece and checks each shard's pieces against them.

use std::ops::Range;
use std::path::{Path, PathBuf};

use xxhash_rust::xxh3::xxh3_128;

use crate::error::{Error, Result};

/// One input file as a shard read it: its path, size and the hashes of its pieces.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Digest {
    /// The path, as the request names it (a folder's files each have their own digest).
    pub path: PathBuf,
    /// The size in bytes.
    pub size: u64,
    /// The bytes per piece.
    pub piece: u64,
    /// The index and XXH3-128 hash of each piece hashed, ascending (every piece of the
    /// file, or those that hold the bytes a shard reads).
    pub pieces: Vec<(u64, u128)>,
}

/// Bytes per piece of a file's hash.
pub const PIECE: u64 = 64 << 20;

/// Files above this size are hashed from memory maps rather than read into memory.
const MAPPED: u64 = 1 << 20;

/// The digest of `path`: one for a file, one per file (in name order) of a folder; of
/// every piece, or of those that hold the byte ranges `reads` of a file.
pub fn digest(path: &Path, reads: Option<&[Range<u64>]>) -> Result<Vec<Digest>> {
    digest_in_pieces(path, reads, PIECE)
}

/// [`digest`] with pieces of `piece` bytes.
fn digest_in_pieces(path: &Path, reads: Option<&[Range<u64>]>, piece: u64) -> Result<Vec<Digest>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, "read", e))?;
    if !meta.is_dir() {
        return Ok(vec![file_digest(path, meta.len(), reads, piece)?]);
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
            file_digest(f, size, None, piece)
        })
        .collect()
}

/// The digests of every path of `paths` (see [`digest`]), in order; `reads` gives the
/// bytes read of the files read only in part.
pub fn digests<'a>(
    paths: impl IntoIterator<Item = &'a Path>,
    reads: &[(PathBuf, Vec<Range<u64>>)],
) -> Result<Vec<Digest>> {
    let mut all = Vec::new();
    for p in paths {
        let mine = reads.iter().find(|(f, _)| f == p).map(|(_, r)| &r[..]);
        all.extend(digest(p, mine)?);
    }
    Ok(all)
}

/// The pieces of a file of `size` bytes that hold the byte ranges `reads` (every piece
/// when `None`; an empty file has one empty piece).
fn pieces_of(size: u64, reads: Option<&[Range<u64>]>, piece: u64) -> Vec<u64> {
    let count = size.div_ceil(piece).max(1);
    let Some(reads) = reads else {
        return (0..count).collect();
    };
    let mut pieces: Vec<u64> = reads
        .iter()
        .filter(|r| r.start < r.end)
        .flat_map(|r| r.start / piece..r.end.min(size).div_ceil(piece).min(count))
        .collect();
    pieces.sort_unstable();
    pieces.dedup();
    pieces
}

fn file_digest(path: &Path, size: u64, reads: Option<&[Range<u64>]>, piece: u64) -> Result<Digest> {
    let indices = pieces_of(size, reads, piece);
    let hashes = match size < MAPPED {
        true => {
            let bytes = std::fs::read(path).map_err(|e| Error::io(path, "read", e))?;
            let at = |k: u64| (k * piece).min(bytes.len() as u64) as usize;
            let hash = |&k: &u64| xxh3_128(&bytes[at(k)..at(k + 1)]);
            indices.iter().map(hash).collect()
        }
        false => mapped_pieces(path, size, &indices, piece)?,
    };
    Ok(Digest {
        path: path.to_path_buf(),
        size,
        piece,
        pieces: indices.into_iter().zip(hashes).collect(),
    })
}

/// The XXH3-128 hash of each piece `indices` of the file `path` of `size` bytes, each
/// piece memory-mapped on its own (in parallel) and unmapped once hashed, so that the
/// pages held stay a few pieces whatever the file's size.
fn mapped_pieces(path: &Path, size: u64, indices: &[u64], piece: u64) -> Result<Vec<u128>> {
    use rayon::prelude::*;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
    indices
        .par_iter()
        .map(|&k| {
            let (from, to) = (k * piece, ((k + 1) * piece).min(size));
            let len = usize::try_from(to - from).expect("a piece fits in memory");
            // SAFETY: the map is read once, here; a file truncated meanwhile by another
            // process is the one hazard of every memory map of input files.
            let map = unsafe { memmap2::MmapOptions::new().offset(from).len(len).map(&file) }
                .map_err(|e| Error::io(path, "map", e))?;
            Ok(xxh3_128(&map))
        })
        .collect()
}

/// Where two fingerprints' inputs differ, in words (`None` when they agree): their paths,
/// sizes, or the hashes of a piece both hashed.
pub fn inputs_difference(a: &[Digest], b: &[Digest]) -> Option<String> {
    for (x, y) in a.iter().zip(b) {
        if x.path != y.path {
            return Some(format!(
                "the inputs differ ({} against {})",
                x.path.display(),
                y.path.display()
            ));
        }
        if x.size != y.size {
            return Some(format!(
                "{} differs ({} bytes against {} bytes)",
                x.path.display(),
                x.size,
                y.size
            ));
        }
        if let Some(d) = piece_difference(x, y) {
            return Some(d);
        }
    }
    (a.len() != b.len()).then(|| format!("{} input files against {}", a.len(), b.len()))
}

/// The first piece that both digests of one file hashed, differently, in words.
fn piece_difference(x: &Digest, y: &Digest) -> Option<String> {
    let theirs: std::collections::HashMap<u64, u128> = y.pieces.iter().copied().collect();
    let (k, h, g) = x
        .pieces
        .iter()
        .find_map(|&(k, h)| theirs.get(&k).filter(|&&g| g != h).map(|&g| (k, h, g)))?;
    let from = k * x.piece;
    Some(format!(
        "{} differs (bytes {from}..{}: hash {} against {})",
        x.path.display(),
        (from + x.piece).min(x.size),
        short(h),
        short(g)
    ))
}

/// The first 12 hexadecimal digits of a hash.
fn short(hash: u128) -> String {
    format!("{hash:032x}")[..12].to_string()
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
        let (da, db) = (digest(&a, None).unwrap(), digest(&b, None).unwrap());
        assert_eq!(da[0].pieces, db[0].pieces);
        assert_eq!((da[0].size, da[0].pieces.len()), (6, 1));
        std::fs::write(&b, "1 2 4\n").unwrap();
        let db2 = digest(&b, None).unwrap();
        assert_ne!(db[0].pieces, db2[0].pieces);
        let d = inputs_difference(&db, &db2).unwrap();
        assert!(d.contains("b.txt differs (bytes 0..6: hash "), "{d}");
        std::fs::write(&b, "1 2 3 4\n").unwrap();
        let d = inputs_difference(&db, &digest(&b, None).unwrap()).unwrap();
        assert!(d.contains("b.txt differs (6 bytes against 8 bytes)"), "{d}");
        // a folder: its files in name order
        let all = digest(dir.path(), None).unwrap();
        assert_eq!(all.len(), 2);
        assert!(all[0].path.ends_with("a.txt") && all[1].path.ends_with("b.txt"));
        let e = digest(&dir.path().join("missing"), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing: cannot read"), "{e}");
    }

    #[test]
    fn a_shard_hashes_the_pieces_that_hold_what_it_reads() {
        let dir = tempfile::tempdir().unwrap();
        let big = dir.path().join("big.bin");
        // a mapped file (above MAPPED) of 300 pieces of 4 KiB and 123 bytes more
        let len = (MAPPED.max(300 * 4096) + 123) as usize;
        let data: Vec<u8> = (0..len).map(|i| (i * 7 % 251) as u8).collect();
        std::fs::write(&big, &data).unwrap();
        let at = |reads: Option<&[Range<u64>]>| digest_in_pieces(&big, reads, 4096).unwrap();
        let whole = at(None).remove(0);
        assert_eq!(whole.pieces.len() as u64, (len as u64).div_ceil(4096));
        // the same hashes on any number of threads, and as a file read into memory hashes
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert_eq!(one.install(|| at(None)), vec![whole.clone()]);
        let small = dir.path().join("small.bin");
        std::fs::write(&small, &data[..3 * 4096 + 5]).unwrap();
        let hashes = |d: &Digest| d.pieces.iter().map(|p| p.1).collect::<Vec<_>>();
        let read_whole = digest_in_pieces(&small, None, 4096).unwrap().remove(0);
        assert_eq!(hashes(&read_whole)[..3], hashes(&whole)[..3]);
        assert_ne!(hashes(&read_whole)[3], hashes(&whole)[3]);
        // a header and a span of rows: the pieces that hold them, each once
        let reads = [0..10, 5000..3 * 4096 + 1, 3 * 4096..3 * 4096 + 2];
        let part = at(Some(&reads)).remove(0);
        let indices: Vec<u64> = part.pieces.iter().map(|p| p.0).collect();
        assert_eq!(indices, vec![0, 1, 2, 3]);
        assert_eq!(part.pieces[..], whole.pieces[..4]);
        let tail = len as u64 - 1..len as u64 + 99;
        let last = at(Some(std::slice::from_ref(&tail))).remove(0);
        assert_eq!(last.pieces, vec![*whole.pieces.last().unwrap()]);
        let whole_one = std::slice::from_ref(&whole);
        assert_eq!(
            inputs_difference(std::slice::from_ref(&part), whole_one),
            None
        );
        // a byte changed in piece 200: a shard that read it differs, one that did not agrees
        let mut other = data.clone();
        other[200 * 4096 + 5] ^= 1;
        std::fs::write(&big, &other).unwrap();
        let now = at(None);
        assert_eq!(inputs_difference(&[part], &now), None);
        let d = inputs_difference(&at(Some(&[0..1, 200 * 4096..200 * 4096 + 1])), &[whole]);
        assert!(d.unwrap().contains("differs (bytes 819200..823296: hash"));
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
