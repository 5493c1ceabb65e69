//! hloc's HDF5 feature files, read in pure Rust (the `hdf5-pure` crate: no libhdf5):
//! - global features (`global-feats-*.h5`): one group per image, named by the image's
//!   path (nested groups where the name has `/`), holding a dataset `global_descriptor`
//!   of D values; read as a descriptor file whose rows are the images in lexicographic
//!   order of their names, with the timestamps of the names when every file name is a
//!   number (ns when any exceeds 1e10, else s, as for image folders);
//! - local features (`feats-*.h5`): per image `keypoints` (K x 2), `descriptors` (d x K, as
//!   hloc stores them), `scores` (K) and `image_size` (width, height), read one image at a
//!   time.
//!
//! Values may be float16 (hloc's `as_half`), float32 or float64; datasets contiguous,
//! compact or chunked with gzip, shuffle and Fletcher-32, as h5py writes them. The file is
//! mapped, not read whole: only the datasets asked for are read.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use half::f16;
use hdf5_pure::{Dataset, Datatype, DatatypeByteOrder, FloatingPointLayout, FormatError, Group};

use super::descriptors::DescriptorFile;
use crate::descriptors::{DescriptorMatrix, Storage};
use crate::error::{Error, Result, plural};
use crate::timestamp::{Decimal, Nanos, TimeUnit};

/// The first bytes of every HDF5 file written without a user block (as h5py writes them).
pub const SIGNATURE: &[u8; 8] = b"\x89HDF\r\n\x1a\n";

/// An open HDF5 file, with its groups that hold datasets.
pub struct H5File {
    path: PathBuf,
    /// The file's length in bytes.
    len: u64,
    /// Every group holding at least one dataset, by its full name, in lexicographic order,
    /// with its datasets by name.
    groups: BTreeMap<String, BTreeMap<String, Dataset>>,
}

impl std::fmt::Debug for H5File {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("H5File")
            .field("path", &self.path)
            .field("groups", &self.groups.len())
            .finish()
    }
}

/// The bytes of a mapped file, as the HDF5 reader reads them.
struct MappedSource(memmap2::Mmap);

impl hdf5_pure::Source for MappedSource {
    fn len(&self) -> u64 {
        self.0.len() as u64
    }

    fn read_at(&self, offset: u64, buf: &mut [u8]) -> std::result::Result<(), FormatError> {
        let overflow = FormatError::OffsetOverflow {
            offset,
            length: buf.len() as u64,
        };
        let start = usize::try_from(offset).map_err(|_| overflow.clone())?;
        let end = start.checked_add(buf.len()).ok_or(overflow)?;
        let bytes = self.0.get(start..end).ok_or(FormatError::UnexpectedEof {
            expected: buf.len(),
            available: self.0.len().saturating_sub(start),
        })?;
        buf.copy_from_slice(bytes);
        Ok(())
    }
}

/// Whether `path` starts with the HDF5 signature.
pub fn is_hdf5(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 8];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|()| &head == SIGNATURE)
}

