//! Engine configuration (thesis §16.2.5 Configurability): internal calculation unit, minimal distance
//! between objects, and the algorithmic behaviour — traversal, smoother, resolver settings, default
//! evading axis.

use gantry_geometry::profile::Coordination;
use gantry_geometry::Axis;
use gantry_pathfind::{Budget, Strategy};
use gantry_spline::SmoothingConfig;
use gantry_units::InternalUnits;

/// How the engine plans. `Config::default()` is what the CLI uses.
#[derive(Clone, Debug)]
pub struct Config {
    /// Internal calculation unit (mm by default). Scene files are in mm; requests in any unit.
    pub units: InternalUnits,
    /// Extra distance kept between any two objects beyond their clearances (≥ 0).
    pub min_distance: f64,
    /// Path search strategy over the lazy waypoint map. A* by default: the engine has an admissible
    /// heuristic (the obstacle-free time-optimal move), so it expands fewer waypoints than Dijkstra
    /// for the same, fastest route.
    pub traversal: Strategy,
    /// Work limit of one search (20,000 waypoint expansions by default: a deck move needs tens).
    pub budget: Budget,
    /// Route smoothing (natural cubic spline by default); `None` drives every corner with a stop.
    pub smoothing: Option<SmoothingConfig>,
    /// How the axes of one straight leg are coordinated (straight line by default).
    pub coordination: Coordination,
    /// Evading axis tried first when several are equally good (thesis §16.2.5 "default evading
    /// axis"); `None` lets costs decide alone.
    pub default_evading_axis: Option<Axis>,
    /// Slack added to every wait for a moving blocker (s).
    pub wait_slack: f64,
    /// How many blockers may be moved aside (passive evading) for one statement.
    pub max_blocker_moves: usize,
    /// The shared rail: bodies without a parent that own this axis ride one rail and never pass each
    /// other (thesis §2.1 "objects do collide when mounted on the same track"), whatever their other
    /// axes do. `None` leaves row detection to geometry alone.
    pub rail_axis: Option<Axis>,
    /// How far (mm) the bottom of an object may be from the top it is set down on when a gripper
    /// lets go of it (`free`): closer counts as resting on it, farther is refused as "left in the
    /// air". Transfers set objects down exactly; this covers hand-typed heights.
    pub placement_tolerance: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            units: InternalUnits::default(),
            min_distance: 0.0,
            traversal: Strategy::AStar,
            budget: Budget {
                max_expansions: 20_000,
                max_time: None,
            },
            smoothing: Some(SmoothingConfig::default()),
            coordination: Coordination::StraightLine,
            default_evading_axis: None,
            wait_slack: 0.001,
            max_blocker_moves: 4,
            rail_axis: Some(Axis::X),
            placement_tolerance: 0.5,
        }
    }
}
