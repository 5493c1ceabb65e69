//! NumPy `.npy` arrays: the header is parsed by `ndarray-npy`, the data decoded here into
//! the element types submerge uses (float16/32/64 matrices, numeric vectors), C or Fortran
//! order, either byte order.

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;
use std::sync::Arc;

use half::f16;
use ndarray_npy::npy::header::Header;

use crate::descriptors::{ByteSource, DenseMatrix, Elements, Storage};
use crate::error::{Error, Result};
use crate::timestamp::{NANOSECOND_THRESHOLD_POW10, Nanos, TimeUnit};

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
        Error::format(
            name,
            format!("expected a NumPy .npy array, found something else ({e})"),
        )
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

/// Reads `count` elements of `N` bytes each and decodes them with `f`, in chunks, so the
/// raw bytes are never held next to the decoded values. Fails on a short stream and on
/// data past the end of the array.
fn read_elements<R: Read, T, const N: usize>(
    reader: &mut R,
    name: &str,
    count: usize,
    big_endian: bool,
    f: impl Fn([u8; N]) -> T,
) -> Result<Vec<T>> {
    let bytes = count.saturating_mul(N);
    let mut out = Vec::new();
    out.try_reserve_exact(count).map_err(|_| {
        Error::format(
            name,
            format!("cannot allocate {bytes} bytes for the array data"),
        )
    })?;
    let mut chunk = vec![0u8; (1 << 20) / N * N];
    let mut read = 0usize;
    while read < bytes {
        let want = chunk.len().min(bytes - read);
        let mut got = 0;
        while got < want {
            match reader.read(&mut chunk[got..want]) {
                Ok(0) => {
                    return Err(Error::format(
                        name,
                        format!(
                            "truncated: the header promises {bytes} bytes of data, the file holds {}",
                            read + got
                        ),
                    ));
                }
                Ok(k) => got += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    return Err(Error::format(
                        name,
                        format!("cannot read the array data: {e}"),
                    ));
                }
            }
        }
        out.extend(chunk[..want].chunks_exact(N).map(|c| {
            let mut b: [u8; N] = c.try_into().expect("chunk of N bytes");
            if big_endian {
                b.reverse();
            }
            f(b)
        }));
        read += want;
    }
    let mut extra = [0u8; 1];
    if reader.read(&mut extra).unwrap_or(0) > 0 {
        return Err(Error::format(
            name,
            "the file holds more data than its header describes",
        ));
    }
    Ok(out)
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

/// The shape and element type of a descriptor matrix from its header.
fn matrix_layout(header: &ArrayHeader, name: &str) -> Result<(usize, usize, Dtype)> {
    let (rows, cols) = match header.shape.as_slice() {
        [r, c] => (*r, *c),
        [r] => (*r, 1),
        s => {
            return Err(Error::format(
                name,
                format!("expected a 2-D array (frames x dimensions), found shape {s:?}"),
            ));
        }
    };
    let dtype = header
        .dtype
        .filter(|d| d.kind == 'f' && matches!(d.size, 2 | 4 | 8))
        .ok_or_else(|| {
            Error::format(
                name,
                format!(
                    "expected float16, float32 or float64 descriptors, found dtype {}",
                    header.descr
                ),
            )
        })?;
    rows.checked_mul(cols)
        .and_then(|c| c.checked_mul(dtype.size))
        .ok_or_else(|| Error::format(name, format!("shape {rows} x {cols} is too large")))?;
    Ok((rows, cols, dtype))
}

/// Reads a 2-D floating-point array (float16, float32 or float64) as a descriptor matrix.
/// A 1-D array is one descriptor per element (dimension 1).
pub fn read_matrix<R: Read>(reader: &mut R, name: &str) -> Result<DenseMatrix> {
    let header = read_header(reader, name)?;
    let (rows, cols, dtype) = matrix_layout(&header, name)?;
    let count = rows * cols;
    let be = dtype.big_endian;
    let fortran = header.fortran;
    fn order<T: Copy>(v: Vec<T>, fortran: bool, rows: usize, cols: usize) -> Vec<T> {
        if fortran {
            to_row_major(v, rows, cols)
        } else {
            v
        }
    }
    let r = reader;
    let storage = match dtype.size {
        2 => {
            let v = read_elements(r, name, count, be, f16::from_le_bytes)?;
            Storage::F16(order(v, fortran, rows, cols).into())
        }
        4 => {
            let v = read_elements(r, name, count, be, f32::from_le_bytes)?;
            Storage::F32(order(v, fortran, rows, cols).into())
        }
        _ => {
            let v = read_elements(r, name, count, be, f64::from_le_bytes)?;
            Storage::F64(order(v, fortran, rows, cols).into())
        }
    };
    DenseMatrix::new(rows, cols, storage)
}

