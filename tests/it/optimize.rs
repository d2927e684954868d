//! The constrained optimiser on problems with known optima: convex and
//! non-convex objectives, bounds, linear constraints active and inactive, a
//! degenerate vertex, a nonlinear constraint, and an infeasible problem.

use shiftsweep::optimize::{FEASIBILITY, Linear, Problem, Solution, minimize};
use shiftsweep::robust::column::Column;
use shiftsweep::sweep::Coding;

fn optimum(problem: &Problem, starts: usize) -> (Vec<f64>, f64) {
    match minimize(problem, starts) {
        Solution::Optimum(o) => {
            // Every optimum is certified by its first-order optimality error.
            assert!(o.kkt <= 1e-6, "KKT residual {}", o.kkt);
            (o.x, o.value)
        }
        Solution::Infeasible { violation, .. } => panic!("reported infeasible ({violation})"),
    }
}

/// The optimiser's tolerance is 1e-8 on the KKT residual in coded units; a
/// solution's error is that over the curvature (≥ 0.5 here): 1e-6 leaves room
/// for finite-difference Hessians.
fn close(x: &[f64], want: &[f64]) {
    for (a, b) in x.iter().zip(want) {
        assert!((a - b).abs() <= 1e-6 * (1.0 + b.abs()), "{x:?} vs {want:?}");
    }
}

#[test]
fn interior_and_bound_optima_of_a_convex_quadratic() {
    let f = |x: &[f64]| (x[0] - 1.5).powi(2) + 2.0 * (x[1] + 0.5).powi(2) + 0.5 * x[0] * x[1];
    // Interior: ∇f = 0 at the solution of [[2, .5], [.5, 4]] x = [3, -2].
    let det = 2.0 * 4.0 - 0.25;
    let want = [
        (3.0 * 4.0 + 2.0 * 0.5) / det,
        (2.0 * -2.0 - 0.5 * 3.0) / det,
    ];
    let p = Problem {
        objective: &f,
        bounds: vec![Coding::new(-5.0, 5.0), Coding::new(-5.0, 5.0)],
        linear: vec![],
        nonlinear: vec![],
    };
    close(&optimum(&p, 1).0, &want);
    // x₀ ≤ 1 active: then x₁ minimises 2(x₁ + .5)² + .5x₁ → x₁ = −0.5 − 0.125.
    let p = Problem {
        objective: &f,
        bounds: vec![Coding::new(-5.0, 1.0), Coding::new(-5.0, 5.0)],
        linear: vec![],
        nonlinear: vec![],
    };
    close(&optimum(&p, 1).0, &[1.0, -0.625]);
}

#[test]
fn linear_constraints_active_and_inactive() {
    let f = |x: &[f64]| (x[0] - 1.0).powi(2) + (x[1] - 1.0).powi(2);
    let bounds = vec![Coding::new(-3.0, 3.0), Coding::new(-3.0, 3.0)];
    // x + y ≤ b.
    let sum_at_most = |b: f64| Problem {
        objective: &f,
        bounds: bounds.clone(),
        linear: vec![Linear {
            a: vec![1.0, 1.0],
            b,
        }],
        nonlinear: vec![],
    };
    // Active: x + y ≤ 1 → the projection (0.5, 0.5).
    close(&optimum(&sum_at_most(1.0), 1).0, &[0.5, 0.5]);
    // Inactive: x + y ≤ 5 → the free minimum (1, 1).
    close(&optimum(&sum_at_most(5.0), 1).0, &[1.0, 1.0]);
    // The seed's kind of ordering constraint, thb ≤ tha − 2, in actual units.
    let g = |x: &[f64]| (x[0] - 15.0).powi(2) + (x[1] - 14.0).powi(2);
    let order = Problem {
        objective: &g,
        bounds: vec![Coding::new(15.0, 18.0), Coding::new(12.0, 14.0)],
        linear: vec![Linear {
            a: vec![-1.0, 1.0],
            b: -2.0,
        }],
        nonlinear: vec![],
    };
    // On the line y = x − 2 the closest point to (15, 14) is (15.5, 13.5).
    close(&optimum(&order, 1).0, &[15.5, 13.5]);
}

#[test]
fn degenerate_vertex() {
    // x ≥ 0, y ≥ 0 and x + y ≥ 0 all active at the optimum (0, 0): three
    // constraints on two variables, the multipliers not unique.
    let f = |x: &[f64]| x[0] + 2.0 * x[1];
    let p = Problem {
        objective: &f,
        bounds: vec![Coding::new(0.0, 1.0), Coding::new(0.0, 1.0)],
        linear: vec![Linear {
            a: vec![-1.0, -1.0],
            b: 0.0,
        }],
        nonlinear: vec![],
    };
    let (x, v) = optimum(&p, 1);
    close(&x, &[0.0, 0.0]);
    assert!(v.abs() < 1e-6);
}

#[test]
fn nonlinear_constraint() {
    // min x + y on the unit disc: (−1/√2, −1/√2).
    let f = |x: &[f64]| x[0] + x[1];
    let disc = |x: &[f64]| x[0] * x[0] + x[1] * x[1] - 1.0;
    let p = Problem {
        objective: &f,
        bounds: vec![Coding::new(-2.0, 2.0), Coding::new(-2.0, 2.0)],
        linear: vec![],
        nonlinear: vec![&disc],
    };
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let (x, _) = optimum(&p, 1);
    close(&x, &[-r, -r]);
    assert!(disc(&x) <= FEASIBILITY);
}

