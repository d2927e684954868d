//! Fit plus full ANOVA of a 3-factor quadratic (10 terms) and cubic (20
//! terms) surface on 10^4, 10^5 and 10^6 rows.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use shiftsweep::rsm::data::Data;
use shiftsweep::rsm::{ModelChoice, analyse};
use shiftsweep::{rsm::Order, sweep::Coding};

fn data(rows: usize) -> Data {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let x: Vec<f64> = (0..rows * 3).map(|_| rng.random_range(-1.0..1.0)).collect();
    let y = x
        .chunks(3)
        .map(|r| (r[0] * 2.0).sin() * r[1] + r[2].powi(3) + rng.random_range(-0.01..0.01))
        .collect();
    Data::new(
        ["A", "B", "C"].map(String::from).to_vec(),
        vec![
            Coding {
                low: -1.0,
                high: 1.0
            };
            3
        ],
        x,
        y,
    )
}

fn fits(c: &mut Criterion) {
    let mut g = c.benchmark_group("fit_anova");
    g.sample_size(10);
    for rows in [10_000, 100_000, 1_000_000] {
        let d = data(rows);
        g.throughput(Throughput::Elements(rows as u64));
        for order in [Order::Quadratic, Order::Cubic] {
            g.bench_with_input(BenchmarkId::new(order.name(), rows), &d, |b, d| {
                b.iter(|| analyse(d, ModelChoice::Order(order), None).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, fits);
criterion_main!(benches);
