//! Image positions, the ground truth of the VPR benchmarks: one position per image (UTM
//! east and north in metres, optionally a third coordinate), in the layouts the benchmarks
//! ship them.
//!
//! - `.npy`: an `N x 2` or `N x 3` array (`N x 1` or a vector for positions along a line;
//!   `2 x N` and `3 x N` are read as their transposes), any float or integer type;
//! - text: one position per line, fields split on commas or whitespace, `#` comments and a
//!   header line skipped;
//! - a list of image paths in VPR-methods-evaluation's naming,
//!   `path/@utm_east@utm_north@...@.jpg` (its `<folder>_images_paths.txt`): the position
//!   is the first two `@` fields, as its `test_dataset.py` reads them (the images need not
//!   exist);
//! - `.npz` with arrays `utmDb`, `utmQ` and optionally `posDistThr`, both sets in one file
//!   (Patch-NetVLAD's `dataset_gt_files`), read by [`read_positions_npz`].
//!
//! Every coordinate must be finite.

use std::io::Read;
use std::path::{Path, PathBuf};

use super::npy::read_array_f64;
use super::text::{read_text, records};
use crate::error::{Error, Result};

/// The positions of a set of images, one per image in its row order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Positions {
    /// Each image's coordinates; unused coordinates are 0.
    pub points: Vec<[f64; 3]>,
    /// Coordinates per position: 1, 2 or 3.
    pub dims: usize,
    /// Where they come from, for messages (a file, or an archive member).
    pub source: String,
}

impl Positions {
    /// Positions from rows of 1 to 3 coordinates, checked to be finite; `source` names them.
    pub fn from_rows(rows: &[Vec<f64>], source: &str) -> Result<Positions> {
        let dims = rows.first().map_or(2, Vec::len);
        let mut points = Vec::with_capacity(rows.len());
        for (i, row) in rows.iter().enumerate() {
            if row.len() != dims || !(1..=3).contains(&dims) {
                return Err(Error::format(
                    source,
                    format!(
                        "row {i}: expected {} coordinates like the first row, found {}",
                        dims.clamp(1, 3),
                        row.len()
                    ),
                ));
            }
            points.push(point(row, source, i)?);
        }
        Ok(Positions {
            points,
            dims,
            source: source.to_string(),
        })
    }

    /// The number of positions.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The smallest box around the positions: its extent along each coordinate.
    pub fn extent(&self) -> [f64; 3] {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        std::array::from_fn(|k| (hi[k] - lo[k]).max(0.0))
    }
}

/// A row of coordinates as a point, checked finite.
fn point(row: &[f64], source: &str, i: usize) -> Result<[f64; 3]> {
    if let Some(v) = row.iter().find(|v| !v.is_finite()) {
        return Err(Error::format(
            source,
            format!("row {i}: expected finite coordinates, found {v}"),
        ));
    }
    let mut p = [0.0; 3];
    p[..row.len()].copy_from_slice(row);
    Ok(p)
}

/// Reads the positions of one set of images from a `.npy` array, a text table, or a list
/// of `@`-named image paths (see the module documentation).
pub fn read_positions(path: &Path) -> Result<Positions> {
    let mut magic = [0u8; 6];
    let n = std::fs::File::open(path)
        .and_then(|mut f| f.read(&mut magic))
        .map_err(|e| Error::io(path, "read", e))?;
    if n >= 6 && &magic == b"\x93NUMPY" {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
        let label = path.display().to_string();
        let (shape, values) = read_array_f64(&mut std::io::BufReader::new(file), &label)
            .map_err(|e| e.in_file(path))?;
        return from_array(&shape, &values, &label).map_err(|e| e.in_file(path));
    }
    if n >= 4 && &magic[..4] == b"PK\x03\x04" {
        return Err(Error::file(
            path,
            "expected the positions of one set of images (.npy, text, or a list of image paths), found an .npz archive: give an archive with utmDb and utmQ as `positions`",
        ));
    }
    let text = read_text(path)?;
    let first = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    match first {
        Some(line) if line.contains('@') => from_image_paths(path, &text),
        _ => from_table(path, &text),
    }
}

/// Positions from an array of shape `shape` (row-major values): `N x 1`, `N x 2` or
/// `N x 3`, or a vector; `source` names it in messages.
pub fn from_array(shape: &[usize], values: &[f64], source: &str) -> Result<Positions> {
    let (shape, values) = transposed_if_columns(shape, values);
    let (rows, cols) = match *shape.as_slice() {
        [n] => (n, 1),
        [n, c] if (1..=3).contains(&c) => (n, c),
        _ => {
            return Err(Error::format(
                source,
                format!(
                    "expected positions as an N x 2 or N x 3 array (UTM east, north[, up]), found shape {shape:?}"
                ),
            ));
        }
    };
    let mut points = Vec::with_capacity(rows);
    for (i, row) in values.chunks_exact(cols.max(1)).take(rows).enumerate() {
        points.push(point(row, source, i)?);
    }
    Ok(Positions {
        points,
        dims: cols,
        source: source.to_string(),
    })
}

