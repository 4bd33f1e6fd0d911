//! The lazily built, time-aware waypoint map of §2.2.1 ("Obstacle Based Splitting", "Map
//! Creation") and the planner entry point.
//!
//! A node is a [`Waypoint`]: a position with the time the moving arm arrives there. From a node
//! the straight move to the goal is tried first; where it collides, the collision resolver's
//! evading points and waits become the next nodes (Fig. A.2–A.4). Both questions go to a
//! [`MapOracle`], the seam where the engine plugs in collision detection and resolution, so this
//! crate knows nothing about arms or geometry. Edge costs are travel times, and the arrival time
//! is the accumulated cost ("as edges already represent the time consumed, the current time can
//! be represented as accumulated costs"), which the oracle uses to look at the deck as it will
//! be at that moment.
//!
//! Several branches may reach the same place at different times. They are different states, but
//! an arrival by a move that is later than an already expanded arrival at the same place, in the
//! same free window, is dominated and dropped (Fig. A.5: "the one with the least costs used is
//! tracked and the others are dropped"). That prunes loops too: going round in circles only ever
//! arrives later.

use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::fmt;
use std::hash::Hash;

use crate::space::{Budget, Nanos, SearchError, SearchSpace};
use crate::traversal::{SearchStrategy, Traversal};

/// A position of the moving arm together with the time it is there (§3.1.12: "the state of an
/// object at a given moment").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Waypoint<P> {
    /// Where the arm is, in the caller's terms (e.g. integer micrometres per axis). It must be
    /// `Eq + Hash`: positions that compare equal are the same place for the search.
    pub position: P,
    /// When the arm is there, in nanoseconds on the planner's clock (§3.2.2).
    pub time: Nanos,
}

/// How the search reached a [`Stop`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Leg {
    /// The start of the route.
    Start,
    /// A collision-free straight move to the goal.
    Straight,
    /// A move to an evading point offered by the oracle.
    Evade,
    /// Waiting in place.
    Wait,
}

/// A state of the waypoint map: a waypoint and the leg that led there. Its identity is both,
/// so two arrivals at one position at different times are different states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Stop<P> {
    /// Where and when.
    pub waypoint: Waypoint<P>,
    /// How the arm got there.
    pub leg: Leg,
}

/// The earliest collision of a move, as the oracle reports it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Blocked<B> {
    /// When the collision would happen (the collision moment), on the planner's clock.
    pub collision_at: Nanos,
    /// What blocks, in the oracle's words (e.g. "arm 2, axis x at 310 mm"): reported back when the
    /// goal is unreachable.
    pub blocker: B,
}

/// Outcome of trying the straight move to the goal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Straight<B> {
    /// The move is collision free and takes `travel` nanoseconds.
    Free {
        /// Travel time of the move.
        travel: Nanos,
    },
    /// The move collides; the earliest collision.
    Blocked(Blocked<B>),
}

/// One way around a collision, offered by the oracle.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Detour<P> {
    /// Move to an evading point, taking `travel` nanoseconds from the current waypoint.
    Move {
        /// The evading point.
        to: P,
        /// Travel time to it.
        travel: Nanos,
    },
    /// Wait where the arm is for `duration` nanoseconds (e.g. until the obstacle has passed).
    Wait {
        /// How long to wait.
        duration: Nanos,
    },
}

/// What the waypoint map needs from the rest of the engine: the straight move with its earliest
/// collision, and the ways around a collision. Both are asked at a waypoint's arrival time, so
/// answers may change as other arms move (time dependence).
pub trait MapOracle<P> {
    /// The oracle's description of an obstacle, carried into [`Unreachable`].
    type Blocker: Clone;

    /// Tries the straight move from `from` (departing at `from.time`) to `goal`.
    fn straight(&self, from: &Waypoint<P>, goal: &P) -> Straight<Self::Blocker>;

    /// Evading points and waits that avoid `blocked`, each with its travel time, for an arm at
    /// `at`. An empty list means the collision cannot be evaded from there (a dead end).
    fn detours(&self, at: &Waypoint<P>, blocked: &Blocked<Self::Blocker>) -> Vec<Detour<P>>;

    /// A lower bound on the travel time from `from` to `goal`, such as the obstacle-free
    /// time-optimal move: the A* / IDA* / Fringe heuristic. It must never overestimate. The
    /// default, 0, is always safe.
    fn lower_bound(&self, from: &P, goal: &P) -> Nanos {
        let _ = (from, goal);
        0
    }