impl H5File {
    /// Opens an HDF5 file and lists its groups; `what` says what it should hold, for the
    /// message when it is not HDF5 at all.
    pub fn open(path: &Path, what: &str) -> Result<H5File> {
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, "read", e))?;
        // SAFETY: the map is read-only; a file changed while it is read gives wrong
        // values or an error, as with any reader, and is the caller's to avoid.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, "map", e))?;
        if map.len() < SIGNATURE.len() || &map[..SIGNATURE.len()] != SIGNATURE {
            let found = match map.len() {
                0 => "an empty file".to_string(),
                n if n < 8 => format!("a file of {}", plural(n, "byte")),
                _ => "a file without the HDF5 signature".to_string(),
            };
            return Err(Error::file(
                path,
                format!("expected an HDF5 file ({what}), found {found}"),
            ));
        }
        let len = map.len();
        let file = hdf5_pure::File::from_source(MappedSource(map))
            .map_err(|e| h5_error(path, "cannot read the HDF5 file", e))?;
        let mut walk = Walk {
            path,
            groups: BTreeMap::new(),
            // every group has an object header of more than 16 bytes in the file, so a walk
            // that visits more only goes round a cycle of links
            visits_left: len / 16 + 16,
        };
        walk.collect(&file.root(), String::new(), 0)?;
        let groups = walk.groups;
        Ok(H5File {
            path: path.to_path_buf(),
            len: len as u64,
            groups,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The full names of the groups that hold a dataset `member`, in lexicographic order.
    pub fn groups_with(&self, member: &str) -> Vec<&str> {
        self.groups
            .iter()
            .filter(|(_, d)| d.contains_key(member))
            .map(|(n, _)| n.as_str())
            .collect()
    }

    /// The names of every dataset in the file, deduplicated, for messages.
    pub fn dataset_names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = self
            .groups
            .values()
            .flat_map(|d| d.keys().map(String::as_str))
            .collect();
        names.sort_unstable();
        names.dedup();
        names
    }

    /// Dataset `member` of group `group`.
    pub fn dataset(&self, group: &str, member: &str) -> Result<&Dataset> {
        self.groups
            .get(group)
            .and_then(|d| d.get(member))
            .ok_or_else(|| {
                Error::file(
                    &self.path,
                    format!("group {group:?}: expected a dataset {member:?}, found none"),
                )
            })
    }

    /// The label of a dataset in messages: `file[group/member]`.
    pub fn label(&self, group: &str, member: &str) -> String {
        format!("{}[{group}/{member}]", self.path.display())
    }
}

/// Groups nested deeper than this are refused (hloc nests an image path's folders).
const MAX_DEPTH: usize = 64;

/// The walk over a file's groups, bounded against link cycles.
struct Walk<'a> {
    path: &'a Path,
    groups: BTreeMap<String, BTreeMap<String, Dataset>>,
    visits_left: usize,
}

impl Walk<'_> {
    /// Adds the groups under `group` (named `name`, at `depth`) that hold datasets.
    fn collect(&mut self, group: &Group, name: String, depth: usize) -> Result<()> {
        if depth > MAX_DEPTH || self.visits_left == 0 {
            return Err(Error::file(
                self.path,
                format!(
                    "group {name:?}: groups nested deeper than {MAX_DEPTH}, or more than the \
                     file can hold: its links form a cycle"
                ),
            ));
        }
        self.visits_left -= 1;
        let path = self.path;
        let context = |e| h5_error(path, &format!("cannot read group {name:?}"), e);
        let datasets: BTreeMap<String, Dataset> = group.iter_datasets().map_err(context)?.collect();
        let children: Vec<(String, Group)> = group.iter_groups().map_err(context)?.collect();
        if !datasets.is_empty() {
            self.groups.insert(name.clone(), datasets);
        }
        for (child, g) in children {
            let full = if name.is_empty() {
                child
            } else {
                format!("{name}/{child}")
            };
            self.collect(&g, full, depth + 1)?;
        }
        Ok(())
    }
}

/// One line for an error of the HDF5 reader, with a hint where one helps.
fn h5_error(path: &Path, what: &str, e: hdf5_pure::Error) -> Error {
    let text = e.to_string();
    let hint = if text.contains("layout version: 5") {
        " (HDF5 2.0 writes chunked datasets so with libver=\"latest\", which this reader \
         does not know yet): write the file with h5py.File(..., libver=\"v114\"), or \
         without compression as hloc does"
    } else {
        ""
    };
    Error::file(path, format!("{what}: {text}{hint}"))
}

/// The values of a dataset in the precision they are stored in.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// float16.
    F16(Vec<f16>),
    /// float32.
    F32(Vec<f32>),
    /// float64, or integers (exact below 2^53).
    F64(Vec<f64>),
}

