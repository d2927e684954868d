//! report.html: one page that opens from disk with nothing else installed
//! (its script, styles and data inline; pictures linked relative to the
//! output folder, which travels whole). A prediction profiler (one cell per
//! response and factor, the surface along the factor with its 95 %
//! confidence band of the mean, every objective under it) and a surface
//! explorer (any response over any pair of factors, contours, infeasible
//! regions hatched, design points, optima and baseline marked) over the
//! sweep's fitted surfaces, then report.md's tables and pictures.
//!
//! The contract a test or a user's script reads (DESIGN.md, report.html):
//! - the URL fragment sets the current point, `#tha=16.5&thb=13`; a factor
//!   not named stays at the box centre; an unknown name, a value out of
//!   bounds or a part that is not valid percent-encoding is a message
//!   (`data-error`), and the valid parts still apply;
//! - each prediction at the current point is an element
//!   `data-prediction="<response>"` with `data-value`, `data-low95`,
//!   `data-high95` (shortest round-trip text), each objective's value
//!   `data-objective="<name>"` with `data-value` and `data-feasible`;
//! - on load the page evaluates its polynomials at the design points and
//!   its objectives and their feasibility at the marked points (optima,
//!   baseline), and compares them with the values written here:
//!   `#selfcheck` (`data-ok`, `data-worst`), a banner when it fails;
//! - a Content-Security-Policy (`default-src 'none'`, the inline script and
//!   style by hash) keeps anything remote or injected from running.

use pulldown_cmark::{Options, Parser};
use serde_json::{Value, json};

use crate::optimize::FEASIBILITY;
use crate::optimize::strategy::Strategy;
use crate::optimize::surrogate::{Fitted, magnitude};
use crate::robust::column::Column;
use crate::rsm::fit::FitError;
use crate::sweep::SweepPlan;
use crate::sweep::objective::{Goal, Objective, Want};

/// At most this many design points go into the page (for the menu, the
/// markers and the self-check): a dense grid's points are strided down to
/// it, so the page stays a few megabytes.
pub const MAX_POINTS: usize = 2000;

/// The self-check passes when every prediction the page computes is within
/// this relative difference of the program's. The page repeats the Rust
/// arithmetic operation for operation, so the two agree exactly; the margin
/// admits a browser whose `Math.sqrt` or `Math.pow` differs in the last bit.
pub const SELFCHECK_TOLERANCE: f64 = 1e-12;

const SCRIPT: &str = include_str!("../../assets/report/report.js");
const STYLE: &str = include_str!("../../assets/report/report.css");

/// Every `stride`-th index below `n`, `stride` chosen so at most
/// [`MAX_POINTS`] remain.
fn strided(n: usize) -> (Vec<usize>, usize) {
    let stride = n.div_ceil(MAX_POINTS).max(1);
    ((0..n).step_by(stride).collect(), stride)
}

/// One response's surface as the page evaluates it, its design data and the
/// program's predictions at the design points.
fn response(plan: &SweepPlan, f: &Fitted, points: &[usize]) -> Value {
    let used = plan
        .objectives
        .iter()
        .any(|o| o.responses().contains(&f.response));
    let mut r = json!({
        "name": f.response.name(),
        "unit": f.response.unit(),
        "used": used,
    });
    let data: Vec<Value> = strided(f.data.rows())
        .0
        .into_iter()
        .map(|i| json!([f.data.row(i), f.data.y[i]]))
        .collect();
    r["data"] = json!(data);
    match &f.analysis {
        Ok(a) => {
            r["kind"] = json!("poly");
            r["coding"] = json!(
                f.data
                    .coding
                    .iter()
                    .map(|c| [c.low, c.high])
                    .collect::<Vec<_>>()
            );
            r["powers"] = json!(a.fit.terms.iter().map(|t| &t.powers).collect::<Vec<_>>());
            r["coef"] = json!(a.fit.coef);
            r["xtx_inv"] = json!(a.fit.xtx_inv);
            r["mse"] = json!(a.anova.mse);
            r["t975"] = json!(a.anova.t975);
        }
        Err(FitError::ConstantResponse { value }) => {
            r["kind"] = json!("constant");
            r["value"] = json!(value);
        }
        Err(e) => {
            r["kind"] = json!("none");
            r["error"] = json!(e.to_string());
        }
    }
    let check: Vec<Value> = points
        .iter()
        .filter_map(|&i| {
            let x = &plan.points[i];
            let p = f.prediction(x)?;
            let mut c = json!({ "x": x, "value": p.value });
            if let Some((lo, hi)) = p.mean95 {
                c["low95"] = json!(lo);
                c["high95"] = json!(hi);
            }
            Some(c)
        })
        .collect();
    r["check"] = json!(check);
    r
}

