//! Which wgpu adapter runs the kernel: a hardware GPU first (discrete, then
//! integrated, then virtual), a software one (device type Cpu, e.g. Mesa's
//! lavapipe) only when the GPU backend is asked for by name, and any adapter
//! whose name contains `--adapter NAME` (or `SHIFTSWEEP_ADAPTER`) when given.

use crate::integrate::Precision;

/// The environment variable that picks an adapter by name.
pub const ADAPTER_ENV: &str = "SHIFTSWEEP_ADAPTER";

/// How the backend was asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Request {
    /// `--backend auto`: a hardware GPU, else none (the CPU backend runs).
    Auto,
    /// `--backend gpu`: any adapter, software ones last.
    Gpu,
}

/// Why no adapter was chosen.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AdapterError {
    #[error("no GPU adapter: wgpu found no Vulkan, Metal or DX12 device")]
    None,
    #[error("--adapter / {ADAPTER_ENV} `{name}` matches no adapter; found: {found}")]
    NoMatch { name: String, found: String },
    #[error("no hardware GPU adapter (found: {found})")]
    SoftwareOnly { found: String },
    #[error("adapter `{adapter}` lacks SHADER_F64 or SHADER_INT64, needed by --precision f64")]
    NoF64 { adapter: String },
}

/// Rank of a device type, best first; None: never chosen by `auto`.
fn rank(t: wgpu::DeviceType, request: Request) -> Option<u8> {
    use wgpu::DeviceType::*;
    match t {
        DiscreteGpu => Some(0),
        IntegratedGpu => Some(1),
        VirtualGpu => Some(2),
        Other | Cpu if request == Request::Gpu => Some(3),
        Other | Cpu => None,
    }
}

/// "name (type, backend)" of every adapter, for messages.
fn listing(adapters: &[wgpu::Adapter]) -> String {
    adapters
        .iter()
        .map(|a| {
            let i = a.get_info();
            format!("{} ({:?}, {:?})", i.name, i.device_type, i.backend)
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Picks the adapter for `request`; `name` (case-insensitive substring of the
/// adapter name) overrides the ranking, and then any device type is taken.
pub fn choose(
    request: Request,
    name: Option<&str>,
    precision: Precision,
) -> Result<wgpu::Adapter, AdapterError> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    let found = listing(&adapters);
    let mut candidates: Vec<(u8, wgpu::Adapter)> = match name {
        Some(n) => {
            let n = n.to_lowercase();
            let hits: Vec<_> = adapters
                .into_iter()
                .filter(|a| a.get_info().name.to_lowercase().contains(&n))
                .map(|a| (rank(a.get_info().device_type, Request::Gpu).unwrap_or(3), a))
                .collect();
            if hits.is_empty() {
                return Err(AdapterError::NoMatch {
                    name: n,
                    found: if found.is_empty() {
                        "none".into()
                    } else {
                        found
                    },
                });
            }
            hits
        }
        None => {
            if adapters.is_empty() {
                return Err(AdapterError::None);
            }
            let ranked: Vec<_> = adapters
                .into_iter()
                .filter_map(|a| rank(a.get_info().device_type, request).map(|r| (r, a)))
                .collect();
            if ranked.is_empty() {
                return Err(AdapterError::SoftwareOnly { found });
            }
            ranked
        }
    };
    candidates.sort_by_key(|(r, _)| *r);
    let wants_f64 = precision == Precision::F64;
    let first = candidates[0].1.get_info().name;
    candidates
        .into_iter()
        .map(|(_, a)| a)
        .find(|a| {
            !wants_f64
                || a.features()
                    .contains(super::kernel::features(Precision::F64))
        })
        .ok_or(AdapterError::NoF64 { adapter: first })
}
