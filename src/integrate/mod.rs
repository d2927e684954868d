//! Integrators of the drivetrain model: the lockstep fixed-step RK4 batch (the
//! WGSL kernel's CPU twin) and the adaptive f64 reference with located events,
//! and [`simulate`], one run through either.

pub mod budget;
pub mod consts;
pub mod dp5;
pub mod lanes;
pub mod lockstep;
pub mod reference;

use crate::metrics::Outcome;
use crate::model::Model;
use crate::model::rhs::sig;

pub use crate::metrics::Precision;

/// How one run is integrated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// The lockstep RK4 integrator at the model's sim.dt.
    Rk4(Precision),
    /// The adaptive f64 reference.
    Reference(reference::Tolerance),
}

/// Integrates one run, calling `trace(k, signals)` at every sample t_k = k·dt.
pub fn simulate(
    model: &Model,
    method: Method,
    trace: &mut dyn FnMut(usize, &[f64; sig::N]),
) -> Outcome {
    match method {
        Method::Rk4(precision) => lockstep::run_one(model, precision, trace),
        Method::Reference(tol) => {
            reference::run_sampled(model, tol, &mut |s| trace(s.k, s.signals)).outcome
        }
    }
}
