//! Model parameters: every key of MODEL.md §1 and §6 with its default, loading
//! from TOML model files and `KEY=VALUE` overrides, and the validation of §1.

use std::path::Path;

use thiserror::Error;

/// A bad parameter: names the key (and the file, where there is one) and, for an
/// unknown key, suggests the nearest known one.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ParamError {
    #[error("unknown model key `{key}`{}", suggest(.suggestion))]
    UnknownKey {
        key: String,
        suggestion: Option<String>,
    },
    #[error("model key `{key}`: {message}")]
    Invalid { key: String, message: String },
    #[error("override `{text}`: expected KEY=VALUE")]
    MalformedOverride { text: String },
    #[error("{path}: {message}")]
    File { path: String, message: String },
    #[error("{path}: {inner}")]
    InFile {
        path: String,
        inner: Box<ParamError>,
    },
}

fn suggest(s: &Option<String>) -> String {
    s.as_ref()
        .map(|k| format!(" (did you mean `{k}`?)"))
        .unwrap_or_default()
}

impl ParamError {
    fn invalid(key: &str, message: impl Into<String>) -> Self {
        ParamError::Invalid {
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// How §1 constrains a scalar key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bound {
    /// Must be > 0.
    Positive,
    /// Must be ≥ 0.
    NonNegative,
    /// Any finite value (schedule start times, engine shape coefficients).
    Finite,
}

macro_rules! params {
    ($( $field:ident : $key:literal = $default:expr, $bound:ident, $doc:literal, $unit:literal; )*) => {
        /// Every scalar key of MODEL.md §1 and §6, in SI units, plus the two windows.
        #[derive(Clone, Debug, PartialEq)]
        pub struct Params {
            $( #[doc = $doc] pub $field: f64, )*
            /// `windows.up`: upshift window [t0, t1], s.
            pub window_up: [f64; 2],
            /// `windows.down`: downshift window [t0, t1], s.
            pub window_down: [f64; 2],
        }

        impl Default for Params {
            fn default() -> Self {
                Params { $( $field: $default, )* window_up: [8.0, 38.0], window_down: [38.0, 60.0] }
            }
        }

        /// The scalar keys in MODEL.md order, with their bound and meaning.
        pub const SCALAR_KEYS: &[(&str, Bound, &str)] = &[ $( ($key, Bound::$bound, $doc), )* ];

        /// The SI unit of a scalar key (`kg/m³`, `N·m·s/rad`); `None` for a
        /// dimensionless key or an unknown one.
        pub fn key_unit(key: &str) -> Option<&'static str> {
            match key { $( $key => Some($unit), )* _ => None }.filter(|u| !u.is_empty())
        }

        impl Params {
            /// The value of a scalar key, `None` for an unknown one.
            pub fn get(&self, key: &str) -> Option<f64> {
                match key { $( $key => Some(self.$field), )* _ => None }
            }

            fn slot(&mut self, key: &str) -> Option<&mut f64> {
                match key { $( $key => Some(&mut self.$field), )* _ => None }
            }
        }
    };
}

params! {
    rho: "environment.rho" = 1.225, Positive, "air density ρ", "kg/m³";
    g: "environment.g" = 9.80665, Positive, "gravity g", "m/s²";
    mass: "environment.mass" = 4082.0, Positive, "gross mass m", "kg";
    climb_speed: "environment.climb_speed" = 0.0, NonNegative, "axial inflow v_c (hover = 0)", "m/s";
    blades: "rotor.blades" = 3.0, Positive, "blades per rotor N_b", "";
    radius: "rotor.radius" = 5.49, Positive, "rotor radius R", "m";
    solidity: "rotor.solidity" = 0.127, Positive, "solidity σ", "";
    lift_slope: "rotor.lift_slope" = 5.73, Positive, "lift slope a0", "1/rad";
    drag_coeff: "rotor.drag_coeff" = 0.012, NonNegative, "profile drag coefficient C_D", "";
    rotor_inertia: "rotor.inertia" = 1350.0, Positive, "polar inertia per rotor I_r", "kg·m²";
    mast_ratio: "mast.ratio" = 10.0, Positive, "parallel-train reduction i_p", "";
    mast_stiffness: "mast.stiffness" = 8.5e5, Positive, "mast stiffness k_m", "N·m/rad";
    mast_damping: "mast.damping" = 6.8e3, NonNegative, "mast damping c_m", "N·m·s/rad";
    ratio_low: "gearbox.ratio_low" = 2.414, Positive, "low-gear ratio i_low = 1 + k1", "";
    ratio_high: "gearbox.ratio_high" = 1.712, Positive, "high-gear ratio i_high = 1 + k2", "";
    j_sun: "gearbox.j_sun" = 0.05, Positive, "sun + input gear inertia J_S", "kg·m²";
    j_carrier: "gearbox.j_carrier" = 0.6, Positive, "carrier + parallel train inertia J_C", "kg·m²";
    j_ring1: "gearbox.j_ring1" = 0.3, Positive, "ring R1 inertia J_R1", "kg·m²";
    j_ring2: "gearbox.j_ring2" = 0.4, Positive, "ring R2 inertia J_R2", "kg·m²";
    shaft_stiffness: "input_shaft.stiffness" = 3.5e4, Positive, "input shaft stiffness k_in", "N·m/rad";
    shaft_damping: "input_shaft.damping" = 20.0, NonNegative, "input shaft damping c_in", "N·m·s/rad";
    power_max: "engine.power_max" = 671e3, Positive, "maximum power per engine P_max", "W";
    speed_rated: "engine.speed_rated" = 628.3185, Positive, "rated engine speed Ω_e0", "rad/s";
    p1: "engine.p1" = 1.0, Finite, "engine shape p(w) = p1 w + p2 w² − p3 w³", "";
    p2: "engine.p2" = 1.0, Finite, "engine shape coefficient p2", "";
    p3: "engine.p3" = 1.0, Finite, "engine shape coefficient p3", "";
    engine_lag: "engine.lag" = 0.15, Positive, "fuel-to-torque time constant τ_e", "s";
    engine_inertia: "engine.inertia" = 1.0, Positive, "power turbine + combining gearbox inertia J_e", "kg·m²";
    governor_kp: "engine.governor.kp" = 1.5, NonNegative, "speed governor proportional gain k_p (fuel per unit speed error)", "";
    governor_ki: "engine.governor.ki" = 0.3, NonNegative, "speed governor integral gain k_i", "1/s";
    fuel_max: "engine.fuel_max" = 1.0, Positive, "upper limit of each engine's fuel command", "";
    owc_stiffness: "owc.stiffness" = 2.0e5, Positive, "one-way clutch stiffness k_o", "N·m/rad";
    owc_stiffness_cubic: "owc.stiffness_cubic" = 0.0, NonNegative, "one-way clutch hardening k_o3", "N·m/rad³";
    owc_damping: "owc.damping" = 200.0, NonNegative, "one-way clutch damping c_o", "N·m·s/rad";
    piston_area: "clutch.piston_area" = 0.012, Positive, "piston area A_p", "m²";
    return_force: "clutch.return_force" = 2000.0, NonNegative, "return spring force F_ret", "N";
    mu_dynamic: "clutch.mu_dynamic" = 0.08, NonNegative, "dynamic friction coefficient μ_d", "";
    mu_static: "clutch.mu_static" = 0.10, NonNegative, "static friction coefficient μ_s", "";
    clutch_radius: "clutch.radius" = 0.15, Positive, "effective friction radius r_e", "m";
    faces: "clutch.faces" = 10.0, Positive, "number of friction faces n", "";
    pressure_max: "clutch.pressure_max" = 1.6e6, NonNegative, "maximum clutch pressure p_max", "Pa";
    t_end: "sim.t_end" = 60.0, Positive, "simulated time", "s";
    dt: "sim.dt" = 1e-3, Positive, "fixed step of the lockstep integrators", "s";
    up_fue1_start: "schedule.up.fue1.start" = 15.0, Finite, "upshift fuel ramp start, engine 1 (Fue1)", "s";
    up_fue2_start: "schedule.up.fue2.start" = 15.0, Finite, "upshift fuel ramp start, engine 2 (t_ha)", "s";
    up_hyd_start: "schedule.up.hyd.start" = 12.0, Finite, "upshift clutch pressure ramp start (t_hb)", "s";
    up_pit1_start: "schedule.up.pit1.start" = 12.0, Finite, "upshift pitch ramp start, rotor 1 (Pit1)", "s";
    up_pit2_start: "schedule.up.pit2.start" = 9.0, Finite, "upshift pitch ramp start, rotor 2 (t_hc)", "s";
    down_fue1_start: "schedule.down.fue1.start" = 45.0, Finite, "downshift fuel ramp start, engine 1 (Fue1)", "s";
    down_fue2_start: "schedule.down.fue2.start" = 45.0, Finite, "downshift fuel ramp start, engine 2 (t_la)", "s";
    down_hyd_start: "schedule.down.hyd.start" = 42.0, Finite, "downshift clutch pressure release start (t_lb)", "s";
    down_pit1_start: "schedule.down.pit1.start" = 42.0, Finite, "downshift pitch ramp start, rotor 1 (Pit1)", "s";
    down_pit2_start: "schedule.down.pit2.start" = 42.0, Finite, "downshift pitch ramp start, rotor 2 (t_lc)", "s";
    up_fue_duration: "schedule.up.fue.duration" = 3.0, Positive, "upshift fuel ramp duration", "s";
    up_hyd_duration: "schedule.up.hyd.duration" = 2.0, Positive, "upshift pressure ramp duration", "s";
    up_pit_duration: "schedule.up.pit.duration" = 3.0, Positive, "upshift pitch ramp duration", "s";
    down_duration: "schedule.down.duration" = 3.0, Positive, "downshift ramp duration (fuel, pressure, pitch)", "s";
    up_hyd_steepness: "schedule.up.hyd.steepness" = 3.0, NonNegative, "pressure ramp steepness κ (0 = linear)", "";
}

/// The two window keys, which take `[t0, t1]` arrays.
pub const WINDOW_KEYS: [&str; 2] = ["windows.up", "windows.down"];

/// A value given for a key: a number, or an array of numbers for a window.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Number(f64),
    Pair([f64; 2]),
}

impl Value {
    /// Interprets a TOML value (integers widen to f64).
    pub fn from_toml(key: &str, v: &toml::Value) -> Result<Value, ParamError> {
        let num = |v: &toml::Value| match v {
            toml::Value::Float(f) => Some(*f),
            toml::Value::Integer(i) => Some(*i as f64),
            _ => None,
        };
        if let Some(x) = num(v) {
            return Ok(Value::Number(x));
        }
        if let toml::Value::Array(a) = v
            && let [a0, a1] = a.as_slice()
            && let (Some(x0), Some(x1)) = (num(a0), num(a1))
        {
            return Ok(Value::Pair([x0, x1]));
        }
        Err(ParamError::invalid(
            key,
            format!("expected a number or [t0, t1], found `{v}`"),
        ))
    }
}

/// The keys of the time grid t_k = k·dt, which every run of a lockstep batch
/// shares: no factor or draw may set them.
pub const GRID_KEYS: [&str; 2] = ["sim.dt", "sim.t_end"];

/// Every known key: the scalar keys and the window keys.
pub fn all_keys() -> impl Iterator<Item = &'static str> {
    SCALAR_KEYS
        .iter()
        .map(|(k, _, _)| *k)
        .chain(WINDOW_KEYS.iter().copied())
}

