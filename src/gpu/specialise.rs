//! The kernel for one batch: `shaders/drivetrain.wgsl` with its `//@generated`
//! lines filled for the batch's [`Variant`] (what it records, which constants
//! vary across it), so that an invocation holds only what its batch needs:
//! the accumulators of the recorded responses, and its own copy of only the
//! constants that differ between runs. Every constant that a batch shares is
//! read from one copy (`batch`). The arithmetic is the template's in every
//! variant, so a recorded response has the same bits in all of them.
//!
//! Two rewrites keep the invocation's private state small and in registers:
//! only the members of `RunState` that most steps touch are held privately
//! (`Hot`; the [`COLD`] ones are written in the state buffer where they are
//! set), and the loops the template marks `//@unroll` are written out, so
//! that every private array is indexed by a literal.

use std::fmt::Write;

use super::layout::{Member, StateLayout, Varying, consts_members};
use crate::integrate::Precision;
use crate::metrics::{Record, WINDOWS};
use crate::model::rhs::SIGNAL_NAMES;

/// What one kernel is specialised on, besides the grid.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Variant {
    pub record: Record,
    pub varying: Varying,
}

impl Variant {
    /// Every response recorded and every constant per run: the kernel that
    /// serves any batch.
    pub fn general() -> Variant {
        Variant {
            record: Record::all(),
            varying: Varying::all(),
        }
    }

    pub fn state(&self) -> StateLayout {
        StateLayout::of(&self.record)
    }
}

/// The kernel source for `variant`: the precision prelude, then the template
/// with its generated parts.
pub fn source(precision: Precision, variant: &Variant) -> String {
    let prelude = match precision {
        Precision::F32 => include_str!("../../shaders/real_f32.wgsl"),
        Precision::F64 => include_str!("../../shaders/real_f64.wgsl"),
    };
    let template = rewrite_constants(include_str!("../../shaders/drivetrain.wgsl"), variant);
    let template = unroll(&template.lines().collect::<Vec<_>>(), &template);
    let state = variant.state();
    let mut out = format!("{prelude}\n");
    for line in template.lines() {
        match line.trim().strip_prefix("//@generated ") {
            Some("RunState") => out += &wgsl_struct("RunState", state.members()),
            Some("Hot") => out += &hot(state.members()),
            Some("PerRun") => out += &per_run(&variant.varying),
            Some("sample_windows") => out += &sample_windows(&state),
            Some("switch_windows") => out += &switch_windows(&state),
            Some(other) => panic!("drivetrain.wgsl: unknown generated part `{other}`"),
            None => {
                out += line;
                out.push('\n');
            }
        }
    }
    out
}

fn wgsl_type(m: &Member) -> String {
    if m.array {
        format!("array<real, {}>", m.len)
    } else {
        "real".to_string()
    }
}

fn wgsl_struct(name: &str, members: &[Member]) -> String {
    let mut s = format!("struct {name} {{\n");
    for m in members {
        let _ = writeln!(s, "    {}: {},", m.name, wgsl_type(m));
    }
    if members.is_empty() {
        // A struct needs a member.
        s += "    unused: real,\n";
    }
    s + "}\n"
}

/// The members of `RunState` set at most once per window or per switch (the
/// event times, the flags, the values sampled at a window's ends): the kernel
/// writes them in the state buffer where they are set, so that they take no
/// register through the steps between.
pub const COLD: [&str; 8] = [
    "first",
    "last",
    "events",
    "event_frac",
    "mode_at_up_end",
    "delta_at_down_end",
    "non_finite",
    "overspeed",
];

/// `Hot`, the members of `RunState` but the [`COLD`] ones, and `load_hot` and
/// `store_hot`, which copy them between `s` and `states[run]`.
fn hot(members: &[Member]) -> String {
    let hot: Vec<Member> = members
        .iter()
        .filter(|m| !COLD.contains(&m.name))
        .copied()
        .collect();
    let mut s = wgsl_struct("Hot", &hot);
    s += "\nfn load_hot() {\n";
    for m in &hot {
        let _ = writeln!(s, "    s.{0} = states[run].{0};", m.name);
    }
    s += "}\n\nfn store_hot() {\n";
    for m in &hot {
        let _ = writeln!(s, "    states[run].{0} = s.{0};", m.name);
    }
    s + "}\n"
}

