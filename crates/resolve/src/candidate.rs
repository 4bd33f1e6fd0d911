//! What a resolver proposes: candidates (ways around the collision, each with its time cost) and
//! refusals (ways that were considered and rejected, with the reason). The path finder picks the
//! cheapest combination of candidates; the refusals explain an unreachable target.

use std::fmt;

use gantry_geometry::profile::{Kinematics, ProfileError, Trapezoid};
use gantry_geometry::{Axis, BodyId};

use crate::Priority;

/// Which way along an axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Toward smaller values (west on x, south on y, down on z).
    Negative,
    /// Toward larger values (east on x, north on y, up on z).
    Positive,
}

impl Direction {
    /// −1 or +1.
    pub fn sign(self) -> f64 {
        match self {
            Direction::Negative => -1.0,
            Direction::Positive => 1.0,
        }
    }

    /// The other way.
    pub fn opposite(self) -> Direction {
        match self {
            Direction::Negative => Direction::Positive,
            Direction::Positive => Direction::Negative,
        }
    }

    /// Both directions, negative first.
    pub const BOTH: [Direction; 2] = [Direction::Negative, Direction::Positive];
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Direction::Negative => "negative",
            Direction::Positive => "positive",
        })
    }
}

/// One body moving one of its own axes, rest to rest (own-axis values, as in
/// [`gantry_geometry::State::axis_values`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisMove {
    /// The body that moves.
    pub body: BodyId,
    /// Its own axis.
    pub axis: Axis,
    /// Own-axis value before.
    pub from: f64,
    /// Own-axis value after.
    pub to: f64,
    /// Time-optimal duration under the axis' limits (s).
    pub duration: f64,
}

impl AxisMove {
    /// The time-optimal trapezoid of this move starting at `start_time`, for detection and dispatch.
    pub fn profile(
        &self,
        kinematics: Kinematics,
        start_time: f64,
    ) -> Result<Trapezoid, ProfileError> {
        Trapezoid::time_optimal(self.from, self.to, kinematics, start_time)
    }
}

/// A way around a collision, with its time cost from kinematics.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Candidate {
    /// The moving body goes to an evading point first (a new waypoint, §2.4.3). With sub-devices the
    /// offset is split between the owners of the axis in its chain; row neighbours ahead are pushed.
    Evade {
        /// The axis evaded on (resolve on it no more for this obstacle, §2.4.5).
        axis: Axis,
        /// Which way.
        direction: Direction,
        /// The moving body's absolute origin at the evading point.
        waypoint: [f64; 3],
        /// Own-axis moves of the owners and of pushed neighbours.
        moves: Vec<AxisMove>,
        /// Time to get there (s): the slowest of the moves, which run together.
        cost: f64,
    },
    /// The moving body waits until the blocker has passed (Change Speed, §2.4; a wait node). The
    /// duration is the overlap interval detection reported (separation − contact): a first guess
    /// that the path finder verifies — if the delayed move still meets the blocker, detection reports
    /// the next moment and resolution offers the next wait.
    Wait {
        /// How long (s).
        duration: f64,
    },
    /// The moving body waits until the blocking body's committed motion has ended
    /// ([`crate::CollisionCase::obstacle_rests_from`]): from then on the blocker stays where it is,
    /// so one wait replaces a creep of small waits behind it. Measured on the planner clock, so a
    /// planner can wait from wherever its search stands, not only from the contact.
    WaitUntilRest {
        /// When the blocker's committed motion ends (s, planner clock).
        until: f64,
        /// Time from the contact until then (s, ≥ 0).
        cost: f64,
    },
    /// The moving body waits until the bodies carrying it have ended their committed motion
    /// ([`crate::CollisionCase::carriers_rest_from`]): a channel that would be lowered into a rack
    /// while its arm still carries it past waits for the arm, then moves alone (issue 14: waits on
    /// a parent's motion, for parked and moving obstacles alike).
    WaitForCarrier {
        /// When the carriers' committed motion ends (s, planner clock).
        until: f64,
        /// Time from the contact until then (s, ≥ 0).
        cost: f64,
    },
    /// Passive evading (§2.4.4): an idle blocker is moved out of the way first, as a prefixed waypoint
    /// of its own (and pushes its row neighbours ahead of it).
    MoveBlocker {
        /// The blocking body.
        blocker: BodyId,
        /// The axis it moves along.
        axis: Axis,
        /// Which way.
        direction: Direction,
        /// Own-axis moves of the blocker's owners and pushed neighbours.
        moves: Vec<AxisMove>,
        /// Time of the prefix (s): the slowest of its moves.
        cost: f64,
    },
    /// Active evading (§2.4.4 Collaborate): the moving body and a moving blocker both correct, the
    /// offset divided by their capabilities (Division of Cost). When the requester outranks the
    /// blocker only the blocker's moves are present (a higher priority is never delayed).
    Collaborate {
        /// The blocking body.
        blocker: BodyId,
        /// The axis of the correction.
        axis: Axis,
        /// Which way the moving body goes (the blocker goes the other way).
        direction: Direction,
        /// The moving body's absolute origin after its share.
        waypoint: [f64; 3],
        /// Own-axis moves of both sides and pushed neighbours.
        moves: Vec<AxisMove>,
        /// Time of the correction (s).
        cost: f64,
    },
}

