//! Writing `.npz` archives as NumPy's `np.savez` writes them: each member a `.npy` stored
//! uncompressed, streamed member by member, so that no copy of a large matrix is made. The
//! one writer of every `.npz` submerge writes (bags of words, holistic descriptors, the
//! predictions of `vpr-eval`, an HDC basis).

use std::io::Write;

use zip::write::{SimpleFileOptions, StreamWriter};

/// An `.npz` archive being written.
pub struct NpzWriter<W: Write> {
    zip: zip::ZipWriter<StreamWriter<W>>,
    options: SimpleFileOptions,
}

impl<W: Write> NpzWriter<W> {
    /// An archive into `w`; `large` when a member may reach 4 GiB (ZIP64 records).
    pub fn new(w: W, large: bool) -> Self {
        let options = SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            .last_modified_time(zip::DateTime::default())
            .large_file(large);
        NpzWriter {
            zip: zip::ZipWriter::new_stream(w),
            options,
        }
    }

    /// The member `name.npy`: its `.npy` header (from `npy_bytes` with no data), then
    /// what `body` writes.
    pub fn member(
        &mut self,
        name: &str,
        header: &[u8],
        body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        self.zip
            .start_file(format!("{name}.npy"), self.options)
            .map_err(std::io::Error::other)?;
        self.zip.write_all(header)?;
        body(&mut self.zip)
    }

    /// The member `name.npy` whose `.npy` bytes are all in `npy`.
    pub fn whole(&mut self, name: &str, npy: &[u8]) -> std::io::Result<()> {
        self.member(name, npy, |_| Ok(()))
    }

    /// Ends the archive (its central directory); returns the writer.
    pub fn finish(self) -> std::io::Result<W> {
        let inner = self.zip.finish().map_err(std::io::Error::other)?;
        Ok(inner.into_inner())
    }
}

/// The bytes of an `.npz` archive: each `(name, npy bytes)` member stored as `name.npy`.
pub fn npz_bytes(members: &[(&str, Vec<u8>)]) -> std::io::Result<Vec<u8>> {
    let mut npz = NpzWriter::new(Vec::new(), false);
    for (name, bytes) in members {
        npz.whole(name, bytes)?;
    }
    npz.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::npy::{npy_bytes, npy_vector};

    #[test]
    fn members_read_back_as_numpy_arrays_whole_or_streamed() {
        let header = npy_bytes("<f8", false, "(3,)", &[]);
        let mut npz = NpzWriter::new(Vec::new(), false);
        npz.member("streamed", &header, |w| {
            for v in [1.0f64, 2.5, -3.0] {
                w.write_all(&v.to_le_bytes())?;
            }
            Ok(())
        })
        .unwrap();
        npz.whole(
            "whole",
            &npy_vector("<i8", &[7i64, 8], |v| v.to_le_bytes().to_vec()),
        )
        .unwrap();
        let bytes = npz.finish().unwrap();
        let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
        let names: Vec<String> = zip.file_names().map(str::to_string).collect();
        assert_eq!(names, ["streamed.npy", "whole.npy"]);
        let mut read = |name: &str| {
            let mut out = Vec::new();
            std::io::Read::read_to_end(&mut zip.by_name(name).unwrap(), &mut out).unwrap();
            out
        };
        let streamed = read("streamed.npy");
        assert_eq!(&streamed[..header.len()], &header[..]);
        assert_eq!(
            &streamed[header.len()..header.len() + 8],
            &1.0f64.to_le_bytes()
        );
        assert_eq!(streamed.len(), header.len() + 24);
        assert!(read("whole.npy").ends_with(&8i64.to_le_bytes()));
    }
}
