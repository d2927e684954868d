//! What the pictures of one run show: the main signals of MODEL.md §9 over
//! time in panels by unit, the response windows shaded, and the clutch
//! events (lock, unlock, engagement, release) marked; and the Markdown that
//! embeds pictures in a report.

use std::path::Path;

use super::plot::{self, Event, Panel, PlotError};
use crate::metrics::{EventMetric, Outcome, WINDOWS, grid_time, response_index};
use crate::model::Params;
use crate::model::rhs::{SIGNAL_NAMES, sig};

/// Samples per curve a picture keeps at most.
pub const MAX_POINTS: usize = 3000;

/// The samples of one run a picture is drawn from: every `every`-th sample.
pub struct Recording {
    every: usize,
    dt: f64,
    pub t: Vec<f64>,
    pub signals: Vec<[f64; sig::N]>,
}

impl Recording {
    /// Keeps at most about [`MAX_POINTS`] of the run's `steps` + 1 samples.
    pub fn new(p: &Params) -> Recording {
        Recording {
            every: p.steps().div_ceil(MAX_POINTS).max(1),
            dt: p.dt,
            t: Vec::new(),
            signals: Vec::new(),
        }
    }

    pub fn sample(&mut self, k: usize, s: &[f64; sig::N]) {
        if k.is_multiple_of(self.every) {
            self.t.push(grid_time(k, self.dt));
            self.signals.push(*s);
        }
    }
}

/// The panels: each with the signals that share its unit and scale.
const PANELS: [(&str, &[usize]); 6] = [
    ("engine speed, rad/s", &[sig::ENGINE_SPEED]),
    ("rotor speed, rad/s", &[sig::ROTOR_SPEED]),
    (
        "gearbox torque, N·m",
        &[sig::INPUT_TORQUE, sig::OUTPUT_TORQUE],
    ),
    (
        "clutch torque, N·m",
        &[sig::FRICTION_TORQUE, sig::OWC_TORQUE],
    ),
    ("clutch pressure, Pa", &[sig::PRESSURE]),
    ("thrust, N", &[sig::THRUST]),
];

/// Draws a run: its signals, its windows, and the events its outcome records.
pub fn run_picture(
    path: &Path,
    title: &str,
    p: &Params,
    rec: &Recording,
    outcome: &Outcome,
) -> Result<(), PlotError> {
    let panels: Vec<Panel> = PANELS
        .iter()
        .map(|(label, signals)| Panel {
            label: label.to_string(),
            curves: signals
                .iter()
                .map(|&s| {
                    (
                        SIGNAL_NAMES[s].replace('_', " "),
                        rec.signals.iter().map(|v| v[s]).collect(),
                    )
                })
                .collect(),
        })
        .collect();
    let windows = vec![
        ("up".to_string(), p.window_up),
        ("down".to_string(), p.window_down),
    ];
    let mut events = Vec::new();
    for w in WINDOWS {
        for e in EventMetric::TIMES.map(EventMetric::name) {
            let name = format!("{w}.{e}");
            let i = response_index(&name).expect("catalogue name");
            if let Some(t) = outcome.responses[i] {
                events.push(Event {
                    t,
                    label: e.trim_end_matches("_time").to_string(),
                });
            }
        }
    }
    let title = format!("{title}: status {}", outcome.status.name());
    plot::traces(path, &title, &rec.t, &panels, &windows, &events)
}

/// A Markdown section embedding pictures: `![caption](relative/path)`.
pub fn markdown_section(heading: &str, intro: &str, pictures: &[(String, String)]) -> String {
    let mut out = format!("\n## {heading}\n\n{intro}\n\n");
    for (caption, file) in pictures {
        out.push_str(&format!("![{caption}]({file})\n\n"));
    }
    out
}