/// The known key nearest to `key` (Jaro–Winkler on the dotted name), if any is close.
pub fn nearest_key(key: &str) -> Option<String> {
    crate::suggest::nearest(key, all_keys())
}

fn unknown(key: &str) -> ParamError {
    ParamError::UnknownKey {
        key: key.to_string(),
        suggestion: nearest_key(key),
    }
}

impl Params {
    /// Sets one key. Values are checked for their kind here and for §1's rules in
    /// [`Params::validate`].
    pub fn set(&mut self, key: &str, value: Value) -> Result<(), ParamError> {
        match (key, value) {
            ("windows.up", Value::Pair(w)) => self.window_up = w,
            ("windows.down", Value::Pair(w)) => self.window_down = w,
            ("windows.up" | "windows.down", Value::Number(_)) => {
                return Err(ParamError::invalid(key, "expected [t0, t1]"));
            }
            (_, v) => {
                let slot = self.slot(key).ok_or_else(|| unknown(key))?;
                match v {
                    Value::Number(x) => *slot = x,
                    Value::Pair(_) => return Err(ParamError::invalid(key, "expected a number")),
                }
            }
        }
        Ok(())
    }

    /// Applies every entry of a TOML table; nested tables join their names with
    /// dots, so `[clutch] pressure_max = 1e6` and `"clutch.pressure_max" = 1e6`
    /// both name `clutch.pressure_max`.
    pub fn apply_table(&mut self, table: &toml::Table) -> Result<(), ParamError> {
        let mut flat = Vec::new();
        flatten("", table, &mut flat);
        for (key, v) in flat {
            let value = Value::from_toml(&key, v)?;
            self.set(&key, value)?;
        }
        Ok(())
    }

