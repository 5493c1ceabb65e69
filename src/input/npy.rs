//! NumPy `.npy` arrays: the header is parsed by `ndarray-npy`, the data decoded here into
//! the element types submerge uses (float16/32/64 matrices, numeric vectors), C or Fortran
//! order, either byte order.

use std::io::Read;

use half::f16;
use ndarray_npy::npy::header::Header;

use crate::descriptors::{DescriptorMatrix, Storage};
use crate::error::{Error, Result};

/// The element type of an array, from its NumPy type string (`'<f4'`, `'|u1'`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Dtype {
    kind: char,
    size: usize,
    big_endian: bool,
}

impl Dtype {
    fn parse(descr: &str) -> Option<Dtype> {
        let s = descr.trim_matches(|c| c == '\'' || c == '"');
        let mut chars = s.chars();
        let order = chars.next()?;
        let big_endian = match order {
            '<' | '|' | '=' => false,
            '>' => true,
            _ => return None,
        };
        let kind = chars.next()?;
        let size: usize = chars.as_str().parse().ok()?;
        Some(Dtype {
            kind,
            size,
            big_endian,
        })
    }
}

/// The parsed header of an array: shape, order and element type.
pub struct ArrayHeader {
    /// The array's shape.
    pub shape: Vec<usize>,
    /// True for Fortran (column-major) order.
    pub fortran: bool,
    /// The NumPy type string, e.g. `<f4`.
    pub descr: String,
    dtype: Option<Dtype>,
}

/// Reads and parses the header at the start of an `.npy` stream; `name` names the file (or
/// the archive member) in error messages.
pub fn read_header<R: Read>(reader: &mut R, name: &str) -> Result<ArrayHeader> {
    let header = Header::from_reader(reader).map_err(|e| {
        Error::Invalid(format!(
            "{name}: expected a NumPy .npy array, found something else ({e})"
        ))
    })?;
    let descr = header.type_descriptor.to_string();
    let descr = descr.trim_matches(|c| c == '\'' || c == '"').to_string();
    Ok(ArrayHeader {
        shape: header.shape.clone(),
        fortran: header.layout.is_fortran(),
        dtype: Dtype::parse(&descr),
        descr,
    })
}

fn read_exact_data<R: Read>(reader: &mut R, name: &str, bytes: usize) -> Result<Vec<u8>> {
    let mut data = Vec::new();
    data.try_reserve_exact(bytes).map_err(|_| {
        Error::Invalid(format!(
            "{name}: cannot allocate {bytes} bytes for the array data"
        ))
    })?;
    reader
        .take(bytes as u64)
        .read_to_end(&mut data)
        .map_err(|e| Error::Invalid(format!("{name}: cannot read the array data: {e}")))?;
    if data.len() < bytes {
        return Err(Error::Invalid(format!(
            "{name}: truncated: the header promises {bytes} bytes of data, the file holds {}",
            data.len()
        )));
    }
    let mut extra = [0u8; 1];
    if reader.read(&mut extra).unwrap_or(0) > 0 {
        return Err(Error::Invalid(format!(
            "{name}: the file holds more data than its header describes"
        )));
    }
    Ok(data)
}

fn decode<T, const N: usize>(data: &[u8], big_endian: bool, f: impl Fn([u8; N]) -> T) -> Vec<T> {
    data.chunks_exact(N)
        .map(|c| {
            let mut b: [u8; N] = c.try_into().expect("chunk of N bytes");
            if big_endian {
                b.reverse();
            }
            f(b)
        })
        .collect()
}

/// Reorders column-major data of a `rows x cols` matrix into row-major order.
fn to_row_major<T: Copy>(data: Vec<T>, rows: usize, cols: usize) -> Vec<T> {
    if rows <= 1 || cols <= 1 {
        return data;
    }
    let mut out = Vec::with_capacity(data.len());
    for r in 0..rows {
        for c in 0..cols {
            out.push(data[c * rows + r]);
        }
    }
    out
}

/// Reads a 2-D floating-point array (float16, float32 or float64) as a descriptor matrix.
/// A 1-D array is one descriptor per element (dimension 1).
pub fn read_matrix<R: Read>(reader: &mut R, name: &str) -> Result<DescriptorMatrix> {
    let header = read_header(reader, name)?;
    let (rows, cols) = match header.shape.as_slice() {
        [r, c] => (*r, *c),
        [r] => (*r, 1),
        s => {
            return Err(Error::Invalid(format!(
                "{name}: expected a 2-D array (frames x dimensions), found shape {s:?}"
            )));
        }
    };
    let dtype = header.dtype.filter(|d| d.kind == 'f').ok_or_else(|| {
        Error::Invalid(format!(
            "{name}: expected float16, float32 or float64 descriptors, found dtype {}",
            header.descr
        ))
    })?;
    let count = rows
        .checked_mul(cols)
        .ok_or_else(|| Error::Invalid(format!("{name}: shape {rows} x {cols} is too large")))?;
    let bytes = count.saturating_mul(dtype.size);
    let storage = match dtype.size {
        2 => {
            let data = read_exact_data(reader, name, bytes)?;
            let v = decode::<_, 2>(&data, dtype.big_endian, f16::from_le_bytes);
            Storage::F16(if header.fortran {
                to_row_major(v, rows, cols)
            } else {
                v
            })
        }
        4 => {
            let data = read_exact_data(reader, name, bytes)?;
            let v = decode::<_, 4>(&data, dtype.big_endian, f32::from_le_bytes);
            Storage::F32(if header.fortran {
                to_row_major(v, rows, cols)
            } else {
                v
            })
        }
        8 => {
            let data = read_exact_data(reader, name, bytes)?;
            let v = decode::<_, 8>(&data, dtype.big_endian, f64::from_le_bytes);
            Storage::F64(if header.fortran {
                to_row_major(v, rows, cols)
            } else {
                v
            })
        }
        _ => {
            return Err(Error::Invalid(format!(
                "{name}: expected float16, float32 or float64 descriptors, found dtype {}",
                header.descr
            )));
        }
    };
    DescriptorMatrix::new(rows, cols, storage)
}