/// The template `text` (as `lines`) with every loop marked `//@unroll`
/// (`for (var i = 0u; i < B; i++) {` on the next line, B a literal or a
/// `const` of the template, its body closed at the loop's indent) written out
/// as B blocks, each its body with `i` the literal index; marked loops nested
/// in the body are written out too.
fn unroll(lines: &[&str], text: &str) -> String {
    let mut out = String::new();
    let mut l = 0;
    while l < lines.len() {
        if lines[l].trim() != "//@unroll" {
            out += lines[l];
            out.push('\n');
            l += 1;
            continue;
        }
        let head = lines[l + 1];
        let indent = &head[..head.len() - head.trim_start().len()];
        let (var, bound) = loop_head(head.trim())
            .unwrap_or_else(|| panic!("drivetrain.wgsl: //@unroll before `{head}`"));
        let close = format!("{indent}}}");
        let end = (l + 2..lines.len())
            .find(|&e| lines[e] == close)
            .unwrap_or_else(|| panic!("drivetrain.wgsl: `{head}` is not closed"));
        let body = unroll(&lines[l + 2..end], text);
        for i in 0..trip_count(bound, text) {
            let _ = writeln!(out, "{indent}{{");
            for line in body.lines() {
                out += &replace_ident(line, var, &format!("{i}u"));
                out.push('\n');
            }
            out += &close;
            out.push('\n');
        }
        l = end + 1;
    }
    out
}

/// The index and the bound of `for (var i = 0u; i < B; i++) {`.
fn loop_head(head: &str) -> Option<(&str, &str)> {
    let rest = head.strip_prefix("for (var ")?;
    let (var, rest) = rest.split_once(" = 0u; ")?;
    let bound = rest
        .strip_prefix(&format!("{var} < "))?
        .strip_suffix(&format!("; {var}++) {{"))?;
    Some((var, bound))
}

/// A loop bound: a literal `4u`, or the value of `const B: u32 = 4u;` in `text`.
fn trip_count(bound: &str, text: &str) -> u32 {
    let literal = |s: &str| s.strip_suffix('u').and_then(|n| n.parse().ok());
    literal(bound)
        .or_else(|| {
            let decl = format!("const {bound}: u32 = ");
            let at = text.find(&decl)? + decl.len();
            literal(text[at..].split(';').next()?)
        })
        .unwrap_or_else(|| panic!("drivetrain.wgsl: loop bound {bound} is not a u32 constant"))
}

/// `line` with every whole identifier `name` replaced by `with`.
fn replace_ident(line: &str, name: &str, with: &str) -> String {
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut out = String::with_capacity(line.len());
    let mut rest = line;
    while let Some(i) = rest.find(name) {
        let before = rest[..i].chars().next_back();
        let after = rest[i + name.len()..].chars().next();
        out += &rest[..i];
        if before.is_some_and(ident) || after.is_some_and(ident) {
            out += name;
        } else {
            out += with;
        }
        rest = &rest[i + name.len()..];
    }
    out + rest
}

/// `PerRun`: the varying members, as the per-run buffer holds them. The
/// kernel reads them there where it uses them (`per_run[run].x`), never
/// copied into the invocation: a read-only buffer lets the driver reload a
/// constant from cache where registers run short, where a private copy
/// would have to stay in a register or spill.
fn per_run(varying: &Varying) -> String {
    wgsl_struct("PerRun", &varying.members())
}