    /// Whether the move that arrived at `at` is really possible, asked once when `at` is expanded
    /// and before it counts for dominance pruning. An oracle may offer [`Detour::Move`]s without
    /// checking them (lazy edge evaluation: only the detours the search actually expands are ever
    /// checked) and check them here instead; an arrival that is not valid is a dead end and does
    /// not shadow a later, valid arrival at the same place. A detour to the goal position itself
    /// is accepted as the goal without being expanded, so it must be checked when offered. The
    /// default, `true`, suits oracles that check every detour they offer.
    fn arrival_valid(&self, at: &Waypoint<P>) -> bool {
        let _ = at;
        true
    }

    /// The free window `at` lies in, for dominance pruning: arrivals at the same position in the
    /// same window are interchangeable except for time, so a later arrival by a move is dropped
    /// once an earlier one was expanded. This assumes that what a later arrival could do, the
    /// earlier one can do after the waits the oracle offers. The default, one window for all
    /// time, suits oracles whose waits are "until the obstacle has passed"; return distinct keys
    /// for separate safe intervals, or `None` to never prune arrivals at `at`.
    fn free_window(&self, at: &Waypoint<P>) -> Option<u64> {
        let _ = at;
        Some(0)
    }
}

impl<P, O: MapOracle<P> + ?Sized> MapOracle<P> for &O {
    type Blocker = O::Blocker;
    fn straight(&self, from: &Waypoint<P>, goal: &P) -> Straight<Self::Blocker> {
        (**self).straight(from, goal)
    }
    fn detours(&self, at: &Waypoint<P>, blocked: &Blocked<Self::Blocker>) -> Vec<Detour<P>> {
        (**self).detours(at, blocked)
    }
    fn lower_bound(&self, from: &P, goal: &P) -> Nanos {
        (**self).lower_bound(from, goal)
    }
    fn free_window(&self, at: &Waypoint<P>) -> Option<u64> {
        (**self).free_window(at)
    }
    fn arrival_valid(&self, at: &Waypoint<P>) -> bool {
        (**self).arrival_valid(at)
    }
}

/// A blocked move met during the search, kept to explain an unreachable goal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Obstruction<P, B> {
    /// The waypoint the blocked straight move started from.
    pub at: Waypoint<P>,
    /// When it would collide.
    pub collision_at: Nanos,
    /// What blocks it.
    pub blocker: B,
    /// How many detours the oracle offered (0: it cannot be evaded from there).
    pub evasions: usize,
}

/// Most obstructions kept for the report; further ones are only counted.
const KEPT_OBSTRUCTIONS: usize = 32;

/// Why the goal cannot be reached: every blocked move and what became of its detours.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unreachable<P, B> {
    /// Where the search started.
    pub start: Waypoint<P>,
    /// The goal position.
    pub goal: P,
    /// The first blocked moves met (at most 32), in the order they were met.
    pub obstructions: Vec<Obstruction<P, B>>,
    /// How many blocked moves were met in all.
    pub blocked_moves: usize,
    /// Waypoints expanded.
    pub expanded: usize,
    /// Later arrivals dropped as dominated (including loops).
    pub dominated: usize,
}

impl<P: fmt::Debug, B: fmt::Display> fmt::Display for Unreachable<P, B> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "goal {:?} cannot be reached from {:?} at {} ns",
            self.goal, self.start.position, self.start.time
        )?;
        for (i, o) in self.obstructions.iter().take(3).enumerate() {
            f.write_str(if i == 0 { ": " } else { "; " })?;
            write!(
                f,
                "{} blocks the move from {:?} at {} ns (collision at {} ns) and ",
                o.blocker, o.at.position, o.at.time, o.collision_at
            )?;
            if o.evasions == 0 {
                f.write_str("no evading point avoids it")?;
            } else {
                write!(
                    f,
                    "its {} detours lead only to dead ends, loops or later arrivals",
                    o.evasions
                )?;
            }
        }
        if self.blocked_moves > 3 {
            write!(f, "; {} more blocked moves", self.blocked_moves - 3)?;
        }
        write!(
            f,
            " ({} waypoints tried, {} dominated arrivals dropped)",
            self.expanded, self.dominated
        )
    }
}

