//! A fitted surface as people and tools read it: the aligned ANOVA report
//! (Design-Expert's sections), the JSON with every number, and the
//! coefficient CSV (`--surface`).

use serde_json::{Map, Value, json};

use crate::optimize::surrogate::Fitted;
use crate::rsm::anova::Source;
use crate::rsm::data::Data;
use crate::rsm::{Analysis, Prediction};
use crate::sweep::SweepPlan;

use super::{aligned, fmt_float, opt, sig};

/// What a report names: the response, its unit, and how the model was chosen.
pub struct Subject<'a> {
    pub response: &'a str,
    pub unit: Option<String>,
    pub model: String,
    pub data: &'a Data,
}

fn p_value(p: Option<f64>) -> String {
    match p {
        Some(p) if p < 1e-4 => "< 0.0001".into(),
        Some(p) => format!("{p:.4}"),
        None => "—".into(),
    }
}

/// The columns of an ANOVA table.
const SOURCE_HEAD: [&str; 6] = [
    "Source",
    "Sum of squares",
    "df",
    "Mean square",
    "F value",
    "p-value",
];

fn source_row(name: &str, s: &Source) -> Vec<String> {
    vec![
        name.into(),
        sig(s.ss, 6),
        s.df.to_string(),
        sig(s.ms, 6),
        opt(s.f, |f| format!("{f:.2}")),
        p_value(s.p),
    ]
}

/// The aligned report.
pub fn table(a: &Analysis, s: &Subject) -> String {
    let an = &a.anova;
    let d = s.data;
    let unit = s
        .unit
        .as_deref()
        .map(|u| format!(" ({u})"))
        .unwrap_or_default();
    let mut out = format!("Response: {}{unit}\nModel: {}\n", s.response, s.model);
    out.push_str(&rows_line(d));
    let coding: Vec<String> = d
        .factors
        .iter()
        .zip(&d.coding)
        .map(|(f, c)| format!("{f} [{}, {}]", fmt_float(c.low), fmt_float(c.high)))
        .collect();
    out.push_str(&format!(
        "Coded to [-1, 1] by {}: {}\n",
        coding_source(d),
        coding.join(", ")
    ));
    if !a.removed.is_empty() {
        out.push_str(&format!(
            "Removed by backward elimination: {}\n",
            a.removed.join(", ")
        ));
    }
    if an.exact {
        out.push_str("The model reproduces the data to rounding: F, t and p do not exist.\n");
    }

    if let Some(seq) = &a.sequential {
        out.push_str("\nSequential model sums of squares (Type I)\n");
        let mut rows = vec![head(&SOURCE_HEAD)];
        for row in seq {
            match &row.test {
                Some(t) => rows.push(source_row(&row.label(), t)),
                None => rows.push(vec![row.label(), "aliased".into()]),
            }
        }
        out.push_str(&aligned(&rows));
        out.push_str(&format!("Suggested: {}\n", a.order.name()));
    }

    out.push_str("\nANOVA (partial sums of squares, Type III)\n");
    let mut rows = vec![head(&SOURCE_HEAD)];
    rows.push(source_row("Model", &an.model));
    for t in &an.terms {
        if let Some(src) = &t.anova {
            rows.push(source_row(&format!("  {}", t.name), src));
        }
    }
    rows.push(source_row("Residual", &an.residual));
    if let Ok(l) = &an.lack_of_fit {
        rows.push(source_row("  Lack of fit", &l.lack_of_fit));
        rows.push(source_row("  Pure error", &l.pure_error));
    }
    rows.push(source_row("Cor total", &an.cor_total));
    out.push_str(&aligned(&rows));
    if let Err(why) = &an.lack_of_fit {
        out.push_str(&format!("Lack of fit: not available, {why}\n"));
    }

    out.push_str("\nFit statistics\n");
    let stats = [
        ("Std. dev.", opt(an.std_dev, |x| sig(x, 6))),
        ("Mean", sig(an.mean, 6)),
        ("C.V. %", opt(an.cv_percent, |x| format!("{x:.2}"))),
        ("PRESS", opt(an.press, |x| sig(x, 6))),
        ("R²", format!("{:.4}", an.r2)),
        ("Adjusted R²", opt(an.adj_r2, |x| format!("{x:.4}"))),
        ("Predicted R²", opt(an.pred_r2, |x| format!("{x:.4}"))),
        (
            "Adeq precision",
            opt(an.adeq_precision, |x| format!("{x:.4}")),
        ),
    ];
    out.push_str(&aligned(&stats.map(|(k, v)| vec![k.to_string(), v])));

    out.push_str("\nCoefficients (estimates and tests in coded units)\n");
    let mut rows = vec![head(&[
        "Term",
        "Coded",
        "Std. error",
        "95% CI low",
        "95% CI high",
        "t",
        "p-value",
        "VIF",
        "Actual",
    ])];
    for t in &an.terms {
        rows.push(vec![
            t.name.clone(),
            sig(t.coef_coded, 6),
            opt(t.se, |x| sig(x, 4)),
            opt(t.ci95.map(|c| c.0), |x| sig(x, 6)),
            opt(t.ci95.map(|c| c.1), |x| sig(x, 6)),
            opt(t.t, |x| format!("{x:.2}")),
            p_value(t.p),
            opt(t.vif, |x| format!("{x:.2}")),
            sig(t.coef_actual, 8),
        ]);
    }
    out.push_str(&aligned(&rows));

    out.push_str(&format!("\nIn actual units:\n{} =\n", s.response));
    for t in &an.terms {
        let sign = if t.coef_actual < 0.0 { "-" } else { "+" };
        let name = if t.name == "1" {
            String::new()
        } else {
            format!(" * {}", t.name)
        };
        out.push_str(&format!("  {sign} {}{name}\n", sig(t.coef_actual.abs(), 8)));
    }
    out
}

