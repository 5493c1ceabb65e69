//! Descriptor files: a `.npy` matrix (one row per trajectory frame, in time order), or an
//! `.npz` archive with arrays `descriptors` (N x D) and `timestamps` (N, seconds or
//! nanoseconds), matched to the frames by timestamp (without `timestamps`, one row per
//! frame as in a `.npy` file), or hloc's global features (`.h5`, see [`super::hloc`]).

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use super::SAME_IMAGE_TOLERANCE;
use super::npy::{open_matrix, open_matrix_at, read_matrix, read_timestamps, read_vector_f64};
use crate::descriptors::bow::BowVector;
use crate::descriptors::{DenseMatrix, DescriptorMatrix};
use crate::error::{Error, Result};
use crate::timestamp::{Nanos, nearest, span};

/// The contents of one descriptor file.
#[derive(Debug, Clone)]
pub struct DescriptorFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// One descriptor per row.
    pub matrix: DescriptorMatrix,
    /// The timestamp of each row (`.npz` only).
    pub timestamps: Option<Vec<Nanos>>,
    /// Whether every value has been checked ([`DescriptorFile::check_rows`]).
    values_checked: bool,
}

impl DescriptorFile {
    /// The descriptors of `path` (a file, or the label of an array given in memory), checked:
    /// at least one dimension, every value finite, every squared norm representable.
    pub fn checked(
        path: &Path,
        matrix: DescriptorMatrix,
        timestamps: Option<Vec<Nanos>>,
    ) -> Result<DescriptorFile> {
        DescriptorFile::unchecked(path, matrix, timestamps)?.into_checked()
    }

    /// The descriptors of `path` with their shape checked (at least one dimension) but not
    /// yet their values: for a reader of only some rows, who checks those
    /// ([`DescriptorFile::check_rows`]).
    pub fn unchecked(
        path: &Path,
        matrix: DescriptorMatrix,
        timestamps: Option<Vec<Nanos>>,
    ) -> Result<DescriptorFile> {
        if matrix.as_dense().is_some_and(|m| m.dim() == 0) {
            return Err(Error::file(
                path,
                format!(
                    "expected descriptors of at least one dimension, found {} x 0",
                    matrix.rows()
                ),
            ));
        }
        Ok(DescriptorFile {
            path: path.to_path_buf(),
            matrix,
            timestamps,
            values_checked: false,
        })
    }

    /// The file with every value checked ([`DescriptorFile::check_rows`] of every row).
    fn into_checked(mut self) -> Result<DescriptorFile> {
        self.check_rows(0..self.matrix.rows())?;
        self.values_checked = true;
        Ok(self)
    }

    /// Fails unless every value of `rows` is finite and every squared norm representable
    /// (at once when every value was checked before).
    pub fn check_rows(&self, rows: std::ops::Range<usize>) -> Result<()> {
        let Some(m) = self.matrix.as_dense().filter(|_| !self.values_checked) else {
            return Ok(());
        };
        self.check_found(
            m.first_non_finite_in(rows.clone()),
            m.first_overflowing_row_in(rows),
        )
    }

    /// [`DescriptorFile::check_rows`] of the rows `rows` (any order).
    pub fn check_row_list(&self, rows: &[u32]) -> Result<()> {
        let Some(m) = self.matrix.as_dense().filter(|_| !self.values_checked) else {
            return Ok(());
        };
        self.check_found(m.first_non_finite_of(rows), m.first_overflowing_of(rows))
    }

    /// Fails at a non-finite value (row, column) or a row whose squared norm overflows.
    fn check_found(
        &self,
        non_finite: Option<(usize, usize)>,
        overflow: Option<usize>,
    ) -> Result<()> {
        if let Some((r, c)) = non_finite {
            return Err(Error::file(
                &self.path,
                format!(
                    "row {r}, column {c}: expected finite descriptor values, found NaN or infinity"
                ),
            ));
        }
        if let Some(r) = overflow {
            return Err(Error::file(
                &self.path,
                format!(
                    "row {r}: expected descriptor values whose squared norm fits a double (below about 1e154), \
                     found larger ones: scale the descriptors"
                ),
            ));
        }
        Ok(())
    }
}