/// Reads a 1-D numeric array (any float or integer type) as `f64` values; integers above
/// 2^53 lose their last digits, as they would in NumPy.
pub fn read_vector_f64<R: Read>(reader: &mut R, name: &str) -> Result<Vec<f64>> {
    let header = read_header(reader, name)?;
    let n = match header.shape.as_slice() {
        [n] => *n,
        [n, 1] | [1, n] => *n,
        s => {
            return Err(Error::Invalid(format!(
                "{name}: expected a 1-D array, found shape {s:?}"
            )));
        }
    };
    let unsupported = || {
        Error::Invalid(format!(
            "{name}: expected a numeric array, found dtype {}",
            header.descr
        ))
    };
    let dtype = header.dtype.ok_or_else(unsupported)?;
    let data = read_exact_data(reader, name, n.saturating_mul(dtype.size))?;
    let be = dtype.big_endian;
    let values = match (dtype.kind, dtype.size) {
        ('f', 2) => decode::<_, 2>(&data, be, |b| f16::from_le_bytes(b).to_f64()),
        ('f', 4) => decode::<_, 4>(&data, be, |b| f64::from(f32::from_le_bytes(b))),
        ('f', 8) => decode::<_, 8>(&data, be, f64::from_le_bytes),
        ('i', 1) => decode::<_, 1>(&data, be, |b| f64::from(i8::from_le_bytes(b))),
        ('i', 2) => decode::<_, 2>(&data, be, |b| f64::from(i16::from_le_bytes(b))),
        ('i', 4) => decode::<_, 4>(&data, be, |b| f64::from(i32::from_le_bytes(b))),
        ('i', 8) => decode::<_, 8>(&data, be, |b| i64::from_le_bytes(b) as f64),
        ('u', 1) => decode::<_, 1>(&data, be, |b| f64::from(b[0])),
        ('u', 2) => decode::<_, 2>(&data, be, |b| f64::from(u16::from_le_bytes(b))),
        ('u', 4) => decode::<_, 4>(&data, be, |b| f64::from(u32::from_le_bytes(b))),
        ('u', 8) => decode::<_, 8>(&data, be, |b| u64::from_le_bytes(b) as f64),
        _ => return Err(unsupported()),
    };
    Ok(values)
}

/// The bytes of an `.npy` file (format 1.0): `descr` is the NumPy type string (`<f4`),
/// `shape` a Python tuple (`(2, 3)`), `data` the raw elements in the stated order.
pub fn npy_bytes(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    let dict = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    let mut header = dict.into_bytes();
    let pad = (64 - (10 + header.len() + 1) % 64) % 64;
    header.extend(std::iter::repeat_n(b' ', pad));
    header.push(b'\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header);
    out.extend(data);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fortran_order_is_transposed() {
        // 2 x 3 matrix [[1,2,3],[4,5,6]] stored column-major: 1 4 2 5 3 6
        let data: Vec<u8> = [1.0f32, 4.0, 2.0, 5.0, 3.0, 6.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let bytes = npy_bytes("<f4", true, "(2, 3)", &data);
        let m = read_matrix(&mut bytes.as_slice(), "x.npy").unwrap();
        assert_eq!(m.row_f64(0), vec![1.0, 2.0, 3.0]);
        assert_eq!(m.row_f64(1), vec![4.0, 5.0, 6.0]);
    }

    #[test]
    fn big_endian_float64_and_half() {
        let data: Vec<u8> = [1.5f64, -2.0]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let bytes = npy_bytes(">f8", false, "(1, 2)", &data);
        let m = read_matrix(&mut bytes.as_slice(), "x.npy").unwrap();
        assert_eq!(m.row_f64(0), vec![1.5, -2.0]);
        let data: Vec<u8> = [f16::from_f32(0.5), f16::from_f32(3.0)]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let bytes = npy_bytes("<f2", false, "(2, 1)", &data);
        let m = read_matrix(&mut bytes.as_slice(), "x.npy").unwrap();
        assert_eq!(m.dtype_name(), "float16");
        assert_eq!(m.row_f64(1), vec![3.0]);
    }

    #[test]
    fn truncated_and_wrong_dtype_are_errors() {
        let data = [0u8; 10];
        let bytes = npy_bytes("<f4", false, "(2, 3)", &data);
        let e = read_matrix(&mut bytes.as_slice(), "x.npy").unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
        let bytes = npy_bytes("<i4", false, "(2, 3)", &[0u8; 24]);
        let e = read_matrix(&mut bytes.as_slice(), "x.npy").unwrap_err();
        assert!(e.to_string().contains("found dtype <i4"), "{e}");
        let e = read_matrix(&mut b"hello world".as_slice(), "x.npy").unwrap_err();
        assert!(e.to_string().contains("expected a NumPy .npy array"), "{e}");
    }

    #[test]
    fn integer_vectors() {
        let data: Vec<u8> = [1_403_636_579_763_555_584i64, 5]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let bytes = npy_bytes("<i8", false, "(2,)", &data);
        let v = read_vector_f64(&mut bytes.as_slice(), "t.npy").unwrap();
        assert_eq!(v, vec![1_403_636_579_763_555_584i64 as f64, 5.0]);
    }
}
