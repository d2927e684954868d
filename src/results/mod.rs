//! Results files: the results CSV of DESIGN.md (its writer, [`csv`], and its
//! reader, [`Table`]), the sidecar paths beside it (`FILE.csv.meta.json`,
//! `.partial`, `.journal`), and [`AtomicFile`], through which every file of
//! the crate is written whole or not at all. Below `sweep` (which writes
//! results) and `rsm` (which reads them).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub mod csv;
pub mod table;

pub use csv::fmt_float;
pub use table::{Table, TableError};

/// `FILE.csv.meta.json` and friends: the output path with a suffix appended.
pub fn sidecar(out: &Path, suffix: &str) -> PathBuf {
    let mut s = out.as_os_str().to_os_string();
    s.push(suffix);
    PathBuf::from(s)
}

/// A file written under a temporary name and renamed into place by [`AtomicFile::commit`];
/// dropped uncommitted, it removes itself.
pub struct AtomicFile {
    tmp: PathBuf,
    dest: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    pub fn create(dest: &Path) -> std::io::Result<AtomicFile> {
        let mut name = dest.file_name().unwrap_or_default().to_os_string();
        name.push(format!(".partial-{}", std::process::id()));
        let tmp = dest.with_file_name(name);
        let writer = BufWriter::new(File::create(&tmp)?);
        Ok(AtomicFile {
            tmp,
            dest: dest.to_path_buf(),
            writer: Some(writer),
        })
    }

    /// Writes a whole file atomically.
    pub fn write(dest: &Path, bytes: &[u8]) -> std::io::Result<()> {
        let mut f = AtomicFile::create(dest)?;
        f.writer().write_all(bytes)?;
        f.commit()
    }

    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("open until committed")
    }

    /// Flushes and renames into place.
    pub fn commit(mut self) -> std::io::Result<()> {
        let w = self.writer.take().expect("open until committed");
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&self.tmp, &self.dest)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}
