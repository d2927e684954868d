//! report.html in a real browser (headless Chromium, `--dump-dom`): the
//! page's self-check passes with no script error, the predictions and
//! objective values it shows at a fragment equal the fits' to 1e-9
//! relative, a bad fragment is a message on the page, it never shows NaN,
//! and it needs nothing but its own folder.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use shiftsweep::optimize::surrogate::Fitted;
use shiftsweep::pipeline;
use shiftsweep::robust::column::Column;
use shiftsweep::sweep::SweepPlan;

use crate::common::{on_cpu, stderr};

/// The relative agreement the issue asks of the page against `fit`: the
/// page repeats the Rust arithmetic, so any real difference is a bug.
const AGREE: f64 = 1e-9;

/// Whether the browser tests must find Chromium (`SHIFTSWEEP_REQUIRE_BROWSER=1`,
/// set by `.ci/run`, which installs it).
fn require_browser() -> bool {
    std::env::var("SHIFTSWEEP_REQUIRE_BROWSER").is_ok_and(|v| v == "1")
}

fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    assert!(
        !require_browser(),
        "SHIFTSWEEP_REQUIRE_BROWSER=1, but no chromium on PATH"
    );
    eprintln!("skipped: no chromium on PATH");
    None
}

/// The DOM of `page#fragment` after its script ran.
fn dom(browser: &Path, page: &Path, fragment: &str) -> String {
    let profile = tempfile::tempdir().unwrap();
    let url = format!(
        "file://{}#{fragment}",
        page.canonicalize().unwrap().display()
    );
    let o = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            &format!("--user-data-dir={}", profile.path().display()),
            "--dump-dom",
            &url,
        ])
        .output()
        .expect("chromium runs");
    assert!(o.status.success(), "{}", stderr(&o));
    String::from_utf8(o.stdout).unwrap()
}

/// The attributes of every element carrying attribute `key`, by its value.
fn elements(dom: &str, key: &str) -> HashMap<String, HashMap<String, String>> {
    let mut out = HashMap::new();
    let needle = format!(" {key}=\"");
    let mut from = 0;
    while let Some(i) = dom[from..].find(&needle) {
        let at = from + i;
        let start = dom[..at].rfind('<').unwrap();
        let end = at + dom[at..].find('>').unwrap();
        let attrs = attributes(&dom[start..end]);
        out.insert(attrs[key].clone(), attrs);
        from = end;
    }
    out
}

fn attributes(tag: &str) -> HashMap<String, String> {
    let mut out = HashMap::new();
    let mut rest = tag;
    while let Some(eq) = rest.find("=\"") {
        let name = rest[..eq].rsplit(' ').next().unwrap().to_string();
        let value_end = eq + 2 + rest[eq + 2..].find('"').unwrap();
        out.insert(name, rest[eq + 2..value_end].replace("&amp;", "&"));
        rest = &rest[value_end + 1..];
    }
    out
}

/// The part of the DOM a reader sees: everything before the data and the
/// script.
fn visible(dom: &str) -> &str {
    &dom[..dom.find("<script type=\"application/json\"").unwrap()]
}

fn close(got: &str, want: f64, what: &str) {
    let g: f64 = got
        .parse()
        .unwrap_or_else(|_| panic!("{what}: `{got}` is no number"));
    assert!(
        (g - want).abs() <= AGREE * want.abs().max(f64::MIN_POSITIVE),
        "{what}: page {g} against fit {want}"
    );
}

/// The point a fragment sets: the box centre with the named factors moved.
fn point(plan: &SweepPlan, fragment: &str) -> Vec<f64> {
    let mut x: Vec<f64> = plan.bounds().iter().map(|c| c.mid()).collect();
    for part in fragment.split('&').filter(|p| !p.is_empty()) {
        let (k, v) = part.split_once('=').unwrap();
        let j = plan.factors.iter().position(|f| f.name == k).unwrap();
        x[j] = v.parse().unwrap();
    }
    x
}

