//! Engine configuration (thesis §16.2.5 Configurability): internal calculation unit, minimal distance
//! between objects, and the algorithmic behaviour — traversal, smoother, resolver settings, default
//! evading axis.

use gantry_geometry::profile::Coordination;
use gantry_geometry::Axis;
use gantry_pathfind::{Budget, SearchStrategy};
use gantry_resolve::Division;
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
    pub traversal: SearchStrategy,
    /// Work limit of one search (20,000 waypoint expansions by default: a deck move needs tens).
    pub budget: Budget,
    /// Route smoothing (natural cubic spline by default); `None` drives every corner with a stop.
    pub smoothing: Option<SmoothingConfig>,
    /// How the axes of one straight leg are coordinated (straight line by default).
    pub coordination: Coordination,
    /// Evading axis preferred when several are equally good (thesis §16.2.5 "default evading
    /// axis"): a detour that evades on another axis costs the search a nanosecond more, so among
    /// routes of equal travel time it keeps one that evades on this axis. `None` lets travel time
    /// decide alone.
    pub default_evading_axis: Option<Axis>,
    /// How the default resolver divides an offset between bodies that can all move along an axis
    /// (thesis §2.4.4 division of cost).
    pub division: Division,
    /// Slack added to every wait for a moving blocker (s).
    pub wait_slack: f64,
    /// How many blockers may be moved aside (passive evading) for one statement.
    pub max_blocker_moves: usize,
    /// The shared rail: bodies without a parent that own this axis ride one rail (thesis §2.1
    /// "objects do collide when mounted on the same track") and never pass each other where their
    /// boxes can meet, whatever their other axes do; arms that can never meet (other depths or
    /// heights) pass each other ([`gantry_resolve::Rows::with_rail`]). `None` leaves row detection
    /// to geometry alone.
    pub rail_axis: Option<Axis>,
    /// How far (mm) the bottom of an object may be from the top it is set down on when a gripper
    /// lets go of it (`free`): closer counts as resting on it, farther is refused as "left in the
    /// air". Transfers set objects down exactly; this covers hand-typed heights.
    pub placement_tolerance: f64,
    /// How hard the time scaling of a smoothed route works (`gantry_spline::TimeScalingConfig`).
    pub time_scaling: TimeScaling,
    /// The planner's screens: cheap, certain tests in front of exact detection queries. They only
    /// decide what the query would decide the same way; [`Screens::Off`] plans without them
    /// (slower, the same plans — a unit test compares both bit for bit).
    pub screens: Screens,
    /// The order a group's statements are planned in (`move liha x=700mm; move roma x=1000mm`):
    /// the fastest of several orders by default, so the makespan does not depend on how the group
    /// was written (see [`GroupOrder`]).
    pub group_order: GroupOrder,
}

/// How the statements of one group are ordered for planning (see [`Config::group_order`]). Each
/// statement is fitted around the ones planned before it, so the order decides who waits or
/// evades.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GroupOrder {
    /// In the written order.
    AsWritten,
    /// The order whose group ends first, among at most `max_orders` tried on a scratch timeline.
    /// Statements on one arm (and its channels) keep their written order as a block; the blocks
    /// are permuted: every order while there are at most `max_orders` (all orders of up to 4 arms
    /// with 24), else the written order, each block first, and the reverse. The written order wins
    /// ties (within 1 µs). Each order tried costs one plan of the group.
    Fastest {
        /// How many orders at most (≥ 1; 1 is [`GroupOrder::AsWritten`]).
        max_orders: usize,
    },
}

impl Default for GroupOrder {
    fn default() -> Self {
        GroupOrder::Fastest { max_orders: 24 }
    }
}

/// Whether the planner uses its screens (see [`Config::screens`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Screens {
    /// In front of every exact query where they apply (the default).
    #[default]
    On,
    /// Never: every question goes to detection.
    Off,
}

/// Effort of the time scaling that drives a smoothed route under the axes' limits (the axes
/// themselves come from the moving body).
///
/// The defaults were chosen with `cargo run --release -p gantry-spline --example time_scaling` on
/// the engine bench's evading route (up, across, down): 2 knots per piece and 8 balancing rounds
/// reach a 15 % shorter duration than the spline crate's general defaults (6 knots, 32 rounds,
/// 64 local stretching rounds: 1.18 s vs 1.00 s) in 19 µs instead of 330 µs; the local stretching
/// rounds improved that duration by less than 0.1 ms, so they are off and the exact uniform stretch
/// makes the timing feasible at once. Every smoothed motion is re-checked for collisions whatever
/// these settings are; they only trade planning time for how closely the motion follows the curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeScaling {
    /// `TimeScalingConfig::knots_per_piece`.
    pub knots_per_piece: usize,
    /// `TimeScalingConfig::balance_rounds`.
    pub balance_rounds: usize,
    /// `TimeScalingConfig::max_iterations`.
    pub max_iterations: usize,
}

impl Default for TimeScaling {
    fn default() -> Self {
        TimeScaling {
            knots_per_piece: 2,
            balance_rounds: 8,
            max_iterations: 0,
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Config {
            units: InternalUnits::default(),
            min_distance: 0.0,
            traversal: SearchStrategy::AStar,
            budget: Budget {
                max_expansions: 20_000,
                max_time: None,
            },
            smoothing: Some(SmoothingConfig::default()),
            coordination: Coordination::StraightLine,
            default_evading_axis: None,
            division: Division::default(),
            wait_slack: 0.001,
            max_blocker_moves: 4,
            rail_axis: Some(Axis::X),
            placement_tolerance: 0.5,
            time_scaling: TimeScaling::default(),
            screens: Screens::On,
            group_order: GroupOrder::default(),
        }
    }
}
