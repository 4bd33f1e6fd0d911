//! gantry-resolve: collision resolution (thesis §2.4, §3.1.6). When detection reports a collision
//! moment, a [`Resolver`] proposes the ways around it, each with its time cost, and the path finder
//! picks the cheapest combination.
//!
//! * **Function resolution** ([`evade_axis`], [`evading_points`]; §2.4.3): per axis, the interval of
//!   origin values at which the body's volume overlaps the obstacle in closed form, the free
//!   sub-ranges on both sides (clipped to the merged reachable range, narrowed by surrounding
//!   obstacles) and the nearest evading point on each side. Clearances are in the volumes (§2.4.6), so
//!   an evading point really clears.
//! * **Costs** from kinematics: every candidate's time comes from
//!   [`gantry_geometry::profile::minimum_duration`], the profile generator the planner uses.
//! * **Sub-devices and division of cost** ([`divide`]; §2.4.3, §2.4.4, Fig. A.10): an offset is split
//!   between every body that can move along the axis — with equal acceleration factors half each.
//! * **Change speed**: a [`Candidate::Wait`] until a moving blocker has passed, and, where the caller
//!   says when the blocker's committed motion ends, a [`Candidate::WaitUntilRest`] until then (after
//!   it the blocker stays put). A blocker at rest before the contact, or an object, is never waited
//!   for — unless the bodies carrying the moving one bring it there: then a
//!   [`Candidate::WaitForCarrier`] until they rest (a channel waits for its arm to pass a rack).
//! * **Device collaboration** (§2.4.4): an idle blocker moved aside first ([`Candidate::MoveBlocker`],
//!   passive evading); a moving blocker and the requester correcting together
//!   ([`Candidate::Collaborate`], active evading), or waiting, whichever costs less.
//! * **Priorities**: a blocker is moved only if its priority is at most the requester's; a higher
//!   priority is not asked to wait for a lower one to pass. Only the wait until rest is offered
//!   whatever the priorities: the blocker's committed motion can no longer give way, so waiting it
//!   out is the requester's choice beside its evasions.
//! * **Rows** ([`Rows`], [`push_row`]): arms on one rail, channels on one beam keep their order; moving
//!   one pushes its neighbours along or says why the target is unreachable.
//! * **Brake-safe following** ([`min_braking_gap`], [`earliest_brake_safe_start`]): row members that
//!   move one behind the other keep a distance from which both can brake at once without meeting
//!   (closed form over stopping distances; see the module documentation of `following`).
//! * **Evading axis alternation** (§2.4.5): axes in [`Request::evaded`] are not resolved on again.
//!
//! Input: a [`CollisionCase`] — detection's moment ([`gantry_detect::CollisionMoment`]) turned into
//! a case by [`CollisionCase::from_detected`] together with the deck's state at the contact time, which
//! resolution needs for owners, rows and surrounding obstacles) — the [`Request`] being planned
//! (priority, goal, axes already evaded) and the [`Deck`] (scene, rows, every body's status).
//!
//! Architecture invariant: resolve never runs detection, path finding or dispatch; it borrows only
//! detect's plain moment types ([`Obstacle`], [`AxisSet`]) and the shared scene model. Candidates are
//! proposals: the engine re-checks the moves they add (the blocker's prefix, pushed neighbours) with
//! detection before committing them.
//!
//! ```
//! use gantry_geometry::{load_scene_str, Axis, ObjectId};
//! use gantry_resolve::{
//!     BodyStatus, Candidate, CollisionCase, Deck, Direction, FunctionResolver, Obstacle, Request,
//!     Resolver, Rows,
//! };
//!
//! // A 20 × 20 device on x/y, 1 mm clearance, and a 400 × 400 obstacle it is inside of.
//! let scene = load_scene_str(r#"
//! name = "one device"
//! deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 1000.0, 100.0] }
//! [[object]]
//! id = "obstacle"
//! min = [300.0, 300.0, 0.0]
//! max = [700.0, 700.0, 50.0]
//! [[device]]
//! id = "device"
//! box = { min = [-10.0, -10.0, 0.0], max = [10.0, 10.0, 20.0] }
//! clearance = 1.0
//! axes.x = { range = [10.0, 990.0], v_max = 100.0, a_max = 1000.0 }
//! axes.y = { range = [10.0, 990.0], v_max = 100.0, a_max = 1000.0 }
//! "#, "inline.toml").unwrap();
//! let device = scene.body_id("device").unwrap();
//! let mut state = scene.home_state();
//! state.axis_values[device.index()] = [500.0, 640.0, 0.0]; // 60 mm from the north border
//!
//! let rows = Rows::derive(&scene);
//! let status = vec![BodyStatus::idle(); scene.bodies.len()];
//! let deck = Deck::new(&scene, &rows, &status);
//! let moment = CollisionCase {
//!     body: device,
//!     obstacle: Obstacle::Object(ObjectId(0)),
//!     contact: 0.0,
//!     separation: None,
//!     obstacle_rests_from: None,
//!     carriers_rest_from: None,
//!     state,
//!     volumes: None,
//! };
//! let found = FunctionResolver::default()
//!     .resolve(&deck, &Request::default(), &moment)
//!     .unwrap();
//! // Nearest border: north. The volume (half size 10 + clearance 1) must start at y = 700.
//! match found.best().unwrap() {
//!     Candidate::Evade { axis, direction, waypoint, cost, .. } => {
//!         assert_eq!((*axis, *direction), (Axis::Y, Direction::Positive));
//!         assert_eq!(waypoint[1], 711.0);
//!         // 71 mm with v = 100, a = 1000: 71 / 100 + 100 / 1000 = 0.81 s (cruise reached).
//!         assert!((cost - 0.81).abs() < 1e-12);
//!     }
//!     other => panic!("expected an evading point, got {other:?}"),
//! }
//! ```

mod candidate;
mod error;
mod evade;
mod following;
mod moment;
mod resolver;
mod rows;
mod split;

pub use candidate::{AxisMove, Candidate, Direction, Refusal};
pub use error::ResolveError;
pub use evade::{
    clearing_interval, evade_axis, evading_points, forbidden_interval, AxisEvasion, EvadingPoints,
    Probe, Side,
};
pub use following::{
    braking_gap, earliest_brake_safe_start, min_braking_gap, min_braking_gap_within, BrakeState,
    DriftBudget, GapMin, RowTrack,
};
pub use moment::{Activity, AxisSet, BodyStatus, CollisionCase, Deck, Obstacle, Priority, Request};
pub use resolver::{FunctionResolver, Resolution, ResolveConfig, Resolver};
pub use rows::{push_row, row_extent, Push, PushError, RowError, RowMove, Rows};
pub use split::{divide, Capability, Division, Split};

// The README (what crates.io shows) is compiled and run as doc tests, so its examples cannot rot;
// this item exists only under `cargo test --doc` and does not change the rendered crate docs.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
