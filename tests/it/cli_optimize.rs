//! `shiftsweep run` and `shiftsweep optimize` as a user runs them: the paper
//! pipelines write every file and the report agrees with the CSVs; the
//! optimum on the simulator is never worse than the surface's; constraints
//! hold; the Pareto front trades one response for the other; bad input
//! exits 2 and writes nothing.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::common::{shiftsweep, stderr};

fn root(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// optimum.csv as (strategy, source) → column → cell.
fn optimum_csv(path: &Path) -> HashMap<(String, String), HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            let m: HashMap<String, String> = head
                .iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect();
            ((m["strategy"].clone(), m["source"].clone()), m)
        })
        .collect()
}

/// The rows of the Markdown table under `## {section}`: first cell → cells.
fn md_table(md: &str, section: &str) -> (Vec<String>, HashMap<String, Vec<String>>) {
    let start = md.find(&format!("## {section}\n")).expect(section);
    let rows: Vec<Vec<String>> = md[start..]
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            l.trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect();
    let head = rows[0].clone();
    let body = rows[2..]
        .iter()
        .map(|r| (r[0].clone(), r[1..].to_vec()))
        .collect();
    (head, body)
}

/// A report cell (6 significant digits) against a CSV cell (round trip).
fn agrees(cell: &str, csv: &str, what: &str) {
    let (a, b): (f64, f64) = (cell.parse().expect(what), csv.parse().expect(what));
    assert!(
        (a - b).abs() <= 5e-6 * b.abs().max(1e-300),
        "{what}: report {cell}, CSV {csv}"
    );
}

fn check_pipeline(dir: &Path, objectives: &[&str]) {
    for f in [
        "results.csv",
        "results.csv.meta.json",
        "fits.json",
        "anova.md",
        "optimum.csv",
        "report.md",
    ] {
        assert!(dir.join(f).is_file(), "{}: {f} missing", dir.display());
    }
    let rows = optimum_csv(&dir.join("optimum.csv"));
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    let fits: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("fits.json")).unwrap()).unwrap();
    // The pictures report.md embeds exist: one per strategy over time, and
    // a surface map per response and factor pair.
    let pictures: Vec<&str> = md
        .lines()
        .filter_map(|l| l.strip_prefix("![")?.split_once("](")?.1.strip_suffix(')'))
        .collect();
    for p in &pictures {
        assert!(dir.join(p).is_file(), "{}: {p} missing", dir.display());
    }
    for strategy in std::iter::once("baseline").chain(objectives.iter().copied()) {
        assert!(
            pictures.contains(&format!("plots/{strategy}.png").as_str()),
            "{strategy}"
        );
    }
    let maps = pictures
        .iter()
        .filter(|p| p.starts_with("maps/map-"))
        .count();
    let responses = fits["fits"].as_array().unwrap().len();
    assert_eq!(maps, 3 * responses, "three factor pairs per response");
    let anova = std::fs::read_to_string(dir.join("anova.md")).unwrap();
    for f in fits["fits"].as_array().unwrap() {
        let name = f["response"].as_str().unwrap();
        assert!(anova.contains(&format!("## {name}\n")), "{name}");
        assert!(f.get("terms").is_some() || f.get("error").is_some());
    }
    // Every response cell of both comparison tables is the CSV's number.
    for (section, source) in [
        ("Simulated responses", "simulation"),
        ("Responses on the surfaces", "surface"),
    ] {
        let (head, body) = md_table(&md, section);
        for strategy in std::iter::once("baseline").chain(objectives.iter().copied()) {
            let csv = &rows[&(strategy.to_string(), source.to_string())];
            let cells = &body[strategy];
            for (h, cell) in head[1..].iter().zip(cells) {
                let column = h.split(" (").next().unwrap();
                agrees(
                    cell,
                    &csv[column],
                    &format!("{section} {strategy} {column}"),
                );
            }
        }
    }
    // The strategies table: factors and both objective values.
    let (head, body) = md_table(&md, "Strategies");
    for strategy in objectives {
        let csv_sur = &rows[&(strategy.to_string(), "surface".to_string())];
        let csv_sim = &rows[&(strategy.to_string(), "simulation".to_string())];
        let cells = &body[*strategy];
        assert_eq!(cells[0], "optimum");
        for (h, cell) in head[1..].iter().zip(cells) {
            if h == "value (surface)" {
                agrees(cell, &csv_sur["value"], "surface value");
            } else if h == "value (simulated)" {
                agrees(cell, &csv_sim["value"], "simulated value");
            } else if csv_sur.contains_key(h) && h != "status" {
                agrees(cell, &csv_sur[h], h);
            }
        }
        assert_eq!(csv_sim["status"], "ok");
    }
}

