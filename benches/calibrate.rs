//! The calibration benchmark: 6 parameters fitted to 17 tests × 6
//! responses (the seed's Box–Behnken upshift design, simulated at a known
//! truth, f64) from 8 starts on the CPU backend: one `calibrate` call per
//! sample, the wall time, batches and runs of the whole fit.

use criterion::{Criterion, criterion_group, criterion_main};
use shiftsweep::backend::CpuLockstep;
use shiftsweep::calibrate::{self, file::CalibrationProblem};
use shiftsweep::integrate::Precision;
use shiftsweep::sweep::SweepPlan;
use shiftsweep::sweep::run::{self as sweep_run, Options};

/// Six parameters these responses determine (every singular value of the
/// scaled Jacobian above 1e-4 of the largest): not the input-shaft damping,
/// which they do not see, nor μ_d with the pressure gain, of which only the
/// product enters (both would make the fit crawl along a ridge instead).
const TRUTH: [(&str, f64); 6] = [
    ("clutch.mu_dynamic", 0.085),
    ("engine.lag", 0.17),
    ("engine.inertia", 1.1),
    ("input_shaft.stiffness", 3.2e4),
    ("mast.damping", 7.5e3),
    ("rotor.inertia", 1400.0),
];

/// μ_s above every μ_d of the box (up to 2 × 0.085), in the truth and in
/// the calibration's fixed model, so no start is an impossible parameter set.
const MU_STATIC: &str = "\"clutch.mu_static\" = 0.2";

const RESPONSES: &str = "[\"up.engine_speed.overshoot\", \"up.input_torque.overshoot\", \
    \"up.output_torque.overshoot\", \"up.friction_torque.overshoot\", \"up.clutch_energy\", \"up.lock_time\"]";

fn problem(dir: &std::path::Path) -> CalibrationProblem {
    let shipped = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/paper-upshift-bbd.toml"),
    )
    .unwrap();
    // The seed's 17 design points, at the truth, recording six responses.
    let design =
        &shipped[shipped.find("[[factor]]").unwrap()..shipped.find("# How `optimize`").unwrap()];
    let model: String = TRUTH
        .iter()
        .map(|(k, v)| format!("\"{k}\" = {v:?}\n"))
        .collect();
    let spec = format!(
        "name = \"truth\"\nresponses = {RESPONSES}\n[model]\n{MU_STATIC}\n{model}\n{design}"
    );
    let plan = SweepPlan::parse(&spec, "truth.toml").unwrap();
    let backend = CpuLockstep {
        precision: Precision::F64,
    };
    sweep_run::run(&plan, &backend, &Options::default(), &dir.join("tests.csv")).unwrap();
    let parameters: String = TRUTH
        .iter()
        .map(|(k, v)| {
            format!(
                "[[parameter]]\nkey = \"{k}\"\nlow = {:?}\nhigh = {:?}\nstart = {:?}\nscale = \"log\"\n",
                0.5 * v,
                2.0 * v,
                1.2 * v
            )
        })
        .collect();
    let cal = format!(
        "name = \"bench\"\n[model]\n{MU_STATIC}\n[[factor]]\nname = \"tha\"\nkey = \"schedule.up.fue2.start\"\n\
         [[factor]]\nname = \"thb\"\nkey = \"schedule.up.hyd.start\"\n\
         [[factor]]\nname = \"thc\"\nkey = \"schedule.up.pit2.start\"\n{parameters}\
         [data]\nfile = \"tests.csv\"\n[calibrate]\nstarts = 8\n"
    );
    std::fs::write(dir.join("cal.toml"), cal).unwrap();
    CalibrationProblem::load(&dir.join("cal.toml")).unwrap()
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let problem = problem(dir.path());
    let backend = CpuLockstep {
        precision: Precision::F64,
    };
    let mut g = c.benchmark_group("calibrate");
    g.sample_size(10);
    g.bench_function("6 parameters, 17 tests x 6 responses, 8 starts, f64 cpu", |b| {
        b.iter(|| {
            let cal = calibrate::calibrate(&problem, &backend, false, &mut |_| {}).unwrap();
            eprintln!(
                "fit: {} batches, {} runs (largest batch {}), {:.1} s, {:.0} runs/s; best start {} after {} iterations ({})",
                cal.fit_work.batches,
                cal.fit_work.runs,
                cal.fit_work.largest_batch,
                cal.fit_work.wall_s,
                cal.fit_work.runs as f64 / cal.fit_work.wall_s,
                cal.best,
                cal.solution().iterations,
                cal.solution().stop.name()
            );
            cal
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
