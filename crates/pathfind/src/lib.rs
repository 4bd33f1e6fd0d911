//! gantry-pathfind: the fastest route for one arm through a lazily built, time-aware map of
//! waypoints (thesis §2.2.1 "Obstacle Based Splitting", chapter 4, §3.1.4).
//!
//! The planner does not grid the deck. It searches a small map of abstract waypoints — positions
//! with arrival times — that is built while it is searched: from a waypoint the straight move to
//! the goal is tried; where it collides, evading points and waits become the next waypoints.
//! Edge costs are travel times in integer nanoseconds, so the cheapest path is the fastest route
//! ("use fastest route, not shortest one").
//!
//! This crate depends on no other gantry crate. The engine plugs collision detection and
//! resolution in through one small trait, [`MapOracle`] ("try this move, tell me the earliest
//! collision", "give me the ways around it"). The search itself is exchangeable ([`Traversal`],
//! §3.1.4): [`Dijkstra`] (the default), [`AStar`], [`IdaStar`] and [`FringeSearch`], all on the
//! same seam, [`SearchSpace`], a successor function. [`Graph`] is an explicit graph on the same
//! seam, for the thesis' LMT tests (§9.1.1) and benches.
//!
//! Every search runs within a [`Budget`] and ends with a route or an error: no nodes
//! ([`SearchError::EmptyMap`]), unreachable goal ([`PlanError::Unreachable`], naming what blocks
//! and why it cannot be evaded) or the budget spent.
//!
//! # Example
//!
//! One arm on a line (positions in mm, 1 mm per ms). A box occupies 40..60 mm until t = 100 ms;
//! the oracle offers to wait until it is gone or to evade to a parking position off the line.
//!
//! ```
//! use gantry_pathfind::{
//!     plan, Blocked, Detour, Leg, MapOracle, Nanos, PlanConfig, Straight, SearchStrategy, Waypoint,
//! };
//!
//! const MS: Nanos = 1_000_000;
//!
//! struct BoxUntil100ms;
//!
//! impl MapOracle<i64> for BoxUntil100ms {
//!     type Blocker = &'static str;
//!
//!     fn straight(&self, from: &Waypoint<i64>, goal: &i64) -> Straight<&'static str> {
//!         let travel = from.position.abs_diff(*goal) * MS;
//!         // Entering 40 mm before the box has gone collides (moving right from 0).
//!         let reach_box = from.time + (40 - from.position).max(0) as u64 * MS;
//!         if from.position < 40 && reach_box < 100 * MS {
//!             Straight::Blocked(Blocked { collision_at: reach_box, blocker: "box at 40..60 mm" })
//!         } else {
//!             Straight::Free { travel }
//!         }
//!     }
//!
//!     fn detours(&self, at: &Waypoint<i64>, blocked: &Blocked<&'static str>) -> Vec<Detour<i64>> {
//!         // Wait so the box has gone when the arm reaches it.
//!         vec![Detour::Wait { duration: 100 * MS - blocked.collision_at.min(100 * MS) }]
//!     }
//!
//!     fn lower_bound(&self, from: &i64, goal: &i64) -> Nanos {
//!         from.abs_diff(*goal) * MS
//!     }
//! }
//!
//! let start = Waypoint { position: 0, time: 0 };
//! let route = plan(&BoxUntil100ms, start, 100, &PlanConfig::default()).unwrap();
//! // Wait 60 ms at 0, then 100 ms of travel.
//! assert_eq!(route.travel, 160 * MS);
//! let legs: Vec<Leg> = route.stops.iter().map(|s| s.leg).collect();
//! assert_eq!(legs, [Leg::Start, Leg::Wait, Leg::Straight]);
//!
//! // Every strategy finds the same travel time.
//! for strategy in SearchStrategy::ALL {
//!     let config = PlanConfig { strategy, ..PlanConfig::default() };
//!     assert_eq!(plan(&BoxUntil100ms, start, 100, &config).unwrap().travel, 160 * MS);
//! }
//! ```

mod adapter;
mod dijkstra;
mod dynamic;
mod graph;
mod ida_star;
mod lazy;
mod random;
mod space;
mod table;
mod traversal;

pub use dynamic::DynTraversal;
pub use graph::{Graph, GraphError, GraphQuery, NodeId};
pub use lazy::{
    plan, plan_dyn, plan_with, Blocked, Detour, LazyMap, Leg, MapOracle, Obstruction, PlanConfig,
    PlanError, Route, Stop, Straight, Unreachable, Waypoint,
};
pub use random::RandomGraph;
pub use space::{Budget, Found, Nanos, SearchError, SearchSpace};
pub use traversal::{AStar, Dijkstra, FringeSearch, IdaStar, SearchStrategy, Traversal};

// The README (what crates.io shows) is compiled and run as doc tests, so its examples cannot rot;
// this item exists only under `cargo test --doc` and does not change the rendered crate docs.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
