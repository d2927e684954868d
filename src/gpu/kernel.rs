//! The host side of the WGSL kernel: the device, the pipelines (one per grid
//! and [`Variant`], built once: the grid passed as `override` constants, the
//! variant generated into the source), and a batch's trip through it: upload
//! (packed in parallel), dispatches chunked over time (capped only on
//! software adapters), readback of the accumulators (unpacked in parallel). A batch is split into parts where one storage buffer or one
//! dispatch could not hold it, and into waves where the device memory would not.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use super::cache::{self, DiskCache};
use super::layout::{self, Span, StateLayout, Varying};
use super::specialise::{Variant, source};
use crate::backend::{DeviceError, Outcomes};
use crate::integrate::Precision;
use crate::integrate::consts::RunConsts;
use crate::integrate::lockstep::Grid;
use crate::metrics::{Outcome, Record};
use crate::model::Model;

/// Invocations per workgroup (`@workgroup_size` in the shader).
const WORKGROUP: u32 = 64;
/// Wall time one dispatch aims at: short of any driver watchdog (2 s on
/// Windows), long enough that submission overhead vanishes, often enough for
/// progress.
const DISPATCH_TARGET: Duration = Duration::from_millis(150);
/// Steps of the first dispatch, before its timing is known, and of the first
/// one inside a shift window (its steps cost a multiple of a flat step's:
/// passes, located switches, divergent invocations).
const FIRST_STEPS: u32 = 32;
/// The most a dispatch grows over the last one: a chunk sized on cheap steps
/// that runs into dearer ones overshoots the target by at most this factor
/// times their cost ratio.
const MAX_GROWTH: f64 = 2.0;
/// How long the host waits for one submission before it calls the device
/// hung: 200 times [`DISPATCH_TARGET`], far beyond any dispatch this sizing
/// makes, and short of a Slurm task's patience.
const DISPATCH_TIMEOUT: Duration = Duration::from_secs(30);
/// The most steps of one dispatch on a software adapter. Mesa's llvmpipe
/// (lavapipe) ends any invocation's loops after 65,535 iterations in all,
/// inner loops counted (found here: 4,096 steps per dispatch run, 8,192 do
/// not: 8 to 16 loop iterations per step); 2,048 leaves a factor 2. A
/// hardware adapter has no such limit: there only [`DISPATCH_TARGET`] sizes
/// a dispatch.
const SOFTWARE_MAX_STEPS: u32 = 2048;

/// The most steps one dispatch may take on an adapter of this type.
fn max_steps(device: wgpu::DeviceType) -> u32 {
    match device {
        wgpu::DeviceType::Cpu => SOFTWARE_MAX_STEPS,
        _ => u32::MAX,
    }
}
/// The device features the kernel needs in `precision`: f64 arithmetic, and
/// 64-bit integers for its non-finite test on the bits (real_f64.wgsl).
pub fn features(precision: Precision) -> wgpu::Features {
    match precision {
        Precision::F32 => wgpu::Features::empty(),
        Precision::F64 => wgpu::Features::SHADER_F64 | wgpu::Features::SHADER_INT64,
    }
}

/// The most device memory one wave of parts may take.
const WAVE_BYTES: u64 = 2 << 30;

/// Why the device could not be opened.
#[derive(Debug, thiserror::Error)]
#[error("opening adapter `{adapter}`: {source}")]
pub struct OpenError {
    adapter: String,
    source: wgpu::RequestDeviceError,
}

/// A wgpu device with the kernel compiled for one precision.
pub struct Kernel {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    precision: Precision,
    /// The most bytes one storage binding may hold.
    max_binding: u64,
    /// The most workgroups of one dispatch.
    max_groups: u32,
    layout: wgpu::PipelineLayout,
    bind_layout: wgpu::BindGroupLayout,
    pipelines: Mutex<Vec<(GridKey, Variant, wgpu::ComputePipeline)>>,
    /// The wall time spent building pipelines (naga's translation and the
    /// driver's compilation), all variants together.
    compile: Mutex<Duration>,
    /// The driver's compiled pipelines on disk, where the adapter keeps them.
    disk: Option<DiskCache>,
    /// Why the device failed, once it has: its loss, or an error wgpu
    /// raised outside any scope (out of memory, a failed submission).
    failure: Arc<Mutex<Option<String>>>,
}

