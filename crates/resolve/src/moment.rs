//! What the resolver is asked about: a [`CollisionCase`] — the collision moment detection reported
//! (thesis §3.1.5 `CollisionMoment`) with the deck's state at its contact — the move being planned (its priority, goal and the axes already evaded, §3.1.6's
//! third parameter) and the deck around it (who is idle, who is moving, with which priority).
//!
//! Detection's moment ([`gantry_detect::CollisionMoment`]) describes the two parties only; resolution
//! also needs where every other body is at that instant (owners along the chain, row neighbours,
//! surrounding obstacles). [`CollisionCase::from_detected`] pairs detect's moment with that state;
//! [`Obstacle`] and [`AxisSet`] are detect's own types.

use gantry_geometry::{Aabb, BodyId, Scene, State};

pub use gantry_detect::{AxisSet, Obstacle};

use crate::Rows;

/// A move priority (thesis §2.4.4 Priority Schema, footnote 6: "the bigger the number, the higher the
/// priority"). A blocker may be moved only when its priority is equal to or below the requester's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Priority(pub i32);

/// Whether a body is currently performing a move.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Activity {
    /// Parked: it can be moved away as a prefixed waypoint of its own (passive evading, §2.4.4).
    #[default]
    Idle,
    /// Performing a move: the requester may wait for it or both may correct (active evading, §2.4.4).
    Moving,
}

/// What the resolver needs to know about every body besides its position.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct BodyStatus {
    /// Idle or moving.
    pub activity: Activity,
    /// Priority of its current move; for an idle body, the priority a request needs to move it.
    pub priority: Priority,
}

impl BodyStatus {
    /// An idle body with the default priority 0.
    pub fn idle() -> BodyStatus {
        BodyStatus::default()
    }

    /// A moving body with the given priority.
    pub fn moving(priority: Priority) -> BodyStatus {
        BodyStatus {
            activity: Activity::Moving,
            priority,
        }
    }
}

/// A collision as resolution sees it: detection's collision moment (the moving body, what it hits,
/// when) with the positional state of the deck at that instant (thesis §2.4.2: "fetches all relevant `state_a` at `tΔ`").
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionCase {
    /// The body whose move collides.
    pub body: BodyId,
    /// What it hits.
    pub obstacle: Obstacle,
    /// Time of first contact (s, planner clock).
    pub contact: f64,
    /// When the two stop overlapping along their planned motions (s); `None` when they never do (a
    /// parked obstacle). Waiting this long lets a moving blocker pass.
    pub separation: Option<f64>,
    /// When the obstacle body's committed motion ends (s, planner clock), where the caller knows it:
    /// after it the body stays where it is. A blocker moving after the contact is offered a
    /// [`crate::Candidate::Wait`] by the separation and a [`crate::Candidate::WaitUntilRest`]; one at
    /// rest from before the contact cannot be waited out. `None`: not known (waits by the
    /// separation alone). Objects never move by themselves: they get no waits whatever this says.
    pub obstacle_rests_from: Option<f64>,
    /// When the committed motion of the bodies carrying the moving one ends (s, planner clock),
    /// where the caller knows it: a channel lowered while its arm still travels meets what the arm
    /// carries it past. A [`crate::Candidate::WaitForCarrier`] until then is offered for any
    /// obstacle, parked or moving, when the carriers still move after the contact. `None`: not
    /// known, or nothing carries it.
    pub carriers_rest_from: Option<f64>,
    /// Own-axis values of every body at `contact`.
    pub state: State,
    /// The moving body's and the obstacle's collision volumes at `contact` as detection saw them
    /// (dynamic dimensions included, §3.2.4); `None` computes them from the scene and `state`.
    pub volumes: Option<(Aabb, Aabb)>,
}

impl CollisionCase {
    /// Resolution's view of a moment detection reported, with the deck's state at its contact time
    /// (e.g. every committed own motion evaluated at `m.contact`). Detection's volumes are kept; a
    /// separation at `+∞` (never) becomes `None`; when the obstacle's motion ends is not known
    /// ([`CollisionCase::with_obstacle_rest`] says it).
    pub fn from_detected(m: &gantry_detect::CollisionMoment, state: State) -> CollisionCase {
        CollisionCase {
            body: m.body,
            obstacle: m.obstacle,
            contact: m.contact,
            separation: m.separation.is_finite().then_some(m.separation),
            obstacle_rests_from: None,
            carriers_rest_from: None,
            state,
            volumes: Some((m.body_state.volume, m.obstacle_state.volume)),
        }
    }

    /// The case with the time the committed motion of the bodies carrying the moving one ends
    /// ([`CollisionCase::carriers_rest_from`]).
    pub fn with_carrier_rest(self, rests_from: f64) -> CollisionCase {
        CollisionCase {
            carriers_rest_from: Some(rests_from),
            ..self
        }
    }

    /// The case with the time the obstacle body's committed motion ends
    /// ([`CollisionCase::obstacle_rests_from`]).
    pub fn with_obstacle_rest(self, rests_from: f64) -> CollisionCase {
        CollisionCase {
            obstacle_rests_from: Some(rests_from),
            ..self
        }
    }
}

/// The move being planned, as far as resolution cares.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Request {
    /// The move's priority.
    pub priority: Priority,
    /// Absolute origin the moving body is heading for. A blocker moved aside must clear the box the
    /// body sweeps from its contact position to here; `None` clears only the contact position.
    pub goal: Option<[f64; 3]>,
    /// Axes already evaded on for this obstacle: not resolved on again (§2.4.5 Evading Axis
    /// Alternation, §3.1.6's third parameter).
    pub evaded: AxisSet,
}

/// The deck around a collision: the scene, its rows of bodies that keep their order, and every
/// body's status (index = [`BodyId`]).
#[derive(Clone, Copy, Debug)]
pub struct Deck<'a> {
    /// Bodies, objects, ranges, kinematics.
    pub scene: &'a Scene,
    /// Which bodies cannot pass each other on which axis.
    pub rows: &'a Rows,
    /// Status per body (index = [`BodyId`]).
    pub status: &'a [BodyStatus],
}

impl<'a> Deck<'a> {
    /// The deck with the given scene, rows and statuses.
    pub fn new(scene: &'a Scene, rows: &'a Rows, status: &'a [BodyStatus]) -> Deck<'a> {
        Deck {
            scene,
            rows,
            status,
        }
    }

    /// Status of a body (idle with priority 0 when the list is too short; [`crate::Resolver`]s check
    /// the length first).
    pub fn status(&self, body: BodyId) -> BodyStatus {
        self.status.get(body.index()).copied().unwrap_or_default()
    }

    /// The body's identifier, for messages.
    pub fn name(&self, body: BodyId) -> String {
        self.scene
            .bodies
            .get(body.index())
            .map(|b| b.id.clone())
            .unwrap_or_else(|| format!("body #{}", body.0))
    }
}
