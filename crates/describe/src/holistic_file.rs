//! Writing holistic descriptors (one vector per image) as the files submerge and NumPy
//! read: a float32 `.npy` matrix, or an `.npz` with `descriptors` and `timestamps`. The
//! file is streamed from the matrix (atomically, through a temporary file), so writing it
//! needs no second copy of the descriptors in memory.

use std::io::Write;
use std::path::Path;

use submerge_core::atomic::write_atomic_with;
use submerge_core::error::Result;
use submerge_core::input::npy::{npy_bytes, timestamps_npy};
use submerge_core::input::npz::NpzWriter;
use submerge_core::timestamp::Nanos;

/// Writes the holistic descriptors `data` (float32, row-major, `dims` values per image) to
/// `path`: for an `.npy` path the matrix, for an `.npz` path `descriptors` plus
/// `timestamps` when given (see [`timestamps_npy`]).
pub fn write_holistic_file(
    path: &Path,
    data: &[f32],
    dims: usize,
    timestamps: Option<&[Nanos]>,
) -> Result<()> {
    let npy = path.extension().is_some_and(|e| e == "npy");
    write_atomic_with(path, |w| {
        if npy {
            write_matrix(w, data, dims)
        } else {
            write_npz(w, data, dims, timestamps)
        }
    })
}

/// The `.npy` of the float32 matrix, header then rows.
fn write_matrix(w: &mut dyn Write, data: &[f32], dims: usize) -> std::io::Result<()> {
    let rows = data.len().checked_div(dims).unwrap_or(0);
    // The header alone: the bytes `npy_bytes` writes before the data.
    w.write_all(&npy_bytes("<f4", false, &format!("({rows}, {dims})"), &[]))?;
    write_rows(w, data, dims)
}

/// The rows of the float32 matrix, little-endian.
fn write_rows(w: &mut dyn Write, data: &[f32], dims: usize) -> std::io::Result<()> {
    let mut bytes = Vec::with_capacity(dims.max(1) * 4);
    for row in data.chunks(dims.max(1)) {
        bytes.clear();
        bytes.extend(row.iter().flat_map(|v| v.to_le_bytes()));
        w.write_all(&bytes)?;
    }
    Ok(())
}

/// The `.npz` (a zip archive of stored `.npy` members), streamed.
fn write_npz(
    w: &mut dyn Write,
    data: &[f32],
    dims: usize,
    timestamps: Option<&[Nanos]>,
) -> std::io::Result<()> {
    let mut npz = NpzWriter::new(w, data.len() * 4 >= u32::MAX as usize);
    let rows = data.len().checked_div(dims).unwrap_or(0);
    let header = npy_bytes("<f4", false, &format!("({rows}, {dims})"), &[]);
    npz.member("descriptors", &header, |w| write_rows(w, data, dims))?;
    if let Some(t) = timestamps {
        npz.whole("timestamps", &timestamps_npy(t))?;
    }
    npz.finish()?;
    Ok(())
}
