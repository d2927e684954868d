//! The residual map θ ↦ r(θ): every measured value of every test and trace,
//! simulated at θ and weighted, rᵢ = (simulatedᵢ − measuredᵢ)/sdᵢ. Where a
//! response or signal has no sd it is weighted by the RMS of its measured
//! values (and σ² is then estimated from the fit, [`super::uncertainty`]).
//! All tests of all θ of one call go to the backend as one batch; traces are
//! one-lane lockstep runs of the same algorithm (bit for bit what any lane
//! of a batch gives), in parallel. With `[data] levels = "free"` each
//! response's residuals are taken about their own weighted mean: its level
//! is an offset fitted with the parameters, and only its variation over the
//! tests is fitted.

use rayon::prelude::*;

use super::file::{CalibrationProblem, Levels};
use crate::backend::{Backend, DeviceError};
use crate::integrate::{self, Method, Precision};
use crate::metrics::{Record, Status, grid_time};
use crate::model::Model;
use crate::model::rhs::{SIGNAL_NAMES, sig};

/// What one residual measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Source {
    /// Test `test`'s response `response` (an index into `CalibrationProblem::responses`).
    Response { test: usize, response: usize },
    /// Trace `trace`'s signal `signal` (an index into its signals) at sample `sample`.
    Trace {
        trace: usize,
        signal: usize,
        sample: usize,
    },
}

/// One residual: what it measures, the measured value and its weight.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub source: Source,
    pub measured: f64,
    /// The given sd, or the RMS weight.
    pub sd: f64,
}

/// A row with its names as residuals.csv gives them.
#[derive(Clone, Debug, PartialEq)]
pub struct Named {
    pub row: Row,
    /// The test's label, or `FILE@t` for a trace sample.
    pub test: String,
    /// The response, or the trace's signal.
    pub response: String,
}

/// Linear interpolation of a trace's sample between the grid samples k and k + 1.
#[derive(Clone, Copy, Debug)]
struct Stencil {
    k: usize,
    frac: f64,
}

/// The residual map of a problem on a backend.
pub struct Residuals<'a> {
    pub problem: &'a CalibrationProblem,
    backend: &'a dyn Backend,
    pub rows: Vec<Row>,
    record: Record,
    /// Per trace, per sample: where it falls on the grid.
    stencils: Vec<Vec<Stencil>>,
}

/// The RMS of the given values (1 where there are none or all are 0).
fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for v in values {
        s += v * v;
        n += 1;
    }
    let r = (s / n.max(1) as f64).sqrt();
    if r > 0.0 { r } else { 1.0 }
}

