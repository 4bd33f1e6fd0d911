//! gantry-geometry: the scene model and the motion model every other crate shares.
//!
//! * [`Scene`] — the deck box, passive [`Object`]s and [`Body`]s with their own axes, mounted on each
//!   other (thesis §2.1, §2.4.3). Loaded from TOML by [`load_scene`] (format: `docs/scene-format.md`),
//!   validated with errors that name file, line and key.
//! * [`OpeningGrid`] — the wells of a plate, the spots of a tip rack: openings a channel body may
//!   enter from above (issue 17); [`TipGrid`] — a multi-channel head's tips, which enter them all
//!   at once.
//! * [`motion`] and [`profile`] — a body's motion as per-axis piecewise polynomials of time and the
//!   kinematic profiles that generate them.
//!
//! Architecture invariant: geometry knows nothing about the request language, detection or planning;
//! it is plain data plus the arithmetic on it.
//!
//! ```
//! use gantry_geometry::{load_scene_str, Axis};
//!
//! let scene = load_scene_str(r#"
//! name = "one arm"
//! deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 500.0, 500.0] }
//! [[device]]
//! id = "arm"
//! box = { min = [0.0, 0.0, 0.0], max = [100.0, 500.0, 100.0] }
//! axes.x = { range = [0.0, 900.0], v_max = 800.0, a_max = 2000.0 }
//! "#, "inline.toml").unwrap();
//! let arm = scene.body_id("arm").unwrap();
//! assert_eq!(scene.body(arm).merged_range[Axis::X.index()], [0.0, 900.0]);
//! ```

mod aabb;
mod load;
pub mod motion;
mod openings;
pub mod profile;
mod scene;

pub use aabb::Aabb;
pub use gantry_units::Axis;
pub use load::{
    default_scene, load_scene, load_scene_str, SceneError, DEFAULT_SCENE_TOML, MAX_COORDINATE,
    MAX_TRAVERSE_SECONDS,
};
pub use openings::{
    LabwareHeights, OpeningGrid, OpeningIndex, TipGrid, TipSpec, BOTTOM_SLACK, MAX_OPENING_ROWS,
};
pub use scene::{AxisLimits, Body, BodyId, Object, ObjectId, Scene, State};

// The README (what crates.io shows) is compiled and run as doc tests, so its examples cannot rot;
// this item exists only under `cargo test --doc` and does not change the rendered crate docs.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
