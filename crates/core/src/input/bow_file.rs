//! Writing bags of words as ORB-BOW's `.npz` (the format [`super::descriptors`] reads):
//! sparse CSR as SciPy writes it (`scipy.sparse.load_npz`: arrays `data`, `indices`,
//! `indptr`, `shape`, `format`), with `timestamps` when given, or dense (a `descriptors`
//! matrix marked by a `scoring` member, read back as bags of words).

use std::io::Write;
use std::path::Path;

use crate::atomic::write_atomic_with;
use crate::descriptors::bow::BowVector;
use crate::error::{Error, Result};
use crate::input::npy::{npy_bytes, npy_vector, timestamps_npy};
use crate::input::npz::NpzWriter;
use crate::timestamp::Nanos;

/// Largest dense matrix written with `dense` (elements), beyond which only sparse is
/// sensible.
pub const MAX_DENSE_ELEMENTS: usize = 200_000_000;

/// The `.npz` bytes of bag-of-words vectors over `words` words: sparse CSR as SciPy writes
/// it, or with `dense` a float32 `descriptors` matrix; `timestamps` when given.
pub fn bow_npz(
    path: &Path,
    vectors: &[BowVector],
    words: usize,
    timestamps: Option<&[Nanos]>,
    dense: bool,
) -> Result<Vec<u8>> {
    check_dense(path, vectors.len(), words, dense)?;
    let mut bytes = Vec::new();
    write_npz(&mut bytes, vectors, words, timestamps, dense)
        .map_err(|e| Error::file(path, format!("cannot write the archive: {e}")))?;
    Ok(bytes)
}

/// Writes [`bow_npz`]'s archive to `path` (atomically), streamed from the vectors: no
/// copy of them is made in memory.
pub fn write_bow_npz(
    path: &Path,
    vectors: &[BowVector],
    words: usize,
    timestamps: Option<&[Nanos]>,
    dense: bool,
) -> Result<()> {
    check_dense(path, vectors.len(), words, dense)?;
    write_atomic_with(path, |w| write_npz(w, vectors, words, timestamps, dense))
}

/// The refusal of a dense matrix larger than [`MAX_DENSE_ELEMENTS`].
fn check_dense(path: &Path, n: usize, words: usize, dense: bool) -> Result<()> {
    if dense && n.saturating_mul(words) > MAX_DENSE_ELEMENTS {
        return Err(Error::file(
            path,
            format!(
                "a dense {n} x {words} matrix is too large; write the sparse form (without `dense`)"
            ),
        ));
    }
    Ok(())
}

/// The archive's members, one after the other, each streamed: a `.npy` header, then its
/// values vector by vector.
fn write_npz(
    w: &mut dyn Write,
    vectors: &[BowVector],
    words: usize,
    timestamps: Option<&[Nanos]>,
    dense: bool,
) -> std::io::Result<()> {
    let entries: usize = vectors.iter().map(Vec::len).sum();
    let large = (vectors.len().saturating_mul(words) * 4).max(entries * 8) >= u32::MAX as usize;
    let mut npz = NpzWriter::new(w, large);
    match dense {
        true => dense_members(&mut npz, vectors, words)?,
        false => sparse_members(&mut npz, vectors, words, entries)?,
    }
    if let Some(t) = timestamps {
        npz.whole("timestamps", &timestamps_npy(t))?;
    }
    npz.finish()?;
    Ok(())
}

/// The `.npy` header of an array of `descr` values in `shape`.
fn header(descr: &str, shape: String) -> Vec<u8> {
    npy_bytes(descr, false, &shape, &[])
}

/// A 0-d array of a string (NumPy's `<U`: four bytes a character).
fn text_npy(t: &str) -> Vec<u8> {
    let chars: Vec<u8> = t.chars().flat_map(|c| (c as u32).to_le_bytes()).collect();
    npy_bytes(&format!("<U{}", t.chars().count()), false, "()", &chars)
}

/// The dense form: a `scoring` of "L1" that marks the matrix as bags of words, and the
/// float32 `descriptors`, row by row.
fn dense_members(
    npz: &mut NpzWriter<&mut dyn Write>,
    vectors: &[BowVector],
    words: usize,
) -> std::io::Result<()> {
    npz.whole("scoring", &text_npy("L1"))?;
    let shape = format!("({}, {words})", vectors.len());
    npz.member("descriptors", &header("<f4", shape), |w| {
        let mut row = vec![0f32; words];
        for v in vectors {
            row.iter_mut().for_each(|x| *x = 0.0);
            for &(word, x) in v {
                row[word as usize] = x as f32;
            }
            let bytes: Vec<u8> = row.iter().flat_map(|v| v.to_le_bytes()).collect();
            w.write_all(&bytes)?;
        }
        Ok(())
    })
}

/// The sparse form, CSR as SciPy writes it: `indices`, `indptr`, `format`, `shape`, `data`.
fn sparse_members(
    npz: &mut NpzWriter<&mut dyn Write>,
    vectors: &[BowVector],
    words: usize,
    entries: usize,
) -> std::io::Result<()> {
    let n = vectors.len();
    npz.member("indices", &header("<i8", format!("({entries},)")), |w| {
        for v in vectors {
            let bytes: Vec<u8> = v
                .iter()
                .flat_map(|&(x, _)| i64::from(x).to_le_bytes())
                .collect();
            w.write_all(&bytes)?;
        }
        Ok(())
    })?;
    npz.member("indptr", &header("<i8", format!("({},)", n + 1)), |w| {
        let mut at = 0i64;
        w.write_all(&at.to_le_bytes())?;
        for v in vectors {
            at += v.len() as i64;
            w.write_all(&at.to_le_bytes())?;
        }
        Ok(())
    })?;
    npz.whole("format", &text_npy("csr"))?;
    let shape = [n as i64, words as i64];
    npz.whole(
        "shape",
        &npy_vector("<i8", &shape, |v: i64| v.to_le_bytes().to_vec()),
    )?;
    npz.member("data", &header("<f8", format!("({entries},)")), |w| {
        for v in vectors {
            let bytes: Vec<u8> = v.iter().flat_map(|&(_, x)| x.to_le_bytes()).collect();
            w.write_all(&bytes)?;
        }
        Ok(())
    })
}
