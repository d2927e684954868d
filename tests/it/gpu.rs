//! The WGSL kernel: its layouts against the host's, and its results against the
//! CPU twin and the f64 lockstep run. Naga checks run everywhere; the rest needs
//! a Vulkan (or Metal, DX12) adapter of any kind, lavapipe included, and says
//! "skipped" on stderr where there is none.

use std::path::Path;
use std::sync::OnceLock;

use shiftsweep::backend::{Backend, DeviceError};
use shiftsweep::gpu::layout::{Member, StateLayout, Varying};
use shiftsweep::gpu::{AdapterError, GpuLockstep, Kernel, Request, Variant, source};
use shiftsweep::integrate::consts::RunConsts;
use shiftsweep::integrate::{Precision, budget, lockstep};
use shiftsweep::metrics::{Metric, Outcome, Record, Response, Status};
use shiftsweep::model::{Model, Params};
use shiftsweep::sweep::SweepPlan;

fn parse(precision: Precision, variant: &Variant) -> naga::Module {
    let src = source(precision, variant);
    let module =
        naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&src)));
    module
}

/// (name, byte offset) of every member of the WGSL struct `name`, and its size.
fn members(module: &naga::Module, name: &str) -> (Vec<(String, usize)>, usize) {
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name} in the shader"));
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        panic!("{name} is not a struct")
    };
    let list = members
        .iter()
        .map(|m| (m.name.clone().unwrap(), m.offset as usize))
        .collect();
    (list, *span as usize)
}

/// The variants the kernel's checks cover: the general batch's and the
/// paper sweeps'.
fn scanned_variants() -> [Variant; 3] {
    [
        Variant::general(),
        variant_of("paper-upshift-bbd.toml"),
        variant_of("paper-downshift-bbd.toml"),
    ]
}

/// The variant a sweep's batch gets: its record, and the constants its runs
/// do not share.
fn variant_of(file: &str) -> Variant {
    let plan = load(file);
    let consts: Vec<Vec<f64>> = (0..plan.runs())
        .map(|r| RunConsts::new(&plan.model(r)).to_array())
        .collect();
    Variant {
        record: Record::of(&plan.responses),
        varying: Varying::of(&consts),
    }
}

/// (name, offset in elements) of flat members.
fn offsets(members: &[Member]) -> Vec<(String, usize)> {
    let mut o = 0;
    members
        .iter()
        .map(|m| {
            o += m.len;
            (m.name.to_string(), o - m.len)
        })
        .collect()
}

/// The shader parses and validates in both precisions and for the general
/// and the paper sweeps' variants, and its `Consts`, `PerRun`, `RunState`
/// and `Span` are laid out member for member as the host's layouts.
#[test]
fn wgsl_layouts_match() {
    let variants = scanned_variants();
    for (precision, bytes) in [(Precision::F32, 4), (Precision::F64, 8)] {
        for variant in &variants {
            let module = parse(precision, variant);
            let consts: Vec<(String, usize)> = RunConsts::<f32>::FIELDS
                .iter()
                .map(|(n, o)| (n.to_string(), *o))
                .collect();
            let per_run = offsets(&variant.varying.members());
            let state = StateLayout::of(&variant.record);
            for (name, host, len) in [
                ("Consts", consts, RunConsts::<f32>::LEN),
                (
                    "PerRun",
                    per_run,
                    variant
                        .varying
                        .pick(&vec![
                            0.0;
                            shiftsweep::integrate::consts::RunConsts::<u32>::LEN
                        ])
                        .len(),
                ),
                ("RunState", offsets(state.members()), state.elements()),
            ] {
                let (wgsl, size) = members(&module, name);
                let host: Vec<(String, usize)> =
                    host.into_iter().map(|(n, o)| (n, o * bytes)).collect();
                if !host.is_empty() {
                    assert_eq!(wgsl, host, "{name} in {precision:?}");
                }
                assert_eq!(size, len * bytes, "size of {name} in {precision:?}");
            }
            let (span, size) = members(&module, "Span");
            let names: Vec<&str> = span.iter().map(|(n, _)| n.as_str()).collect();
            assert_eq!(names, ["k0", "k1", "runs", "one"]);
            assert_eq!(size, std::mem::size_of::<shiftsweep::gpu::layout::Span>());
        }
    }
}