/// Positions from a text table of 1 to 3 numbers per line.
fn from_table(path: &Path, text: &str) -> Result<Positions> {
    let recs = records(text);
    let dims = recs.first().map_or(2, |r| r.fields.len());
    if !(1..=3).contains(&dims) {
        let r = &recs[0];
        return Err(Error::line(
            path,
            r.line,
            format!(
                "expected a position (UTM east, north[, up]: 1 to 3 numbers), found {} fields",
                r.fields.len()
            ),
        ));
    }
    let mut points = Vec::with_capacity(recs.len());
    for r in &recs {
        r.expect_exactly(path, dims, "a position like the first line's")?;
        let mut p = [0.0; 3];
        for (k, c) in p.iter_mut().take(dims).enumerate() {
            *c = r.number(path, k, ["east", "north", "up"][k])?;
        }
        points.push(p);
    }
    Ok(Positions {
        points,
        dims,
        source: path.display().to_string(),
    })
}

/// Positions from a list of image paths named `path/@utm_east@utm_north@...`: the first
/// two `@` fields of each line, as VPR-methods-evaluation reads them (blank lines and `#`
/// comments are skipped).
fn from_image_paths(path: &Path, text: &str) -> Result<Positions> {
    let mut points = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim_end_matches('\r');
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        points.push(utm_of_path(line).ok_or_else(|| {
            Error::line(
                path,
                i + 1,
                format!(
                    "expected an image path named path/@utm_east@utm_north@...@.jpg (VPR-methods-evaluation's naming), found {line:?}"
                ),
            )
        })?);
    }
    Ok(Positions {
        points,
        dims: 2,
        source: path.display().to_string(),
    })
}

/// The UTM east and north of an image path `.../@east@north@...`, when both are finite
/// numbers.
pub fn utm_of_path(line: &str) -> Option<[f64; 3]> {
    let mut fields = line.split('@').skip(1);
    let mut number = || -> Option<f64> {
        let v: f64 = fields.next()?.trim().parse().ok()?;
        v.is_finite().then_some(v)
    };
    Some([number()?, number()?, 0.0])
}

/// Both sets of positions and the radius from one `.npz` archive in Patch-NetVLAD's layout:
/// `utmDb` (database), `utmQ` (queries), optionally `posDistThr` (metres).
#[derive(Debug, Clone)]
pub struct PositionsArchive {
    /// The database images' positions.
    pub database: Positions,
    /// The queries' positions.
    pub queries: Positions,
    /// `posDistThr`, when the archive has it.
    pub radius: Option<f64>,
    /// The archive.
    pub path: PathBuf,
}

/// An archive member: its shape, its values (row-major) and its label for messages.
type Member = (Vec<usize>, Vec<f64>, String);

/// Reads a [`PositionsArchive`].
pub fn read_positions_npz(path: &Path) -> Result<PositionsArchive> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
    let mut archive = zip::ZipArchive::new(std::io::BufReader::new(file)).map_err(|e| {
        Error::file(
            path,
            format!("expected a NumPy .npz archive with arrays utmDb and utmQ, found no zip archive ({e})"),
        )
    })?;
    // (member name, array name): np.savez stores array `utmDb` as `utmDb.npy`
    let members: Vec<(String, String)> = archive
        .file_names()
        .map(|n| {
            (
                n.to_string(),
                n.strip_suffix(".npy").unwrap_or(n).to_string(),
            )
        })
        .collect();
    let names: Vec<&str> = members.iter().map(|m| m.1.as_str()).collect();
    let mut array = |key: &str| -> Result<Option<Member>> {
        let Some((member, _)) = members.iter().find(|m| m.1 == key) else {
            return Ok(None);
        };
        let mut entry = archive
            .by_name(member)
            .map_err(|e| Error::file(path, format!("cannot open {key}: {e}")))?;
        let label = format!("{}[{key}]", path.display());
        let (shape, values) = read_array_f64(&mut entry, &label)?;
        Ok(Some((shape, values, label)))
    };
    let (db, q) = (array("utmDb")?, array("utmQ")?);
    let radius = array("posDistThr")?;
    let (Some(db), Some(q)) = (db, q) else {
        return Err(Error::file(
            path,
            format!("expected arrays utmDb and utmQ (Patch-NetVLAD's layout), found {names:?}"),
        ));
    };
    let radius = match radius {
        Some((_, v, label)) if v.len() == 1 => {
            if !(v[0].is_finite() && v[0] > 0.0) {
                return Err(Error::format(
                    label,
                    format!("expected a positive radius, found {}", v[0]),
                ));
            }
            Some(v[0])
        }
        Some((shape, _, label)) => {
            return Err(Error::format(
                label,
                format!("expected one number (the radius in metres), found shape {shape:?}"),
            ));
        }
        None => None,
    };
    let set = |(shape, values, label): Member| from_array(&shape, &values, &label);
    Ok(PositionsArchive {
        database: set(db)?,
        queries: set(q)?,
        radius,
        path: path.to_path_buf(),
    })
}

