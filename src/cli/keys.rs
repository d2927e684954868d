//! `keys`: every model and schedule key with its default, rule and meaning.

use shiftsweep::model::{Bound, Params, SCALAR_KEYS, WINDOW_KEYS, key_unit};
use shiftsweep::report;

pub fn run() {
    let p = Params::default();
    let w = SCALAR_KEYS.iter().map(|k| k.0.len()).max().unwrap_or(0);
    for (key, bound, doc) in SCALAR_KEYS {
        let rule = match bound {
            Bound::Positive => "> 0",
            Bound::NonNegative => "≥ 0",
            Bound::Finite => "finite",
        };
        let v = p.get(key).expect("listed key");
        let unit = key_unit(key).map(|u| format!(", {u}")).unwrap_or_default();
        println!(
            "{key:<w$}  {:>12}  {rule:<6}  {doc}{unit}",
            report::fmt_float(v)
        );
    }
    for (key, v) in WINDOW_KEYS.iter().zip([p.window_up, p.window_down]) {
        println!(
            "{key:<w$}  {:>12}  {:<6}  window [t0, t1], s",
            format!("[{}, {}]", v[0], v[1]),
            ""
        );
    }
}