/// Opens an `.npy` descriptor matrix, memory-mapped when its data can be used in place
/// (little-endian, row-major) and read into memory otherwise.
pub fn open_matrix(path: &Path) -> Result<DenseMatrix> {
    let len = std::fs::metadata(path)
        .map_err(|e| Error::io(path, "read", e))?
        .len();
    open_matrix_at(path, 0, len, &path.display().to_string())
}

/// Where the rows of an `.npy` matrix lie in its file, when they are stored in place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowLayout {
    /// The offset of the first row (the header's length).
    pub data_start: u64,
    /// The bytes of one row.
    pub row_bytes: u64,
    /// The number of rows.
    pub rows: usize,
}

impl RowLayout {
    /// The byte ranges that reading `rows` reads: the header and those rows.
    pub fn reads(&self, rows: std::ops::Range<usize>) -> Vec<std::ops::Range<u64>> {
        let at = |r: usize| self.data_start + r as u64 * self.row_bytes;
        vec![0..self.data_start, at(rows.start)..at(rows.end)]
    }
}

/// The [`RowLayout`] of the `.npy` matrix at `path`, when [`open_matrix`] maps its rows in
/// place (little-endian, row-major, of the size its header gives); `None` for any other
/// file, which a reader reads whole.
pub fn row_layout(path: &Path) -> Option<RowLayout> {
    let file = File::open(path).ok()?;
    let size = file.metadata().ok()?.len();
    let mut reader = BufReader::new(file);
    let name = path.display().to_string();
    let header = read_header(&mut reader, &name).ok()?;
    let (rows, cols, dtype) = matrix_layout(&header, &name).ok()?;
    let data_start = reader.stream_position().ok()?;
    let row_bytes = (cols as u64).checked_mul(dtype.size as u64)?;
    let in_place = !header.fortran || rows <= 1 || cols <= 1;
    let whole = data_start.checked_add(row_bytes.checked_mul(rows as u64)?)? == size;
    (in_place && !dtype.big_endian && whole).then_some(RowLayout {
        data_start,
        row_bytes,
        rows,
    })
}

/// Opens the `.npy` array stored in the `len` bytes at `start` of the file at `path` (a
/// whole `.npy` file, or an uncompressed member of an `.npz` archive) as [`open_matrix`]
/// does; `name` names it in error messages.
pub fn open_matrix_at(path: &Path, start: u64, len: u64, name: &str) -> Result<DenseMatrix> {
    open_matrix_in(path, start, len, name).map_err(|e| e.in_file(path))
}

/// [`open_matrix_at`], its errors named by `name`.
fn open_matrix_in(path: &Path, start: u64, len: u64, name: &str) -> Result<DenseMatrix> {
    let file = File::open(path).map_err(|e| Error::io(path, "read", e))?;
    let mut reader = BufReader::new(file);
    reader
        .seek(SeekFrom::Start(start))
        .map_err(|e| Error::io(path, "read", e))?;
    let header = read_header(&mut (&mut reader).take(len), name)?;
    let (rows, cols, dtype) = matrix_layout(&header, name)?;
    let offset = reader
        .stream_position()
        .map_err(|e| Error::io(path, "read", e))?;
    let bytes = (rows * cols * dtype.size) as u64;
    let available = (start + len).saturating_sub(offset);
    if available < bytes {
        return Err(Error::format(
            name,
            format!(
                "truncated: the header promises {bytes} bytes of data, the file holds {available}"
            ),
        ));
    }
    if available > bytes {
        return Err(Error::format(
            name,
            "the file holds more data than its header describes",
        ));
    }
    let row_major = !header.fortran || rows <= 1 || cols <= 1;
    if row_major && !dtype.big_endian && bytes > 0 {
        // SAFETY: the map is read-only; like every program that maps its input, we rely on
        // the file not being truncated while the run reads it.
        let map = unsafe { memmap2::Mmap::map(reader.get_ref()) }
            .map(|m| Arc::new(m) as Arc<dyn ByteSource>)
            .map_err(|e| Error::io(path, "map", e))?;
        let (offset, count) = (offset as usize, rows * cols);
        let storage = match dtype.size {
            2 => Elements::mapped(map, offset, count).map(Storage::F16),
            4 => Elements::mapped(map, offset, count).map(Storage::F32),
            _ => Elements::mapped(map, offset, count).map(Storage::F64),
        };
        if let Some(storage) = storage {
            return DenseMatrix::new(rows, cols, storage);
        }
    }
    reader
        .seek(SeekFrom::Start(start))
        .map_err(|e| Error::io(path, "read", e))?;
    read_matrix(&mut (&mut reader).take(len), name)
}

