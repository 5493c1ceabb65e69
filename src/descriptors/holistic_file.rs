//! Writing holistic descriptors (one vector per image) as the files submerge and NumPy
//! read: a float32 `.npy` matrix, or an `.npz` with `descriptors` and `timestamps`.

use std::path::Path;

use crate::error::{Error, Result};
use crate::input::npy::{npy_bytes, npz_bytes, timestamps_npy};
use crate::timestamp::Nanos;

/// The bytes of a holistic descriptor file: for an `.npy` path the float32 matrix, for an
/// `.npz` path `descriptors` plus `timestamps` when given (see [`timestamps_npy`]).
pub fn holistic_file_bytes(
    path: &Path,
    rows: &[Vec<f32>],
    dims: usize,
    timestamps: Option<&[Nanos]>,
) -> Result<Vec<u8>> {
    let data: Vec<u8> = rows
        .iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let matrix = npy_bytes("<f4", false, &format!("({}, {dims})", rows.len()), &data);
    if path.extension().is_some_and(|e| e == "npy") {
        return Ok(matrix);
    }
    let mut members = vec![("descriptors", matrix)];
    if let Some(t) = timestamps {
        members.push(("timestamps", timestamps_npy(t)));
    }
    npz_bytes(&members).map_err(|e| Error::file(path, format!("cannot write the archive: {e}")))
}