/// Why planning failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError<P, B> {
    /// Start and goal are not connected (map state 5 of §2.2.1), with the reason.
    #[error("{0}")]
    Unreachable(Box<Unreachable<P, B>>),
    /// The search stopped for another reason, e.g. its budget ran out.
    #[error(transparent)]
    Search(SearchError),
}

/// A planned route: the stops from the start to the goal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Route<P> {
    /// The stops, the start first (leg [`Leg::Start`]) and the goal last; only the start when it
    /// already is the goal.
    pub stops: Vec<Stop<P>>,
    /// Total travel time, waits included: arrival time at the goal minus start time.
    pub travel: Nanos,
    /// Waypoints expanded by the search.
    pub expanded: usize,
    /// Later arrivals dropped as dominated.
    pub dominated: usize,
}

impl<P> Route<P> {
    /// The moves and waits of the route (one fewer than the stops); empty when the start is the
    /// goal.
    pub fn legs(&self) -> impl Iterator<Item = (&Stop<P>, &Stop<P>)> {
        self.stops.iter().zip(self.stops.iter().skip(1))
    }
}

/// Settings of one planning request; [`Default`] gives Dijkstra with the default [`Budget`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PlanConfig {
    /// The traversal strategy.
    pub strategy: SearchStrategy,
    /// The work allowed for the search.
    pub budget: Budget,
}

/// The waypoint map seen as a [`SearchSpace`]: built while the strategy asks for successors.
///
/// Use [`plan`] or [`plan_with`] unless you drive a traversal yourself.
pub struct LazyMap<'o, P, O: MapOracle<P>> {
    oracle: &'o O,
    goal: P,
    earliest: RefCell<HashMap<(P, u64), Nanos>>,
    obstructions: RefCell<Vec<Obstruction<P, O::Blocker>>>,
    blocked_moves: Cell<usize>,
    dominated: Cell<usize>,
}

impl<'o, P: Clone + Eq + Hash, O: MapOracle<P>> LazyMap<'o, P, O> {
    /// An empty map towards `goal`, asking `oracle` as it is searched.
    pub fn new(oracle: &'o O, goal: P) -> Self {
        Self {
            oracle,
            goal,
            earliest: RefCell::new(HashMap::new()),
            obstructions: RefCell::new(Vec::new()),
            blocked_moves: Cell::new(0),
            dominated: Cell::new(0),
        }
    }

    /// Whether `stop` is dominated by an earlier expanded arrival; records it otherwise.
    fn dominated(&self, stop: &Stop<P>) -> bool {
        if stop.leg == Leg::Wait {
            // Waits are how time is bought at a place: never dropped in favour of the arrival
            // they wait from.
            return false;
        }
        let Some(window) = self.oracle.free_window(&stop.waypoint) else {
            return false;
        };
        let mut earliest = self.earliest.borrow_mut();
        let key = (stop.waypoint.position.clone(), window);
        match earliest.get_mut(&key) {
            Some(t) if *t < stop.waypoint.time => {
                self.dominated.set(self.dominated.get() + 1);
                true
            }
            Some(t) => {
                *t = stop.waypoint.time;
                false
            }
            None => {
                earliest.insert(key, stop.waypoint.time);
                false
            }
        }
    }
}

impl<P: Clone + Eq + Hash, O: MapOracle<P>> SearchSpace for LazyMap<'_, P, O> {
    type Node = Stop<P>;

    fn successors(&self, stop: &Stop<P>, out: &mut Vec<(Stop<P>, Nanos)>) {
        if stop.leg == Leg::Evade && !self.oracle.arrival_valid(&stop.waypoint) {
            return;
        }
        if self.dominated(stop) {
            return;
        }
        let here = &stop.waypoint;
        let blocked = match self.oracle.straight(here, &self.goal) {
            Straight::Free { travel } => {
                let waypoint = Waypoint {
                    position: self.goal.clone(),
                    time: here.time.saturating_add(travel),
                };
                out.push((
                    Stop {
                        waypoint,
                        leg: Leg::Straight,
                    },
                    travel,
                ));
                return;
            }
            Straight::Blocked(blocked) => blocked,
        };
        let detours = self.oracle.detours(here, &blocked);
        self.blocked_moves.set(self.blocked_moves.get() + 1);
        {
            let mut obstructions = self.obstructions.borrow_mut();
            if obstructions.len() < KEPT_OBSTRUCTIONS {
                obstructions.push(Obstruction {
                    at: here.clone(),
                    collision_at: blocked.collision_at,
                    blocker: blocked.blocker,
                    evasions: detours.len(),
                });
            }
        }
        for detour in detours {
            let (position, leg, travel) = match detour {
                Detour::Move { to, travel } => (to, Leg::Evade, travel),
                Detour::Wait { duration } => (here.position.clone(), Leg::Wait, duration),
            };
            let waypoint = Waypoint {
                position,
                time: here.time.saturating_add(travel),
            };
            out.push((Stop { waypoint, leg }, travel));
        }
    }

    fn is_goal(&self, stop: &Stop<P>) -> bool {
        stop.waypoint.position == self.goal
    }

    fn heuristic(&self, stop: &Stop<P>) -> Nanos {
        self.oracle.lower_bound(&stop.waypoint.position, &self.goal)
    }
}

