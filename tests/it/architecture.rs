//! The layering of docs/DESIGN.md as a test: the top-level modules of `src/`
//! import each other (`crate::…`) along a DAG. Any cycle fails, naming the
//! modules and a file of each edge in it, and so does any import up the
//! layer table DESIGN.md gives (read from it), naming the file.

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

/// The layer table of docs/DESIGN.md ("### Layering": one numbered line per
/// layer, its modules in backticks): module → layer, lowest first.
fn layers() -> BTreeMap<String, usize> {
    let design = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/DESIGN.md");
    let text = std::fs::read_to_string(&design).expect("docs/DESIGN.md");
    let section = text
        .split("### Layering\n")
        .nth(1)
        .expect("DESIGN.md has a Layering section");
    let mut out = BTreeMap::new();
    for line in section.lines().skip_while(|l| !l.starts_with("1. ")) {
        let Some((n, rest)) = line.split_once(". ") else {
            break;
        };
        let Ok(layer) = n.parse::<usize>() else {
            break;
        };
        for name in rest.split('`').skip(1).step_by(2) {
            out.insert(name.to_string(), layer);
        }
    }
    out
}

/// The imports of `g` that go up the layer table `layer`, each as
/// "low (layer) → high (layer), file", and the modules the table lacks.
fn upward(
    g: &BTreeMap<String, BTreeMap<String, String>>,
    layer: &BTreeMap<String, usize>,
) -> (Vec<String>, Vec<String>) {
    let mut up = Vec::new();
    let mut missing = BTreeSet::new();
    for (low, edges) in g {
        for (high, file) in edges {
            match (layer.get(low), layer.get(high)) {
                (Some(a), Some(b)) if b > a => {
                    up.push(format!("{low} ({a}) → {high} ({b}), {file}"));
                }
                (Some(_), Some(_)) => {}
                (a, b) => {
                    if a.is_none() {
                        missing.insert(low.clone());
                    }
                    if b.is_none() {
                        missing.insert(high.clone());
                    }
                }
            }
        }
    }
    (up, missing.into_iter().collect())
}

/// The DAG is the intended one: every top-level module is in DESIGN.md's
/// layer table, and none imports a module of a higher layer (modules of one
/// layer may import each other: the cycle test keeps that a DAG).
#[test]
fn no_module_imports_a_higher_layer() {
    let layer = layers();
    assert!(layer.len() >= 10, "DESIGN.md's layer table: {layer:?}");
    let g = graph();
    let (up, mut missing) = upward(&g, &layer);
    missing.extend(g.keys().filter(|m| !layer.contains_key(*m)).cloned());
    missing.dedup();
    assert!(
        missing.is_empty(),
        "not in DESIGN.md's layer table: {missing:?}"
    );
    assert!(up.is_empty(), "imports up the layer table: {up:#?}");
}

/// A graph of one edge per module: (module, (imported module, file)).
fn graph_of(edges: &[(&str, (&str, &str))]) -> BTreeMap<String, BTreeMap<String, String>> {
    edges
        .iter()
        .map(|&(n, (m, f))| (n.to_string(), [(m.to_string(), f.to_string())].into()))
        .collect()
}

/// The check flags an import one layer up and a module the table lacks.
#[test]
fn the_layer_check_sees_an_upward_import() {
    let g = graph_of(&[
        ("gpu", ("sweep", "gpu/kernel.rs")),
        ("sweep", ("gpu", "sweep/run.rs")),
        ("extra", ("gpu", "extra.rs")),
    ]);
    let layer = layers();
    let (up, missing) = upward(&g, &layer);
    assert_eq!(up, ["gpu (3) → sweep (4), gpu/kernel.rs".to_string()]);
    assert_eq!(missing, ["extra"]);
}

#[test]
fn the_scanner_sees_grouped_and_plain_imports() {
    let got = imports("use crate::{model::Params, sweep};\nlet x = crate::rsm::f(); // crate::map");
    let want: BTreeSet<String> = ["model", "rsm", "sweep"].map(String::from).into();
    assert_eq!(got, want);
    let g = graph_of(&[("a", ("b", "a.rs")), ("b", ("a", "b.rs"))]);
    assert_eq!(cycle(&g), Some(vec!["a".into(), "b".into(), "a".into()]));
}

/// A file's module path under src/: `sweep/run.rs` → [sweep, run],
/// `sweep/mod.rs` → [sweep], `lib.rs` → [].
fn module_path(rel: &Path) -> Vec<String> {
    let mut segs: Vec<String> = rel
        .with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if segs.last().is_some_and(|s| s == "mod" || s == "lib") {
        segs.pop();
    }
    segs
}