/// Reads a `.npy`, `.npz` or hloc global-feature `.h5` descriptor file and checks that
/// every value is finite.
pub fn read_descriptor_file(path: &Path) -> Result<DescriptorFile> {
    read_descriptor_file_unchecked(path)?.into_checked()
}

/// [`read_descriptor_file`] without the check of the values of a `.npy` or `.npz` file,
/// for a reader of only some rows, who checks those ([`DescriptorFile::check_rows`]).
pub fn read_descriptor_file_unchecked(path: &Path) -> Result<DescriptorFile> {
    let file = File::open(path).map_err(|e| Error::io(path, "read", e))?;
    let mut reader = BufReader::new(file);
    let mut magic = [0u8; 4];
    {
        use std::io::{Read, Seek, SeekFrom};
        let n = reader
            .read(&mut magic)
            .map_err(|e| Error::io(path, "read", e))?;
        reader
            .seek(SeekFrom::Start(0))
            .map_err(|e| Error::io(path, "read", e))?;
        if n < 4 {
            return Err(Error::file(
                path,
                "expected a NumPy .npy or .npz file (or hloc's .h5), found a file of fewer than 4 bytes",
            ));
        }
    }
    if magic == super::hloc::SIGNATURE[..4] {
        drop(reader);
        return super::hloc::read_global_features(path);
    }
    let (matrix, timestamps) = if &magic == b"PK\x03\x04" {
        read_npz(path, reader)?
    } else {
        drop(reader);
        (open_matrix(path)?.into(), None)
    };
    DescriptorFile::unchecked(path, matrix, timestamps)
}

/// An open `.npz` archive of descriptors, its members named as messages name them.
struct Npz<'a> {
    path: &'a Path,
    archive: zip::ZipArchive<BufReader<File>>,
    names: Vec<String>,
}

impl<'a> Npz<'a> {
    fn open(path: &'a Path, reader: BufReader<File>) -> Result<Self> {
        let archive = zip::ZipArchive::new(reader).map_err(|e| {
            Error::file(
                path,
                format!("expected a NumPy .npz archive, found a broken zip file ({e})"),
            )
        })?;
        let names = archive.file_names().map(str::to_string).collect();
        Ok(Npz {
            path,
            archive,
            names,
        })
    }

    /// The member holding array `key` (`key.npy`, or `key` as some writers name it).
    fn find(&self, key: &str) -> Option<String> {
        self.names
            .iter()
            .find(|n| n.as_str() == format!("{key}.npy") || n.as_str() == key)
            .cloned()
    }

    /// How messages name a member: `file.npz[member]`.
    fn label(&self, member: &str) -> String {
        format!(
            "{}[{}]",
            self.path.display(),
            member.trim_end_matches(".npy")
        )
    }

    fn entry(&mut self, name: &str) -> Result<zip::read::ZipFile<'_, BufReader<File>>> {
        let path = self.path;
        self.archive
            .by_name(name)
            .map_err(|e| Error::file(path, format!("cannot open {name}: {e}")))
    }

    /// The archive's `timestamps`, when it has them, checked to be one per row.
    fn timestamps(&mut self, rows: usize) -> Result<Option<Vec<Nanos>>> {
        let Some(t) = self.find("timestamps") else {
            return Ok(None);
        };
        let label = self.label(&t);
        let times = read_timestamps(&mut self.entry(&t)?, &label)?;
        checked_timestamps(self.path, times, rows).map(Some)
    }

    /// The matrix in member `name`, mapped in place where it is stored uncompressed (as
    /// `np.savez` stores members).
    fn matrix(&mut self, name: &str, map: bool) -> Result<DenseMatrix> {
        let (path, label) = (self.path, self.label(name));
        let mut entry = self.entry(name)?;
        if map
            && entry.compression() == zip::CompressionMethod::Stored
            && entry.size() == entry.compressed_size()
        {
            let (start, len) = (entry.data_start(), entry.size());
            drop(entry);
            return open_matrix_at(path, start, len, &label);
        }
        read_matrix(&mut entry, &label)
    }
}

