//! gantry-engine: the facade that wires the subsystem crates together (thesis §3.1.2).
//!
//! The engine owns no algorithm of its own: it adapts the scene model to the seams the other crates
//! define (e.g. [`SceneCatalogue`] implements the request language's [`gantry_dsl::Catalogue`]) and
//! runs the flow parse → plan → smooth → verify → dispatch.
//!
//! ```
//! use gantry_engine::{parse_request, SceneCatalogue};
//! use gantry_geometry::default_scene;
//!
//! let scene = default_scene();
//! let state = scene.home_state();
//! let catalogue = SceneCatalogue::new(&scene, &state);
//! let requests = parse_request("move liha/1 x=300mm z+=-2cm; move roma y=120mm", &catalogue, &Default::default()).unwrap();
//! assert_eq!(requests.len(), 2);
//! ```

mod catalogue;

pub use catalogue::{parse_request, SceneCatalogue};
