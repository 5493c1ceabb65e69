//! Ground truth of frame-level VPR: the VPR-Bench CSV (`query,matching_references`, the
//! references space-separated) or a boolean (or 0/1) `.npy` matrix.

use std::path::Path;

use ndarray::Array2;

use super::Layout;
use crate::error::{Error, Result};
use crate::input::npy::read_matrix;
use crate::input::text::read_text;

/// Reads a ground truth as `gt[db, query]` for a matrix of `n_db` x `n_query`.
pub fn read_vpr_ground_truth(
    path: &Path,
    layout: Layout,
    n_db: usize,
    n_query: usize,
) -> Result<Array2<bool>> {
    let is_npy = std::fs::read(path)
        .map_err(|e| Error::io(path, "read", e))?
        .starts_with(b"\x93NUMPY");
    if is_npy {
        return read_npy_gt(path, layout, n_db, n_query);
    }
    let text = read_text(path)?;
    let mut gt = Array2::from_elem((n_db, n_query), false);
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') || (i == 0 && line.starts_with("query")) {
            continue;
        }
        let (q, refs) = line.split_once(',').ok_or_else(|| {
            Error::line(path, i + 1, "expected query,matching_references (a comma)")
        })?;
        let q: usize = q.trim().parse().map_err(|_| {
            Error::line(path, i + 1, format!("expected a query index, found {q:?}"))
        })?;
        if q >= n_query {
            return Err(Error::line(
                path,
                i + 1,
                format!("query {q} is out of range: the matrix has {n_query} queries"),
            ));
        }
        for r in refs.split_whitespace() {
            let r: usize = r.parse().map_err(|_| {
                Error::line(
                    path,
                    i + 1,
                    format!("expected a reference index, found {r:?}"),
                )
            })?;
            if r >= n_db {
                return Err(Error::line(
                    path,
                    i + 1,
                    format!("reference {r} is out of range: the matrix has {n_db} database images"),
                ));
            }
            gt[[r, q]] = true;
        }
    }
    Ok(gt)
}

fn read_npy_gt(path: &Path, layout: Layout, n_db: usize, n_query: usize) -> Result<Array2<bool>> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
    let mut reader = std::io::BufReader::new(file);
    let name = path.display().to_string();
    let m = match read_matrix(&mut reader, &name) {
        Ok(m) => m,
        Err(_) => read_bool_npy(path)?,
    };
    let (rows, cols) = (m.rows(), m.dim());
    let expected = match layout {
        Layout::QueryByDb => (n_query, n_db),
        Layout::DbByQuery => (n_db, n_query),
    };
    if (rows, cols) != expected {
        return Err(Error::file(
            path,
            format!(
                "expected a {} x {} ground truth (the similarity matrix's layout), found {rows} x {cols}",
                expected.0, expected.1
            ),
        ));
    }
    let mut gt = Array2::from_elem((n_db, n_query), false);
    for r in 0..rows {
        let row = m.row_f64(r);
        for (c, v) in row.iter().enumerate() {
            let (d, q) = match layout {
                Layout::QueryByDb => (c, r),
                Layout::DbByQuery => (r, c),
            };
            gt[[d, q]] = *v != 0.0;
        }
    }
    Ok(gt)
}

/// A boolean or integer `.npy` matrix as 0/1 floats (through `ndarray-npy`).
fn read_bool_npy(path: &Path) -> Result<crate::descriptors::DenseMatrix> {
    use ndarray_npy::ReadNpyExt;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
    let rows: Vec<Vec<f64>> = if let Ok(a) = Array2::<bool>::read_npy(&file) {
        a.rows()
            .into_iter()
            .map(|r| r.iter().map(|&b| f64::from(u8::from(b))).collect())
            .collect()
    } else {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
        let a = Array2::<i64>::read_npy(file)
            .or_else(|_| {
                let f = std::fs::File::open(path)?;
                Array2::<u8>::read_npy(f)
                    .map(|a| a.mapv(i64::from))
                    .map_err(std::io::Error::other)
            })
            .map_err(|e| {
                Error::file(
                    path,
                    format!("expected a 2-D boolean, integer or float ground-truth matrix ({e})"),
                )
            })?;
        a.rows()
            .into_iter()
            .map(|r| r.iter().map(|&x| x as f64).collect())
            .collect()
    };
    crate::descriptors::DenseMatrix::from_rows_f64(&rows)
}