#[test]
fn multistart_finds_the_global_minimum_of_a_non_convex_function() {
    // Two wells near x = ±1; the tilt makes x ≈ −1.0371 the global one. From
    // the centre and Sobol' starts the best is the left well.
    let f = |x: &[f64]| (x[0] * x[0] - 1.0).powi(2) + 0.3 * x[0] + (x[1] - 0.25).powi(2);
    let p = Problem {
        objective: &f,
        bounds: vec![Coding::new(-0.5, 2.0), Coding::new(-1.0, 1.0)],
        linear: vec![],
        nonlinear: vec![],
    };
    // On [−0.5, 2] the left well is cut off: the right one at 4x(x²−1) = −0.3.
    let right = newton(|x| 4.0 * x * (x * x - 1.0) + 0.3, 1.0);
    close(&optimum(&p, 1).0, &[right, 0.25]);
    let p = Problem {
        objective: &f,
        bounds: vec![Coding::new(-2.0, 2.0), Coding::new(-1.0, 1.0)],
        linear: vec![],
        nonlinear: vec![],
    };
    let left = newton(|x| 4.0 * x * (x * x - 1.0) + 0.3, -1.0);
    let (x, _) = optimum(&p, 8);
    close(&x, &[left, 0.25]);
}

fn newton(g: impl Fn(f64) -> f64, mut x: f64) -> f64 {
    for _ in 0..50 {
        let d = (g(x + 1e-7) - g(x - 1e-7)) / 2e-7;
        x -= g(x) / d;
    }
    x
}

#[test]
fn an_infeasible_problem_is_reported_as_infeasible() {
    let f = |x: &[f64]| x[0] + x[1];
    let p = Problem {
        objective: &f,
        bounds: vec![Coding::new(0.0, 1.0), Coding::new(0.0, 1.0)],
        linear: vec![Linear {
            a: vec![1.0, 1.0],
            b: -3.0,
        }],
        nonlinear: vec![],
    };
    match minimize(&p, 4) {
        Solution::Infeasible { violation, .. } => assert!(violation > 0.5, "{violation}"),
        Solution::Optimum(o) => panic!("infeasible problem solved at {:?}", o.x),
    }
}

#[test]
fn surrogate_and_simulator_optima_agree_where_the_surface_is_exact() {
    use shiftsweep::optimize::pattern::{self, Settings};
    use shiftsweep::optimize::surrogate::{self, Fitted, Surfaces};
    use shiftsweep::rsm::{ModelChoice, Order, data::Data};
    use shiftsweep::sweep::objective::{Goal, Objective, Scaled};
    // A "simulator" that is a quadratic: its Box–Behnken fit is exact, so
    // both paths minimise the same function, one by interior point on the
    // fitted polynomial, one by pattern search on the function itself.
    let q = |x: &[f64]| {
        (x[0] - 16.2).powi(2)
            + 3.0 * (x[1] - 12.9).powi(2)
            + 0.5 * (x[2] - 13.0).powi(2)
            + 0.4 * (x[0] - 16.2) * (x[1] - 12.9)
    };
    let bounds = [
        Coding::new(15.0, 18.0),
        Coding::new(12.0, 13.0),
        Coding::new(9.0, 12.0),
    ];
    let coding = bounds.to_vec();
    let design = shiftsweep::sweep::design::bbd(3, 3);
    let xs: Vec<Vec<f64>> = design
        .iter()
        .map(|u| {
            u.iter()
                .zip(&coding)
                .map(|(u, c)| c.mid() + c.half() * u)
                .collect()
        })
        .collect();
    let data = Data::new(
        ["a", "b", "c"].map(String::from).to_vec(),
        coding,
        xs.concat(),
        xs.iter().map(|x| q(x)).collect(),
    );
    let fitted = Fitted::new(
        Column::Response(0),
        data,
        ModelChoice::Order(Order::Quadratic),
        None,
    );
    assert!(fitted.analysis.as_ref().unwrap().fit.is_exact());
    let objective = Objective {
        name: "q".into(),
        goal: Goal::Minimize(vec![Scaled {
            response: Column::Response(0),
            scale: 1.0,
            weight: 1.0,
        }]),
        constraints: vec![],
    };
    let Solution::Optimum(sur) =
        surrogate::optimize(&objective, &bounds, &Surfaces::of(&[fitted])).unwrap()
    else {
        panic!("feasible")
    };
    let eval = |xs: &[Vec<f64>]| Ok(xs.iter().map(|x| Some(q(x))).collect());
    let sim = pattern::search(&bounds, &[], &eval, &[], Settings::default())
        .unwrap()
        .unwrap();
    // c has no cross term: its minimum 13 lies past the bound, so c = 12;
    // then ∂q/∂a = ∂q/∂b = 0 at (16.2, 12.9), inside the box.
    let want = [16.2, 12.9, 12.0];
    close(&sur.x, &want);
    // The pattern search stops at mesh 1e-3 (coded): within that times
    // half the range of each factor.
    for ((a, b), c) in sim.x.iter().zip(&want).zip(bounds) {
        assert!((a - b).abs() <= 1e-3 * c.half(), "{:?} vs {want:?}", sim.x);
    }
    assert!(sim.cost - sur.value <= 1e-5);
}