fn want(w: Want) -> (&'static str, Option<f64>) {
    match w {
        Want::Minimize => ("minimize", None),
        Want::Maximize => ("maximize", None),
        Want::Target(t) => ("target", Some(t)),
    }
}

/// The surfaces' prediction of column `k` at `x`, NaN where it has none
/// (so a constraint on it fails, as the page's does).
fn predicted(fits: &[Fitted], x: &[f64], k: Column) -> f64 {
    fits.iter()
        .find(|f| f.response == k)
        .and_then(|f| f.prediction(x))
        .map_or(f64::NAN, |p| p.value)
}

/// Whether `x` meets every constraint of `o` on the surfaces: g ≤
/// FEASIBILITY × the constraint's magnitude (the optimiser's scaling).
fn feasible(o: &Objective, x: &[f64], scales: &[f64], fits: &[Fitted]) -> bool {
    o.constraints
        .iter()
        .zip(scales)
        .all(|(c, s)| c.excess(x, &|k| predicted(fits, x, k)) <= FEASIBILITY * s)
}

/// An objective as the page evaluates it, with each constraint's magnitude
/// ([`magnitude`]).
fn objective(o: &Objective, scales: &[f64]) -> Value {
    let terms: Vec<Value> = match &o.goal {
        Goal::Minimize(t) => t
            .iter()
            .map(|t| json!({ "response": t.response.name(), "scale": t.scale, "weight": t.weight }))
            .collect(),
        Goal::Desirability(t) => t
            .iter()
            .map(|t| {
                let (w, target) = want(t.want);
                json!({
                    "response": t.response.name(), "want": w, "target": target,
                    "low": t.low, "high": t.high, "weight": t.weight, "importance": t.importance,
                })
            })
            .collect(),
    };
    let constraints: Vec<Value> = o
        .constraints
        .iter()
        .zip(scales)
        .map(|(c, scale)| {
            json!({
                "text": c.text,
                "factors": c.factors,
                "responses": c.responses.iter().map(|(k, a)| json!([k.name(), a])).collect::<Vec<_>>(),
                "bound": c.bound,
                "scale": scale,
            })
        })
        .collect();
    json!({
        "name": o.name,
        "sense": o.sense(),
        "goal": match o.goal { Goal::Minimize(_) => "minimize", Goal::Desirability(_) => "desirability" },
        "terms": terms,
        "constraints": constraints,
    })
}