fn read_npz(
    path: &Path,
    reader: BufReader<File>,
) -> Result<(DescriptorMatrix, Option<Vec<Nanos>>)> {
    let mut npz = Npz::open(path, reader)?;
    if let (Some(ip), Some(ix), Some(dt), Some(sh)) = (
        npz.find("indptr"),
        npz.find("indices"),
        npz.find("data"),
        npz.find("shape"),
    ) {
        let mut vector = |name: &str| -> Result<Vec<f64>> {
            let label = npz.label(name);
            read_vector_f64(&mut npz.entry(name)?, &label)
        };
        let (indptr, indices, data, shape) =
            (vector(&ip)?, vector(&ix)?, vector(&dt)?, vector(&sh)?);
        let vectors = bow_rows(path, &indptr, &indices, &data, &shape)?;
        let times = npz.timestamps(vectors.len())?;
        return Ok((DescriptorMatrix::from_bow(vectors), times));
    }
    if let (Some(_), Some(name)) = (npz.find("scoring"), npz.find("descriptors")) {
        // A dense ORB-BOW matrix (`describe orb-bow --dense`): its non-zero entries are the
        // bag of words, compared by the L1 score like the sparse form.
        let vectors = dense_bow_rows(path, &npz.matrix(&name, false)?)?;
        let times = npz.timestamps(vectors.len())?;
        return Ok((DescriptorMatrix::from_bow(vectors), times));
    }
    let Some(name) = npz.find("descriptors") else {
        return Err(Error::file(
            path,
            format!(
                "expected an array 'descriptors' (and 'timestamps'), or ORB-BOW's 'indptr', 'indices', 'data', 'shape', in the archive, found {:?}",
                npz.names
                    .iter()
                    .map(|n| n.trim_end_matches(".npy"))
                    .collect::<Vec<_>>()
            ),
        ));
    };
    let matrix = npz.matrix(&name, true)?;
    // No timestamps: one row per frame, in order, as a `.npy` file.
    let times = npz.timestamps(matrix.rows())?;
    Ok((matrix.into(), times))
}

/// The bags of words of a dense ORB-BOW matrix: each row's non-zero word weights.
fn dense_bow_rows(path: &Path, matrix: &DenseMatrix) -> Result<Vec<BowVector>> {
    let mut vectors = Vec::with_capacity(matrix.rows());
    for r in 0..matrix.rows() {
        let row = matrix.row_f64(r);
        if let Some(c) = row.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(Error::file(
                path,
                format!(
                    "row {r}, column {c}: expected a finite non-negative word weight, found {}",
                    row[c]
                ),
            ));
        }
        vectors.push(
            row.iter()
                .enumerate()
                .filter(|(_, x)| **x > 0.0)
                .map(|(w, &x)| (w as u32, x))
                .collect(),
        );
    }
    Ok(vectors)
}

/// The timestamps, checked to be one per row.
fn checked_timestamps(path: &Path, times: Vec<Nanos>, rows: usize) -> Result<Vec<Nanos>> {
    if times.len() != rows {
        return Err(Error::file(
            path,
            format!(
                "expected one timestamp per descriptor row ({rows}), found {} timestamps",
                times.len()
            ),
        ));
    }
    Ok(times)
}