    /// Applies a `KEY=VALUE` override; VALUE is a TOML value (`1.5e6`, `[8, 38]`).
    pub fn apply_override(&mut self, text: &str) -> Result<(), ParamError> {
        let (key, raw) = text
            .split_once('=')
            .ok_or_else(|| ParamError::MalformedOverride {
                text: text.to_string(),
            })?;
        let key = key.trim();
        if key.is_empty() {
            return Err(ParamError::MalformedOverride {
                text: text.to_string(),
            });
        }
        let parsed: toml::Table = toml::from_str(&format!("v = {}", raw.trim()))
            .map_err(|_| ParamError::invalid(key, format!("`{}` is not a number", raw.trim())))?;
        let value = Value::from_toml(key, &parsed["v"])?;
        self.set(key, value)
    }

    /// Reads a model file (TOML, tables by the dotted prefixes of the keys) over
    /// the current values. Errors name the file.
    pub fn apply_file(&mut self, path: &Path) -> Result<(), ParamError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ParamError::File {
            path: shown.clone(),
            message: e.to_string(),
        })?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| ParamError::File {
            path: shown.clone(),
            message: e.to_string().trim_end().to_string(),
        })?;
        self.apply_table(&table).map_err(|e| ParamError::InFile {
            path: shown,
            inner: Box::new(e),
        })
    }

    /// The first of [`GRID_KEYS`] whose value differs from `other`'s.
    pub fn grid_differs(&self, other: &Params) -> Option<&'static str> {
        GRID_KEYS.into_iter().find(|k| self.get(k) != other.get(k))
    }

    /// The number of fixed steps t_end/dt, checked to be whole.
    pub fn steps(&self) -> usize {
        (self.t_end / self.dt).round() as usize
    }

    /// MODEL.md §1: every rule a parameter set must satisfy before anything runs.
    pub fn validate(&self) -> Result<(), ParamError> {
        for &(key, bound, _) in SCALAR_KEYS {
            let x = self.get(key).expect("listed key");
            if !x.is_finite() {
                return Err(ParamError::invalid(key, format!("{x} is not finite")));
            }
            match bound {
                Bound::Positive if x <= 0.0 => {
                    return Err(ParamError::invalid(key, format!("{x} must be > 0")));
                }
                Bound::NonNegative if x < 0.0 => {
                    return Err(ParamError::invalid(key, format!("{x} must be ≥ 0")));
                }
                _ => {}
            }
        }
        if self.ratio_high <= 1.0 {
            return Err(ParamError::invalid(
                "gearbox.ratio_high",
                format!("{} must be > 1", self.ratio_high),
            ));
        }
        if self.ratio_low <= self.ratio_high {
            return Err(ParamError::invalid(
                "gearbox.ratio_low",
                format!(
                    "{} must exceed gearbox.ratio_high = {}",
                    self.ratio_low, self.ratio_high
                ),
            ));
        }
        if self.mu_static < self.mu_dynamic {
            return Err(ParamError::invalid(
                "clutch.mu_static",
                format!(
                    "{} must be ≥ clutch.mu_dynamic = {}",
                    self.mu_static, self.mu_dynamic
                ),
            ));
        }
        // Eq. 2–4: p(1) = 1 and p'(1) = 0.
        if (self.p1 + self.p2 - self.p3 - 1.0).abs() > 1e-9 {
            return Err(ParamError::invalid(
                "engine.p1",
                "p1 + p2 − p3 must equal 1 (rated power at rated speed)",
            ));
        }
        if (self.p1 + 2.0 * self.p2 - 3.0 * self.p3).abs() > 1e-9 {
            return Err(ParamError::invalid(
                "engine.p1",
                "p1 + 2·p2 − 3·p3 must equal 0 (power maximum at rated speed)",
            ));
        }
        let ratio = self.t_end / self.dt;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0) {
            return Err(ParamError::invalid(
                "sim.dt",
                format!("sim.t_end / sim.dt = {ratio} is not a whole number of steps"),
            ));
        }
        for (key, [t0, t1]) in [
            ("windows.up", self.window_up),
            ("windows.down", self.window_down),
        ] {
            if !(t0.is_finite() && t1.is_finite()) || t0 >= t1 {
                return Err(ParamError::invalid(key, format!("[{t0}, {t1}] is empty")));
            }
            if t0 < 0.0 || t1 > self.t_end {
                return Err(ParamError::invalid(
                    key,
                    format!("[{t0}, {t1}] lies outside [0, sim.t_end = {}]", self.t_end),
                ));
            }
            if t1 - t0 < self.dt {
                return Err(ParamError::invalid(
                    key,
                    format!(
                        "[{t0}, {t1}] holds fewer than two samples at dt = {}",
                        self.dt
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Flattens nested TOML tables into dotted keys (`[clutch] radius` is
/// `clutch.radius`), in the table's order.
pub fn flatten<'a>(prefix: &str, table: &'a toml::Table, out: &mut Vec<(String, &'a toml::Value)>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            _ => out.push((key, v)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_come_from_the_descriptions() {
        assert_eq!(key_unit("schedule.up.fue2.start"), Some("s"));
        assert_eq!(key_unit("clutch.pressure_max"), Some("Pa"));
        assert_eq!(key_unit("schedule.up.hyd.steepness"), None);
        assert_eq!(key_unit("no.such.key"), None);
    }

    #[test]
    fn defaults_are_valid() {
        Params::default().validate().unwrap();
        assert_eq!(Params::default().steps(), 60_000);
    }

    #[test]
    fn nested_and_dotted_tables_name_the_same_key() {
        let mut a = Params::default();
        a.apply_table(
            &toml::from_str("[clutch]\npressure_max = 1e6\n[schedule.up.fue2]\nstart = 16")
                .unwrap(),
        )
        .unwrap();
        let mut b = Params::default();
        b.apply_table(
            &toml::from_str("\"clutch.pressure_max\" = 1e6\n\"schedule.up.fue2.start\" = 16")
                .unwrap(),
        )
        .unwrap();
        assert_eq!(a, b);
        assert_eq!(a.pressure_max, 1e6);
        assert_eq!(a.up_fue2_start, 16.0);
    }

    #[test]
    fn unknown_key_suggests_nearest() {
        let err = Params::default()
            .apply_override("clutch.presure_max=1")
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown model key `clutch.presure_max` (did you mean `clutch.pressure_max`?)"
        );
    }

    #[test]
    fn validation_names_the_key() {
        let mut p = Params::default();
        p.apply_override("gearbox.j_sun=-1").unwrap();
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("gearbox.j_sun")
        );
        let mut p = Params::default();
        p.apply_override("sim.dt=7e-4").unwrap();
        assert!(p.validate().unwrap_err().to_string().contains("sim.dt"));
        let mut p = Params::default();
        p.apply_override("windows.up=[8, 70]").unwrap();
        assert!(p.validate().unwrap_err().to_string().contains("windows.up"));
        let mut p = Params::default();
        p.apply_override("clutch.mu_static=0.05").unwrap();
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("clutch.mu_static")
        );
        assert!(matches!(
            Params::default().apply_override("rotor.radius"),
            Err(ParamError::MalformedOverride { .. })
        ));
    }
}