/// Loads `dir/report.html` at each fragment: the self-check passed, no
/// script error, no NaN, and every prediction (value, 95 % band of the mean)
/// and objective value equal to the fits'. Returns how many predictions with
/// a band it compared.
fn check(browser: &Path, spec: &Path, dir: &Path, fragments: &[&str]) -> usize {
    let plan = SweepPlan::load(spec).unwrap();
    let fits: Vec<Fitted> = pipeline::fit_all(&plan, &dir.join("results.csv")).unwrap();
    let page = dir.join("report.html");
    let mut banded = 0;
    for fragment in fragments {
        let full = dom(browser, &page, fragment);
        let d = visible(&full);
        let self_check = elements(d, "id").remove("selfcheck").unwrap();
        assert_eq!(self_check["data-ok"], "true", "{fragment}: {self_check:?}");
        assert!(
            !d.contains("data-script-error"),
            "{fragment}: a script error"
        );
        assert!(!d.contains("data-error"), "{fragment}: a message");
        assert!(!d.contains("NaN"), "{fragment}: NaN shown");
        let x = point(&plan, fragment);
        let shown = elements(d, "data-prediction");
        for f in &fits {
            let name = f.response.name();
            let Some(p) = f.prediction(&x) else { continue };
            let e = &shown[&name];
            close(&e["data-value"], p.value, &format!("{fragment} {name}"));
            if let Some((lo, hi)) = p.mean95 {
                close(&e["data-low95"], lo, &format!("{fragment} {name} low95"));
                close(&e["data-high95"], hi, &format!("{fragment} {name} high95"));
                banded += 1;
            }
        }
        let objectives = elements(d, "data-objective");
        for o in &plan.objectives {
            let predict = |k: Column| {
                let f = fits.iter().find(|f| f.response == k).unwrap();
                f.prediction(&x).unwrap().value
            };
            let want = o.value(o.cost(&predict));
            close(
                &objectives[&o.name]["data-value"],
                want,
                &format!("{fragment} {}", o.name),
            );
        }
    }
    banded
}

fn run(spec: &Path, out: &Path) {
    on_cpu("run", spec, "--out-dir", out);
}

/// The shipped upshift pipeline's output folder, run once for the tests
/// that only read it (in Cargo's scratch folder for integration tests).
fn upshift() -> &'static Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report_html-upshift");
        let _ = std::fs::remove_dir_all(&dir);
        run(&shipped("paper-upshift-bbd.toml"), &dir);
        dir
    })
}

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sweeps")
        .join(name)
}

/// The shipped pipelines' pages: a full quadratic (upshift) and a reduced
/// one (downshift, backward elimination at 0.1).
#[test]
fn the_paper_pipelines_pages_agree_with_their_fits_in_a_browser() {
    let Some(browser) = chromium() else { return };
    let dir = tempfile::tempdir().unwrap();
    let up = shipped("paper-upshift-bbd.toml");
    run(&up, &dir.path().join("up"));
    let n = check(
        &browser,
        &up,
        &dir.path().join("up"),
        &["", "tha=16.5&thb=13", "tha=15.25&thb=12.125&thc=11.75"],
    );
    assert!(n > 0, "no band compared");
    let down = shipped("paper-downshift-bbd.toml");
    run(&down, &dir.path().join("down"));
    let plan = SweepPlan::load(&down).unwrap();
    let names: Vec<&str> = plan.factors.iter().map(|f| f.name.as_str()).collect();
    let (lo, hi) = (plan.factors[0].low, plan.factors[1].high);
    let frag = format!("{}={lo}&{}={hi}", names[0], names[1]);
    check(&browser, &down, &dir.path().join("down"), &["", &frag]);
}

/// A cubic (the upshift on a 4-level grid, 64 runs, 20 terms) with a
/// desirability objective beside the seed's, and a robust sweep, whose
/// surfaces are its per-point statistic columns.
#[test]
fn a_cubic_and_a_robust_sweeps_pages_agree_with_their_fits() {
    let Some(browser) = chromium() else { return };
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(shipped("paper-upshift-bbd.toml")).unwrap();
    let design = text.find("[design]").unwrap();
    let fit = text.find("[fit]").unwrap();
    let cubic = format!(
        "{}[design]\nkind = \"grid\"\nlevels = 4\n\n{}",
        &text[..design],
        &text[fit..]
    )
    .replace("model = \"quadratic\"", "model = \"cubic\"")
        + "\n[[objective]]\nname = \"smooth\"\ndesirability = [\n\
        { response = \"up.friction_torque.rise\", goal = \"minimize\", low = 640.0, high = 745.0 },\n\
        { response = \"up.lock_time\", goal = \"target\", target = 13.1, low = 13.0, high = 13.3, weight = 2, importance = 5 },\n]\n";
    let spec = dir.path().join("cubic.toml");
    std::fs::write(&spec, cubic).unwrap();
    run(&spec, &dir.path().join("cubic"));
    let fits = std::fs::read_to_string(dir.path().join("cubic/fits.json")).unwrap();
    assert!(fits.contains("tha^3"), "a cubic was fitted");
    check(
        &browser,
        &spec,
        &dir.path().join("cubic"),
        &["tha=17&thc=9.5"],
    );

    let shipped_robust = std::fs::read_to_string(shipped("robust-upshift.toml")).unwrap();
    let spec = dir.path().join("robust.toml");
    std::fs::write(
        &spec,
        shipped_robust.replace("samples = 256", "samples = 12"),
    )
    .unwrap();
    run(&spec, &dir.path().join("robust"));
    let d = dom(&browser, &dir.path().join("robust/report.html"), "");
    let shown = elements(visible(&d), "data-prediction");
    assert!(
        shown.contains_key("up.engine_speed.dip.p95") && shown.contains_key("ok_fraction"),
        "{:?}",
        shown.keys()
    );
    check(&browser, &spec, &dir.path().join("robust"), &["thb=12.25"]);
}

