//! The drivetrain model of MODEL.md: parameters, aerodynamics, trim, schedules
//! and the f64 equations of motion. Knows nothing of sweeps or integrators.

mod aero;
mod derived;
mod params;
pub mod rhs;
pub mod schedule;

pub use aero::{Loads, Rotor};
pub use derived::{Derived, Trim, ix};
pub use params::{
    Bound, GRID_KEYS, ParamError, Params, SCALAR_KEYS, Value, WINDOW_KEYS, all_keys, flatten,
    key_unit, nearest_key,
};

/// A validated parameter set with its derived constants.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub params: Params,
    pub derived: Derived,
}

impl Model {
    /// Validates `params` (MODEL.md §1) and derives the constants of §2–§5.
    /// A fuel limit below either gear's trim fuel is refused: that trim
    /// (MODEL.md §4), and so the steady start or the high gear, could not be
    /// held (§6a).
    pub fn new(params: Params) -> Result<Model, ParamError> {
        params.validate()?;
        let derived = Derived::new(&params);
        let trim_fuel = derived.low.fuel.max(derived.high.fuel);
        if params.fuel_max < trim_fuel {
            return Err(ParamError::Invalid {
                key: "engine.fuel_max".to_string(),
                message: format!(
                    "{} is below the trim fuel {trim_fuel:.4} of the gears (MODEL.md §4): the engines could not hold it",
                    params.fuel_max
                ),
            });
        }
        Ok(Model { params, derived })
    }
}

impl Default for Model {
    fn default() -> Self {
        Model::new(Params::default()).expect("defaults are valid")
    }
}
