//! The driver's compiled pipelines kept on disk between processes (wgpu's
//! `PipelineCache`, Vulkan only), so that every process of a sweep (each
//! Slurm task is one) does not compile its kernels again: one file per
//! adapter under the user's cache directory, which wgpu checks against the
//! adapter and driver before it uses it.

use std::path::PathBuf;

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

    /// Writes the cache's data after a pipeline was built: to a file of
    /// this process renamed into place, so that no process reads half of
    /// one. A failure costs only the next process's compilation, so it is
    /// a warning.
    pub fn save(&self) {
        let Some(data) = self.cache.get_data() else {
            return;
        };
        let tmp = self
            .path
            .with_extension(format!("tmp{}", std::process::id()));
        let written = self
            .path
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|()| std::fs::write(&tmp, &data))
            .and_then(|()| std::fs::rename(&tmp, &self.path));
        if let Err(e) = written {
            let _ = std::fs::remove_file(&tmp);
            eprintln!(
                "warning: pipeline cache {} not written: {e}",
                self.path.display()
            );
        }
    }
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