/// A fragment naming no factor, a value out of bounds and one that is no
/// number are each a message on the page; the known factors still apply.
#[test]
fn a_bad_fragment_is_said_on_the_page() {
    let Some(browser) = chromium() else { return };
    let page = upshift().join("report.html");
    for (fragment, kind) in [
        ("thx=1", "unknown-factor"),
        ("tha=99", "out-of-bounds"),
        ("tha=abc", "not-a-number"),
        ("tha=%", "bad-encoding"),
        ("%E0%A4%A=1", "bad-encoding"),
    ] {
        let full = dom(&browser, &page, &format!("thb=13&{fragment}"));
        let d = visible(&full);
        let errors = elements(d, "data-error");
        assert!(errors.contains_key(kind), "{fragment}: {errors:?}");
        assert!(!d.contains("NaN"), "{fragment}: NaN shown");
        let boxes = elements(d, "data-factor");
        assert_eq!(boxes["thb"]["value"], "13", "{fragment}: thb still set");
        let thb = elements(d, "data-prediction");
        assert!(thb.values().all(|e| e.contains_key("data-value")));
        assert!(
            !d.contains("data-script-error"),
            "{fragment}: a script error"
        );
        let self_check = elements(d, "id").remove("selfcheck").unwrap();
        assert_eq!(self_check["data-ok"], "true", "{fragment}: the page ran on");
    }
}

/// The page is one file that needs only its folder: no `http` in any `src`
/// or `href`, every relative picture present.
#[test]
fn the_page_needs_nothing_but_its_folder() {
    let dir = upshift();
    let page = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let mut pictures = 0;
    for attr in ["src=\"", "href=\""] {
        for (i, _) in page.match_indices(attr) {
            let rest = &page[i + attr.len()..];
            let target = &rest[..rest.find('"').unwrap()];
            assert!(!target.contains("http"), "{attr}{target}");
            if attr == "src=\"" {
                assert!(dir.join(target).is_file(), "{target} missing");
                pictures += 1;
            }
        }
    }
    assert!(
        pictures > 10,
        "the report's pictures are linked ({pictures})"
    );
    assert!(!page.contains("<link"), "no external style sheet");
}

/// `page` with `script` (a `<script>…</script></body>`) in place of its
/// `</body>`, and without its Content-Security-Policy, which would refuse
/// the added script: how a test drives the page as a user would.
fn with_script(page: &str, script: &str) -> String {
    let start = page
        .find("<meta http-equiv=\"Content-Security-Policy\"")
        .expect("the page has a policy");
    let end = start + page[start..].find('>').unwrap() + 1;
    format!("{}{}", &page[..start], &page[end..]).replace("</body>", script)
}

/// The DOM of the page `page` (its text) driven by `script` as
/// [`with_script`] adds it, at `fragment`.
fn driven(browser: &Path, page: &str, script: &str, fragment: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("driven.html");
    std::fs::write(&file, with_script(page, script)).unwrap();
    dom(browser, &file, fragment)
}