/// What a pipeline is specialised on.
#[derive(Clone, Copy, PartialEq)]
struct GridKey {
    dt: u64,
    steps: usize,
    windows: [(usize, usize); 2],
}

impl From<&Grid> for GridKey {
    fn from(g: &Grid) -> Self {
        GridKey {
            dt: g.dt.to_bits(),
            steps: g.steps,
            windows: g.windows,
        }
    }
}

impl Kernel {
    /// Opens `adapter` with its own limits (large storage buffers) and builds the module.
    pub fn new(adapter: wgpu::Adapter, precision: Precision) -> Result<Kernel, OpenError> {
        let info = adapter.get_info();
        let limits = adapter.limits();
        let features = features(precision) | cache::features(&adapter);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("shiftsweep"),
            required_features: features,
            required_limits: limits.clone(),
            memory_hints: wgpu::MemoryHints::Performance,
            ..Default::default()
        }))
        .map_err(|source| OpenError {
            adapter: info.name.clone(),
            source,
        })?;
        // A lost device, or an error wgpu would otherwise panic on, is kept
        // and returned by the batch that meets it (`Kernel::check`).
        let failure = Arc::new(Mutex::new(None::<String>));
        let keep = |failure: &Arc<Mutex<Option<String>>>, reason: String| {
            let mut f = failure.lock().unwrap_or_else(|p| p.into_inner());
            f.get_or_insert(reason);
        };
        let lost = failure.clone();
        device.set_device_lost_callback(move |why, message| {
            keep(&lost, format!("{why:?}: {message}"));
        });
        let errors = failure.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| keep(&errors, e.to_string())));
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty,
            count: None,
        };
        let storage = |read_only| wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        let bind_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("runs"),
            entries: &[
                entry(0, storage(true)),
                entry(1, storage(false)),
                entry(
                    2,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
                entry(3, storage(true)),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("runs"),
            bind_group_layouts: &[Some(&bind_layout)],
            immediate_size: 0,
        });
        let disk = DiskCache::open(&device, &info);
        Ok(Kernel {
            queue,
            info,
            precision,
            max_binding: limits
                .max_storage_buffer_binding_size
                .min(limits.max_buffer_size),
            max_groups: limits.max_compute_workgroups_per_dimension,
            layout,
            bind_layout,
            pipelines: Mutex::new(Vec::new()),
            compile: Mutex::new(Duration::ZERO),
            disk,
            device,
            failure,
        })
    }

    pub fn info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// Destroys the device, as a driver reset or a hung device does: every
    /// later batch fails with [`DeviceError::Lost`] (the failure path's test).
    pub fn destroy(&self) {
        self.device.destroy();
    }

    /// The wall time spent building pipelines so far.
    pub fn compile_time(&self) -> Duration {
        *self.compile.lock().expect("compile timer")
    }

    /// The most runs one part (one storage buffer, one dispatch) holds, for
    /// any batch: with the largest state and per-run constants.
    pub fn max_part_runs(&self) -> usize {
        self.part_limit(&Variant::general())
    }

    /// The most runs one part of a batch of `variant` holds.
    fn part_limit(&self, variant: &Variant) -> usize {
        let bytes = element_bytes(self.precision) as u64;
        let per_run =
            (variant.state().elements() as u64 * bytes).max(RunConsts::<u32>::LEN as u64 * bytes);
        ((self.max_binding / per_run) as usize).min(self.max_groups as usize * WORKGROUP as usize)
    }

    /// The pipeline for `grid` and `variant`, built on first use.
    fn pipeline(&self, grid: &Grid, variant: &Variant) -> wgpu::ComputePipeline {
        let key = GridKey::from(grid);
        let mut cache = self.pipelines.lock().expect("pipeline cache");
        if let Some((_, _, p)) = cache.iter().find(|(k, v, _)| *k == key && v == variant) {
            return p.clone();
        }
        let start = Instant::now();
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("drivetrain.wgsl"),
                source: wgpu::ShaderSource::Wgsl(source(self.precision, variant).into()),
            });
        let [(up0, up1), (down0, down1)] = grid.windows;
        let dt = grid.dt;
        let constants = [
            ("STEPS", grid.steps as f64),
            ("UP_K0", up0 as f64),
            ("UP_K1", up1 as f64),
            ("DOWN_K0", down0 as f64),
            ("DOWN_K1", down1 as f64),
            ("H", dt),
            ("INV_DT", 1.0 / dt),
        ];
        let p = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("advance"),
                layout: Some(&self.layout),
                module: &module,
                entry_point: Some("advance"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    zero_initialize_workgroup_memory: false,
                },
                cache: self.disk.as_ref().map(DiskCache::cache),
            });
        *self.compile.lock().expect("compile timer") += start.elapsed();
        if let Some(disk) = &self.disk {
            disk.save();
        }
        cache.push((key, variant.clone(), p.clone()));
        p
    }

    /// Runs every model (sharing one grid) to t_end with the kernel
    /// specialised to `record` and to the constants that vary across the
    /// batch, splitting the batch into parts of at most `part_runs` runs;
    /// `progress(fraction)` after every dispatch.
    pub fn run(
        &self,
        models: &[Model],
        record: &Record,
        part_runs: usize,
        progress: &dyn Fn(f64),
    ) -> Outcomes {
        // A loss the device already knows of runs its callback here.
        let _ = self.device.poll(wgpu::PollType::Poll);
        self.check()?;
        let grid = Grid::of(models)
            .expect("a plan's runs share the grid")
            .recording(*record);
        // Every run's constants (in parallel: each solves its run's trim).
        let consts: Vec<Vec<f64>> = models
            .par_iter()
            .map(|m| RunConsts::new(m).to_array())
            .collect();
        let variant = Variant {
            record: *record,
            varying: Varying::of(&consts),
        };
        let pipeline = self.pipeline(&grid, &variant);
        let state = variant.state();
        let batch = self.batch_buffer(&consts[0]);
        let part_runs = part_runs.clamp(1, self.part_limit(&variant));
        let bytes_per_run =
            ((state.elements() + consts[0].len()) * 2 * element_bytes(self.precision)) as u64;
        let wave_runs = ((WAVE_BYTES / bytes_per_run) as usize / part_runs).max(1) * part_runs;
        let total = models.len() as f64;
        let mut out = Vec::with_capacity(models.len());
        for (w, wave) in models.chunks(wave_runs).enumerate() {
            let done = (w * wave_runs) as f64;
            let share = wave.len() as f64 / total;
            let first = w * wave_runs;
            let parts: Vec<Part> = wave
                .chunks(part_runs)
                .enumerate()
                .map(|(p, chunk)| {
                    let at = first + p * part_runs;
                    let part = &consts[at..at + chunk.len()];
                    self.upload(chunk, part, &variant, &batch)
                })
                .collect();
            self.advance(&parts, &pipeline, &grid, &|f| {
                progress((done + f * wave.len() as f64) / total)
            })?;
            out.extend(self.read_back(&parts, &grid, &state)?);
            progress((done / total) + share);
        }
        Ok(out)
    }

    /// The device's failure, where it has failed.
    fn check(&self) -> Result<(), DeviceError> {
        let failure = self.failure.lock().unwrap_or_else(|p| p.into_inner());
        match &*failure {
            Some(reason) => Err(DeviceError::Lost {
                adapter: self.info.name.clone(),
                reason: reason.clone(),
            }),
            None => Ok(()),
        }
    }

    /// The batch's shared constants, one copy (those of its first run: a
    /// member that differs anywhere is read per run instead).
    fn batch_buffer(&self, consts: &[f64]) -> wgpu::Buffer {
        let mut image = Vec::new();
        self.push(&mut image, consts);
        self.buffer_with("batch", &image, wgpu::BufferUsages::STORAGE)
    }

    /// A buffer holding `contents`, written through the queue (wgpu's
    /// `create_buffer_init` maps it at creation and panics where the device
    /// is lost; a write is an error the device keeps, [`Kernel::check`]).
    fn buffer_with(&self, label: &str, contents: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
        let align = wgpu::COPY_BUFFER_ALIGNMENT as usize;
        let size = contents.len().div_ceil(align).max(1) * align;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size as u64,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // Images are whole 4- or 8-byte elements; an empty one leaves the
        // buffer as created, zeroed.
        assert_eq!(contents.len() % align, 0, "{label}: not whole words");
        self.queue.write_buffer(&buffer, 0, contents);
        buffer
    }

    /// Appends elements, rounded once to the kernel's precision, to an image.
    fn push(&self, image: &mut Vec<u8>, elements: &[f64]) {
        match self.precision {
            Precision::F32 => layout::push::<f32>(image, elements),
            Precision::F64 => layout::push::<f64>(image, elements),
        }
    }

    /// Packs every run's varying constants and initial state (in parallel)
    /// and uploads them.
    fn upload(
        &self,
        models: &[Model],
        consts: &[Vec<f64>],
        variant: &Variant,
        batch: &wgpu::Buffer,
    ) -> Part {
        let state = variant.state();
        let images: Vec<(Vec<u8>, Vec<u8>)> = models
            .par_iter()
            .zip(consts)
            .map(|(m, c)| {
                let (mut per_run, mut initial) = (Vec::new(), Vec::new());
                self.push(&mut per_run, &variant.varying.pick(c));
                self.push(&mut initial, &state.initial(m));
                (per_run, initial)
            })
            .collect();
        let consts: Vec<u8> = images.iter().flat_map(|(c, _)| c.iter().copied()).collect();
        let states: Vec<u8> = images.iter().flat_map(|(_, s)| s.iter().copied()).collect();
        let consts = self.buffer_with("per_run", &consts, wgpu::BufferUsages::STORAGE);
        let states = self.buffer_with(
            "states",
            &states,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        );
        let span = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("span"),
            size: std::mem::size_of::<Span>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("runs"),
            layout: &self.bind_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: batch.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: states.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: span.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: consts.as_entire_binding(),
                },
            ],
        });
        Part {
            runs: models.len(),
            states,
            span,
            bind,
            _consts: consts,
        }
    }

    /// Every part over the whole time span, one submission per time chunk,
    /// each sized from the last one's wall time to about [`DISPATCH_TARGET`].
    fn advance(
        &self,
        parts: &[Part],
        pipeline: &wgpu::ComputePipeline,
        grid: &Grid,
        progress: &dyn Fn(f64),
    ) -> Result<(), DeviceError> {
        let steps = grid.steps as u32;
        let cap = max_steps(self.info.device_type);
        let mut k0 = 0u32;
        let mut chunk = FIRST_STEPS.min(steps);
        while k0 < steps {
            if window_starts(grid).contains(&k0) {
                chunk = chunk.min(FIRST_STEPS);
            }
            let k1 = chunk_end(k0, chunk, steps, grid);
            let mut encoder = self.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(pipeline);
                for p in parts {
                    let span = Span {
                        k0,
                        k1,
                        runs: p.runs as u32,
                        one: layout::ONE,
                    };
                    self.queue
                        .write_buffer(&p.span, 0, bytemuck::bytes_of(&span));
                    pass.set_bind_group(0, &p.bind, &[]);
                    pass.dispatch_workgroups((p.runs as u32).div_ceil(WORKGROUP), 1, 1);
                }
            }
            let start = Instant::now();
            let index = self.queue.submit([encoder.finish()]);
            self.wait(index)?;
            let took = start.elapsed().as_secs_f64().max(1e-6);
            let scale = (DISPATCH_TARGET.as_secs_f64() / took).clamp(0.25, MAX_GROWTH);
            chunk = ((f64::from(k1 - k0) * scale) as u32).clamp(1, cap);
            k0 = k1;
            progress(f64::from(k0) / f64::from(steps));
        }
        Ok(())
    }

    /// Waits for submission `index`: at most [`DISPATCH_TIMEOUT`], then the
    /// device is hung; a device lost meanwhile is an error too.
    fn wait(&self, index: wgpu::SubmissionIndex) -> Result<(), DeviceError> {
        let polled = self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: Some(DISPATCH_TIMEOUT),
        });
        self.check()?;
        match polled {
            Ok(_) => Ok(()),
            Err(wgpu::PollError::Timeout) => Err(DeviceError::Hung {
                adapter: self.info.name.clone(),
                seconds: DISPATCH_TIMEOUT.as_secs(),
            }),
            Err(e) => Err(DeviceError::Lost {
                adapter: self.info.name.clone(),
                reason: e.to_string(),
            }),
        }
    }

    /// Copies every part's states to the host and reduces them to outcomes.
    fn read_back(
        &self,
        parts: &[Part],
        grid: &Grid,
        state: &StateLayout,
    ) -> Result<Vec<Outcome>, DeviceError> {
        let run_bytes = state.elements() * element_bytes(self.precision);
        let mut encoder = self.device.create_command_encoder(&Default::default());
        let staging: Vec<wgpu::Buffer> = parts
            .iter()
            .map(|p| {
                let size = (p.runs * run_bytes) as u64;
                let b = self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback"),
                    size,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                encoder.copy_buffer_to_buffer(&p.states, 0, &b, 0, size);
                b
            })
            .collect();
        let index = self.queue.submit([encoder.finish()]);
        for b in &staging {
            let failure = self.failure.clone();
            b.map_async(wgpu::MapMode::Read, .., move |r| {
                if let Err(e) = r {
                    let mut f = failure.lock().unwrap_or_else(|p| p.into_inner());
                    f.get_or_insert(format!("mapping the readback buffer: {e}"));
                }
            });
        }
        self.wait(index)?;
        let mut out = Vec::new();
        for b in &staging {
            let view = b
                .get_mapped_range(..)
                .expect("the readback buffer is mapped");
            out.par_extend(view.par_chunks_exact(run_bytes).map(|bytes| {
                let v = match self.precision {
                    Precision::F32 => layout::read::<f32>(bytes),
                    Precision::F64 => layout::read::<f64>(bytes),
                };
                state.outcome(&v, grid, self.precision)
            }));
        }
        Ok(out)
    }
}