impl Values {
    /// The number of values.
    pub fn len(&self) -> usize {
        match self {
            Values::F16(v) => v.len(),
            Values::F32(v) => v.len(),
            Values::F64(v) => v.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every value as f64.
    pub fn to_f64(&self) -> Vec<f64> {
        match self {
            Values::F16(v) => v.iter().map(|x| x.to_f64()).collect(),
            Values::F32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            Values::F64(v) => v.clone(),
        }
    }
}

/// How a dataset's values are stored, as far as this reader takes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Half { big_endian: bool },
    Single,
    Double,
    Integer,
}

fn kind_of(file: &H5File, ds: &Dataset, label: &str, name: &str) -> Result<Kind> {
    let datatype = ds
        .datatype()
        .map_err(|e| h5_error(&file.path, &format!("{name}: cannot read its type"), e))?;
    match datatype {
        Datatype::FloatingPoint {
            size: 2,
            byte_order,
            layout,
        } if is_ieee_half(&layout) => Ok(Kind::Half {
            big_endian: matches!(byte_order, DatatypeByteOrder::BigEndian),
        }),
        Datatype::FloatingPoint { size: 4, .. } => Ok(Kind::Single),
        Datatype::FloatingPoint { size: 8, .. } => Ok(Kind::Double),
        Datatype::FixedPoint { size, .. } if size <= 8 => Ok(Kind::Integer),
        other => Err(Error::format(
            label,
            format!(
                "expected float16, float32, float64 or integer values, found {}",
                type_name(&other)
            ),
        )),
    }
}

/// Whether a 2-byte float is IEEE 754 binary16 (float16), not another 16-bit format.
fn is_ieee_half(l: &FloatingPointLayout) -> bool {
    (l.bit_offset, l.bit_precision) == (0, 16)
        && (l.exponent_location, l.exponent_size, l.exponent_bias) == (10, 5, 15)
        && (l.mantissa_location, l.mantissa_size) == (0, 10)
}

fn type_name(t: &Datatype) -> String {
    match t {
        Datatype::FloatingPoint { size: 2, .. } => "a 16-bit float that is not IEEE float16".into(),
        Datatype::FloatingPoint { size, .. } => format!("a {}-bit float", 8 * size),
        Datatype::FixedPoint { size, .. } => format!("a {}-bit integer", 8 * size),
        Datatype::String { .. } => "strings".into(),
        Datatype::Compound { .. } => "a compound type".into(),
        _ => "another type".into(),
    }
}

/// The shape and values of a dataset.
pub fn read_values(file: &H5File, group: &str, member: &str) -> Result<(Vec<usize>, Values)> {
    let label = file.label(group, member);
    let ds = file.dataset(group, member)?;
    let (shape, kind) = shape_and_kind(file, ds, group, member)?;
    let failed = |e| {
        h5_error(
            &file.path,
            &format!("{group}/{member}: cannot read its values"),
            e,
        )
    };
    let values = match kind {
        Kind::Half { big_endian } => {
            let raw = ds.read_raw().map_err(failed)?;
            Values::F16(
                raw.chunks_exact(2)
                    .map(|b| {
                        let bits = [b[0], b[1]];
                        f16::from_bits(if big_endian {
                            u16::from_be_bytes(bits)
                        } else {
                            u16::from_le_bytes(bits)
                        })
                    })
                    .collect(),
            )
        }
        Kind::Single => Values::F32(ds.read_f32().map_err(failed)?),
        Kind::Double | Kind::Integer => Values::F64(ds.read_f64().map_err(failed)?),
    };
    let count: usize = shape.iter().product();
    if values.len() != count {
        return Err(Error::format(
            label,
            format!(
                "expected {count} values for shape {shape:?}, found {}",
                values.len()
            ),
        ));
    }
    Ok((shape, values))
}

/// The shape and element type of dataset `member` of `group`.
fn shape_and_kind(
    file: &H5File,
    ds: &Dataset,
    group: &str,
    member: &str,
) -> Result<(Vec<usize>, Kind)> {
    let (label, name) = (file.label(group, member), format!("{group}/{member}"));
    let shape = ds
        .shape()
        .map_err(|e| h5_error(&file.path, &format!("{name}: cannot read its shape"), e))?;
    // A shape written without its data can declare far more than the file holds, even
    // compressed a thousand times: refused before anything is allocated for it.
    let bytes = shape
        .iter()
        .try_fold(8u64, |n, &d| n.checked_mul(d))
        .unwrap_or(u64::MAX);
    if bytes > file.len.saturating_mul(1000).saturating_add(1 << 20) {
        return Err(Error::file(
            &file.path,
            format!(
                "{name}: its shape {shape:?} declares more data than a file of {} bytes holds",
                file.len
            ),
        ));
    }
    let shape: Vec<usize> = shape
        .iter()
        .map(|&n| usize::try_from(n).unwrap_or(usize::MAX))
        .collect();
    Ok((shape, kind_of(file, ds, &label, &name)?))
}

/// What a global-feature file holds, for the message when it holds none.
const GLOBAL: &str = "hloc's global features: one group per image with a dataset global_descriptor";

/// Reads hloc's global features as a descriptor file (see the module).
pub fn read_global_features(path: &Path) -> Result<DescriptorFile> {
    let file = H5File::open(path, GLOBAL)?;
    let names = file.groups_with("global_descriptor");
    if names.is_empty() {
        let found = file.dataset_names();
        let hint = if found.contains(&"keypoints") && found.contains(&"descriptors") {
            ": these are local features (`describe hdc --local-features` aggregates them)"
        } else {
            ""
        };
        return Err(Error::file(
            path,
            format!("expected {GLOBAL}, found datasets {found:?}{hint}"),
        ));
    }
    let (dim, kind) = global_layout(&file, &names)?;
    // no capacity reserved from the declared shapes: the vectors grow with the data read
    let mut storage = match kind {
        Kind::Half { .. } => Storage::F16(Vec::new().into()),
        Kind::Single => Storage::F32(Vec::new().into()),
        _ => Storage::F64(Vec::new().into()),
    };
    for name in &names {
        let (_, values) = read_values(&file, name, "global_descriptor")?;
        append(&mut storage, values);
    }
    let matrix = DescriptorMatrix::new(names.len(), dim, storage)?;
    DescriptorFile::checked(path, matrix, timestamps_of_names(&names))
}

/// The dimension every `global_descriptor` has (shape `[D]` or `[1, D]`), and the widest
/// element type among them.
fn global_layout(file: &H5File, names: &[&str]) -> Result<(usize, Kind)> {
    let mut layout: Option<(usize, Kind, &str)> = None;
    for name in names {
        let label = file.label(name, "global_descriptor");
        let ds = file.dataset(name, "global_descriptor")?;
        let (shape, kind) = shape_and_kind(file, ds, name, "global_descriptor")?;
        let dim = match shape.as_slice() {
            [d] | [1, d] => *d,
            s => {
                return Err(Error::format(
                    label,
                    format!("expected a vector of D values, found shape {s:?}"),
                ));
            }
        };
        layout = Some(match layout {
            None => (dim, kind, name),
            Some((d, _, first)) if d != dim => {
                return Err(Error::format(
                    label,
                    format!("expected {d} values as in group {first:?}, found {dim}"),
                ));
            }
            Some((d, k, first)) => (d, wider(k, kind), first),
        });
    }
    let (dim, kind, _) = layout.expect("names is not empty");
    Ok((dim, kind))
}

/// The element type that holds both `a` and `b` exactly.
fn wider(a: Kind, b: Kind) -> Kind {
    let rank = |k: Kind| match k {
        Kind::Half { .. } => 0,
        Kind::Single => 1,
        _ => 2,
    };
    if rank(a) >= rank(b) { a } else { b }
}

/// Appends `values` to `storage`, converting exactly to its (wider or equal) type.
fn append(storage: &mut Storage, values: Values) {
    use crate::descriptors::Elements::Owned;
    match (storage, values) {
        (Storage::F16(Owned(s)), Values::F16(v)) => s.extend(v),
        (Storage::F32(Owned(s)), Values::F32(v)) => s.extend(v),
        (Storage::F32(Owned(s)), Values::F16(v)) => s.extend(v.iter().map(|x| x.to_f32())),
        (Storage::F64(Owned(s)), v) => s.extend(v.to_f64()),
        _ => unreachable!("the storage is as wide as every dataset"),
    }
}

/// The timestamps in image names (the stem of each name's last component), when every
/// one is a number: nanoseconds when any exceeds 1e10, else seconds.
pub fn timestamps_of_names(names: &[&str]) -> Option<Vec<Nanos>> {
    let numbers: Vec<Decimal> = names
        .iter()
        .map(|n| {
            let file = n.rsplit('/').next()?;
            // the extension, unless what follows the last dot is a number's decimals
            let stem = match file.rsplit_once('.') {
                Some((s, ext)) if !ext.bytes().all(|b| b.is_ascii_digit()) => s,
                _ => file,
            };
            Decimal::parse(stem)
        })
        .collect::<Option<_>>()?;
    let unit = TimeUnit::detect(&numbers);
    numbers.iter().map(|d| d.to_nanos(unit)).collect()
}

/// One image of a local-feature file, as hloc stores it.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalFeatures {
    /// `(x, y)` of each keypoint, in pixels.
    pub keypoints: Vec<(f64, f64)>,
    /// The descriptors, one row of `dim` values per keypoint (transposed from hloc's
    /// d x K).
    pub descriptors: Vec<f64>,
    /// The descriptor dimension d.
    pub dim: usize,
    /// `(width, height)` of the image.
    pub image_size: (f64, f64),
}

