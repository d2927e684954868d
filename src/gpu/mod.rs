//! The GPU backend: `shaders/drivetrain.wgsl` on a wgpu adapter, the CPU
//! lockstep integrator's twin. [`adapter`] picks the device, [`layout`] holds
//! the buffers shared with the shader, [`specialise`] writes the kernel for
//! a batch, [`kernel`] drives the dispatches, [`cache`] keeps the driver's
//! compiled pipelines on disk.

pub mod adapter;
pub mod cache;
pub mod kernel;
pub mod layout;
pub mod specialise;

use crate::backend::{Backend, Outcomes};
use crate::integrate::Precision;
use crate::metrics::Record;
use crate::model::Model;

pub use adapter::{ADAPTER_ENV, AdapterError, Request};
pub use kernel::Kernel;
pub use specialise::{Variant, source};

/// Why the GPU backend could not start.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(transparent)]
    Adapter(#[from] AdapterError),
    #[error(transparent)]
    Open(#[from] kernel::OpenError),
}

/// The lockstep kernel on one adapter.
pub struct GpuLockstep {
    kernel: Kernel,
    /// Runs per part: one storage buffer, one dispatch.
    part_runs: usize,
}

impl GpuLockstep {
    /// Picks an adapter for `request` (by `name` if given) and opens it.
    pub fn open(
        request: Request,
        name: Option<&str>,
        precision: Precision,
    ) -> Result<Self, GpuError> {
        let adapter = adapter::choose(request, name, precision)?;
        let kernel = Kernel::new(adapter, precision)?;
        Ok(Self::with_parts(kernel, usize::MAX))
    }

    /// The backend with parts of at most `part_runs` runs (to test the split).
    pub fn with_parts(kernel: Kernel, part_runs: usize) -> Self {
        let part_runs = part_runs.min(kernel.max_part_runs());
        GpuLockstep { kernel, part_runs }
    }

    /// Whether the adapter is a software rasteriser on the CPU (lavapipe).
    pub fn is_software(&self) -> bool {
        self.kernel.info().device_type == wgpu::DeviceType::Cpu
    }
}

impl Backend for GpuLockstep {
    fn name(&self) -> &'static str {
        "gpu"
    }

    fn adapter(&self) -> String {
        let i = self.kernel.info();
        format!(
            "{} ({:?}, {:?}, driver {} {})",
            i.name, i.device_type, i.backend, i.driver, i.driver_info
        )
    }

    fn precision(&self) -> Precision {
        self.kernel.precision()
    }

    fn chunk_runs(&self) -> usize {
        // About a second of work: ~2^18 runs on a data-centre GPU; a software
        // adapter runs at CPU-backend speed.
        if self.is_software() { 4096 } else { 1 << 18 }
    }

    fn compile_s(&self) -> f64 {
        self.kernel.compile_time().as_secs_f64()
    }

    fn run_recording(&self, models: &[Model], record: &Record, progress: &dyn Fn(f64)) -> Outcomes {
        self.kernel.run(models, record, self.part_runs, progress)
    }
}