/// Rewrites every `c.member` of the template to where the member lives in
/// this variant: `batch.member`, or `per_run[run].member` where it varies.
fn rewrite_constants(template: &str, variant: &Variant) -> String {
    let members = consts_members();
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_';
    let mut out = String::with_capacity(template.len() + template.len() / 4);
    let mut rest = template;
    while let Some(i) = rest.find("c.") {
        let before = rest[..i].chars().next_back();
        let after = &rest[i + 2..];
        let name_len = after.find(|c: char| !ident(c)).unwrap_or(after.len());
        let name = &after[..name_len];
        out += &rest[..i];
        let is_read = !before.is_some_and(ident)
            && name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_');
        if !is_read {
            out += "c.";
            rest = after;
            continue;
        }
        assert!(
            members.iter().any(|m| m.name == name),
            "drivetrain.wgsl reads c.{name}, which RunConsts does not have"
        );
        let place = if variant.varying.varies(name) {
            "per_run[run]"
        } else {
            "batch"
        };
        let _ = write!(out, "{place}.{name}");
        rest = &after[name_len..];
    }
    out + rest
}

/// `sample_windows(k, sg)`: sample k of the kept signals into their slots,
/// straight-line (no loop, no dynamic index: every slot can live in a
/// register). The arithmetic is the twin's `Group::sample`.
fn sample_windows(state: &StateLayout) -> String {
    let bounds = ["UP", "DOWN"];
    let mut s = String::from(
        "// Sample k of the signals whose band or peak rate the batch records.\n\
         fn sample_windows(k: u32, sg: array<real, 11>) {\n",
    );
    for (w, bound) in bounds.iter().enumerate() {
        let bands: Vec<(usize, usize)> = slots(&state.bands, w);
        let rates: Vec<(usize, usize)> = slots(&state.rates, w);
        if bands.is_empty() && rates.is_empty() {
            continue;
        }
        let _ = writeln!(
            s,
            "    // {}\n    if k >= {bound}_K0 && k <= {bound}_K1 {{\n        if k == {bound}_K0 {{",
            WINDOWS[w]
        );
        for &(j, i) in &bands {
            let _ = writeln!(s, "            states[run].first[{j}] = sg[{i}];");
        }
        s += "        } else {\n";
        for &(j, i) in &rates {
            let _ = writeln!(
                s,
                "            s.rate[{j}] = max(s.rate[{j}], abs(sg[{i}] - s.prev[{j}]) * INV_DT);"
            );
        }
        s += "        }\n";
        for &(j, i) in &bands {
            let _ = writeln!(
                s,
                "        s.max[{j}] = max(s.max[{j}], sg[{i}]);\n        s.min[{j}] = min(s.min[{j}], sg[{i}]);"
            );
        }
        if !bands.is_empty() {
            let _ = writeln!(s, "        if k == {bound}_K1 {{");
            for &(j, i) in &bands {
                let _ = writeln!(
                    s,
                    "            states[run].last[{j}] = sg[{i}]; // {}",
                    SIGNAL_NAMES[i]
                );
            }
            s += "        }\n";
        }
        s += "    }\n";
    }
    for (j, &(_, i)) in state.rates.iter().enumerate() {
        let _ = writeln!(s, "    s.prev[{j}] = sg[{i}];");
    }
    s + "}\n"
}

/// `switch_windows(k, at, before, after)`: the signals on both sides of a
/// switch located at (k + at)·dt into the extremes of the kept bands of each
/// window holding it, and its jump out of every kept rate's previous sample,
/// straight-line. The arithmetic is the twin's `Group::sample_switch`.
fn switch_windows(state: &StateLayout) -> String {
    let bounds = ["UP", "DOWN"];
    let mut s = String::from(
        "// The signals on both sides of a switch at (k + at)·dt, for the recorded\n\
         // bands and peak rates.\n\
         fn switch_windows(k: u32, at: real, before: array<real, 11>, after: array<real, 11>) {\n",
    );
    for (w, bound) in bounds.iter().enumerate() {
        let bands = slots(&state.bands, w);
        if bands.is_empty() {
            continue;
        }
        let _ = writeln!(
            s,
            "    // {}\n    if in_window(k, vec2<u32>({bound}_K0, {bound}_K1), at) {{",
            WINDOWS[w]
        );
        for &(j, i) in &bands {
            let _ = writeln!(
                s,
                "        s.max[{j}] = max(s.max[{j}], max(before[{i}], after[{i}]));\n        s.min[{j}] = min(s.min[{j}], min(before[{i}], after[{i}]));"
            );
        }
        s += "    }\n";
    }
    for (j, &(_, i)) in state.rates.iter().enumerate() {
        let _ = writeln!(
            s,
            "    s.prev[{j}] = s.prev[{j}] + (after[{i}] - before[{i}]);"
        );
    }
    s + "}\n"
}