/// What a local-feature file holds.
const LOCAL: &str =
    "hloc's local features: one group per image with keypoints, descriptors and image_size";

/// hloc's local features: the images (groups with `keypoints`), read one at a time.
#[derive(Debug, Clone)]
pub struct LocalFeatureFile {
    file: Arc<H5File>,
    names: Vec<String>,
}

impl LocalFeatureFile {
    /// Opens a local-feature file and lists its images.
    pub fn open(path: &Path) -> Result<LocalFeatureFile> {
        let file = H5File::open(path, LOCAL)?;
        let names: Vec<String> = file
            .groups_with("keypoints")
            .into_iter()
            .map(str::to_string)
            .collect();
        if names.is_empty() {
            let found = file.dataset_names();
            let hint = if found.contains(&"global_descriptor") {
                ": these are global features, descriptors for evaluate, join and vpr-eval"
            } else {
                ""
            };
            return Err(Error::file(
                path,
                format!("expected {LOCAL}, found datasets {found:?}{hint}"),
            ));
        }
        Ok(LocalFeatureFile {
            file: Arc::new(file),
            names,
        })
    }

    /// The image names (group names), in lexicographic order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The timestamps of the image names, when every one is a number.
    pub fn timestamps(&self) -> Option<Vec<Nanos>> {
        let names: Vec<&str> = self.names.iter().map(String::as_str).collect();
        timestamps_of_names(&names)
    }