/// The bag-of-words rows of SciPy's CSR arrays, checked: `indptr` from 0, non-decreasing,
/// ending at the number of entries; words below `shape[1]`, ascending within a row;
/// weights finite and positive.
pub fn bow_rows(
    path: &Path,
    indptr: &[f64],
    indices: &[f64],
    data: &[f64],
    shape: &[f64],
) -> Result<Vec<crate::descriptors::bow::BowVector>> {
    let bad = |what: String| Error::file(path, format!("ORB-BOW arrays: {what}"));
    let [rows, words] = shape else {
        return Err(bad(format!(
            "expected shape with 2 values, found {}",
            shape.len()
        )));
    };
    let whole = |v: f64| v >= 0.0 && v.fract() == 0.0 && v < 9.0e15;
    if !whole(*rows) || !whole(*words) {
        return Err(bad(format!(
            "expected a whole-number shape, found {shape:?}"
        )));
    }
    let (rows, words) = (*rows as usize, *words as usize);
    if indptr.len() != rows + 1 || indptr[0] != 0.0 {
        return Err(bad(format!(
            "expected indptr of {} values starting at 0, found {} values",
            rows + 1,
            indptr.len()
        )));
    }
    if indices.len() != data.len() || indptr[rows] != indices.len() as f64 {
        return Err(bad(format!(
            "indptr ends at {}, with {} indices and {} weights",
            indptr[rows],
            indices.len(),
            data.len()
        )));
    }
    let mut out = Vec::with_capacity(rows);
    for r in 0..rows {
        let (a, b) = (indptr[r], indptr[r + 1]);
        if !whole(a) || !whole(b) || b < a {
            return Err(bad(format!("row {r}: indptr {a} .. {b} is not a range")));
        }
        let mut v = Vec::with_capacity((b - a) as usize);
        for k in a as usize..b as usize {
            let (w, x) = (indices[k], data[k]);
            if !whole(w) || w as usize >= words || w > f64::from(u32::MAX) {
                return Err(bad(format!(
                    "row {r}: expected a word below {words}, found {w}"
                )));
            }
            if !(x.is_finite() && x > 0.0) {
                return Err(bad(format!(
                    "row {r}: expected positive finite weights, found {x}"
                )));
            }
            if v.last().is_some_and(|&(p, _): &(u32, f64)| p as f64 >= w) {
                return Err(bad(format!(
                    "row {r}: expected ascending words, found {w} after {}",
                    v.last().map_or(0, |p: &(u32, f64)| p.0)
                )));
            }
            v.push((w as u32, x));
        }
        out.push(v);
    }
    Ok(out)
}