/// A drag in the first cell (tha) from a quarter to three quarters of its
/// width, as pointer events: tha moves to where the pointer is on the cell's
/// axis, 15 + 3·(0.75·190 − 6)/178 = 17.3006 (the cell is 190 wide with 6 of
/// padding a side), on the thousandth grid of its range, 17.301; the box, the
/// link and every prediction follow.
#[test]
fn dragging_a_cell_moves_the_point_and_the_link() {
    let Some(browser) = chromium() else { return };
    let page = std::fs::read_to_string(upshift().join("report.html")).unwrap();
    let drag = r#"<script>
const svg = document.querySelector("svg.cell");
const b = svg.getBoundingClientRect();
const ev = (t, x) => svg.dispatchEvent(new PointerEvent(t, { clientX: x, clientY: b.top + 10, pointerId: 1, bubbles: true }));
ev("pointerdown", b.left + 0.25 * b.width);
ev("pointermove", b.left + 0.75 * b.width);
ev("pointerup", b.left + 0.75 * b.width);
document.body.setAttribute("data-hash", location.hash);
</script>
</body>"#;
    let full = driven(&browser, &page, drag, "");
    let d = visible(&full);
    let hash = elements(d, "data-hash").into_keys().next().unwrap();
    let tha: f64 = elements(d, "data-factor")["tha"]["value"].parse().unwrap();
    assert_eq!(tha, 17.301);
    assert_eq!(hash, format!("#tha={tha}&thb=12.5&thc=10.5"));
    let plan = SweepPlan::load(&shipped("paper-upshift-bbd.toml")).unwrap();
    let fits = pipeline::fit_all(&plan, &upshift().join("results.csv")).unwrap();
    let shown = elements(d, "data-prediction");
    for f in &fits {
        let p = f.prediction(&[tha, 12.5, 10.5]).unwrap();
        close(&shown[&f.response.name()]["data-value"], p.value, "dragged");
    }
}

/// A drag of many moves writes the link once, when it ends: browsers
/// rate-limit `history.replaceState` (Safari throws after ~100 calls in
/// 10 s), so a call per pointer move breaks a long drag.
#[test]
fn a_drag_writes_the_link_once_when_it_ends() {
    let Some(browser) = chromium() else { return };
    let page = std::fs::read_to_string(upshift().join("report.html")).unwrap();
    let drag = r#"<script>
let calls = 0;
const replace = history.replaceState.bind(history);
history.replaceState = (...a) => { calls++; return replace(...a); };
const svg = document.querySelector("svg.cell");
const b = svg.getBoundingClientRect();
const ev = (t, x) => svg.dispatchEvent(new PointerEvent(t, { clientX: x, clientY: b.top + 10, pointerId: 1, bubbles: true }));
ev("pointerdown", b.left + 0.25 * b.width);
for (let i = 0; i <= 150; i++) ev("pointermove", b.left + (0.25 + 0.5 * i / 150) * b.width);
document.body.setAttribute("data-during", String(calls));
ev("pointerup", b.left + 0.75 * b.width);
document.body.setAttribute("data-calls", String(calls));
document.body.setAttribute("data-hash", location.hash);
</script>
</body>"#;
    let full = driven(&browser, &page, drag, "");
    let d = visible(&full);
    let body = elements(d, "data-calls").into_values().next().unwrap();
    assert_eq!(body["data-during"], "0", "no link written during the drag");
    assert_eq!(body["data-calls"], "1", "one link written when it ends");
    assert_eq!(body["data-hash"], "#tha=17.301&thb=12.5&thc=10.5");
}

/// Clearing a factor's box, or leaving a partial number in it (which the
/// browser reads as ""), leaves the point where it was, also where 0 is in
/// the factor's range (the page's tha range is widened to [0, 18] here, so
/// `Number("")`, 0, would be a valid value).
#[test]
fn an_empty_box_leaves_the_point_where_it_is() {
    let Some(browser) = chromium() else { return };
    let page = std::fs::read_to_string(upshift().join("report.html")).unwrap();
    let widened = page.replacen("\"low\":15.0,\"high\":18.0", "\"low\":0.0,\"high\":18.0", 1);
    assert_ne!(widened, page, "tha's range is in the page's data");
    let clear = r#"<script>
const box = document.querySelector('input[data-factor="tha"]');
box.value = "";
box.dispatchEvent(new Event("change"));
</script>
</body>"#;
    let full = driven(&browser, &widened, clear, "tha=16");
    let d = visible(&full);
    assert_eq!(elements(d, "data-factor")["tha"]["value"], "16");
    assert!(!d.contains("data-error"), "no message for an empty box");
    let plan = SweepPlan::load(&shipped("paper-upshift-bbd.toml")).unwrap();
    let fits = pipeline::fit_all(&plan, &upshift().join("results.csv")).unwrap();
    let shown = elements(d, "data-prediction");
    for f in &fits {
        let p = f.prediction(&[16.0, 12.5, 10.5]).unwrap();
        close(&shown[&f.response.name()]["data-value"], p.value, "cleared");
    }
}