    /// Image `i` as messages name it.
    pub fn label(&self, i: usize) -> String {
        format!("{}[{}]", self.file.path.display(), self.names[i])
    }

    /// Reads image `i`, checked: K x 2 (or more columns) keypoints, d x K descriptors.
    pub fn image(&self, i: usize) -> Result<LocalFeatures> {
        let (file, name) = (&*self.file, self.names[i].as_str());
        let (ks, kp) = read_values(file, name, "keypoints")?;
        let (ds, desc) = read_values(file, name, "descriptors")?;
        let (_, size) = read_values(file, name, "image_size")?;
        let (k, kcols, dim) = local_shapes(file, name, &ks, &ds)?;
        let finite = |values: Values, member: &str| -> Result<Vec<f64>> {
            let v = values.to_f64();
            match v.iter().position(|x| !x.is_finite()) {
                None => Ok(v),
                Some(i) => Err(Error::format(
                    file.label(name, member),
                    format!("element {i}: expected a finite value, found NaN or infinity"),
                )),
            }
        };
        let size = finite(size, "image_size")?;
        let [w, h] = size.as_slice() else {
            return Err(Error::format(
                file.label(name, "image_size"),
                format!("expected 2 values (width, height), found {}", size.len()),
            ));
        };
        let kp = finite(kp, "keypoints")?;
        Ok(LocalFeatures {
            keypoints: kp
                .chunks_exact(kcols)
                .take(k)
                .map(|p| (p[0], p[1]))
                .collect(),
            descriptors: transpose(&finite(desc, "descriptors")?, dim, k),
            dim,
            image_size: (*w, *h),
        })
    }
}