/// Every float a·b ± c (or c ± a·b, ±(a·b) ± c) inside one function of the
/// kernel: what a Vulkan driver may contract at will (naga emits no
/// NoContraction), as "function: expression".
fn unfused_multiply_adds(src: &str) -> Vec<String> {
    use naga::{BinaryOperator as B, Expression as E, UnaryOperator as U};
    let module = naga::front::wgsl::parse_str(src).unwrap();
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap();
    let functions = module.functions.iter().map(|(h, f)| (f, &info[h])).chain(
        module
            .entry_points
            .iter()
            .enumerate()
            .map(|(i, e)| (&e.function, info.get_entry_point(i))),
    );
    let mut found = Vec::new();
    for (f, fi) in functions {
        let is_float = |h: naga::Handle<naga::Expression>| {
            matches!(
                fi[h].ty.inner_with(&module.types).scalar_kind(),
                Some(naga::ScalarKind::Float)
            )
        };
        let is_product = |h: naga::Handle<naga::Expression>| {
            let h = match f.expressions[h] {
                E::Unary {
                    op: U::Negate,
                    expr,
                } => expr,
                _ => h,
            };
            matches!(
                f.expressions[h],
                E::Binary {
                    op: B::Multiply,
                    ..
                }
            )
        };
        for (h, e) in f.expressions.iter() {
            if let E::Binary {
                op: B::Add | B::Subtract,
                left,
                right,
            } = *e
                && is_float(h)
                && (is_product(left) || is_product(right))
            {
                found.push(format!("{}: {:?}", f.name.as_deref().unwrap_or("?"), h));
            }
        }
    }
    found
}

/// The kernel writes every multiply-add inside a function as `fma()`, in
/// both precisions and every variant the paper sweeps and the general batch
/// get, so a driver's contraction heuristics choose none of them (the CPU
/// twin fuses the same ones with `mul_add`). The scan itself finds the
/// forms it looks for, and no integer ones.
#[test]
fn every_multiply_add_is_fused() {
    let probe = "fn f(a: f32, b: f32, c: f32, i: u32) -> f32 {\n\
                 let p = a * b;\n\
                 let u = i * 4u + 1u;\n\
                 return (p + c) + (c - -(a * c)) + fma(a, b, c) + f32(u);\n}";
    assert_eq!(unfused_multiply_adds(probe).len(), 2, "{probe}");
    let variants = scanned_variants();
    for precision in [Precision::F32, Precision::F64] {
        for variant in &variants {
            let left = unfused_multiply_adds(&source(precision, variant));
            assert!(
                left.is_empty(),
                "{precision:?}: a·b ± c left to the driver: {left:?}"
            );
        }
    }
}

/// 32-bit values an invocation holds across the step loop: its private
/// variables and the entry point's locals, by type size.
fn private_state(module: &naga::Module) -> usize {
    let size = |ty: naga::Handle<naga::Type>| module.types[ty].inner.size(module.to_ctx()) as usize;
    let globals: usize = module
        .global_variables
        .iter()
        .filter(|(_, g)| g.space == naga::AddressSpace::Private)
        .map(|(_, g)| size(g.ty))
        .sum();
    let entry = module
        .entry_points
        .iter()
        .find(|e| e.name == "advance")
        .expect("the entry point");
    let locals: usize = entry
        .function
        .local_variables
        .iter()
        .map(|(_, v)| size(v.ty))
        .sum();
    (globals + locals) / 4
}

/// The largest function's locals, in 32-bit values, and its name: live while
/// it runs, on top of the private state.
fn largest_locals(module: &naga::Module) -> (String, usize) {
    let size = |ty: naga::Handle<naga::Type>| module.types[ty].inner.size(module.to_ctx()) as usize;
    module
        .functions
        .iter()
        .map(|(_, f)| {
            let n: usize = f.local_variables.iter().map(|(_, v)| size(v.ty)).sum();
            (f.name.clone().unwrap_or_default(), n / 4)
        })
        .max_by_key(|(_, n)| *n)
        .unwrap_or_default()
}

/// Registers an NVIDIA thread may use (PTX's limit on every recent GPU, the
/// H100's included).
const REGISTERS: usize = 255;

