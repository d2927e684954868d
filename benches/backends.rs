//! The CPU and GPU backends on the same plan: runs of the shipped upshift grid's
//! factor ranges, 60 s at dt = 1e-3. Throughput is in lane-steps (one RK4 step
//! of one run); runs/s is that over 60,000. The GPU is any wgpu adapter
//! (lavapipe where there is no GPU), named on stderr; `SHIFTSWEEP_BENCH_RUNS`
//! sets the batch (default 1024 on a hardware GPU, 64 on a software one).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use shiftsweep::backend::{Backend, CpuLockstep};
use shiftsweep::gpu::{GpuLockstep, Request};
use shiftsweep::integrate::Precision;
use shiftsweep::sweep::SweepPlan;

fn bench(c: &mut Criterion) {
    let plan = SweepPlan::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/upshift-grid.toml"),
    )
    .expect("the shipped grid loads");
    let gpu = match GpuLockstep::open(Request::Gpu, None, Precision::F32) {
        Ok(g) => Some(g),
        Err(e) => {
            eprintln!("no GPU backend: {e}");
            None
        }
    };
    let default_runs = match &gpu {
        Some(g) if !g.is_software() => 1024,
        _ => 64,
    };
    let runs = std::env::var("SHIFTSWEEP_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default_runs);
    let models = shiftsweep::bench::points(&plan, runs, 0x5eed);
    let steps = models[0].params.steps();
    let cpu = CpuLockstep {
        precision: Precision::F32,
    };
    let mut backends: Vec<&dyn Backend> = vec![&cpu];
    if let Some(g) = &gpu {
        backends.push(g);
    }
    let mut group = c.benchmark_group(format!("backends_{runs}_runs_60s"));
    group.sample_size(10);
    group.throughput(Throughput::Elements((runs * steps) as u64));
    for b in backends {
        eprintln!("{}: {}", b.name(), b.adapter());
        group.bench_function(b.name(), |bench| {
            bench.iter(|| b.run(&models, &|_| {}).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