/// Reads a 1-D numeric array (any float or integer type) as `f64` values; integers above
/// 2^53 lose their last digits, as they would in NumPy.
pub fn read_vector_f64<R: Read>(reader: &mut R, name: &str) -> Result<Vec<f64>> {
    let (shape, values) = read_array_f64(reader, name)?;
    match shape.as_slice() {
        [_] | [_, 1] | [1, _] => Ok(values),
        s => Err(Error::format(
            name,
            format!("expected a 1-D array, found shape {s:?}"),
        )),
    }
}

/// Reads a numeric array of any shape (any float or integer type, C or Fortran order) as
/// its shape and its `f64` values in row-major (C) order.
pub fn read_array_f64<R: Read>(reader: &mut R, name: &str) -> Result<(Vec<usize>, Vec<f64>)> {
    let header = read_header(reader, name)?;
    read_array_after_header(reader, name, &header)
}

/// The values of an array whose header has been read.
fn read_array_after_header<R: Read>(
    reader: &mut R,
    name: &str,
    header: &ArrayHeader,
) -> Result<(Vec<usize>, Vec<f64>)> {
    let n = header
        .shape
        .iter()
        .try_fold(1usize, |a, &b| a.checked_mul(b))
        .ok_or_else(|| Error::format(name, format!("shape {:?} is too large", header.shape)))?;
    let unsupported = || {
        Error::format(
            name,
            format!("expected a numeric array, found dtype {}", header.descr),
        )
    };
    let dtype = header.dtype.ok_or_else(unsupported)?;
    let be = dtype.big_endian;
    let r = reader;
    let values = match (dtype.kind, dtype.size) {
        ('f', 2) => read_elements(r, name, n, be, |b| f16::from_le_bytes(b).to_f64())?,
        ('f', 4) => read_elements(r, name, n, be, |b| f64::from(f32::from_le_bytes(b)))?,
        ('f', 8) => read_elements(r, name, n, be, f64::from_le_bytes)?,
        ('i', 1) => read_elements(r, name, n, be, |b| f64::from(i8::from_le_bytes(b)))?,
        ('i', 2) => read_elements(r, name, n, be, |b| f64::from(i16::from_le_bytes(b)))?,
        ('i', 4) => read_elements(r, name, n, be, |b| f64::from(i32::from_le_bytes(b)))?,
        ('i', 8) => read_elements(r, name, n, be, |b| i64::from_le_bytes(b) as f64)?,
        ('u', 1) => read_elements(r, name, n, be, |b: [u8; 1]| f64::from(b[0]))?,
        ('u', 2) => read_elements(r, name, n, be, |b| f64::from(u16::from_le_bytes(b)))?,
        ('u', 4) => read_elements(r, name, n, be, |b| f64::from(u32::from_le_bytes(b)))?,
        ('u', 8) => read_elements(r, name, n, be, |b| u64::from_le_bytes(b) as f64)?,
        ('b', 1) => read_elements(r, name, n, be, |b: [u8; 1]| f64::from(b[0] != 0))?,
        _ => return Err(unsupported()),
    };
    let values = if header.fortran && header.shape.len() > 1 {
        fortran_to_c(&values, &header.shape)
    } else {
        values
    };
    Ok((header.shape.clone(), values))
}

