//! The driver's compiled pipelines kept on disk between processes (wgpu's
//! `PipelineCache`, Vulkan only), so that every process of a sweep (each
//! Slurm task is one) does not compile its kernels again: one file per
//! adapter under the user's cache directory, which wgpu checks against the
//! adapter and driver before it uses it.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The environment variable that names the cache directory; empty turns the
/// cache off. Unset: `$XDG_CACHE_HOME/shiftsweep`, else `~/.cache/shiftsweep`.
pub const CACHE_ENV: &str = "SHIFTSWEEP_CACHE_DIR";

/// The features a device asks for to keep a cache: PIPELINE_CACHE where the
/// adapter has it.
pub fn features(adapter: &wgpu::Adapter) -> wgpu::Features {
    adapter.features() & wgpu::Features::PIPELINE_CACHE
}

/// A pipeline cache and the file it lives in.
pub struct DiskCache {
    cache: wgpu::PipelineCache,
    path: PathBuf,
}

impl DiskCache {
    /// The cache of `device` (opened with [`features`]), loaded from its
    /// file where there is one; None where the device keeps no cache or no
    /// cache directory is known.
    pub fn open(device: &wgpu::Device, info: &wgpu::AdapterInfo) -> Option<DiskCache> {
        if !device.features().contains(wgpu::Features::PIPELINE_CACHE) {
            return None;
        }
        let key = wgpu::util::pipeline_cache_key(info)?;
        let path = directory()?.join(format!("{key}.bin"));
        let data = std::fs::read(&path).ok();
        // SAFETY: the data is what `get_data` returned for an adapter with
        // this key (the file is named by it, and only `save` writes it);
        // wgpu checks its header against the adapter and driver and, with
        // `fallback`, starts an empty cache where it does not match.
        let cache = unsafe {
            device.create_pipeline_cache(&wgpu::PipelineCacheDescriptor {
                label: Some("shiftsweep"),
                data: data.as_deref(),
                fallback: true,
            })
        };
        Some(DiskCache { cache, path })
    }

    pub fn cache(&self) -> &wgpu::PipelineCache {
        &self.cache
    }

    /// Writes the cache's data after a pipeline was built: through a
    /// uniquely named temporary file in the same directory, renamed into
    /// place, so that no process reads half of one and two processes (two
    /// Slurm tasks on a shared home, perhaps with the same PID on different
    /// nodes) never write the same temporary file. A failure costs only the
    /// next process's compilation, so it is a warning.
    pub fn save(&self) {
        let Some(data) = self.cache.get_data() else {
            return;
        };
        if let Err(e) = write_atomically(&self.path, &data) {
            eprintln!(
                "warning: pipeline cache {} not written: {e}",
                self.path.display()
            );
        }
    }
}

/// Writes `data` to `path` through a uniquely named temporary file beside it
/// and a rename (the temporary file is removed where anything fails).
fn write_atomically(path: &Path, data: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let mut tmp = tempfile::Builder::new()
        .prefix(".pipeline-cache-")
        .tempfile_in(dir)?;
    tmp.write_all(data)?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// The cache directory ([`CACHE_ENV`]).
fn directory() -> Option<PathBuf> {
    match std::env::var_os(CACHE_ENV) {
        Some(d) if d.is_empty() => None,
        Some(d) => Some(PathBuf::from(d)),
        None => std::env::var_os("XDG_CACHE_HOME")
            .filter(|d| !d.is_empty())
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
            .map(|d| d.join("shiftsweep")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writers of one cache file never share a temporary file: many threads
    /// of one process (one PID, as two Slurm tasks on different nodes may
    /// have) each write a different content to the same path, and the file
    /// ends up exactly one of them, with no temporary file left.
    #[test]
    fn concurrent_writers_leave_one_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cache").join("key.bin");
        let contents: Vec<Vec<u8>> = (0..8u8).map(|i| vec![i; 1 << 16]).collect();
        std::thread::scope(|s| {
            for c in &contents {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..20 {
                        write_atomically(path, c).unwrap();
                    }
                });
            }
        });
        let got = std::fs::read(&path).unwrap();
        assert!(
            contents.contains(&got),
            "the file is one writer's whole data"
        );
        let left: Vec<_> = std::fs::read_dir(path.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            left,
            [std::ffi::OsString::from("key.bin")],
            "no temporary file left"
        );
    }
}