fn head(cells: &[&str]) -> Vec<String> {
    cells.iter().map(|c| c.to_string()).collect()
}

fn coding_source(d: &Data) -> &'static str {
    match d.coding_source {
        "meta" => "the sweep's factor bounds (meta file)",
        "data" => "the data's range",
        _ => "the given bounds",
    }
}

fn rows_line(d: &Data) -> String {
    let mut notes = Vec::new();
    if d.failed > 0 {
        notes.push(format!(
            "{} rows with a status other than ok left out",
            d.failed
        ));
    }
    if d.missing > 0 {
        notes.push(format!("{} rows without a value left out", d.missing));
    }
    let notes = if notes.is_empty() {
        String::new()
    } else {
        format!(" ({})", notes.join("; "))
    };
    format!("Rows: {}{notes}\n", d.rows())
}

fn source_json(s: &Source) -> Value {
    json!({"ss": s.ss, "df": s.df, "ms": s.ms, "f": s.f, "p": s.p})
}

/// Every number of the analysis.
pub fn json(a: &Analysis, s: &Subject) -> Value {
    let an = &a.anova;
    let d = s.data;
    let terms: Vec<Value> = an
        .terms
        .iter()
        .map(|t| {
            json!({
                "name": t.name,
                "coef_actual": t.coef_actual,
                "coef_coded": t.coef_coded,
                "se": t.se,
                "t": t.t,
                "p": t.p,
                "ci95": t.ci95.map(|c| [c.0, c.1]),
                "vif": t.vif,
            })
        })
        .collect();
    let mut anova_terms = Map::new();
    for t in &an.terms {
        if let Some(src) = &t.anova {
            anova_terms.insert(t.name.clone(), source_json(src));
        }
    }
    let mut model = source_json(&an.model);
    model["name"] = json!(s.model);
    model["order"] = json!(a.order.name());
    let (lof, lof_note) = match &an.lack_of_fit {
        Ok(l) => {
            let mut v = source_json(&l.lack_of_fit);
            v["pure_error"] = source_json(&l.pure_error);
            (v, Value::Null)
        }
        Err(why) => (Value::Null, json!(why)),
    };
    let factors: Vec<Value> = d
        .factors
        .iter()
        .zip(&d.coding)
        .map(|(f, c)| json!({"name": f, "low": c.low, "high": c.high}))
        .collect();
    let sequential = a.sequential.as_ref().map(|seq| {
        seq.iter()
            .map(|r| {
                let mut v = r
                    .test
                    .as_ref()
                    .map(source_json)
                    .unwrap_or_else(|| json!({"aliased": true}));
                v["source"] = json!(r.label());
                v
            })
            .collect::<Vec<_>>()
    });
    json!({
        "response": s.response,
        "unit": s.unit,
        "model": model,
        "factors": factors,
        "coding": d.coding_source,
        "rows": {"used": d.rows(), "failed_left_out": d.failed, "missing_left_out": d.missing},
        "removed": a.removed,
        "sequential": sequential,
        "exact": an.exact,
        "terms": terms,
        "anova": {
            "model": source_json(&an.model),
            "terms": anova_terms,
            "residual": source_json(&an.residual),
            "lack_of_fit": lof.clone(),
            "cor_total": source_json(&an.cor_total),
        },
        "residual": source_json(&an.residual),
        "lack_of_fit": lof,
        "lack_of_fit_note": lof_note,
        "std_dev": an.std_dev,
        "mean": an.mean,
        "cv_percent": an.cv_percent,
        "press": an.press,
        "r2": an.r2,
        "adj_r2": an.adj_r2,
        "pred_r2": an.pred_r2,
        "adeq_precision": an.adeq_precision,
    })
}

