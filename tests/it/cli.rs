//! The `shiftsweep simulate` command as a user runs it: output formats, the
//! trace file, and bad input (exit status 2, a message naming the key or file).

use crate::common::{shiftsweep, stderr};

#[test]
fn simulate_prints_every_response_and_the_status() {
    let o = shiftsweep(&["simulate"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let names = shiftsweep::metrics::response_names();
    for name in &names {
        assert!(
            text.lines().any(|l| l.starts_with(name.as_str())),
            "missing {name}"
        );
    }
    assert_eq!(text.lines().count(), names.len() + 1);
    assert!(text.lines().last().unwrap().ends_with("ok"));
}

#[test]
fn simulate_json_agrees_with_the_library() {
    let o = shiftsweep(&["simulate", "--json", "--set", "schedule.up.fue2.start=16.5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "ok");
    let p = shiftsweep::model::Params {
        up_fue2_start: 16.5,
        ..Default::default()
    };
    let m = shiftsweep::model::Model::new(p).unwrap();
    let lib = shiftsweep::integrate::lockstep::run_one(
        &m,
        shiftsweep::integrate::Precision::F64,
        &mut |_, _| {},
    );
    let names = shiftsweep::metrics::response_names();
    let obj = v["responses"].as_object().unwrap();
    assert_eq!(obj.len(), names.len());
    for (name, value) in names.iter().zip(&lib.responses) {
        assert_eq!(obj[name].as_f64(), *value, "{name}");
    }
    assert!(obj["up.unlock_time"].is_null());
}

#[test]
fn reference_integrator_and_trace() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("trace.csv");
    let o = shiftsweep(&[
        "simulate",
        "--integrator",
        "reference",
        "--trace",
        trace.to_str().unwrap(),
        "--every",
        "100",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "t");
    assert_eq!(&header[1..], &shiftsweep::model::rhs::SIGNAL_NAMES);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // Samples 0, 100, …, 60000: 601 rows of t and 11 signals.
    assert_eq!(rows.len(), 601);
    assert!(rows.iter().all(|r| r.len() == 12));
    assert_eq!(rows[0][0], 0.0);
    assert!((rows[600][0] - 60.0).abs() < 1e-9);
    // Engine speed starts at its rating.
    assert_eq!(rows[0][1], 628.3185);
    // Nothing else left in the directory (no partial files).
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

fn assert_bad_input(args: &[&str], needle: &str) {
    let o = shiftsweep(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    assert!(o.stdout.is_empty(), "{args:?} printed results");
}

#[test]
fn bad_input_exits_2_naming_the_key_or_file() {
    assert_bad_input(
        &["simulate", "--set", "clutch.presure_max=1e6"],
        "did you mean `clutch.pressure_max`",
    );
    assert_bad_input(
        &["simulate", "--set", "rotor.inertia=-1350"],
        "rotor.inertia",
    );
    assert_bad_input(
        &["simulate", "--set", "gearbox.j_ring1=0"],
        "gearbox.j_ring1",
    );
    assert_bad_input(
        &["simulate", "--set", "rotor.inertia"],
        "expected KEY=VALUE",
    );
    assert_bad_input(&["simulate", "--set", "rotor.inertia=abc"], "rotor.inertia");
    assert_bad_input(&["simulate", "--dt", "7e-4"], "sim.dt");
    assert_bad_input(
        &["simulate", "--model", "/no/such/model.toml"],
        "/no/such/model.toml",
    );

    let dir = tempfile::tempdir().unwrap();
    let malformed = dir.path().join("malformed.toml");
    std::fs::write(&malformed, "[clutch\npressure_max = 1e6\n").unwrap();
    assert_bad_input(
        &["simulate", "--model", malformed.to_str().unwrap()],
        "malformed.toml",
    );
    let unknown = dir.path().join("unknown.toml");
    std::fs::write(&unknown, "[engine]\nlagg = 0.2\n").unwrap();
    let o = shiftsweep(&["simulate", "--model", unknown.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown.toml") && stderr(&o).contains("`engine.lagg`"),
        "{}",
        stderr(&o)
    );
    // A trace that cannot be written is bad input too, and nothing is printed.
    assert_bad_input(
        &["simulate", "--trace", "/no/such/dir/t.csv"],
        "/no/such/dir/t.csv",
    );
}

#[test]
fn model_file_sets_keys_by_table() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("model.toml");
    std::fs::write(
        &file,
        "[clutch]\npressure_max = 2e5\n[windows]\nup = [8, 38]\n",
    )
    .unwrap();
    let o = shiftsweep(&["simulate", "--json", "--model", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "no_lock");
}

#[test]
fn keys_lists_every_key() {
    let o = shiftsweep(&["keys"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    for key in shiftsweep::model::all_keys() {
        assert!(text.lines().any(|l| l.starts_with(key)), "missing {key}");
    }
}

/// Every command, as the CLI defines them.
const COMMANDS: [&str; 16] = [
    "simulate",
    "sweep",
    "merge",
    "slurm",
    "status",
    "fit",
    "optimize",
    "run",
    "validate",
    "bench",
    "map",
    "sensitivity",
    "calibrate",
    "keys",
    "completions",
    "man",
];

/// How a shell's completion script offers the command `c`.
fn offered(shell: &str, c: &str) -> String {
    match shell {
        "bash" => format!("shiftsweep,{c})"),
        "zsh" => format!("({c})"),
        _ => format!("__fish_shiftsweep_needs_command\" -f -a \"{c}\""),
    }
}

/// The completion scripts and the manual page come from the CLI's own
/// definition: each offers every command in that shell's own form (and a
/// flag of one), and an unknown shell is bad input.
#[test]
fn completions_and_man_page_cover_every_command() {
    for shell in ["bash", "zsh", "fish"] {
        let o = shiftsweep(&["completions", shell]);
        assert!(o.status.success(), "{shell}: {}", stderr(&o));
        let text = String::from_utf8(o.stdout).unwrap();
        for c in COMMANDS {
            assert!(
                text.contains(&offered(shell, c)),
                "{shell} completions lack `{c}`"
            );
        }
        assert!(
            text.contains("spec-hash"),
            "{shell} completions lack sweep's --spec-hash"
        );
    }
    let o = shiftsweep(&["man"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let page = String::from_utf8(o.stdout).unwrap();
    assert!(
        page.contains(".TH shiftsweep 1"),
        "{}",
        &page[..200.min(page.len())]
    );
    for c in COMMANDS {
        let entry = format!("shiftsweep\\-{c}(1)");
        assert!(page.contains(&entry), "the man page lacks `{entry}`");
    }
    let o = shiftsweep(&["completions", "tcsh"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// An output path that is a folder is bad input, said once, naming the flag;
/// nothing is written.
#[test]
fn an_output_that_is_a_folder_is_named_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let o = shiftsweep(&[
        "sweep",
        "sweeps/paper-upshift-bbd.toml",
        "--out",
        d,
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("--out") && e.contains(d), "{e}");
    assert_eq!(e.matches("is a directory").count(), 1, "{e}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    // A range check runs before any work: clap's own exit status 2.
    let o = shiftsweep(&[
        "optimize",
        "sweeps/paper-upshift-bbd.toml",
        "--pareto",
        "a,b",
        "--points",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--points"), "{}", stderr(&o));
}

/// Every `shiftsweep` (or `cargo run --release --`) command in the shell
/// blocks of README.md, docs/PERFORMANCE.md and docs/ACCURACY.md parses:
/// run with `--help` appended, each exits 0, where an unknown command, an
/// unknown flag or a bad value before it exits 2. The guide cannot drift
/// from the CLI.
#[test]
fn every_command_in_the_guide_parses() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut checked = 0;
    for doc in ["README.md", "docs/PERFORMANCE.md", "docs/ACCURACY.md"] {
        let text = std::fs::read_to_string(root.join(doc)).unwrap();
        let mut in_sh = false;
        let mut line = String::new();
        for raw in text.lines() {
            if raw.starts_with("```") {
                in_sh = raw == "```sh";
                continue;
            }
            if !in_sh {
                continue;
            }
            line.push_str(raw.split(" #").next().unwrap().trim_start_matches('#'));
            if line.ends_with('\\') {
                line.pop();
                continue;
            }
            for command in std::mem::take(&mut line).split("&&") {
                let command = command.split(['>', '|']).next().unwrap();
                let words = shlex::split(command).unwrap_or_default();
                let words: Vec<&str> = words
                    .iter()
                    .map(String::as_str)
                    .skip_while(|w| w.contains('=') || *w == "time")
                    .collect();
                let args: Vec<&str> = match words.as_slice() {
                    ["shiftsweep", rest @ ..] => rest.to_vec(),
                    ["cargo", "run", "--release", "--", rest @ ..] => rest.to_vec(),
                    _ => continue,
                };
                let mut with_help = args.clone();
                with_help.push("--help");
                let o = shiftsweep(&with_help);
                assert!(
                    o.status.success(),
                    "{doc}: `shiftsweep {}` does not parse: {}",
                    args.join(" "),
                    stderr(&o)
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 25, "only {checked} commands found");
}