/// Reads a 1-D array of timestamps (any integer or float type; seconds, or nanoseconds when
/// any value exceeds 1e10) exactly: integers as integers, floats by their exact value,
/// each rounded to the nearest nanosecond.
pub fn read_timestamps<R: Read>(reader: &mut R, name: &str) -> Result<Vec<Nanos>> {
    let header = read_header(reader, name)?;
    let (n, dtype) = match (header.shape.as_slice(), header.dtype) {
        ([n] | [n, 1] | [1, n], Some(d)) => (*n, d),
        (s, _) => {
            return Err(Error::format(
                name,
                format!(
                    "expected a 1-D numeric array of timestamps, found shape {s:?} of dtype {}",
                    header.descr
                ),
            ));
        }
    };
    let be = dtype.big_endian;
    let r = reader;
    let integers: Vec<i128> = match (dtype.kind, dtype.size) {
        ('i', 1) => read_elements(r, name, n, be, |b| i128::from(i8::from_le_bytes(b)))?,
        ('i', 2) => read_elements(r, name, n, be, |b| i128::from(i16::from_le_bytes(b)))?,
        ('i', 4) => read_elements(r, name, n, be, |b| i128::from(i32::from_le_bytes(b)))?,
        ('i', 8) => read_elements(r, name, n, be, |b| i128::from(i64::from_le_bytes(b)))?,
        ('u', 1) => read_elements(r, name, n, be, |b: [u8; 1]| i128::from(b[0]))?,
        ('u', 2) => read_elements(r, name, n, be, |b| i128::from(u16::from_le_bytes(b)))?,
        ('u', 4) => read_elements(r, name, n, be, |b| i128::from(u32::from_le_bytes(b)))?,
        ('u', 8) => read_elements(r, name, n, be, |b| i128::from(u64::from_le_bytes(b)))?,
        ('f', _) => {
            let mut header = header;
            header.shape = vec![n];
            let floats = read_array_after_header(r, name, &header)?.1;
            return floats_to_nanos(name, &floats, TimeUnit::detect_f64(&floats));
        }
        _ => {
            return Err(Error::format(
                name,
                format!("expected numeric timestamps, found dtype {}", header.descr),
            ));
        }
    };
    let threshold = 10i128.pow(NANOSECOND_THRESHOLD_POW10);
    let unit = if integers.iter().any(|v| v.abs() > threshold) {
        TimeUnit::Nanoseconds
    } else {
        TimeUnit::Seconds
    };
    let scale = 10i128.pow(unit.nanos_exponent());
    let times = integers
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            v.checked_mul(scale)
                .filter(|x| x.abs() <= i128::from(Nanos::LIMIT))
                .map(|x| Nanos(x as i64))
                .ok_or_else(|| out_of_range(name, i, &v.to_string(), unit))
        })
        .collect::<Result<_>>()?;
    Ok(times)
}

/// Float timestamps in `unit` as nanoseconds, checked finite and in range.
fn floats_to_nanos(name: &str, values: &[f64], unit: TimeUnit) -> Result<Vec<Nanos>> {
    if let Some(i) = values.iter().position(|t| !t.is_finite()) {
        return Err(Error::format(
            format!("{name}[{i}]"),
            format!("expected a finite timestamp, found {}", values[i]),
        ));
    }
    values
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            Nanos::from_f64(v, unit).ok_or_else(|| out_of_range(name, i, &v.to_string(), unit))
        })
        .collect()
}

fn out_of_range(name: &str, i: usize, value: &str, unit: TimeUnit) -> Error {
    Error::format(
        format!("{name}[{i}]"),
        format!(
            "timestamp {value} {} is out of range (timestamps are limited to 4e9 s from 0)",
            unit.symbol()
        ),
    )
}

/// The `.npy` bytes of timestamps that [`read_timestamps`] reads back exactly: int64
/// nanoseconds when any exceeds 1e10 ns (10 s), so that they read back as nanoseconds;
/// float64 seconds for a clock that stays within 10 s of 0, where a float is exact to far
/// below a nanosecond.
pub fn timestamps_npy(times: &[Nanos]) -> Vec<u8> {
    let threshold = 10i64.pow(NANOSECOND_THRESHOLD_POW10);
    if times.iter().any(|t| t.0.abs() > threshold) {
        npy_vector("<i8", times, |t: Nanos| t.0.to_le_bytes().to_vec())
    } else {
        npy_vector("<f8", times, |t: Nanos| t.seconds().to_le_bytes().to_vec())
    }
}

