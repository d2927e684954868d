//! The lockstep integrator, f32 and f64: 256 lanes, 60 s at dt = 1e-3, on all
//! cores. Throughput is reported in lane-steps (one RK4 step of one run).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use shiftsweep::integrate::{Precision, lockstep};
use shiftsweep::model::{Model, Params};

const LANES: usize = 256;

/// 256 upshift timings spread over the seed's Table 4 ranges.
fn models() -> Vec<Model> {
    (0..LANES)
        .map(|i| {
            let f = i as f64 / (LANES - 1) as f64;
            let p = Params {
                up_fue2_start: 15.0 + 3.0 * f,
                up_hyd_start: 12.0 + (f * 7.0).fract(),
                up_pit2_start: 9.0 + 3.0 * (f * 13.0).fract(),
                ..Params::default()
            };
            Model::new(p).expect("valid timings")
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let models = models();
    let steps = models[0].params.steps();
    let mut g = c.benchmark_group("lockstep_256_lanes_60s");
    g.sample_size(10);
    g.throughput(Throughput::Elements((LANES * steps) as u64));
    g.bench_function("f32", |b| {
        b.iter(|| lockstep::run(&models, Precision::F32).unwrap())
    });
    g.bench_function("f64", |b| {
        b.iter(|| lockstep::run(&models, Precision::F64).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
