//! Optimised strategies as people and tools read them: the `optimize`
//! report and JSON, the `run` job's fits.json, anova.md, optimum.csv and
//! report.md (the seed's Tables 12–13: each strategy against the baseline,
//! per response, on the surfaces and in simulation), and the Pareto CSV.

use serde_json::{Map, Value, json};

use super::table::{header, row, six};
use super::{fmt_float, opt};
use crate::optimize::Solution;
use crate::optimize::pareto::Point;
use crate::optimize::strategy::{On, Search, Strategy};
use crate::optimize::surrogate::Fitted;
use crate::robust::column::Column;
use crate::sweep::SweepPlan;
use crate::sweep::objective::{Goal, Objective};
use crate::sweep::run::Summary;

fn csv_opt(x: Option<f64>) -> String {
    x.map(fmt_float).unwrap_or_default()
}

fn unit(r: Column) -> String {
    r.unit()
}

/// `y − ŷ` and `100·(y − ŷ)/|ŷ|`: how far the simulation is from the surface.
fn gap(predicted: Option<f64>, simulated: Option<f64>) -> (Option<f64>, Option<f64>) {
    match (predicted, simulated) {
        (Some(p), Some(s)) => (Some(s - p), (p != 0.0).then(|| 100.0 * (s - p) / p.abs())),
        _ => (None, None),
    }
}