/// The coefficient table as CSV for other tools, `term,coef_actual,coef_coded,se,t,p`,
/// one row per term: ŷ = Σ coef_actual · term evaluates the surface in actual
/// units, with no coding needed.
pub fn surface_csv(a: &Analysis) -> String {
    let mut out = String::from("term,coef_actual,coef_coded,se,t,p\n");
    let cell = |x: Option<f64>| x.map(fmt_float).unwrap_or_default();
    for t in &a.anova.terms {
        out.push_str(&format!(
            "{},{},{},{},{},{}\n",
            t.name,
            fmt_float(t.coef_actual),
            fmt_float(t.coef_coded),
            cell(t.se),
            cell(t.t),
            cell(t.p)
        ));
    }
    out
}

/// What the report of a sweep's fitted response names.
fn subject<'a>(name: &'a str, f: &'a Fitted, model: String) -> Subject<'a> {
    Subject {
        response: name,
        unit: Some(f.response.unit()),
        model,
        data: &f.data,
    }
}

/// fits.json: one entry per response, the full analysis or why it failed.
pub fn fits_json(plan: &SweepPlan, fits: &[Fitted]) -> String {
    let entries: Vec<Value> = fits
        .iter()
        .map(|f| {
            let name = &f.response.name();
            match &f.analysis {
                Ok(a) => json(a, &subject(name, f, a.model_name(plan.fit.reduce))),
                Err(e) => json!({ "response": name, "error": e.to_string() }),
            }
        })
        .collect();
    serde_json::to_string_pretty(&json!({ "sweep": plan.name, "fits": entries }))
        .expect("plain JSON")
        + "\n"
}

/// anova.md: every response's ANOVA report.
pub fn anova_md(plan: &SweepPlan, fits: &[Fitted]) -> String {
    let mut out = format!("# {}: response surfaces\n", plan.name);
    for f in fits {
        let name = &f.response.name();
        out.push_str(&format!("\n## {name}\n\n"));
        match &f.analysis {
            Ok(a) => {
                let s = subject(name, f, a.model_name(plan.fit.reduce));
                out.push_str(&format!("```text\n{}```\n", table(a, &s)));
            }
            Err(e) => out.push_str(&format!("No surface: {e}.\n")),
        }
    }
    out
}

/// `fit --at`'s prediction as JSON: the point, the fitted mean, its 95 %
/// confidence interval and the 95 % prediction interval of one new run
/// (null where the fit has no residual mean square).
pub fn prediction_json(factors: &[String], x: &[f64], p: &Prediction) -> Value {
    let at: Map<String, Value> = factors
        .iter()
        .zip(x)
        .map(|(f, v)| (f.clone(), json!(v)))
        .collect();
    json!({
        "at": at,
        "value": p.value,
        "mean95": p.mean95.map(|(lo, hi)| [lo, hi]),
        "new95": p.new95.map(|(lo, hi)| [lo, hi]),
    })
}

/// `fit --at`'s prediction as text.
pub fn prediction_text(factors: &[String], x: &[f64], p: &Prediction) -> String {
    let at: Vec<String> = factors
        .iter()
        .zip(x)
        .map(|(f, v)| format!("{f} = {}", super::short(*v)))
        .collect();
    let interval = |i: Option<(f64, f64)>| match i {
        Some((lo, hi)) => format!("[{}, {}]", sig(lo, 6), sig(hi, 6)),
        None => "— (no residual error)".into(),
    };
    format!(
        "\nPrediction at {}: {}\n  95 % confidence interval of the mean: {}\n  95 % prediction interval of one new run: {}\n",
        at.join(", "),
        sig(p.value, 6),
        interval(p.mean95),
        interval(p.new95)
    )
}