/// The descriptor row of every trajectory frame (`frame_times` ascending): row `i` for
/// frame `i` of a `.npy` file, the row with the nearest timestamp (within 1 ms) for an
/// `.npz` file.
pub fn rows_for_frames(file: &DescriptorFile, frame_times: &[Nanos]) -> Result<Vec<usize>> {
    let rows = file.matrix.rows();
    let Some(times) = &file.timestamps else {
        if rows != frame_times.len() {
            return Err(Error::file(
                &file.path,
                format!(
                    "expected one descriptor row per trajectory frame ({}), found {}; \
                     rows must follow the frames in time order (or use an .npz with timestamps)",
                    crate::error::plural(frame_times.len(), "frame"),
                    crate::error::plural(rows, "row")
                ),
            ));
        }
        return Ok((0..rows).collect());
    };
    let mut order: Vec<usize> = (0..rows).collect();
    order.sort_by_key(|&r| (times[r], r));
    for w in order.windows(2) {
        if times[w[0]] == times[w[1]] {
            return Err(Error::file(
                &file.path,
                format!(
                    "rows {} and {} have the same timestamp {} s",
                    w[0].min(w[1]),
                    w[0].max(w[1]),
                    times[w[0]]
                ),
            ));
        }
    }
    let sorted: Vec<Nanos> = order.iter().map(|&r| times[r]).collect();
    let mut out = Vec::with_capacity(frame_times.len());
    let mut missing = Vec::new();
    for &t in frame_times {
        match nearest(&sorted, t) {
            Some(b) if sorted[b].abs_diff(t) <= SAME_IMAGE_TOLERANCE => out.push(order[b]),
            _ => missing.push(t),
        }
    }
    if !missing.is_empty() {
        return Err(Error::file(
            &file.path,
            format!(
                "expected a descriptor for every trajectory frame, found none within 1 ms for {} of {} frames \
                 (the first at t = {} s); the file's timestamps span {}, the frames' {}",
                missing.len(),
                frame_times.len(),
                missing[0],
                span(&sorted),
                span(frame_times)
            ),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod bow_tests {
    use super::*;
    use crate::input::bow_file::bow_npz;

    fn write(dir: &Path, name: &str, members: &[(&str, Vec<u8>)]) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, crate::input::npy::npz_bytes(members).unwrap()).unwrap();
        p
    }

    fn vector_i8(v: &[i64]) -> Vec<u8> {
        crate::input::npy::npy_vector("<i8", v, |x: i64| x.to_le_bytes().to_vec())
    }

    fn vector_f8(v: &[f64]) -> Vec<u8> {
        crate::input::npy::npy_vector("<f8", v, |x: f64| x.to_le_bytes().to_vec())
    }

    #[test]
    fn orb_bow_archives_round_trip_and_bad_ones_say_what_is_wrong() {
        let dir = tempfile::tempdir().unwrap();
        let vectors = vec![vec![(1, 0.5), (4, 0.5)], vec![], vec![(0, 1.0)]];
        let p = dir.path().join("ok.npz");
        let stamps = [1, 2, 3].map(Nanos::from_seconds);
        std::fs::write(&p, bow_npz(&p, &vectors, 6, Some(&stamps), false).unwrap()).unwrap();
        let f = read_descriptor_file(&p).unwrap();
        assert_eq!(f.matrix.as_bow().unwrap().vectors(), vectors.as_slice());
        assert_eq!(
            f.timestamps,
            Some(vec![
                Nanos::from_seconds(1),
                Nanos::from_seconds(2),
                Nanos::from_seconds(3)
            ])
        );
        assert_eq!(f.matrix.rows(), 3);
        // Without timestamps: rows in frame order.
        let p = dir.path().join("plain.npz");
        std::fs::write(&p, bow_npz(&p, &vectors, 6, None, false).unwrap()).unwrap();
        assert_eq!(read_descriptor_file(&p).unwrap().timestamps, None);
        // The dense form reads back as the same bags of words (weights as float32).
        let p = dir.path().join("dense.npz");
        std::fs::write(&p, bow_npz(&p, &vectors, 6, None, true).unwrap()).unwrap();
        let dense = read_descriptor_file(&p).unwrap();
        assert_eq!(dense.matrix.as_bow().unwrap().vectors(), vectors.as_slice());

        // indptr, indices, data, shape, the expected message.
        type Case<'a> = (&'a [i64], &'a [i64], &'a [f64], &'a [i64], &'a str);
        let cases: Vec<Case> = vec![
            (
                &[0, 2, 2],
                &[1, 4],
                &[0.5, 0.5],
                &[3, 6],
                "expected indptr of 4 values",
            ),
            (
                &[0, 2, 2, 4],
                &[1, 4, 0],
                &[0.5, 0.5, 1.0],
                &[3, 6],
                "indptr ends at 4",
            ),
            (
                &[0, 2, 2, 3],
                &[1, 9, 0],
                &[0.5, 0.5, 1.0],
                &[3, 6],
                "row 0: expected a word below 6",
            ),
            (
                &[0, 2, 2, 3],
                &[4, 1, 0],
                &[0.5, 0.5, 1.0],
                &[3, 6],
                "ascending words",
            ),
            (
                &[0, 2, 2, 3],
                &[1, 4, 0],
                &[0.5, -0.5, 1.0],
                &[3, 6],
                "positive finite weights",
            ),
            (
                &[0, 2, 1, 3],
                &[1, 4, 0],
                &[0.5, 0.5, 1.0],
                &[3, 6],
                "row 1: indptr 2 .. 1",
            ),
            (
                &[0, 2, 2, 3],
                &[1, 4, 0],
                &[0.5, 0.5, 1.0],
                &[3],
                "shape with 2 values",
            ),
        ];
        for (k, (indptr, indices, data, shape, expected)) in cases.into_iter().enumerate() {
            let p = write(
                dir.path(),
                &format!("bad{k}.npz"),
                &[
                    ("indptr", vector_i8(indptr)),
                    ("indices", vector_i8(indices)),
                    ("data", vector_f8(data)),
                    ("shape", vector_i8(shape)),
                ],
            );
            let e = read_descriptor_file(&p).unwrap_err().to_string();
            assert!(e.contains(expected), "case {k}: {e}");
            assert!(e.contains("bad"), "names the file: {e}");
        }
    }
}