impl Candidate {
    /// Its time cost (s).
    pub fn cost(&self) -> f64 {
        match self {
            Candidate::Evade { cost, .. }
            | Candidate::MoveBlocker { cost, .. }
            | Candidate::Collaborate { cost, .. }
            | Candidate::WaitUntilRest { cost, .. }
            | Candidate::WaitForCarrier { cost, .. } => *cost,
            Candidate::Wait { duration } => *duration,
        }
    }

    /// Its time cost in whole nanoseconds, rounded up (the path finder's integer costs).
    pub fn cost_nanos(&self) -> u64 {
        let ns = (self.cost() * 1e9).ceil();
        if ns.is_finite() && ns > 0.0 {
            ns.min(u64::MAX as f64) as u64
        } else {
            0
        }
    }

    /// The own-axis moves it needs (empty for a wait).
    pub fn moves(&self) -> &[AxisMove] {
        match self {
            Candidate::Evade { moves, .. }
            | Candidate::MoveBlocker { moves, .. }
            | Candidate::Collaborate { moves, .. } => moves,
            Candidate::Wait { .. }
            | Candidate::WaitUntilRest { .. }
            | Candidate::WaitForCarrier { .. } => &[],
        }
    }

    /// The axis the moving body evades on, to record for §2.4.5 (`None` when it does not evade).
    pub fn evaded_axis(&self) -> Option<Axis> {
        match self {
            Candidate::Evade { axis, .. } | Candidate::Collaborate { axis, .. } => Some(*axis),
            _ => None,
        }
    }

    /// Axis and direction of an evasion, blocker move or collaboration.
    pub fn axis_direction(&self) -> Option<(Axis, Direction)> {
        match self {
            Candidate::Evade {
                axis, direction, ..
            }
            | Candidate::MoveBlocker {
                axis, direction, ..
            }
            | Candidate::Collaborate {
                axis, direction, ..
            } => Some((*axis, *direction)),
            Candidate::Wait { .. }
            | Candidate::WaitUntilRest { .. }
            | Candidate::WaitForCarrier { .. } => None,
        }
    }
}

/// A length for messages: rounded to 1e-6 so that `1074.1 + 74.1` reads 1148.2, not
/// 1148.2000000000001.
fn num(x: f64) -> f64 {
    let r = (x * 1e6).round() / 1e6;
    if r.is_finite() {
        r
    } else {
        x
    }
}