/// The 32-bit values an invocation may hold across the step loop, in its
/// precision: the registers less what the flat step (> 99 % of steps) holds
/// on top of the state at its widest point, the fourth RK4 stage: the result
/// it builds (`Sub`: end state, carry, end controls, energy), the third
/// stage's evaluation (`Eval`: derivatives and signals), the stage's argument
/// (N reals) and its controls. All but the argument are counted from the
/// module's own types, so the budget follows them; the located switch's rarer
/// path may hold more and spill there.
fn state_budget(module: &naga::Module) -> usize {
    let size = |name: &str| {
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("the kernel has no type {name}"));
        ty.inner.size(module.to_ctx()) as usize
    };
    // `Regime` is four reals in either precision.
    let real = size("Regime") / 4;
    let stage = size("Sub") + size("Eval") + size("Controls") + shiftsweep::model::ix::N * real;
    REGISTERS - stage / 4
}

/// The paper sweeps' kernels, f32 and f64, hold no more private state than
/// their budget (`state_budget`: 187 32-bit values in f32, 119 in f64, each
/// f64 two registers), the largest function's locals printed beside them.
/// The general kernel, everything recorded and every constant per run,
/// holds more than either.
#[test]
fn private_state_fits_the_budget() {
    let general = private_state(&parse(Precision::F32, &Variant::general()));
    eprintln!("general kernel: {general} private 32-bit values");
    for precision in [Precision::F32, Precision::F64] {
        for file in ["paper-upshift-bbd.toml", "paper-downshift-bbd.toml"] {
            let module = parse(precision, &variant_of(file));
            let n = private_state(&module);
            let budget = state_budget(&module);
            let (name, locals) = largest_locals(&module);
            eprintln!(
                "{file}, {precision:?}: {n} private 32-bit values (budget {budget}); the \
                 largest function's locals ({name}): {locals}"
            );
            assert!(
                n <= budget,
                "{file}, {precision:?}: {n} private 32-bit values, over {budget}"
            );
            if precision == Precision::F32 {
                assert!(general > n, "the general kernel keeps more than {file}");
            }
        }
    }
}

/// Where an expression of `f` indexes at run time (`a[i]`, i not a literal)
/// an array that is not in a storage or uniform buffer: a private variable,
/// a local, an argument or a value. A driver keeps such an array in local
/// memory, not in registers.
fn dynamic_private_indices(module: &naga::Module, f: &naga::Function) -> Vec<String> {
    use naga::Expression as E;
    let in_buffer = |mut h: naga::Handle<naga::Expression>| loop {
        match f.expressions[h] {
            E::Access { base, .. } | E::AccessIndex { base, .. } => h = base,
            E::Load { pointer } => h = pointer,
            E::GlobalVariable(g) => {
                break matches!(
                    module.global_variables[g].space,
                    naga::AddressSpace::Storage { .. } | naga::AddressSpace::Uniform
                );
            }
            _ => break false,
        }
    };
    f.expressions
        .iter()
        .filter_map(|(h, e)| match *e {
            E::Access { base, .. } if !in_buffer(base) => {
                Some(format!("{}: {h:?}", f.name.as_deref().unwrap_or("?")))
            }
            _ => None,
        })
        .collect()
}

/// Every private array of the kernel is indexed by a literal (the marked
/// loops are written out, `guard_at` picks its guard by selects), in both
/// precisions and the variants the paper sweeps and the general batch get;
/// the scan finds the form it looks for on a probe.
#[test]
fn no_private_array_is_indexed_at_run_time() {
    let probe = "@group(0) @binding(0) var<storage, read> b: array<f32, 4>;\n\
                 fn f(a: array<f32, 3>, i: u32) -> f32 {\n\
                 var v = a;\n\
                 return v[i] + a[1] + b[i];\n}";
    let module = naga::front::wgsl::parse_str(probe).expect("the probe parses");
    let found: usize = module
        .functions
        .iter()
        .map(|(_, f)| dynamic_private_indices(&module, f).len())
        .sum();
    assert_eq!(found, 1, "{probe}");
    let variants = scanned_variants();
    for precision in [Precision::F32, Precision::F64] {
        for variant in &variants {
            let module = parse(precision, variant);
            let functions = module.functions.iter().map(|(_, f)| f);
            let entries = module.entry_points.iter().map(|e| &e.function);
            let found: Vec<String> = functions
                .chain(entries)
                .flat_map(|f| dynamic_private_indices(&module, f))
                .collect();
            assert!(
                found.is_empty(),
                "{precision:?}: indexed at run time: {found:?}"
            );
        }
    }
}