/// The first steps of the grid's shift windows.
fn window_starts(grid: &Grid) -> [u32; 2] {
    grid.windows.map(|(k0, _)| k0 as u32)
}

/// The end of a dispatch of `chunk` steps from `k0`: cut where a shift window
/// begins, so that cheap flat steps never size a dispatch of dear ones.
fn chunk_end(k0: u32, chunk: u32, steps: u32, grid: &Grid) -> u32 {
    let end = (k0 + chunk).min(steps);
    window_starts(grid)
        .into_iter()
        .filter(|&w| w > k0 && w < end)
        .fold(end, u32::min)
}

/// One part of a batch on the device.
struct Part {
    runs: usize,
    states: wgpu::Buffer,
    span: wgpu::Buffer,
    bind: wgpu::BindGroup,
    _consts: wgpu::Buffer,
}

fn element_bytes(p: Precision) -> usize {
    match p {
        Precision::F32 => std::mem::size_of::<f32>(),
        Precision::F64 => std::mem::size_of::<f64>(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            dt: 1e-3,
            steps: 60_000,
            windows: [(8_000, 20_000), (38_000, 50_000)],
            record: crate::metrics::Record::all(),
        }
    }

    #[test]
    fn a_dispatch_ends_where_a_shift_window_begins() {
        let g = grid();
        assert_eq!(chunk_end(0, 32, 60_000, &g), 32);
        assert_eq!(chunk_end(7_990, 4_096, 60_000, &g), 8_000);
        // From the window start on, the dispatch runs on into the window.
        assert_eq!(chunk_end(8_000, 4_096, 60_000, &g), 12_096);
        assert_eq!(chunk_end(30_000, 20_000, 60_000, &g), 38_000);
        assert_eq!(chunk_end(59_990, 4_096, 60_000, &g), 60_000);
    }

    #[test]
    fn only_software_adapters_cap_the_steps_of_a_dispatch() {
        assert_eq!(max_steps(wgpu::DeviceType::Cpu), SOFTWARE_MAX_STEPS);
        for hardware in [
            wgpu::DeviceType::DiscreteGpu,
            wgpu::DeviceType::IntegratedGpu,
            wgpu::DeviceType::VirtualGpu,
            wgpu::DeviceType::Other,
        ] {
            assert_eq!(max_steps(hardware), u32::MAX);
        }
    }
}
