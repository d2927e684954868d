//! The layering of docs/DESIGN.md as a test: the top-level modules of `src/`
//! import each other (`crate::…`) along a DAG. Any cycle fails, naming the
//! modules and a file of each edge in it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("src/ is readable") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level modules named by `crate::` paths in `text`: `crate::x::…`
/// and each first segment of `crate::{x::…, y, …}`. Comments are skipped.
fn imports(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            if let Some(group) = rest.strip_prefix('{') {
                let end = group.find('}').unwrap_or(group.len());
                for item in group[..end].split(',') {
                    let name: String = item
                        .trim()
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !name.is_empty() {
                        out.insert(name);
                    }
                }
            } else {
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() {
                    out.insert(name);
                }
            }
        }
    }
    out
}

/// module → (imported module → a file that imports it).
fn graph() -> BTreeMap<String, BTreeMap<String, String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut g: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(&src).expect("under src/");
        let top = rel
            .components()
            .next()
            .expect("a path")
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        // The binary (main.rs, cli/) uses the library by its name, not crate::.
        if top == "main" || top == "lib" || top == "cli" {
            continue;
        }
        let text = std::fs::read_to_string(&f).expect("a source file");
        let edges = g.entry(top.clone()).or_default();
        for m in imports(&text) {
            if m != top {
                edges.entry(m).or_insert_with(|| rel.display().to_string());
            }
        }
    }
    g
}

/// A cycle through the graph, if there is one (depth-first search).
fn cycle(g: &BTreeMap<String, BTreeMap<String, String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeMap<String, String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in g.get(n).into_iter().flat_map(|e| e.keys()) {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = stack.iter().position(|s| s == m).expect("on the stack");
                    let mut c = stack[start..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, g, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            let mut stack = Vec::new();
            if let Some(c) = visit(n, g, &mut state, &mut stack) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn top_level_modules_form_a_dag() {
    let g = graph();
    assert!(g.len() >= 10, "found only {:?}", g.keys());
    if let Some(c) = cycle(&g) {
        let edges: Vec<String> = c
            .windows(2)
            .map(|w| format!("{} → {} ({})", w[0], w[1], g[&w[0]][&w[1]]))
            .collect();
        panic!("import cycle: {}", edges.join(", "));
    }
}

/// The DAG is the intended one: physics and backends never import the
/// layers that use them (DESIGN.md: model → integrate/metrics → backend,
/// gpu → sweep → results users → report → pipeline).
#[test]
fn lower_layers_do_not_import_higher_ones() {
    let g = graph();
    let forbidden: [(&str, &[&str]); 5] = [
        (
            "model",
            &[
                "integrate",
                "backend",
                "gpu",
                "sweep",
                "rsm",
                "optimize",
                "report",
                "pipeline",
            ],
        ),
        (
            "integrate",
            &[
                "backend", "gpu", "sweep", "rsm", "optimize", "report", "pipeline",
            ],
        ),
        (
            "sweep",
            &[
                "rsm",
                "optimize",
                "sensitivity",
                "map",
                "slurm",
                "report",
                "pipeline",
            ],
        ),
        (
            "results",
            &["sweep", "rsm", "optimize", "report", "pipeline"],
        ),
        ("report", &["pipeline"]),
    ];
    for (low, high) in forbidden {
        for h in high {
            assert!(
                !g.get(low).is_some_and(|e| e.contains_key(*h)),
                "{low} imports {h} ({})",
                g[low][*h]
            );
        }
    }
}

#[test]
fn the_scanner_sees_grouped_and_plain_imports() {
    let got = imports("use crate::{model::Params, sweep};\nlet x = crate::rsm::f(); // crate::map");
    let want: BTreeSet<String> = ["model", "rsm", "sweep"].map(String::from).into();
    assert_eq!(got, want);
    let g: BTreeMap<String, BTreeMap<String, String>> =
        [("a", [("b", "a.rs")]), ("b", [("a", "b.rs")])]
            .into_iter()
            .map(|(n, e)| {
                (
                    n.to_string(),
                    e.into_iter()
                        .map(|(m, f)| (m.to_string(), f.to_string()))
                        .collect(),
                )
            })
            .collect();
    assert_eq!(cycle(&g), Some(vec!["a".into(), "b".into(), "a".into()]));
}