/// The kernel's value of a named `const` (a literal), from the naga module.
fn constant(module: &naga::Module, name: &str) -> f64 {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("the kernel has no const {name}"));
    match module.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::Bool(b)) => f64::from(u8::from(b)),
        naga::Expression::Literal(naga::Literal::U32(v)) => f64::from(v),
        naga::Expression::Literal(naga::Literal::F32(v)) => f64::from(v),
        naga::Expression::Literal(naga::Literal::F64(v)) => v,
        naga::Expression::Literal(naga::Literal::AbstractFloat(v)) => v,
        naga::Expression::Literal(naga::Literal::AbstractInt(v)) => v as f64,
        ref e => panic!("const {name} is not a literal: {e:?}"),
    }
}

/// The WGSL index constants and markers are hand copies of the host's: each
/// must equal its `ix::*`, `sig::*` or `metrics::*` original.
#[test]
fn kernel_constants_match_the_host() {
    use shiftsweep::model::ix;
    use shiftsweep::model::rhs::sig;
    let state = [
        ("TE1", ix::TE1),
        ("TE2", ix::TE2),
        ("OMEGA_E", ix::OMEGA_E),
        ("PHI_IN", ix::PHI_IN),
        ("OMEGA_S", ix::OMEGA_S),
        ("OMEGA_C", ix::OMEGA_C),
        ("DELTA", ix::DELTA),
        ("PHI1", ix::PHI1),
        ("PHI2", ix::PHI2),
        ("OMEGA_M1", ix::OMEGA_M1),
        ("OMEGA_M2", ix::OMEGA_M2),
        ("N", ix::N),
    ];
    let signals = [
        ("SIG_ENGINE_SPEED", sig::ENGINE_SPEED),
        ("SIG_INPUT_TORQUE", sig::INPUT_TORQUE),
        ("SIG_ROTOR_SPEED", sig::ROTOR_SPEED),
        ("SIG_ROTOR2_SPEED", sig::ROTOR2_SPEED),
        ("SIG_OUTPUT_TORQUE", sig::OUTPUT_TORQUE),
        ("SIG_FRICTION_TORQUE", sig::FRICTION_TORQUE),
        ("SIG_OWC_TORQUE", sig::OWC_TORQUE),
        ("SIG_THRUST", sig::THRUST),
        ("SIG_RING2_SPEED", sig::RING2_SPEED),
        ("SIG_PRESSURE", sig::PRESSURE),
        ("SIG_ENGINE_TORQUE", sig::ENGINE_TORQUE),
    ];
    assert_eq!(signals.len(), sig::N);
    for precision in [Precision::F32, Precision::F64] {
        let module = parse(precision, &Variant::general());
        for (name, v) in state.iter().chain(&signals) {
            assert_eq!(
                constant(&module, name),
                *v as f64,
                "{name} in {precision:?}"
            );
        }
        assert_eq!(
            constant(&module, "NOT_SAMPLED"),
            shiftsweep::metrics::NOT_SAMPLED,
            "NOT_SAMPLED in {precision:?}"
        );
        assert_eq!(
            constant(&module, "UNSET"),
            shiftsweep::metrics::UNSET,
            "UNSET in {precision:?}"
        );
        use shiftsweep::integrate::lockstep as ls;
        for (name, v) in [
            ("OWC_FREE", ls::OWC_FREE),
            ("OWC_LOADED", ls::OWC_LOADED),
            ("OWC_SEPARATING", ls::OWC_SEPARATING),
            ("PASSES", ls::PASSES as f64),
            ("LOCATE_ITERATIONS", ls::LOCATE_ITERATIONS as f64),
            ("GUARDS", ls::GUARDS as f64),
            ("KINKS", shiftsweep::integrate::consts::KINKS as f64),
        ] {
            assert_eq!(constant(&module, name), v, "{name} in {precision:?}");
        }
        let compensated = match precision {
            Precision::F32 => <f32 as shiftsweep::integrate::lanes::Element>::COMPENSATED,
            Precision::F64 => <f64 as shiftsweep::integrate::lanes::Element>::COMPENSATED,
        };
        assert_eq!(
            constant(&module, "COMPENSATED"),
            f64::from(u8::from(compensated)),
            "COMPENSATED in {precision:?}"
        );
    }
}