#[test]
fn run_without_a_spec_runs_both_paper_pipelines() {
    let dir = tempfile::tempdir().unwrap();
    let o = shiftsweep(&["run", "--out-dir", s(dir.path()), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    check_pipeline(
        &dir.path().join("paper-upshift-bbd"),
        &["Ha", "Hb", "Ha-lift"],
    );
    check_pipeline(&dir.path().join("paper-downshift-bbd"), &["La", "Lb"]);
    // The upshift's Ha optimum is the box's corner: the report says so.
    let report = std::fs::read_to_string(dir.path().join("paper-upshift-bbd/report.md")).unwrap();
    assert!(
        report.contains(
            "**Ha (surface optimum)** sits on the edge of the factor box: tha at its upper bound 18, thb at its upper bound 13, thc at its lower bound 9."
        ),
        "{report}"
    );
    let out = String::from_utf8_lossy(&o.stdout);
    for name in ["Ha", "Hb", "Ha-lift", "La", "Lb"] {
        assert!(out.contains(&format!(" {name} ")), "{out}");
    }
}

fn upshift_data(dir: &Path) -> PathBuf {
    let spec = root("sweeps/paper-upshift-bbd.toml");
    let o = shiftsweep(&["run", s(&spec), "--out-dir", s(dir), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    dir.join("results.csv")
}

fn optimize_json(spec: &Path, args: &[&str]) -> Value {
    let mut all = vec!["optimize", s(spec)];
    all.extend_from_slice(args);
    all.push("--json");
    let o = shiftsweep(&all);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn the_simulator_optimum_is_never_worse_than_the_surfaces() {
    let dir = tempfile::tempdir().unwrap();
    let data = upshift_data(dir.path());
    let spec = root("sweeps/paper-upshift-bbd.toml");
    let sur = optimize_json(&spec, &["--data", s(&data), "--objective", "Ha"]);
    for key in [
        "objective",
        "on",
        "x",
        "value",
        "predicted",
        "simulated",
        "status",
        "gap",
    ] {
        assert!(sur.get(key).is_some(), "{key}");
    }
    assert_eq!(sur["on"], "surrogate");
    assert_eq!(sur["status"], "optimum");
    assert_eq!(sur["simulated_status"], "ok");
    // The surface optimum is what `run` reported (the same fit, the same
    // deterministic multi-start).
    let rows = optimum_csv(&dir.path().join("optimum.csv"));
    agrees(
        &sur["value"].to_string(),
        &rows[&("Ha".into(), "surface".into())]["value"],
        "Ha value",
    );
    let sim = optimize_json(
        &spec,
        &["--data", s(&data), "--objective", "Ha", "--on", "simulator"],
    );
    assert_eq!(sim["on"], "simulator");
    assert_eq!(sim["status"], "optimum");
    assert!(sim["search"]["runs"].as_u64().unwrap() > 125);
    let x: Vec<f64> = ["tha", "thb", "thc"]
        .iter()
        .map(|f| sim["x"][f].as_f64().unwrap())
        .collect();
    let bounds = [(15.0, 18.0), (12.0, 13.0), (9.0, 12.0)];
    for (v, (lo, hi)) in x.iter().zip(bounds) {
        assert!((lo..=hi).contains(v), "{x:?}");
    }
    // The search ends when no poll point at mesh 1e-3 (coded) improves. An
    // independent check: the 5 × 5 × 5 grid of simulations around its
    // answer, 0.01 and 0.02 (coded) away along each factor (clipped to the
    // box), run through `sweep` on the same backend and precision. The
    // answer's own run reproduces its value bit for bit (lane
    // independence), and no neighbour is better.
    let offsets = [-2.0, -1.0, 0.0, 1.0, 2.0];
    let mut points = Vec::new();
    for da in offsets {
        for db in offsets {
            for dc in offsets {
                let p: Vec<String> = x
                    .iter()
                    .zip(bounds)
                    .zip([da, db, dc])
                    .map(|((v, (lo, hi)), d)| {
                        let half = 0.5 * (hi - lo);
                        format!("{:?}", (v + d * 0.01 * half).clamp(lo, hi))
                    })
                    .collect();
                points.push(format!("[{}]", p.join(", ")));
            }
        }
    }
    let text = std::fs::read_to_string(&spec).unwrap();
    let head = &text[..text.find("[design]").unwrap()];
    let around = dir.path().join("around.toml");
    std::fs::write(
        &around,
        format!(
            "{head}[design]\nkind = \"table\"\npoints = [{}]\n",
            points.join(", ")
        ),
    )
    .unwrap();
    let out = dir.path().join("around.csv");
    let o = shiftsweep(&[
        "sweep",
        s(&around),
        "--out",
        s(&out),
        "--precision",
        "f64",
        "--backend",
        "cpu",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Ha = ΔΩe/628.3 + Δω_MR/36.70 + Δτ_f/831 (the sweep file's objective).
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let terms = [
        (col("up.engine_speed.dip"), 628.3),
        (col("up.rotor_speed.rise"), 36.70),
        (col("up.friction_torque.rise"), 831.0),
    ];
    let values: Vec<f64> = lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            assert_eq!(c[col("status")], "ok", "{l}");
            terms
                .iter()
                .map(|&(i, sc)| c[i].parse::<f64>().unwrap() / sc)
                .sum()
        })
        .collect();
    let value = sim["value"].as_f64().unwrap();
    let centre = values[values.len() / 2];
    assert!(
        (centre - value).abs() <= 1e-12 * value,
        "the answer's run gives {centre}, the search reported {value}"
    );
    let best = values.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        value <= best,
        "a neighbour of the simulator optimum is better: {best} < {value}"
    );
    // And the surface's optimum, simulated, is no better either.
    let b = sur["simulated_value"].as_f64().unwrap();
    assert!(
        value <= b,
        "simulator {value} vs surface optimum simulated {b}"
    );
}

fn spec_with(dir: &Path, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(root("sweeps/paper-upshift-bbd.toml")).unwrap();
    let path = dir.join("spec.toml");
    std::fs::write(&path, format!("{text}\n{extra}")).unwrap();
    path
}

#[test]
fn constraints_hold_at_the_optimum_and_infeasible_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let data = upshift_data(dir.path());
    let spec = spec_with(
        dir.path(),
        r#"
[[objective]]
name = "calm"
minimize = [{ response = "up.friction_torque.rise", scale = 831.0 }]
constraints = ["thb <= tha - 4.5", "up.engine_speed.dip <= 160"]

[[objective]]
name = "impossible"
minimize = [{ response = "up.friction_torque.rise", scale = 831.0 }]
constraints = ["up.engine_speed.dip <= 1"]

[[objective]]
name = "desired"
desirability = [
    { response = "up.friction_torque.rise", goal = "minimize", low = 640.0, high = 745.0 },
    { response = "up.engine_speed.dip", goal = "target", target = 150.0, low = 140.0, high = 165.0, importance = 5 },
]
"#,
    );
    let v = optimize_json(&spec, &["--data", s(&data), "--objective", "calm"]);
    assert_eq!(v["status"], "optimum");
    let (tha, thb) = (
        v["x"]["tha"].as_f64().unwrap(),
        v["x"]["thb"].as_f64().unwrap(),
    );
    assert!(thb <= tha - 4.5 + 1e-6, "{tha} {thb}");
    let e = v["predicted"]["up.engine_speed.dip"].as_f64().unwrap();
    assert!(e <= 160.0 + 1e-6, "{e}");
    let v = optimize_json(&spec, &["--data", s(&data), "--objective", "impossible"]);
    assert_eq!(v["status"], "infeasible");
    // Relative to the constraint's magnitude: ΔΩe ≈ 150 against a bound of 1.
    assert!(v["search"]["least_violation"].as_f64().unwrap() > 0.5);
    let v = optimize_json(&spec, &["--data", s(&data), "--objective", "desired"]);
    assert_eq!(v["sense"], "maximize");
    let d = v["value"].as_f64().unwrap();
    assert!(d > 0.0 && d <= 1.0, "{d}");
}

#[test]
fn the_pareto_front_trades_one_response_for_the_other() {
    let dir = tempfile::tempdir().unwrap();
    let data = upshift_data(dir.path());
    let spec = root("sweeps/paper-upshift-bbd.toml");
    let (a, b) = ("up.engine_speed.dip", "up.thrust.overshoot");
    let o = shiftsweep(&[
        "optimize",
        s(&spec),
        "--data",
        s(&data),
        "--pareto",
        &format!("{a},{b}"),
        "--points",
        "9",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut r = csv::Reader::from_reader(o.stdout.as_slice());
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let col = |n: &str| head.iter().position(|h| h == n).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 9);
    let num = |row: &csv::StringRecord, c: &str| -> f64 { row[col(c)].parse().unwrap() };
    for w in rows.windows(2) {
        assert_eq!(&w[1][col("status")], "optimum");
        // Along the front r₂'s bound loosens and r₁ can only fall.
        assert!(num(&w[1], b) >= num(&w[0], b) - 1e-6);
        assert!(num(&w[1], a) <= num(&w[0], a) + 1e-6 * num(&w[0], a));
    }
    assert!(num(&rows[8], a) < num(&rows[0], a));
    assert_eq!(&rows[0][col("simulated_status")], "ok");
}

#[test]
fn bad_objectives_exit_2_and_name_the_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let spec = root("sweeps/paper-upshift-bbd.toml");
    let o = shiftsweep(&["optimize", s(&spec), "--objective", "Hc", "--data", "x.csv"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no [[objective]] `Hc` (defined: Ha, Hb, Ha-lift)"),
        "{}",
        stderr(&o)
    );
    let o = shiftsweep(&["optimize", s(&spec), "--objective", "Ha"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--data"), "{}", stderr(&o));
    for (extra, says) in [
        (
            "[[objective]]\nname = \"x\"\nminimize = [{ response = \"up.lock_time\", scal = 1.0 }]\n",
            "unknown field `scal`",
        ),
        (
            "[[objective]]\nname = \"x\"\nminimize = [{ response = \"up.pressure.peak_to_peak\", scale = 1.0 }]\n",
            "minimize[0]: `up.pressure.peak_to_peak` is not among the sweep's `responses`",
        ),
        (
            "[[objective]]\nname = \"x\"\nminimize = [{ response = \"up.lock_time\", scale = 1.0 }]\nconstraints = [\"thd <= 3\"]\n",
            "constraints[0] `thd <= 3`",
        ),
        (
            "[[objective]]\nname = \"x\"\nminimize = [{ response = \"up.lock_time\", scale = -1.0 }]\n",
            "`scale` = -1 must be a positive number",
        ),
    ] {
        let bad = spec_with(dir.path(), extra);
        let out = dir.path().join("out");
        let o = shiftsweep(&["run", s(&bad), "--out-dir", s(&out), "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "{extra}");
        let e = stderr(&o);
        assert!(e.contains("spec.toml") && e.contains(says), "{e}");
        assert!(!out.exists(), "nothing is written for bad input");
    }
    // A cubic has 20 terms, more than the 17 runs: the job stops at the
    // first objective, with the analysis that says why already written.
    let text = std::fs::read_to_string(&spec)
        .unwrap()
        .replace("model = \"quadratic\"", "model = \"cubic\"");
    let cubic = dir.path().join("cubic.toml");
    std::fs::write(&cubic, text).unwrap();
    let out = dir.path().join("cubic");
    let o = shiftsweep(&["run", s(&cubic), "--out-dir", s(&out), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("objective `Ha`"), "{}", stderr(&o));
    let anova = std::fs::read_to_string(out.join("anova.md")).unwrap();
    assert!(
        anova.contains("No surface: 17 usable rows cannot fit the 20 terms"),
        "{anova}"
    );
    assert!(!out.join("report.md").exists());
    let text = std::fs::read_to_string(&spec)
        .unwrap()
        .replace("thc = 9.0\n", "");
    let bad = dir.path().join("nobase.toml");
    std::fs::write(&bad, text).unwrap();
    let o = shiftsweep(&["run", s(&bad), "--out-dir", s(&dir.path().join("o2"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("[baseline]: no value for factor `thc`"),
        "{}",
        stderr(&o)
    );
}

/// The cells of optimum.csv's row for `strategy` and `source`.
fn optimum_row(csv: &str, strategy: &str, source: &str) -> Vec<String> {
    csv.lines()
        .find(|l| l.starts_with(&format!("{strategy},{source},")))
        .unwrap_or_else(|| panic!("no {strategy},{source} in\n{csv}"))
        .split(',')
        .map(String::from)
        .collect()
}

/// On the shipped downshift pipeline, whose reduced surfaces are poor away
/// from the design points, `run` refines La on the simulator: no worse than
/// the surface optimum simulated, and the very point and value that
/// `optimize --on simulator` finds from the same data (same backend and
/// precision); report.md names it and what refining gained. With
/// `[optimize] refine = false` there is no refined row or section and the
/// rest of optimum.csv is unchanged.
#[test]
fn run_refines_each_optimum_on_the_simulator() {
    let dir = tempfile::tempdir().unwrap();
    let spec = root("sweeps/paper-downshift-bbd.toml");
    let out = dir.path().join("down");
    crate::common::on_cpu("run", &spec, "--out-dir", &out);
    let csv = std::fs::read_to_string(out.join("optimum.csv")).unwrap();
    let surface = optimum_row(&csv, "La", "simulation");
    let refined = optimum_row(&csv, "La", "refined");
    let value = |r: &[String]| -> f64 { r[3].parse().unwrap() };
    assert!(
        value(&refined) <= value(&surface),
        "refined {} against the surface optimum's {}",
        value(&refined),
        value(&surface)
    );
    let j = optimize_json(
        &spec,
        &[
            "--data",
            out.join("results.csv").to_str().unwrap(),
            "--objective",
            "La",
            "--on",
            "simulator",
            "--precision",
            "f32",
            "--backend",
            "cpu",
        ],
    );
    assert_eq!(j["value"].as_f64().unwrap(), value(&refined));
    for (k, name) in ["tla", "tlb", "tlc"].iter().enumerate() {
        let x: f64 = refined[4 + k].parse().unwrap();
        assert_eq!(j["x"][name].as_f64().unwrap(), x, "{name}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Refined on the simulator"), "{report}");
    // La's surface optimum predicts a one-way clutch shock that its
    // simulation does not have (0): the miss is absolute, never "inf %".
    assert!(
        report.contains("simulated 0, off by -14.2521 absolute"),
        "{report}"
    );
    assert!(!report.contains("inf"), "{report}");
    assert!(
        report.lines().any(|l| l.starts_with("| La | ")),
        "La's refined row"
    );

    let text = std::fs::read_to_string(&spec).unwrap() + "\n[optimize]\nrefine = false\n";
    let off = dir.path().join("off.toml");
    std::fs::write(&off, text).unwrap();
    let out_off = dir.path().join("off");
    crate::common::on_cpu("run", &off, "--out-dir", &out_off);
    let csv_off = std::fs::read_to_string(out_off.join("optimum.csv")).unwrap();
    let without: Vec<&str> = csv.lines().filter(|l| !l.contains(",refined,")).collect();
    assert_eq!(csv_off.lines().collect::<Vec<_>>(), without);
    let report_off = std::fs::read_to_string(out_off.join("report.md")).unwrap();
    assert!(!report_off.contains("Refined on the simulator"));
    assert!(!out_off.join("plots/La-refined.png").exists());
    assert!(out.join("plots/La-refined.png").exists());
}
