//! gantry-dsl