/// The paths a file names through `crate::`, `super::` and `self::` (each
/// member of a `{…}` group its own path), resolved against the file's own
/// module path `me`; comments and the file's `#[cfg(test)]` tail skipped.
fn paths(text: &str, me: &[String]) -> Vec<Vec<String>> {
    let code: String = text
        .split("#[cfg(test)]")
        .next()
        .unwrap_or("")
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    for (root, base) in [
        ("crate::", Vec::new()),
        ("super::", me[..me.len().saturating_sub(1)].to_vec()),
        ("self::", me.to_vec()),
    ] {
        for (i, _) in code.match_indices(root) {
            if code[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            let mut segs = base.clone();
            let mut rest = &code[i + root.len()..];
            loop {
                let name = ident(rest);
                if name.is_empty() {
                    break;
                }
                rest = &rest[name.len()..];
                segs.push(name);
                match rest.strip_prefix("::") {
                    Some(r) => rest = r,
                    None => break,
                }
            }
            if let Some(group) = rest.strip_prefix('{') {
                let end = group.find('}').unwrap_or(group.len());
                for item in group[..end].split(',') {
                    let name = ident(item.trim());
                    if !name.is_empty() {
                        let mut p = segs.clone();
                        p.push(name);
                        out.push(p);
                    }
                }
            } else {
                out.push(segs);
            }
        }
    }
    out
}

/// file → the files it imports: each path of [`paths`] resolved to the
/// file of its longest prefix that is a module.
fn file_graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let rel: Vec<PathBuf> = files
        .iter()
        .map(|f| f.strip_prefix(&src).expect("under src/").to_path_buf())
        .collect();
    let by_module: BTreeMap<Vec<String>, String> = rel
        .iter()
        .map(|r| (module_path(r), r.display().to_string()))
        .collect();
    let mut g = BTreeMap::new();
    for (f, r) in files.iter().zip(&rel) {
        let name = r.display().to_string();
        let text = std::fs::read_to_string(f).expect("a source file");
        let me = module_path(r);
        let mut to = BTreeSet::new();
        for p in paths(&text, &me) {
            let file = (0..=p.len())
                .rev()
                .find_map(|n| by_module.get(&p[..n]))
                .expect("the crate root is a module");
            if *file != name {
                to.insert(file.clone());
            }
        }
        g.insert(name, to);
    }
    g
}

/// Pairs of files that import each other, each "a ↔ b".
fn mutual(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<String> {
    g.iter()
        .flat_map(|(a, to)| {
            to.iter()
                .filter(move |b| a < *b && g.get(*b).is_some_and(|t| t.contains(a)))
                .map(move |b| format!("{a} ↔ {b}"))
        })
        .collect()
}

/// Inside a module too the house has no circle: no two files of src/
/// import each other (through `crate::`, `super::` or `self::` paths; a
/// shared helper goes into a file both import, as report/table.rs and
/// sweep/error.rs do).
#[test]
fn no_two_files_import_each_other() {
    let g = file_graph();
    assert!(g.len() > 50, "found only {} files", g.len());
    assert!(
        g["report/refine.rs"].contains("report/table.rs"),
        "the resolver sees super:: imports: {:?}",
        g["report/refine.rs"]
    );
    let pairs = mutual(&g);
    assert!(pairs.is_empty(), "files that import each other: {pairs:#?}");
}

/// The file-level scanner resolves `super::`, `self::` and grouped
/// `crate::` paths, and the pair check flags two files that import each other.
#[test]
fn the_file_scanner_resolves_relative_paths() {
    let me: Vec<String> = ["sweep", "run"].map(String::from).into();
    let got = paths(
        "use super::{points, SweepPlan};\nuse crate::results::csv::f; // crate::x\nself::g();",
        &me,
    );
    let want: Vec<Vec<String>> = vec![
        vec!["results".into(), "csv".into(), "f".into()],
        vec!["sweep".into(), "points".into()],
        vec!["sweep".into(), "SweepPlan".into()],
        vec!["sweep".into(), "run".into(), "g".into()],
    ];
    assert_eq!(got, want);
    let g: BTreeMap<String, BTreeSet<String>> = [
        ("a.rs".to_string(), ["b.rs".to_string()].into()),
        ("b.rs".to_string(), ["a.rs".to_string()].into()),
    ]
    .into();
    assert_eq!(mutual(&g), ["a.rs ↔ b.rs"]);
}

/// One name, one thing: `Problem` names exactly one type in src/ (the
/// optimiser's), not also an error enum and a private helper.
#[test]
fn problem_names_one_type() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let defining: Vec<String> = files
        .iter()
        .filter(|f| {
            let text = std::fs::read_to_string(f).expect("a source file");
            text.lines().any(|l| {
                let l = l.trim_start().trim_start_matches("pub ");
                l.starts_with("struct Problem") || l.starts_with("enum Problem")
            })
        })
        .map(|f| f.strip_prefix(&src).unwrap().display().to_string())
        .collect();
    assert_eq!(defining, ["optimize/mod.rs"]);
}