/// Reorders the elements of an array of this shape from Fortran to C order.
fn fortran_to_c(data: &[f64], shape: &[usize]) -> Vec<f64> {
    let mut out = vec![0.0; data.len()];
    let mut index = vec![0usize; shape.len()];
    for value in out.iter_mut() {
        // `index` runs in C order; its Fortran offset has the first axis fastest.
        let (mut offset, mut stride) = (0, 1);
        for (i, &s) in index.iter().zip(shape) {
            offset += i * stride;
            stride *= s;
        }
        *value = data[offset];
        for axis in (0..shape.len()).rev() {
            index[axis] += 1;
            if index[axis] < shape[axis] {
                break;
            }
            index[axis] = 0;
        }
    }
    out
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

pub use super::npz::npz_bytes;

/// The `.npy` bytes of a vector of little-endian numbers (`descr` such as `<f8`, `<i8`).
pub fn npy_vector<T: Copy>(descr: &str, values: &[T], to_le: impl Fn(T) -> Vec<u8>) -> Vec<u8> {
    let data: Vec<u8> = values.iter().flat_map(|&v| to_le(v)).collect();
    npy_bytes(descr, false, &format!("({},)", values.len()), &data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rows_of_a_matrix_in_place_are_located_in_its_file() {
        let dir = tempfile::tempdir().unwrap();
        let data: Vec<u8> = (0..12).flat_map(|v| (v as f32).to_le_bytes()).collect();
        let write = |name: &str, descr: &str, fortran: bool, data: &[u8]| {
            let path = dir.path().join(name);
            std::fs::write(&path, npy_bytes(descr, fortran, "(4, 3)", data)).unwrap();
            path
        };
        let c = write("c.npy", "<f4", false, &data);
        let layout = row_layout(&c).unwrap();
        let start = std::fs::read(&c).unwrap().len() as u64 - 48;
        assert_eq!(
            layout,
            RowLayout {
                data_start: start,
                row_bytes: 12,
                rows: 4
            }
        );
        assert_eq!(layout.reads(1..3), vec![0..start, start + 12..start + 36]);
        // rows that are not in place, a truncated file, something else: read whole
        assert_eq!(row_layout(&write("f.npy", "<f4", true, &data)), None);
        assert_eq!(row_layout(&write("b.npy", ">f4", false, &data)), None);
        assert_eq!(row_layout(&write("t.npy", "<f4", false, &data[..40])), None);
        assert_eq!(row_layout(&dir.path().join("missing.npy")), None);
    }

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
    fn errors_of_a_file_name_its_path_and_of_a_stream_its_label() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("short.npy");
        std::fs::write(&path, npy_bytes("<f4", false, "(2, 3)", &[0u8; 10])).unwrap();
        let e = open_matrix(&path).unwrap_err();
        assert!(
            matches!(&e, Error::File { path: p, message } if p == &path && message.contains("truncated")),
            "{e:?}"
        );
        let bytes = npy_bytes("<i4", false, "(2, 3)", &[0u8; 24]);
        let e = read_matrix(&mut bytes.as_slice(), "run.npz[x]").unwrap_err();
        assert!(
            matches!(&e, Error::Format { what, .. } if what == "run.npz[x]"),
            "{e:?}"
        );
        assert!(
            e.to_string().starts_with("run.npz[x]: expected float16"),
            "{e}"
        );
    }

    #[test]
    fn timestamps_round_trip_exactly() {
        let cases = [
            // TUM-style seconds at 1.3e9 s: int64 nanoseconds.
            vec![
                Nanos(1_305_031_102_175_304_000),
                Nanos(1_305_031_102_175_303_999),
            ],
            // A relative clock within 10 s: float64 seconds, still exact.
            vec![
                Nanos(0),
                Nanos(1_500_000_001),
                Nanos(9_999_999_999),
                Nanos(-3),
            ],
        ];
        for (k, times) in cases.iter().enumerate() {
            let bytes = timestamps_npy(times);
            let header = read_header(&mut &bytes[..], "t").unwrap();
            assert_eq!(header.descr, if k == 0 { "<i8" } else { "<f8" });
            assert_eq!(&read_timestamps(&mut &bytes[..], "t").unwrap(), times);
        }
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