/// K, the keypoints' columns and d of an image's `keypoints` (K x 2 or more) and
/// `descriptors` (d x K) shapes; no keypoints is K = 0, whatever the shapes say of it.
fn local_shapes(
    file: &H5File,
    name: &str,
    keypoints: &[usize],
    descriptors: &[usize],
) -> Result<(usize, usize, usize)> {
    let (k, kcols) = match keypoints {
        [0, _] | [0] => (0, 2),
        [k, c] if *c >= 2 => (*k, *c),
        s => {
            return Err(Error::format(
                file.label(name, "keypoints"),
                format!("expected K x 2 keypoints (x, y), found shape {s:?}"),
            ));
        }
    };
    let dim = match descriptors {
        [d, kk] if *kk == k => *d,
        [0] if k == 0 => 0,
        s => {
            return Err(Error::format(
                file.label(name, "descriptors"),
                format!(
                    "expected d x {k} descriptors as hloc stores them (one column per \
                 keypoint), found shape {s:?}"
                ),
            ));
        }
    };
    Ok((k, kcols, dim))
}

/// The rows x cols transpose of a row-major matrix.
fn transpose(m: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    let mut out = vec![0.0; rows * cols];
    for (r, row) in m.chunks(cols.max(1)).enumerate().take(rows) {
        for (c, &v) in row.iter().enumerate() {
            out[c * rows + r] = v;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_give_timestamps_when_all_are_numbers() {
        let bare = timestamps_of_names(&["1305031102.175304", "1305031102.2"]);
        assert_eq!(
            bare,
            Some(vec![Nanos(1305031102175304000), Nanos(1305031102200000000)])
        );
        let ns = timestamps_of_names(&["db/1403715273262142976.png", "1403715273312143104.png"]);
        assert_eq!(
            ns,
            Some(vec![Nanos(1403715273262142976), Nanos(1403715273312143104)])
        );
        let s = timestamps_of_names(&["a/1.5.png", "2"]).unwrap();
        assert_eq!(s, vec![Nanos(1_500_000_000), Nanos(2_000_000_000)]);
        assert_eq!(timestamps_of_names(&["000001.png", "left.png"]), None);
    }

    #[test]
    fn transpose_is_hand_computed() {
        // d x K = 2 x 3, one column per keypoint, to K x d
        let m = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        assert_eq!(transpose(&m, 2, 3), vec![1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);
        assert_eq!(transpose(&[], 16, 0), Vec::<f64>::new());
    }

    #[test]
    fn refuses_files_that_are_not_hdf5() {
        let dir = tempfile::tempdir().unwrap();
        for (name, bytes, found) in [
            ("empty.h5", &b""[..], "an empty file"),
            ("short.h5", &b"\x89HD"[..], "a file of 3 bytes"),
            (
                "npy.h5",
                &b"\x93NUMPY\x01\x00{}"[..],
                "a file without the HDF5 signature",
            ),
        ] {
            let p = dir.path().join(name);
            std::fs::write(&p, bytes).unwrap();
            let e = read_global_features(&p).unwrap_err().to_string();
            assert!(
                e.ends_with(&format!("global_descriptor), found {found}")),
                "{e}"
            );
        }
        let p = dir.path().join("sig.h5");
        std::fs::write(&p, b"\x89HDF\r\n\x1a\n\0\0\0").unwrap();
        let e = read_global_features(&p).unwrap_err().to_string();
        assert!(e.contains("sig.h5: cannot read the HDF5 file"), "{e}");
    }
}