/// Plans the fastest route from `start` to `goal` with the strategy and budget of `config`.
///
/// Map states of §2.2.1: the start already at the goal gives a route of one stop and no travel;
/// a free straight move gives one leg; otherwise the cheapest combination of detours and waits
/// the oracle offers; and when none connects, [`PlanError::Unreachable`] says which obstacles
/// block and why they cannot be evaded.
pub fn plan<P, O>(
    oracle: &O,
    start: Waypoint<P>,
    goal: P,
    config: &PlanConfig,
) -> Result<Route<P>, PlanError<P, O::Blocker>>
where
    P: Clone + Eq + Hash + fmt::Debug,
    O: MapOracle<P>,
    O::Blocker: fmt::Display + fmt::Debug,
{
    plan_with(&config.strategy, oracle, start, goal, &config.budget)
}

/// [`plan`] with any [`Traversal`], e.g. one of your own.
pub fn plan_with<T, P, O>(
    traversal: &T,
    oracle: &O,
    start: Waypoint<P>,
    goal: P,
    budget: &Budget,
) -> Result<Route<P>, PlanError<P, O::Blocker>>
where
    T: Traversal,
    P: Clone + Eq + Hash + fmt::Debug,
    O: MapOracle<P>,
    O::Blocker: fmt::Display + fmt::Debug,
{
    search_map(oracle, start, goal, |map, first| {
        traversal.search(map, first, budget)
    })
}

/// [`plan`] with a traversal behind `dyn` (one chosen at run time, as an engine stores it).
pub fn plan_dyn<P, O>(
    traversal: &dyn crate::DynTraversal<Stop<P>>,
    oracle: &O,
    start: Waypoint<P>,
    goal: P,
    budget: &Budget,
) -> Result<Route<P>, PlanError<P, O::Blocker>>
where
    P: Clone + Eq + Hash + fmt::Debug,
    O: MapOracle<P>,
    O::Blocker: fmt::Display + fmt::Debug,
{
    search_map(oracle, start, goal, |map, first| {
        traversal.search_dyn(map, first, budget)
    })
}

/// Builds the lazy map towards `goal`, runs `search` on it from `start` and turns its result
/// into a route or the reason there is none.
fn search_map<P, O>(
    oracle: &O,
    start: Waypoint<P>,
    goal: P,
    search: impl FnOnce(&LazyMap<'_, P, O>, Stop<P>) -> Result<crate::Found<Stop<P>>, SearchError>,
) -> Result<Route<P>, PlanError<P, O::Blocker>>
where
    P: Clone + Eq + Hash + fmt::Debug,
    O: MapOracle<P>,
    O::Blocker: fmt::Display + fmt::Debug,
{
    let map = LazyMap::new(oracle, goal);
    let first = Stop {
        waypoint: start.clone(),
        leg: Leg::Start,
    };
    let result = search(&map, first);
    let dominated = map.dominated.get();
    match result {
        Ok(found) => Ok(Route {
            travel: found.cost,
            stops: found.path,
            expanded: found.expanded,
            dominated,
        }),
        Err(SearchError::NoPath { expanded }) => {
            Err(PlanError::Unreachable(Box::new(Unreachable {
                start,
                goal: map.goal,
                obstructions: map.obstructions.into_inner(),
                blocked_moves: map.blocked_moves.get(),
                expanded,
                dominated,
            })))
        }
        Err(e) => Err(PlanError::Search(e)),
    }
}