/// (slot, signal) of the slots of window w.
fn slots(list: &[(usize, usize)], w: usize) -> Vec<(usize, usize)> {
    list.iter()
        .enumerate()
        .filter(|(_, (lw, _))| *lw == w)
        .map(|(j, &(_, i))| (j, i))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_go_where_the_variant_keeps_them() {
        let mut v = Variant::general();
        let text = "let a = c.mu_d * c.kink_step[0]; abc.x; (c.dt)";
        assert_eq!(
            rewrite_constants(text, &v),
            "let a = per_run[run].mu_d * per_run[run].kink_step[0]; abc.x; (per_run[run].dt)"
        );
        let n = crate::integrate::consts::RunConsts::<u32>::LEN;
        v.varying = Varying::of(&[vec![0.0; n], vec![0.0; n]]);
        assert_eq!(
            rewrite_constants(text, &v),
            "let a = batch.mu_d * batch.kink_step[0]; abc.x; (batch.dt)"
        );
    }

    #[test]
    fn marked_loops_are_written_out_with_literal_indices() {
        let text = "const M: u32 = 2u;\n\
                    fn f() {\n\
                    \x20   //@unroll\n\
                    \x20   for (var w = 0u; w < M; w++) {\n\
                    \x20       //@unroll\n\
                    \x20       for (var i = 0u; i < 2u; i++) {\n\
                    \x20           a[w * 2u + i] = wi[i];\n\
                    \x20       }\n\
                    \x20   }\n\
                    }";
        let out = unroll(&text.lines().collect::<Vec<_>>(), text);
        let writes: Vec<&str> = out
            .lines()
            .filter(|l| l.contains("a["))
            .map(str::trim)
            .collect();
        assert_eq!(
            writes,
            [
                "a[0u * 2u + 0u] = wi[0u];",
                "a[0u * 2u + 1u] = wi[1u];",
                "a[1u * 2u + 0u] = wi[0u];",
                "a[1u * 2u + 1u] = wi[1u];"
            ]
        );
        assert!(!out.contains("for ("), "{out}");
        assert_eq!(out.matches('{').count(), out.matches('}').count());
    }

    #[test]
    fn hot_state_leaves_out_the_cold_members() {
        let state = Variant::general().state();
        let text = hot(state.members());
        assert!(text.contains("    y: array<real, 12>,"));
        assert!(text.contains("    s.clutch_energy = states[run].clutch_energy;"));
        assert!(text.contains("    states[run].carry = s.carry;"));
        for name in COLD {
            assert!(!text.contains(&format!(" {name}")), "{name} in {text}");
        }
    }

    #[test]
    fn sampling_is_straight_line_over_the_kept_slots() {
        let record =
            Record::of(&[crate::metrics::response_index("up.rotor_speed.peak_rate").unwrap()]);
        let text = sample_windows(&StateLayout::of(&record));
        assert!(text.contains("s.rate[0] = max(s.rate[0], abs(sg[2] - s.prev[0]) * INV_DT);"));
        assert!(text.contains("s.prev[0] = sg[2];"));
        assert!(!text.contains("DOWN_K0"));
        assert!(!text.contains("s.max["));
        let text = switch_windows(&StateLayout::of(&record));
        assert!(text.contains("s.prev[0] = s.prev[0] + (after[2] - before[2]);"));
        assert!(!text.contains("in_window"));
    }
}
