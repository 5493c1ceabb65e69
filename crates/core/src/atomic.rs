//! Atomic file output: a failed run never leaves a partial file, and an earlier good file
//! stays untouched until the new one is complete. [`Outputs`] does the same for the
//! several files of one run: all of them are complete before any is renamed into place.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Streams output into `path` through a temporary file in the same folder and a rename;
/// `fill` writes into a buffered writer.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let tmp = write_temporary(path, fill)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, "write", e)
    })
}

/// Writes the temporary twin of `path` (in the same folder) with `fill`, synced to disk;
/// removes it again when writing fails.
fn write_temporary(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<PathBuf> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| Error::file(path, "expected a file path, found a folder"))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let f = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(f);
        fill(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, "write", e));
    }
    Ok(tmp)
}

/// The output files of one run: each written in full to a temporary file by
/// [`Outputs::stage`], all renamed into place by [`Outputs::commit`]. Dropped without a
/// commit (a later output failed), it removes what it staged, and the files at the final
/// paths stay as they were.
#[derive(Debug, Default)]
pub struct Outputs {
    staged: Vec<(PathBuf, PathBuf)>,
}

impl Outputs {
    /// No output staged yet.
    pub fn new() -> Self {
        Outputs::default()
    }

    /// Writes the output that goes to `path` with `fill`, not yet at `path`.
    pub fn stage(
        &mut self,
        path: &Path,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<()> {
        let tmp = write_temporary(path, fill)?;
        self.staged.push((tmp, path.to_path_buf()));
        Ok(())
    }

    /// Renames every staged output to its path, in the order staged.
    pub fn commit(mut self) -> Result<()> {
        for (tmp, path) in std::mem::take(&mut self.staged) {
            std::fs::rename(&tmp, &path).map_err(|e| Error::io(&path, "write", e))?;
        }
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for (tmp, _) in &self.staged {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_land_together_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.json"), dir.path().join("b.npz"));
        std::fs::write(&a, "old").unwrap();
        // the second output fails: the first is not renamed, and its earlier file stays
        let mut out = Outputs::new();
        out.stage(&a, |w| w.write_all(b"new")).unwrap();
        let missing = dir.path().join("no/such/folder/b.npz");
        assert!(out.stage(&missing, |w| w.write_all(b"x")).is_err());
        drop(out);
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "old");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "temporary files left: {left:?}");
        // both succeed: both land
        let mut out = Outputs::new();
        out.stage(&a, |w| w.write_all(b"new")).unwrap();
        out.stage(&b, |w| w.write_all(b"npz")).unwrap();
        out.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "new");
        assert_eq!(std::fs::read_to_string(&b).unwrap(), "npz");
    }
}
