//! The kernel for one batch: `shaders/drivetrain.wgsl` with its `//@generated`
//! lines filled for the batch's [`Variant`] (what it records, which constants
//! vary across it), so that an invocation holds only what its batch needs:
//! the accumulators of the recorded responses, and its own copy of only the
//! constants that differ between runs. Every constant that a batch shares is
//! read from one copy (`batch`). The arithmetic is the template's in every
//! variant, so a recorded response has the same bits in all of them.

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
    let state = variant.state();
    let mut out = format!("{prelude}\n");
    for line in template.lines() {
        match line.trim().strip_prefix("//@generated ") {
            Some("RunState") => out += &wgsl_struct("RunState", state.members()),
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
            let _ = writeln!(s, "            s.first[{j}] = sg[{i}];");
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
        for &(j, i) in &bands {
            let _ = writeln!(s, "        s.last[{j}] = sg[{i}]; // {}", SIGNAL_NAMES[i]);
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
        v.varying = Varying::of(&[vec![0.0; 122], vec![0.0; 122]]);
        assert_eq!(
            rewrite_constants(text, &v),
            "let a = batch.mu_d * batch.kink_step[0]; abc.x; (batch.dt)"
        );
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