/// Why a way around was not offered.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Refusal {
    /// A body would have to go beyond the end of its range.
    #[error("{name} would have to reach {axis} = {} beyond its range end {}", num(*needed), num(*limit))]
    RangeEnd {
        /// The body.
        body: BodyId,
        /// Its identifier.
        name: String,
        /// The axis.
        axis: Axis,
        /// The value it would need (own-axis value for pushed bodies, absolute origin for evading
        /// points).
        needed: f64,
        /// The range end.
        limit: f64,
    },
    /// A body would have to go so far that it, or a body riding on it, would stick out of the deck
    /// (its range allows more: a wider sub-device at the end of its arm's rail).
    #[error("{name} would have to reach {axis} = {} beyond {}, where `{rider}` would leave the deck", num(*needed), num(*limit))]
    DeckEdge {
        /// The body.
        body: BodyId,
        /// Its identifier.
        name: String,
        /// The axis.
        axis: Axis,
        /// The own-axis value it would need.
        needed: f64,
        /// The last own-axis value at which every body riding on it stays inside the deck.
        limit: f64,
        /// The body (itself or one riding on it) that would leave the deck first.
        rider: String,
    },
    /// A body may not be moved: its move priority is above the requester's (§2.4.4 Priority Schema).
    #[error("{name} has move priority {} above the requester's {}; it may not be moved", priority.0, requester.0)]
    Priority {
        /// The body.
        body: BodyId,
        /// Its identifier.
        name: String,
        /// Its priority.
        priority: Priority,
        /// The requester's priority.
        requester: Priority,
    },
    /// The requester outranks a moving blocker, so it must not be delayed by waiting for it.
    #[error("the requester's priority {} is above {name}'s {}; it does not wait for it", requester.0, priority.0)]
    Outranks {
        /// The blocker.
        body: BodyId,
        /// Its identifier.
        name: String,
        /// The blocker's priority.
        priority: Priority,
        /// The requester's priority.
        requester: Priority,
    },
    /// Evading this way would pass a body on the same row (rail or beam), which cannot be passed.
    #[error("{name} cannot pass {neighbour_name} on {axis}: they share a row; move {neighbour_name} instead")]
    RowOrder {
        /// The body that would pass.
        body: BodyId,
        /// Its identifier.
        name: String,
        /// The row neighbour in the way.
        neighbour: BodyId,
        /// Its identifier.
        neighbour_name: String,
        /// The row's axis.
        axis: Axis,
    },
    /// A row neighbour that would have to be pushed is itself moving.
    #[error("{name} would have to be pushed along {axis} but is moving; wait for it")]
    Moving {
        /// The body.
        body: BodyId,
        /// Its identifier.
        name: String,
        /// The axis.
        axis: Axis,
    },
    /// Moving a blocker this way would push the requester itself.
    #[error("moving {name} along {axis} this way would push the moving body {requester_name}")]
    PushesRequester {
        /// The blocker.
        body: BodyId,
        /// Its identifier.
        name: String,
        /// The requester's identifier.
        requester_name: String,
        /// The axis.
        axis: Axis,
    },
    /// The bodies that could share an offset cannot move that far before their ranges end.
    #[error("{axis} needs {} of travel {direction}ward but the bodies taking part can move only {} before their range ends", num(*distance), num(*capacity))]
    OutOfRange {
        /// The axis.
        axis: Axis,
        /// Which way.
        direction: Direction,
        /// Distance needed.
        distance: f64,
        /// Distance available.
        capacity: f64,
    },
    /// The obstacle never moves away, so waiting does not help.
    #[error("{what} does not move away; waiting does not help")]
    NeverSeparates {
        /// The obstacle, in words.
        what: String,
    },
    /// The axis was evaded on already for this obstacle (§2.4.5).
    #[error("{axis} was evaded on already for this obstacle")]
    AlreadyEvaded {
        /// The axis.
        axis: Axis,
    },
}