/// "Σ w·r/s" or "D(…)", for reports.
pub fn describe(o: &Objective) -> String {
    let goal = match &o.goal {
        Goal::Minimize(t) => format!(
            "minimize {}",
            t.iter()
                .map(|t| {
                    let w = if t.weight == 1.0 {
                        String::new()
                    } else {
                        format!("{}·", t.weight)
                    };
                    format!("{w}{}/{}", t.response.name(), t.scale)
                })
                .collect::<Vec<_>>()
                .join(" + ")
        ),
        Goal::Desirability(t) => format!(
            "maximize the desirability of {}",
            t.iter()
                .map(|t| t.response.name())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let cons: Vec<&str> = o.constraints.iter().map(|c| c.text.as_str()).collect();
    if cons.is_empty() {
        goal
    } else {
        format!("{goal} subject to {}", cons.join(", "))
    }
}

fn search_line(s: &Strategy) -> String {
    match &s.search {
        Search::Baseline => "the [baseline] table".into(),
        Search::Surface(o) => format!(
            "{} interior-point iterations from start {} of {} ({} converged, {} in all), KKT residual {:.1e}",
            o.iterations, o.start, o.starts, o.converged_starts, o.total_iterations, o.kkt
        ),
        Search::Simulator(f) => format!(
            "{} runs: a coarse pass and {} batched polls, final mesh {:.1e} (coded){}",
            f.runs,
            f.polls,
            f.step,
            if f.converged {
                ""
            } else {
                ", run budget spent"
            }
        ),
        Search::Infeasible(Some(v)) => {
            format!("no start met the constraints; least violation {v:.3e}")
        }
        Search::Infeasible(None) => "no simulated point met the constraints".into(),
    }
}

fn sim_status(s: &Strategy) -> &'static str {
    s.simulated
        .as_ref()
        .map(|o| o.status().name())
        .unwrap_or("invalid_parameters")
}

/// The `optimize` report: optimum, search, and per response the surface's
/// prediction, the simulation and the gap.
pub fn text(plan: &SweepPlan, o: &Objective, s: &Strategy, responses: &[Column]) -> String {
    let on = s.on.map(|o| o.name()).unwrap_or("—");
    let mut out = format!(
        "Objective: {} ({})\nOn: {on}\nStatus: {}\nSearch: {}\n",
        o.name,
        describe(o),
        s.status(),
        search_line(s)
    );
    let x: Vec<String> = plan
        .factor_names()
        .iter()
        .zip(&s.x)
        .map(|(n, v)| format!("{n} = {}", six(*v)))
        .collect();
    out.push_str(&format!("Optimum: {}\n", x.join(", ")));
    out.push_str(&format!(
        "Value: {} on the surfaces, {} simulated ({}{})\n\n",
        opt(s.predicted_value, six),
        opt(s.simulated_value, six),
        sim_status(s),
        if s.simulated_feasible == Some(false) {
            ", violates a response constraint"
        } else {
            ""
        }
    ));
    let w = responses.iter().map(|&r| r.name().len()).max().unwrap_or(8);
    out.push_str(&format!(
        "{:<w$}  {:>12}  {:>12}  {:>12}  {:>8}  unit\n",
        "response", "surface", "simulated", "gap", "gap %"
    ));
    for &r in responses {
        let (p, y) = (s.predicted(r), s.simulated(r));
        let (g, gp) = gap(p, y);
        out.push_str(&format!(
            "{:<w$}  {:>12}  {:>12}  {:>12}  {:>8}  {}\n",
            r.name(),
            opt(p, six),
            opt(y, six),
            opt(g, six),
            gp.map(|v| format!("{v:.2}")).unwrap_or_else(|| "—".into()),
            unit(r)
        ));
    }
    out
}

fn by_name(pairs: impl Iterator<Item = (Column, Option<f64>)>) -> Value {
    Value::Object(
        pairs
            .map(|(r, v)| (r.name(), json!(v)))
            .collect::<Map<_, _>>(),
    )
}

/// The `optimize --json` object.
pub fn json(plan: &SweepPlan, o: &Objective, s: &Strategy, responses: &[Column]) -> Value {
    let x: Map<String, Value> = plan
        .factor_names()
        .into_iter()
        .zip(&s.x)
        .map(|(n, v)| (n, json!(v)))
        .collect();
    let value = match s.on {
        Some(On::Simulator) => s.simulated_value,
        _ => s.predicted_value,
    };
    let search = match &s.search {
        Search::Surface(o) => json!({
            "iterations": o.iterations, "total_iterations": o.total_iterations,
            "kkt": o.kkt, "start": o.start, "starts": o.starts,
            "converged_starts": o.converged_starts,
        }),
        Search::Simulator(f) => json!({
            "runs": f.runs, "polls": f.polls, "mesh": f.step, "converged": f.converged,
        }),
        Search::Infeasible(v) => json!({ "least_violation": v }),
        Search::Baseline => Value::Null,
    };
    json!({
        "objective": o.name,
        "sense": o.sense(),
        "on": s.on.map(|o| o.name()),
        "status": s.status().name(),
        "x": x,
        "value": value,
        "predicted_value": s.predicted_value,
        "simulated_value": s.simulated_value,
        "simulated_feasible": s.simulated_feasible,
        "predicted": by_name(responses.iter().map(|&r| (r, s.predicted(r)))),
        "simulated": by_name(responses.iter().map(|&r| (r, s.simulated(r)))),
        "simulated_status": sim_status(s),
        "gap": by_name(responses.iter().map(|&r| (r, gap(s.predicted(r), s.simulated(r)).0))),
        "search": search,
    })
}

/// optimum.csv: per strategy two rows, `surface` (the predictions) and
/// `simulation`, then per refined optimum one row `refined` (its
/// simulation); columns strategy, source, status, value, factors, responses.
pub fn csv(plan: &SweepPlan, strategies: &[Strategy], refined: &[Strategy]) -> String {
    let mut out = format!(
        "strategy,source,status,value,{},{}\n",
        plan.factor_names().join(","),
        plan.outputs()
            .iter()
            .map(|&r| r.name())
            .collect::<Vec<_>>()
            .join(",")
    );
    for s in strategies {
        let x: Vec<String> = s.x.iter().map(|v| fmt_float(*v)).collect();
        for (source, status, value, get) in [
            (
                "surface",
                s.status().name(),
                s.predicted_value,
                &(|r| s.predicted(r)) as &dyn Fn(Column) -> Option<f64>,
            ),
            ("simulation", sim_status(s), s.simulated_value, &|r| {
                s.simulated(r)
            }),
        ] {
            let ys: Vec<String> = plan.outputs().iter().map(|&r| csv_opt(get(r))).collect();
            out.push_str(&format!(
                "{},{source},{status},{},{},{}\n",
                s.name,
                csv_opt(value),
                x.join(","),
                ys.join(",")
            ));
        }
    }
    for s in refined {
        let x: Vec<String> = s.x.iter().map(|v| fmt_float(*v)).collect();
        let ys: Vec<String> = plan
            .outputs()
            .iter()
            .map(|&r| csv_opt(s.simulated(r)))
            .collect();
        out.push_str(&format!(
            "{},refined,{},{},{},{}\n",
            s.name,
            sim_status(s),
            csv_opt(s.simulated_value),
            x.join(","),
            ys.join(",")
        ));
    }
    out
}

/// One comparison table (the seed's Tables 12–13) from `get`.
fn comparison(
    plan: &SweepPlan,
    strategies: &[Strategy],
    get: &dyn Fn(&Strategy, Column) -> Option<f64>,
) -> String {
    let mut head = vec!["strategy".to_string()];
    head.extend(
        plan.outputs()
            .iter()
            .map(|&r| format!("{} ({})", r.name(), unit(r))),
    );
    let mut out = header(&head);
    let base = strategies.iter().find(|s| s.name == "baseline");
    for s in strategies {
        let mut cells = vec![s.name.clone()];
        cells.extend(plan.outputs().iter().map(|&r| opt(get(s, r), six)));
        out.push_str(&row(&cells));
        if let (Some(b), false) = (base, s.name == "baseline") {
            let mut cells = vec![format!("{} vs baseline", s.name)];
            cells.extend(
                plan.outputs()
                    .iter()
                    .map(|&r| match (get(b, r), get(s, r)) {
                        (Some(b), Some(v)) if b != 0.0 => {
                            format!("{:+.2} %", 100.0 * (v - b) / b.abs())
                        }
                        (Some(b), Some(v)) => format!("{:+}", six(v - b)),
                        _ => "—".into(),
                    }),
            );
            out.push_str(&row(&cells));
        }
    }
    out
}

/// report.md: the strategies, each optimum refined on the simulator (when
/// `refined` has them), where the surfaces are not to be trusted and which
/// optima sit on the box's edge, the simulated and predicted comparison
/// tables, and the surface-against-simulation gaps at every optimum.
pub fn markdown(
    plan: &SweepPlan,
    fits: &[Fitted],
    strategies: &[Strategy],
    refined: &[Strategy],
    sweep: &Summary,
) -> String {
    let meta = &sweep.meta;
    let mut out = format!(
        "# {}: optimised shift strategies\n\n\
         Sweep: {} runs on {} ({}), {}, dt = {} s. Surfaces: `[fit]` model {}{}.\n",
        plan.name,
        sweep.rows,
        meta.backend,
        meta.adapter,
        meta.precision.name(),
        meta.dt,
        plan.fit.model.name(),
        plan.fit
            .reduce
            .map(|a| format!(", reduced by backward elimination at α = {a}"))
            .unwrap_or_default()
    );
    let failed: Vec<String> = fits
        .iter()
        .filter(|f| f.surface().is_none())
        .map(|f| f.response.name())
        .collect();
    if !failed.is_empty() {
        out.push_str(&format!(
            "No surface for {} (see anova.md).\n",
            failed.join(", ")
        ));
    }
    out.push_str("\n## Objectives\n\n");
    for o in &plan.objectives {
        out.push_str(&format!("- **{}**: {}\n", o.name, describe(o)));
    }
    out.push_str("\n## Strategies\n\n");
    let mut head = vec!["strategy".to_string(), "status".into()];
    head.extend(plan.factor_names());
    head.extend([
        "value (surface)".into(),
        "value (simulated)".into(),
        "search".into(),
    ]);
    out.push_str(&header(&head));
    for s in strategies {
        let mut cells = vec![s.name.clone(), s.status().to_string()];
        cells.extend(s.x.iter().map(|v| six(*v)));
        cells.extend([
            opt(s.predicted_value, six),
            opt(s.simulated_value, six),
            search_line(s),
        ]);
        out.push_str(&row(&cells));
    }
    if !refined.is_empty() {
        out.push_str(&super::refine::section(plan, strategies, refined));
    }
    out.push_str(&super::refine::trust(
        plan,
        fits,
        strategies,
        !refined.is_empty(),
    ));
    let optima = strategies
        .iter()
        .filter(|s| s.status() == crate::optimize::strategy::StrategyKind::Optimum)
        .map(|s| (format!("{} (surface optimum)", s.name), s.x.as_slice()))
        .chain(
            refined
                .iter()
                .map(|s| (format!("{} (refined optimum)", s.name), s.x.as_slice())),
        );
    out.push_str(&super::refine::edges(plan, optima));
    out.push_str("\n## Objective values\n\nEvery objective at every strategy, on the surfaces and simulated (the optimised one in bold; a simulation that breaks the objective's response constraints is marked).\n\n");
    let mut head = vec!["strategy".to_string()];
    for o in &plan.objectives {
        head.extend([
            format!("{} (surface)", o.name),
            format!("{} (simulated)", o.name),
        ]);
    }
    out.push_str(&header(&head));
    for s in strategies {
        let mut cells = vec![s.name.clone()];
        for o in &plan.objectives {
            let (p, y) = s.values(o);
            let mark = |v: String| {
                if o.name == s.name {
                    format!("**{v}**")
                } else {
                    v
                }
            };
            let sim = match s.feasible(o) {
                Some(false) => format!("{} (violates a constraint)", opt(y, six)),
                _ => opt(y, six),
            };
            cells.extend([mark(opt(p, six)), mark(sim)]);
        }
        out.push_str(&row(&cells));
    }
    out.push_str("\n## Simulated responses\n\nEach strategy simulated, and its change against the baseline.\n\n");
    out.push_str(&comparison(plan, strategies, &|s, r| s.simulated(r)));
    out.push_str("\n## Responses on the surfaces\n\nThe fitted surfaces' predictions at the same strategies.\n\n");
    out.push_str(&comparison(plan, strategies, &|s, r| s.predicted(r)));
    out.push_str("\n## Surface against simulation\n\n");
    out.push_str(&header(&[
        "strategy".into(),
        "response".into(),
        "surface".into(),
        "simulated".into(),
        "gap".into(),
        "gap %".into(),
    ]));
    for s in strategies {
        for &r in &plan.outputs() {
            let (p, y) = (s.predicted(r), s.simulated(r));
            let (g, gp) = gap(p, y);
            out.push_str(&row(&[
                s.name.clone(),
                r.name(),
                opt(p, six),
                opt(y, six),
                opt(g, six),
                gp.map(|v| format!("{v:+.2} %"))
                    .unwrap_or_else(|| "—".into()),
            ]));
        }
    }
    out
}

/// The Pareto CSV: point, epsilon, status, factors, both responses on the
/// surfaces and simulated.
pub fn pareto_csv(
    plan: &SweepPlan,
    r: [Column; 2],
    points: &[(Point, Option<Strategy>)],
) -> String {
    let (a, b) = (&r[0].name(), &r[1].name());
    let mut out = format!(
        "point,epsilon,status,{},{a},{b},simulated_status,simulated.{a},simulated.{b}\n",
        plan.factor_names().join(",")
    );
    for (k, (p, s)) in points.iter().enumerate() {
        let eps = csv_opt(p.epsilon);
        match (&p.solution, s) {
            (Solution::Optimum(_), Some(s)) => out.push_str(&format!(
                "{k},{eps},optimum,{},{},{},{},{},{}\n",
                s.x.iter()
                    .map(|v| fmt_float(*v))
                    .collect::<Vec<_>>()
                    .join(","),
                csv_opt(s.predicted(r[0])),
                csv_opt(s.predicted(r[1])),
                sim_status(s),
                csv_opt(s.simulated(r[0])),
                csv_opt(s.simulated(r[1])),
            )),
            _ => out.push_str(&format!(
                "{k},{eps},infeasible,{},,,,,\n",
                vec![""; plan.factors.len()].join(",")
            )),
        }
    }
    out
}