/// A kernel on any adapter, software ones included; None (and a note) where
/// the machine has none at all.
pub fn kernel(precision: Precision) -> Option<Kernel> {
    match shiftsweep::gpu::adapter::choose(Request::Gpu, None, precision) {
        Ok(a) => Some(Kernel::new(a, precision).expect("the adapter opens")),
        Err(AdapterError::None) => {
            crate::common::skip_gpu("no Vulkan, Metal or DX12 adapter on this machine");
            None
        }
        Err(AdapterError::NoF64 { adapter }) => {
            // A missing feature, not a missing adapter: skipped even where
            // the GPU is required.
            eprintln!("skipped: adapter {adapter} lacks SHADER_F64 or SHADER_INT64");
            None
        }
        Err(e) => panic!("{e}"),
    }
}

fn gpu(precision: Precision) -> Option<&'static GpuLockstep> {
    static F32: OnceLock<Option<GpuLockstep>> = OnceLock::new();
    static F64: OnceLock<Option<GpuLockstep>> = OnceLock::new();
    let cell = match precision {
        Precision::F32 => &F32,
        Precision::F64 => &F64,
    };
    cell.get_or_init(|| kernel(precision).map(|k| GpuLockstep::with_parts(k, usize::MAX)))
        .as_ref()
}

fn load(file: &str) -> SweepPlan {
    SweepPlan::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("sweeps")
            .join(file),
    )
    .unwrap()
}

fn plan_models(file: &str) -> Vec<Model> {
    let plan = load(file);
    (0..plan.runs()).map(|r| plan.model(r)).collect()
}

/// The seed's 34 strategies with the governor's commands saturating (both
/// limits reached and left, sliding along them: MODEL.md §6a).
fn saturating_models() -> Vec<Model> {
    let mut out = plan_models("paper-upshift-bbd.toml");
    out.extend(plan_models("paper-downshift-bbd.toml"));
    out.into_iter()
        .map(|m| {
            let mut p = m.params;
            for o in [
                "engine.governor.kp=4",
                "engine.governor.ki=2",
                "engine.fuel_max=0.62",
            ] {
                p.apply_override(o).unwrap();
            }
            Model::new(p).unwrap()
        })
        .collect()
}

/// `n` points drawn uniformly over a grid sweep's factor ranges.
fn random_points(file: &str, n: usize, seed: u64) -> Vec<Model> {
    shiftsweep::bench::points(&load(file), n, seed)
}

/// A batch that records a sweep's responses gives, for each of them, the
/// bits of the batch that records everything, on the CPU twin and on the
/// kernel on a software adapter (f32; within the f32 budget on a hardware
/// one), and None for the rest.
#[test]
fn recording_less_changes_no_recorded_bit() {
    let plan = load("upshift-grid.toml");
    let models = shiftsweep::bench::points(&plan, 40, 3);
    let record = Record::of(&plan.responses);
    let check = |some: &[Outcome], all: &[Outcome], what: &str| {
        for (a, b) in some.iter().zip(all) {
            assert_eq!(a.status, b.status, "{what}");
            for (i, (x, y)) in a.responses.iter().zip(&b.responses).enumerate() {
                if plan.responses.contains(&i) {
                    assert_eq!(
                        x.map(f64::to_bits),
                        y.map(f64::to_bits),
                        "{what}: response {i}"
                    );
                } else if record.keeps(shiftsweep::metrics::catalogue()[i]) {
                    assert_eq!(x, y, "{what}: response {i}");
                } else {
                    assert_eq!(*x, None, "{what}: response {i} not recorded");
                }
            }
        }
    };
    let cpu = shiftsweep::backend::CpuLockstep {
        precision: Precision::F32,
    };
    check(
        &cpu.run_recording(&models, &record, &|_| {}).unwrap(),
        &cpu.run(&models, &|_| {}).unwrap(),
        "CPU twin",
    );
    let Some(g) = gpu(Precision::F32) else { return };
    let (some, all) = (
        g.run_recording(&models, &record, &|_| {}).unwrap(),
        g.run(&models, &|_| {}).unwrap(),
    );
    if g.is_software() {
        check(&some, &all, "kernel");
    } else {
        // Two variants are two compiled kernels, and a hardware driver may
        // contract a product handed across a function differently in each
        // (shaders/drivetrain.wgsl): the f32 budget there, not bits.
        let kept: Vec<Outcome> = all.into_iter().map(|o| o.keeping(&record)).collect();
        check_all(&models, &some, &kept, "kernel on a hardware adapter");
    }
}

