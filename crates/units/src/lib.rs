//! gantry-units: typed quantities for move requests (thesis §3.1.10 Unit Handling).
//!
//! Callers write lengths in whatever unit is natural (`10 cm`, `300mm`, `0.3m`); the engine computes in
//! one internal unit (§16.2.5 "The internal calculation unit", millimetres by default). Quantities are
//! therefore typed values that remember their magnitude in SI base units and are converted exactly once,
//! at the system boundary, with [`InternalUnits`].
//!
//! ```
//! use gantry_units::{InternalUnits, Length, LengthUnit, UnitSpec};
//!
//! let l = Length::new(10.0, LengthUnit::Cm);
//! assert_eq!(l.in_unit(LengthUnit::Mm), 100.0);
//! // The engine's calculation unit is configurable: micrometres instead of millimetres.
//! let um = InternalUnits { length: LengthUnit::Um };
//! assert!((um.length(l) - 100_000.0).abs() < 1e-9);
//! // Unit spellings of the request language, including the thesis' `2cm^2` for an acceleration.
//! assert_eq!(UnitSpec::parse("cm^2"), Some(UnitSpec::Acceleration(LengthUnit::Cm)));
//! ```

mod axis;
mod kinematics;
pub mod poly;
mod quantity;
pub mod suggest;
mod unit;

pub use axis::{Axis, ParseAxisError};
pub use kinematics::{Kinematics, LimitProblem};
pub use quantity::{Acceleration, Length, Quantity, Speed, Volume};
pub use unit::{Dimension, InternalUnits, LengthUnit, UnitSpec, VolumeUnit};

// The README (what crates.io shows) is compiled and run as doc tests, so its examples cannot rot;
// this item exists only under `cargo test --doc` and does not change the rendered crate docs.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