/// The page's data: factors, surfaces, objectives, the strategies' points
/// and the design points.
fn data(plan: &SweepPlan, fits: &[Fitted], strategies: &[Strategy], refined: &[Strategy]) -> Value {
    let (points, stride) = strided(plan.points.len());
    let factors: Vec<Value> = plan
        .factors
        .iter()
        .map(|f| {
            json!({
                "name": f.name, "key": f.key, "unit": crate::model::key_unit(&f.key),
                "low": f.low, "high": f.high,
            })
        })
        .collect();
    let bounds = plan.bounds();
    let scales: Vec<Vec<f64>> = plan
        .objectives
        .iter()
        .map(|o| {
            let predict = |x: &[f64], k: Column| predicted(fits, x, k);
            o.constraints
                .iter()
                .map(|c| magnitude(c, &bounds, &predict))
                .collect()
        })
        .collect();
    // Each mark's objective values and feasibility on the surfaces, as the
    // program computes them, for the page's self-check.
    let at = |x: &[f64]| -> Value {
        plan.objectives
            .iter()
            .zip(&scales)
            .map(|(o, s)| {
                let value = o.value(o.cost(&|k| predicted(fits, x, k)));
                let value = value.is_finite().then_some(value);
                let ok = feasible(o, x, s, fits);
                (o.name.clone(), json!({ "value": value, "feasible": ok }))
            })
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    let marks: Vec<Value> = strategies
        .iter()
        .map(|s| (s, s.status().name()))
        .chain(refined.iter().map(|s| (s, "refined")))
        .map(|(s, kind)| json!({ "name": s.name, "kind": kind, "x": s.x, "objectives": at(&s.x) }))
        .collect();
    json!({
        "sweep": plan.name,
        "factors": factors,
        "responses": fits.iter().map(|f| response(plan, f, &points)).collect::<Vec<_>>(),
        "objectives": plan.objectives.iter().zip(&scales).map(|(o, s)| objective(o, s)).collect::<Vec<_>>(),
        "marks": marks,
        "points": points.iter().map(|&i| &plan.points[i]).collect::<Vec<_>>(),
        "points_note": (stride > 1).then(|| format!("every {stride}th of {}", plan.points.len())),
        "feasibility": FEASIBILITY,
        "selfcheck_tolerance": SELFCHECK_TOLERANCE,
    })
}

/// CSP's hash source of an inline script's or style's text: 'sha256-…'.
fn hash_source(text: &str) -> String {
    use base64::Engine;
    use sha2::Digest;
    let digest = sha2::Sha256::digest(text.as_bytes());
    format!(
        "'sha256-{}'",
        base64::engine::general_purpose::STANDARD.encode(digest)
    )
}

/// The page's Content-Security-Policy: nothing by default; the one inline
/// script and style block by their hashes (and the Markdown's `style`
/// attributes, a table column's alignment, by theirs); pictures from the
/// page's own folder (`'self'` where it is served, `file:` where it is
/// opened from disk). Nothing remote can load, and an injected script or
/// handler does not run.
fn policy(script: &str, style: &str, report: &str) -> String {
    let mut attributes: Vec<&str> = report
        .split("style=\"")
        .skip(1)
        .filter_map(|rest| rest.split('"').next())
        .collect();
    attributes.sort_unstable();
    attributes.dedup();
    let mut styles = hash_source(style);
    if !attributes.is_empty() {
        styles.push_str(" 'unsafe-hashes'");
        for a in attributes {
            styles.push(' ');
            styles.push_str(&hash_source(a));
        }
    }
    format!(
        "default-src 'none'; script-src {}; style-src {styles}; img-src 'self' file:",
        hash_source(script)
    )
}

fn escape(s: &str) -> String {
    let mut out = String::new();
    pulldown_cmark_escape::escape_html(&mut out, s).expect("a String takes any text");
    out
}

/// The whole page: the profiler and the explorer over `data`, then
/// `markdown` (report.md) as HTML.
pub fn page(
    plan: &SweepPlan,
    fits: &[Fitted],
    strategies: &[Strategy],
    refined: &[Strategy],
    markdown: &str,
) -> String {
    let mut report = String::new();
    pulldown_cmark::html::push_html(
        &mut report,
        Parser::new_ext(markdown, Options::ENABLE_TABLES),
    );
    // `</` cannot end the data's script element once written `<\/` (the same
    // string to JSON).
    let data = data(plan, fits, strategies, refined)
        .to_string()
        .replace("</", "<\\/");
    let title = escape(&plan.name);
    // The inline blocks exactly as the page holds them, for their hashes.
    let script = format!("\n{SCRIPT}");
    let style = format!("\n{STYLE}");
    let csp = policy(&script, &style, &report);
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="Content-Security-Policy" content="{csp}">
<title>{title}: shiftsweep report</title>
<style>{style}</style>
</head>
<body>
<h1>{title}: the response surfaces, interactively</h1>
<div id="selfcheck">The page's script has not run: open the file in a browser with JavaScript on.</div>
<div id="messages"></div>
<section id="controls"></section>
<h2>Prediction profiler</h2>
<p class="unit">Each cell: the fitted surface along its factor, the other factors at the current setting, with the 95 % confidence band of the mean. Drag in a cell or type a value to move the current point (the red line); every cell, objective and the link follow. Grey spans: where the objective's constraints are broken.</p>
<section id="profiler"></section>
<h2>Surface explorer</h2>
<section id="explorer"></section>
<h2>Report</h2>
<section id="report">
{report}</section>
<script type="application/json" id="data">{data}</script>
<script>{script}</script>
</body>
</html>
"#
    )
}
