//! gantry-units
