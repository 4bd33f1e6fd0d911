//! The independent checker lives in its own unpublished crate, `gantry-checker` (`tests/checker/`),
//! so that the soak (`tests/soak/`, `cargo xtask soak`) judges its plans and executions with the very
//! same code as these tests; this module only re-exports it under its old path.

pub use gantry_checker::*;