impl<'a> Residuals<'a> {
    pub fn new(problem: &'a CalibrationProblem, backend: &'a dyn Backend) -> Residuals<'a> {
        let mut rows = Vec::new();
        for j in 0..problem.responses.len() {
            let weight = rms(problem.tests.iter().filter_map(|t| t.measured[j]));
            for (i, t) in problem.tests.iter().enumerate() {
                if let Some(m) = t.measured[j] {
                    rows.push(Row {
                        source: Source::Response {
                            test: i,
                            response: j,
                        },
                        measured: m,
                        sd: t.sd[j].unwrap_or(weight),
                    });
                }
            }
        }
        let dt = problem.base.dt;
        let steps = problem.base.steps();
        let mut stencils = Vec::new();
        for (ti, tr) in problem.traces.iter().enumerate() {
            for (s, values) in tr.values.iter().enumerate() {
                let weight = tr.sd[s].unwrap_or_else(|| rms(values.iter().flatten().copied()));
                for (i, v) in values.iter().enumerate() {
                    if let Some(m) = v {
                        rows.push(Row {
                            source: Source::Trace {
                                trace: ti,
                                signal: s,
                                sample: i,
                            },
                            measured: *m,
                            sd: weight,
                        });
                    }
                }
            }
            stencils.push(
                tr.t.iter()
                    .map(|&t| {
                        let k = ((t / dt).floor() as usize).min(steps.saturating_sub(1));
                        let frac = ((t - grid_time(k, dt)) / dt).clamp(0.0, 1.0);
                        Stencil { k, frac }
                    })
                    .collect(),
            );
        }
        Residuals {
            problem,
            backend,
            rows,
            record: Record::of(&problem.responses),
            stencils,
        }
    }

    pub fn precision(&self) -> Precision {
        self.backend.precision()
    }

    /// The backend's name and device.
    pub fn device(&self) -> String {
        format!("{} ({})", self.backend.name(), self.backend.adapter())
    }

    /// Runs per evaluation of one θ (tests + traces).
    pub fn runs_per_point(&self) -> usize {
        self.problem.tests.len() + self.problem.traces.len()
    }

    /// The simulated value of every row at every θ (one batch); None for a
    /// θ where a parameter set is invalid or a run is not `ok`.
    pub fn simulate(&self, thetas: &[Vec<f64>]) -> Result<Vec<Option<Vec<f64>>>, DeviceError> {
        let p = self.problem;
        let models: Vec<Option<Vec<Model>>> = thetas
            .iter()
            .map(|theta| {
                p.tests
                    .iter()
                    .map(|t| {
                        p.params(&t.factors, theta)
                            .ok()
                            .and_then(|q| Model::new(q).ok())
                    })
                    .collect()
            })
            .collect();
        let batch: Vec<Model> = models.iter().flatten().flatten().cloned().collect();
        let mut outcomes = if batch.is_empty() {
            Vec::new()
        } else {
            self.backend.run_recording(&batch, &self.record, &|_| {})?
        }
        .into_iter();
        let responses: Vec<Option<Vec<Vec<Option<f64>>>>> = models
            .iter()
            .map(|ms| {
                let ms = ms.as_ref()?;
                let out: Vec<_> = outcomes.by_ref().take(ms.len()).collect();
                out.iter()
                    .map(|o| {
                        (o.status == Status::Ok)
                            .then(|| p.responses.iter().map(|&k| o.responses[k]).collect())
                    })
                    .collect()
            })
            .collect();
        let traces = self.traces(thetas);
        Ok(responses
            .into_iter()
            .zip(traces)
            .map(|(resp, tr)| {
                let (resp, tr) = (resp?, tr?);
                self.rows
                    .iter()
                    .map(|row| match row.source {
                        Source::Response { test, response } => resp[test][response],
                        Source::Trace {
                            trace,
                            signal,
                            sample,
                        } => Some(tr[trace][signal][sample]),
                    })
                    .collect::<Option<Vec<f64>>>()
                    .filter(|v| v.iter().all(|x| x.is_finite()))
            })
            .collect())
    }

    /// The weighted residuals at every θ.
    pub fn residuals(&self, thetas: &[Vec<f64>]) -> Result<Vec<Option<Vec<f64>>>, DeviceError> {
        Ok(self
            .simulate(thetas)?
            .into_iter()
            .map(|sim| Some(self.weigh(&sim?)))
            .collect())
    }

    /// (simulated − measured)/sd per row; with free levels
    /// ([`Levels::Free`]) less each response's offset b_j/sd, b_j the
    /// minimiser of Σ_i ((s_i − m_i − b_j)/sd_i)² over its rows:
    /// b_j = Σ (s_i − m_i)/sd_i² / Σ 1/sd_i².
    pub fn weigh(&self, simulated: &[f64]) -> Vec<f64> {
        let mut r: Vec<f64> = simulated
            .iter()
            .zip(&self.rows)
            .map(|(s, row)| (s - row.measured) / row.sd)
            .collect();
        if self.problem.levels == Levels::Free {
            let response = |row: &Row| match row.source {
                Source::Response { response, .. } => Some(response),
                Source::Trace { .. } => None,
            };
            let mut sums = vec![(0.0, 0.0); self.problem.responses.len()];
            for (x, row) in r.iter().zip(&self.rows) {
                if let Some(j) = response(row) {
                    sums[j].0 += x / row.sd;
                    sums[j].1 += 1.0 / (row.sd * row.sd);
                }
            }
            for (x, row) in r.iter_mut().zip(&self.rows) {
                if let Some(j) = response(row) {
                    *x -= sums[j].0 / sums[j].1 / row.sd;
                }
            }
        }
        r
    }

    /// Per θ, per trace, per signal: the simulated signal at the trace's
    /// sample times (None for a θ with any invalid or failed trace run).
    fn traces(&self, thetas: &[Vec<f64>]) -> Vec<Option<Vec<Vec<Vec<f64>>>>> {
        let p = self.problem;
        if p.traces.is_empty() {
            return vec![Some(Vec::new()); thetas.len()];
        }
        let jobs: Vec<(usize, usize)> = (0..thetas.len())
            .flat_map(|i| (0..p.traces.len()).map(move |t| (i, t)))
            .collect();
        let method = Method::Rk4(self.precision());
        let runs: Vec<Option<Vec<Vec<f64>>>> = jobs
            .par_iter()
            .map(|&(i, t)| {
                let tr = &p.traces[t];
                let model = Model::new(p.params(&tr.factors, &thetas[i]).ok()?).ok()?;
                let stencils = &self.stencils[t];
                let mut needed: Vec<usize> = stencils.iter().flat_map(|s| [s.k, s.k + 1]).collect();
                needed.sort_unstable();
                needed.dedup();
                let mut kept = vec![[0.0; sig::N]; needed.len()];
                let mut next = 0;
                let outcome = integrate::simulate(&model, method, &mut |k, s| {
                    if next < needed.len() && needed[next] == k {
                        kept[next] = *s;
                        next += 1;
                    }
                });
                if outcome.status != Status::Ok || next < needed.len() {
                    return None;
                }
                let at = |k: usize| needed.binary_search(&k).expect("a needed sample");
                Some(
                    tr.signals
                        .iter()
                        .map(|&s| {
                            stencils
                                .iter()
                                .map(|st| {
                                    let a = kept[at(st.k)][s];
                                    let b = kept[at(st.k + 1)][s];
                                    a + st.frac * (b - a)
                                })
                                .collect()
                        })
                        .collect(),
                )
            })
            .collect();
        let mut runs = runs.into_iter();
        (0..thetas.len())
            .map(|_| {
                // Whole groups first: a short-circuiting collect would leave
                // the rest of a group to the next θ.
                let group: Vec<_> = runs.by_ref().take(p.traces.len()).collect();
                group.into_iter().collect::<Option<Vec<_>>>()
            })
            .collect()
    }

    /// Every row with its names.
    pub fn named(&self) -> Vec<Named> {
        self.rows
            .iter()
            .map(|row| {
                let (test, response) = self.describe(row);
                Named {
                    row: row.clone(),
                    test,
                    response,
                }
            })
            .collect()
    }

    /// How a row is named in residuals.csv: its test (or trace file and
    /// time) and response (or signal).
    fn describe(&self, row: &Row) -> (String, String) {
        let p = self.problem;
        match row.source {
            Source::Response { test, response } => (
                p.tests[test].label.clone(),
                crate::metrics::response_names()[p.responses[response]].clone(),
            ),
            Source::Trace {
                trace,
                signal,
                sample,
            } => {
                let tr = &p.traces[trace];
                (
                    format!("{}@{}", tr.file, tr.t[sample]),
                    SIGNAL_NAMES[tr.signals[signal]].to_string(),
                )
            }
        }
    }
}