/// An array of shape `2 x N` or `3 x N` (N > 3: positions as columns, as MATLAB stores
/// them and some `.npz` files keep them) as `N x 2` or `N x 3`; any other shape as it is.
fn transposed_if_columns(shape: &[usize], values: &[f64]) -> (Vec<usize>, Vec<f64>) {
    match *shape {
        [c, n] if (2..=3).contains(&c) && n > 3 => {
            let t = (0..n * c).map(|e| values[(e % c) * n + e / c]).collect();
            (vec![n, c], t)
        }
        _ => (shape.to_vec(), values.to_vec()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    }

    #[test]
    fn image_paths_give_the_first_two_at_fields() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "database_images_paths.txt",
            b"@0543256.96@4178906.85@10@S@037.75730@-122.50953@@@@@201311@@.jpg\nsub/dir/@1e2@-3@x.jpg\n\n",
        );
        let pos = read_positions(&p).unwrap();
        assert_eq!(
            pos.points,
            vec![[543256.96, 4178906.85, 0.0], [100.0, -3.0, 0.0]]
        );
        assert_eq!(pos.dims, 2);
        let bad = write(dir.path(), "bad.txt", b"a/@1@2@.jpg\nb/no_position.jpg\n");
        let e = read_positions(&bad).unwrap_err().to_string();
        assert!(
            e.contains("bad.txt:2:") && e.contains("no_position.jpg"),
            "{e}"
        );
        let nan = write(dir.path(), "nan.txt", b"a/@1@nan@.jpg\n");
        assert!(
            read_positions(&nan)
                .unwrap_err()
                .to_string()
                .contains("nan.txt:1:")
        );
    }

    #[test]
    fn text_tables_with_a_header_and_integers() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "p.csv",
            b"east,north\n# a comment\n1,2\n3.5, 4\n",
        );
        let pos = read_positions(&p).unwrap();
        assert_eq!(pos.points, vec![[1.0, 2.0, 0.0], [3.5, 4.0, 0.0]]);
        let ragged = write(dir.path(), "r.txt", b"1 2\n3 4 5\n");
        let e = read_positions(&ragged).unwrap_err().to_string();
        assert!(e.contains("r.txt:2:"), "{e}");
        let inf = write(dir.path(), "i.txt", b"1 2\n3 inf\n");
        assert!(
            read_positions(&inf)
                .unwrap_err()
                .to_string()
                .contains("i.txt:2:")
        );
    }

    #[test]
    fn arrays_in_rows_or_columns() {
        let pos = from_array(&[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], "x").unwrap();
        assert_eq!(pos.points, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        assert_eq!(from_array(&[2, 4], &[0.0; 8], "x").unwrap().len(), 4);
        assert!(from_array(&[4, 4], &[0.0; 16], "x").is_err());
        let (shape, t) = transposed_if_columns(&[2, 4], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
        assert_eq!(shape, vec![4, 2]);
        assert_eq!(t, vec![1.0, 5.0, 2.0, 6.0, 3.0, 7.0, 4.0, 8.0]);
        let e = from_array(&[2, 2], &[1.0, f64::NAN, 0.0, 0.0], "y.npy").unwrap_err();
        assert!(e.to_string().contains("y.npy: row 0"), "{e}");
    }

    #[test]
    fn archives_by_member_name_even_with_a_doubled_suffix() {
        use crate::input::npy::{npy_bytes, npz_bytes};
        let dir = tempfile::tempdir().unwrap();
        let two = |v: [f64; 4]| {
            npy_bytes(
                "<f8",
                false,
                "(2, 2)",
                &v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>(),
            )
        };
        // np.savez(path, **{"utmDb.npy": a}) stores "utmDb.npy.npy": not utmDb, no panic
        let odd = npz_bytes(&[("utmDb.npy", two([0.0; 4])), ("utmQ", two([0.0; 4]))]).unwrap();
        let p = write(dir.path(), "odd.npz", &odd);
        let e = read_positions_npz(&p).unwrap_err().to_string();
        assert!(
            e.contains("expected arrays utmDb and utmQ") && e.contains("utmDb.npy"),
            "{e}"
        );
        let good = npz_bytes(&[
            ("utmQ", two([1.0, 2.0, 3.0, 4.0])),
            ("utmDb", two([5.0, 6.0, 7.0, 8.0])),
        ])
        .unwrap();
        let a = read_positions_npz(&write(dir.path(), "good.npz", &good)).unwrap();
        assert_eq!(a.database.points[1], [7.0, 8.0, 0.0]);
        assert_eq!(a.queries.points[0], [1.0, 2.0, 0.0]);
        assert_eq!(a.radius, None);
    }

    #[test]
    fn comments_in_image_path_lists_are_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "l.txt", b"# database of run 3\n@1@2@.jpg\n");
        assert_eq!(read_positions(&p).unwrap().points, vec![[1.0, 2.0, 0.0]]);
    }
}