/// The explorer hatches the region where the selected objective's
/// constraints break on the colour map's canvas, not as a `<rect>` per
/// cell (up to 6,561 of them, rebuilt on every move). A lift constraint of
/// 11 kN, which the upshift breaks over part of the box, makes a region.
#[test]
fn the_explorer_hatches_on_its_canvas() {
    let Some(browser) = chromium() else { return };
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(shipped("paper-upshift-bbd.toml")).unwrap();
    let tight = text.replace(
        "up.thrust.overshoot <= 14000",
        "up.thrust.overshoot <= 11000",
    );
    assert_ne!(tight, text);
    let spec = dir.path().join("tight.toml");
    std::fs::write(&spec, tight).unwrap();
    run(&spec, &dir.path().join("out"));
    let full = dom(&browser, &dir.path().join("out/report.html"), "thc=9");
    let d = visible(&full);
    assert!(!d.contains("url(#hatch)"), "no hatch shapes in the SVG");
    let canvas = elements(d, "data-hatched").into_values().next().unwrap();
    let hatched: usize = canvas["data-hatched"].parse().unwrap();
    assert!(
        hatched > 0 && hatched < 81 * 81,
        "part of the map is hatched: {hatched}"
    );
}

/// The self-check covers the objectives and their feasibility at the marked
/// points, not only the polynomials: the program writes each mark's values,
/// and a page whose objective arithmetic or constraint tolerance differs
/// from the program's (here: the data altered under it) fails its check.
#[test]
fn the_self_check_covers_the_marks_objectives_and_feasibility() {
    let Some(browser) = chromium() else { return };
    let dir = tempfile::tempdir().unwrap();
    let page = std::fs::read_to_string(upshift().join("report.html")).unwrap();
    let full = dom(&browser, &upshift().join("report.html"), "");
    let count: usize = elements(visible(&full), "id")["selfcheck"]["data-count"]
        .parse()
        .unwrap();
    let data = &page[page.find("\"marks\":").unwrap()..];
    let marks = data.matches("\"feasible\":").count();
    assert!(
        marks >= 4 * 4,
        "each mark has every objective's values: {marks}"
    );
    // Every objective of every mark counts twice (value, feasibility).
    assert!(count > 2 * marks, "{count} checks, {marks} mark objectives");
    for (what, from, to) in [
        (
            "a value",
            "\"objectives\":{\"Ha\":{\"value\":",
            "\"objectives\":{\"Ha\":{\"value\":1e3,\"was\":",
        ),
        ("a feasibility", "\"feasible\":true", "\"feasible\":false"),
    ] {
        assert!(page.contains(from), "{what}: {from}");
        let altered = dir.path().join("altered.html");
        std::fs::write(&altered, page.replacen(from, to, 1)).unwrap();
        let full = dom(&browser, &altered, "");
        let self_check = elements(visible(&full), "id").remove("selfcheck").unwrap();
        assert_eq!(
            self_check["data-ok"], "false",
            "{what} altered: {self_check:?}"
        );
    }
}

/// The page carries a Content-Security-Policy that loads nothing by default
/// and allows its own inline script and style by their SHA-256: the page
/// works under it (every other browser test reads it with the policy on),
/// and a script injected into it does not run.
#[test]
fn the_page_runs_under_its_content_security_policy() {
    use base64::Engine;
    use sha2::Digest;
    let page = std::fs::read_to_string(upshift().join("report.html")).unwrap();
    let meta = "<meta http-equiv=\"Content-Security-Policy\" content=\"";
    let at = page.find(meta).expect("a policy") + meta.len();
    let csp = &page[at..at + page[at..].find('"').unwrap()];
    assert!(csp.starts_with("default-src 'none';"), "{csp}");
    let hash = |open: &str, close: &str| {
        let from = page.rfind(open).unwrap() + open.len();
        let text = &page[from..from + page[from..].find(close).unwrap()];
        let digest = sha2::Sha256::digest(text.as_bytes());
        format!(
            "'sha256-{}'",
            base64::engine::general_purpose::STANDARD.encode(digest)
        )
    };
    assert!(
        csp.contains(&format!("script-src {}", hash("<script>", "</script>"))),
        "{csp}"
    );
    assert!(
        csp.contains(&format!("style-src {}", hash("<style>", "</style>"))),
        "{csp}"
    );
    let Some(browser) = chromium() else { return };
    let dir = tempfile::tempdir().unwrap();
    let injected = dir.path().join("injected.html");
    let script = "<script>document.body.setAttribute(\"data-injected\", \"ran\");</script></body>";
    std::fs::write(&injected, page.replace("</body>", script)).unwrap();
    let full = dom(&browser, &injected, "");
    let d = visible(&full);
    assert!(
        !full.contains("data-injected=\"ran\""),
        "the injected script ran"
    );
    assert_eq!(
        elements(d, "id")["selfcheck"]["data-ok"],
        "true",
        "the page's own script ran"
    );
}