/// Every run within the f32 budget of `high`.
fn check_all(models: &[Model], low: &[Outcome], high: &[Outcome], what: &str) {
    let failures: Vec<String> = models
        .iter()
        .enumerate()
        .filter_map(|(i, m)| {
            budget::check(m, &low[i], &high[i])
                .err()
                .map(|v| format!("run {i}: {v:#?}"))
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{what}: {} of {} runs out of budget:\n{}",
        failures.len(),
        models.len(),
        failures.join("\n")
    );
}

/// The kernel and the CPU twin, both f32, each within the f32 budget of the
/// f64 run: with every switch located, a switch that moves between precisions
/// shows in the event times, and the budget allows for it from there.
fn check_against_f64(
    models: &[Model],
    kernel: &[Outcome],
    twin: &[Outcome],
    exact: &[Outcome],
    what: &str,
) {
    check_all(models, kernel, exact, &format!("{what}, kernel vs f64"));
    check_all(models, twin, exact, &format!("{what}, twin vs f64"));
}

/// Kernel f32 against the CPU twin f32 and against the f64 lockstep run, on
/// both paper sweeps and on 256 random points of the grid ranges.
#[test]
fn kernel_matches_twin_and_budget() {
    let Some(g) = gpu(Precision::F32) else { return };
    let mut sets = vec![
        ("paper upshift", plan_models("paper-upshift-bbd.toml")),
        ("paper downshift", plan_models("paper-downshift-bbd.toml")),
    ];
    sets.push(("upshift grid", random_points("upshift-grid.toml", 128, 11)));
    sets.push((
        "downshift grid",
        random_points("downshift-grid.toml", 128, 12),
    ));
    sets.push(("saturating governor", saturating_models()));
    for (what, models) in &sets {
        let k = g.run(models, &|_| {}).unwrap();
        let twin = lockstep::run(models, Precision::F32).unwrap();
        let exact = lockstep::run(models, Precision::F64).unwrap();
        let same = k.iter().zip(&twin).filter(|(a, b)| a == b).count();
        eprintln!(
            "{what}: {same} of {} runs bit-identical to the CPU twin",
            models.len()
        );
        check_all(models, &k, &twin, &format!("{what}, kernel vs twin"));
        check_against_f64(models, &k, &twin, &exact, what);
    }
}

/// `no_lock` and `non_finite` (a step of 0.1 s, unstable: the state
/// overflows in both precisions) come back from the kernel as from the CPU,
/// in f32 and in f64, whose non-finite test reads the exponent bits.
#[test]
fn kernel_statuses() {
    let model = |o: &str| {
        let mut p = Params::default();
        p.apply_override(o).unwrap();
        Model::new(p).unwrap()
    };
    let models = [model("clutch.pressure_max=2e5"), model("sim.dt=0.1")];
    for precision in [Precision::F32, Precision::F64] {
        let Some(g) = gpu(precision) else { continue };
        check_statuses(g, &models, precision);
    }
}

fn check_statuses(g: &GpuLockstep, models: &[Model], precision: Precision) {
    for (m, status) in models.iter().zip([Status::NoLock, Status::NonFinite]) {
        let k = g.run(std::slice::from_ref(m), &|_| {}).unwrap().remove(0);
        let cpu = lockstep::run(std::slice::from_ref(m), precision)
            .unwrap()
            .remove(0);
        assert_eq!(k.status, status, "kernel, {precision:?}");
        assert_eq!(cpu.status, status, "CPU twin, {precision:?}");
        assert_eq!(
            k.responses.iter().map(Option::is_some).collect::<Vec<_>>(),
            cpu.responses
                .iter()
                .map(Option::is_some)
                .collect::<Vec<_>>()
        );
    }
}

/// A device lost (destroyed here, as a driver reset does) fails the batch
/// with an error naming the adapter, instead of a panic or garbage.
#[test]
fn a_lost_device_is_an_error_naming_the_adapter() {
    let Some(k) = kernel(Precision::F32) else {
        return;
    };
    let name = k.info().name.clone();
    k.destroy();
    let g = GpuLockstep::with_parts(k, usize::MAX);
    let models = random_points("upshift-grid.toml", 3, 1);
    match g.run(&models, &|_| {}) {
        Err(DeviceError::Lost { adapter, reason }) => {
            assert_eq!(adapter, name);
            eprintln!("lost: {reason}");
        }
        other => panic!("expected a lost device, got {other:?}"),
    }
}

/// A batch split over parts of 7 runs (several buffers and dispatches) gives
/// the bits of the same batch in one part.
#[test]
fn split_batch_equals_one_batch() {
    let Some(k) = kernel(Precision::F32) else {
        return;
    };
    let models = random_points("upshift-grid.toml", 30, 5);
    let small = GpuLockstep::with_parts(k, 7);
    let split = small.run(&models, &|_| {}).unwrap();
    let whole = gpu(Precision::F32).unwrap().run(&models, &|_| {}).unwrap();
    assert_eq!(split, whole);
}

/// How far two f64 lockstep runs of one model may differ in `response`
/// (value `value`) when their roundings differ (the CPU twin fuses its
/// multiply-adds, the kernel's driver may not): the f32 budget at f64's unit
/// roundoff (× 2⁻²⁹), plus what that leaves out. f64 sums its updates
/// without compensation (`Element::COMPENSATED`), so a state drifts by up
/// to N·u of its scale over the N steps of a run (6.7e-12 at 1 ms), and so
/// may a signal's extreme, by N·u·C_s (the scaled budget's drift is
/// relative to the response's value, for an overshoot far below its
/// signal's), times the budget's factor 7 for the amplification through the
/// lightly damped modes and, since MODEL.md §6a, the governor's loop (an
/// overshoot of the rotor speed under a saturating governor measured 2.5
/// N·u·C_s apart on lavapipe); a rate by that over dt.
pub fn f64_twin_tolerance(m: &Model, response: Response, value: f64) -> f64 {
    let scaled =
        budget::f32_tolerance(m, response, value, 0.0) * f64::EPSILON / f64::from(f32::EPSILON);
    let drift = 7.0 * m.params.steps() as f64 * f64::EPSILON / 2.0;
    match response {
        Response::Signal { signal, metric, .. } => {
            let c = budget::condition_scales(m)[signal];
            let per = if metric == Metric::PeakRate {
                m.params.dt
            } else {
                1.0
            };
            scaled + drift * c / per
        }
        Response::Event { .. } => scaled,
    }
}

/// The f64 kernel (where the adapter has SHADER_F64) against the f64 CPU twin,
/// within [`f64_twin_tolerance`], event times included.
#[test]
fn f64_kernel_matches_twin() {
    let Some(g) = gpu(Precision::F64) else { return };
    let models = random_points("upshift-grid.toml", 32, 9);
    let k = g.run(&models, &|_| {}).unwrap();
    let twin = lockstep::run(&models, Precision::F64).unwrap();
    let cat = shiftsweep::metrics::catalogue();
    for ((m, a), b) in models.iter().zip(&k).zip(&twin) {
        assert_eq!(a.status, b.status);
        for (r, (x, y)) in cat.iter().zip(a.responses.iter().zip(&b.responses)) {
            match (x, y, r) {
                (Some(x), Some(y), _) => {
                    let tol = f64_twin_tolerance(m, *r, *y);
                    assert!(
                        (x - y).abs() <= tol,
                        "{}: {x} vs {y} (tolerance {tol:e})",
                        r.name()
                    );
                }
                _ => assert_eq!(x, y, "{}", r.name()),
            }
        }
    }
}
