//! Why a request could not be planned or executed, as data: every reason is a typed value whose
//! text names the bodies and objects involved and says what to change. Callers match on the
//! variants (a lab scheduler holds a request that is [`Unreachable`](EngineError::Unreachable) and
//! retries it later, but fixes one that is [`Refused`](EngineError::Refused)); the texts are for
//! people.

use std::fmt;

use gantry_dsl::RequestError;
use gantry_units::Axis;

/// An engine failure: bad request text, an unreachable target or a refused request (with the
/// reason), a stale plan, a control call that does not apply, or an internal inconsistency
/// reported instead of a panic.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EngineError {
    /// The request text is invalid (caret message).
    #[error("{0}")]
    Request(#[from] RequestError),
    /// The target cannot be reached collision-free; the reason names what blocks and why.
    #[error("`{request}`: {reason}")]
    Unreachable {
        /// The statement's text.
        request: String,
        /// What blocks and why it cannot be evaded (boxed: errors stay small on the `Ok` path).
        reason: Box<Blockage>,
    },
    /// The request cannot be carried out in the deck's present state (a gripper holds something
    /// else, a place is taken, …) or asks for something the engine does not do; the reason says
    /// what to do instead.
    #[error("`{request}`: {reason}")]
    Refused {
        /// The statement's text (`update <object>` for an outside change of an object).
        request: String,
        /// Why, and what to do instead.
        reason: Box<Rejection>,
    },
    /// [`Engine::commit`](crate::Engine::commit) of a plan made before the timeline last changed.
    #[error("`{request}`: the timeline changed after this plan was made; plan it again")]
    StalePlan {
        /// The plan's statements.
        request: String,
    },
    /// The controllers given to a [`LiveEngine`](crate::LiveEngine) do not match the scene.
    #[error("{0}")]
    Controllers(#[from] ControllerMismatch),
    /// Planning a submitted request took longer than its lead every time: the machine is too slow
    /// or too busy for the clock (a sped-up clock leaves less wall time).
    #[error("`{request}`: planning took longer than its lead {attempts} times (the last lead was {last_lead_ms:.0} ms of clock time); the machine is too slow or too busy for this clock")]
    TooSlow {
        /// The request's text.
        request: String,
        /// Attempts made.
        attempts: u32,
        /// The last lead, in milliseconds of clock time.
        last_lead_ms: f64,
    },
    /// The executed report was asked of an engine that does not run on simulated controllers.
    #[error("the executed report is built from simulated controllers' logs; this engine runs on other controllers")]
    NotSimulated,
    /// A pause, resume or abort that does not apply to the statement in the state it is in.
    #[error("{id} `{request}` is {state:?}: {hint}")]
    Control {
        /// The statement.
        id: crate::StatementId,
        /// Its text.
        request: String,
        /// Its state now.
        state: crate::MoveState,
        /// What can be done instead.
        hint: ControlHint,
    },
    /// A computation produced an invalid motion (a defect; please report it with the request).
    #[error("internal error while planning `{request}`: {detail}")]
    Internal {
        /// The statement's text (empty when no statement was being planned).
        request: String,
        /// What went wrong.
        detail: Box<InternalError>,
    },
}

impl EngineError {
    /// A request refused with `reason`.
    pub fn refused(request: impl Into<String>, reason: Rejection) -> EngineError {
        EngineError::Refused {
            request: request.into(),
            reason: Box::new(reason),
        }
    }

    /// A request whose target cannot be reached, because of `reason`.
    pub fn unreachable(request: impl Into<String>, reason: Blockage) -> EngineError {
        EngineError::Unreachable {
            request: request.into(),
            reason: Box::new(reason),
        }
    }

    /// The error as the reason of a statement that failed or is held: without the statement's
    /// text when the error carries it (the statement is named beside the reason), the whole
    /// message otherwise.
    pub fn reason_text(&self) -> String {
        match self {
            EngineError::Unreachable { reason, .. } => reason.to_string(),
            EngineError::Refused { reason, .. } => reason.to_string(),
            other => other.to_string(),
        }
    }
}

/// What touches in a collision and what it touches, by name: a body (or an object it holds) and
/// an object or another body, at the instant of contact.
#[derive(Clone, Debug, PartialEq)]
pub struct Collision {
    /// The body that touches, or that holds the object that touches.
    pub body: String,
    /// The object held by `body` that touches, when it is not the body itself.
    pub holding: Option<String>,
    /// What is touched.
    pub obstacle: Touched,
    /// When they touch (s).
    pub contact: f64,
    /// The axes on which the contact begins (empty when they overlap from the start).
    pub axes: Vec<Axis>,
}

impl Collision {
    /// Who touches, in words: "`tips_1` (held by `roma`)" or "`liha/1`".
    pub fn toucher(&self) -> String {
        match &self.holding {
            Some(o) => format!("`{o}` (held by `{}`)", self.body),
            None => format!("`{}`", self.body),
        }
    }
}

impl fmt::Display for Collision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let axes: Vec<&str> = self.axes.iter().map(|a| a.name()).collect();
        write!(
            f,
            "{} would hit {} at t = {:.3} s (contact on {})",
            self.toucher(),
            self.obstacle,
            self.contact,
            if axes.is_empty() {
                "-".to_string()
            } else {
                axes.join(", ")
            }
        )
    }
}

/// What a collision touches.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Touched {
    /// A static or passive object, by id.
    Object(String),
    /// A body, by id.
    Body(String),
}

impl fmt::Display for Touched {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Touched::Object(o) => write!(f, "object `{o}`"),
            Touched::Body(b) => write!(f, "`{b}`"),
        }
    }
}

/// Why a target cannot be reached collision-free ([`EngineError::Unreachable`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Blockage {
    /// The search found no route: what blocks the way first, and how hard it tried.
    #[error("{}", no_route_text(.blocker.as_ref(), *.evasions, *.blocked_moves, *.expanded))]
    NoRoute {
        /// What blocks the most promising way (none when nothing was tried).
        blocker: Option<Blocker>,
        /// Ways around the blocker that were tried (evading points, waits, blocker moves).
        evasions: usize,
        /// Moves the search found blocked.
        blocked_moves: usize,
        /// Waypoints it expanded.
        expanded: usize,
    },
    /// The search stopped before it found a route (its budget ran out).
    #[error("target unreachable: {0}")]
    SearchStopped(gantry_pathfind::SearchError),
    /// The target itself puts a moving body (or what it holds) inside an object.
    #[error("the target puts {} inside object `{object}` (clearances included); choose a target outside it", who(.body, .holding.as_deref()))]
    TargetInsideObject {
        /// The moving body.
        body: String,
        /// The object it holds that would be inside, when not the body itself.
        holding: Option<String>,
        /// The object.
        object: String,
    },
    /// The target needs a driver outside its range.
    #[error("`{body}` would need own {axis} = {own}, outside its range [{}, {}]", .range[0], .range[1])]
    OutOfRange {
        /// The driver.
        body: String,
        /// The axis.
        axis: Axis,
        /// The own value it would need.
        own: f64,
        /// Its range.
        range: [f64; 2],
    },
    /// The target moves a body out of the deck.
    #[error("`{body}` would leave the deck")]
    LeavesDeck {
        /// The body.
        body: String,
    },
    /// A neighbour on the row cannot be pushed (priorities, range ends).
    #[error(transparent)]
    Push(gantry_resolve::PushError),
    /// Pushing the neighbours aside keeps meeting bodies on their way.
    #[error("pushing the neighbours aside keeps running into bodies on their way")]
    PushesKeepColliding,
    /// Every plan found follows a row neighbour too closely: if both braked at once, they would
    /// meet (brake-safe following, issue 16).
    #[error("`{body}` would follow `{neighbour}` on their row too closely to stop behind it if either had to brake")]
    FollowsTooClosely {
        /// The body that moves.
        body: String,
        /// Its row neighbour.
        neighbour: String,
    },
    /// A neighbour pushed along its row would itself collide.
    #[error("`{body}` would have to be pushed aside but {} would then hit {} at t = {:.3} s", .collision.holding.as_ref().map_or("it".to_owned(), |_| .collision.toucher()), .collision.obstacle, .collision.contact)]
    PushAsideBlocked {
        /// The neighbour.
        body: String,
        /// What it would hit.
        collision: Box<Collision>,
    },
    /// A body to be moved aside would itself collide there.
    #[error("`{body}` would have to move aside to {axis} = {to}, but {} would then hit {} at t = {:.3} s", .collision.holding.as_ref().map_or("it".to_owned(), |_| .collision.toucher()), .collision.obstacle, .collision.contact)]
    MoveAsideBlocked {
        /// The body moved aside.
        body: String,
        /// The axis it moves on.
        axis: Axis,
        /// Where it would have to go (own axis value).
        to: f64,
        /// What it would hit.
        collision: Box<Collision>,
    },
}

fn who(body: &str, holding: Option<&str>) -> String {
    match holding {
        Some(o) => format!("`{o}` (held by `{body}`)"),
        None => format!("`{body}`"),
    }
}

fn no_route_text(
    blocker: Option<&Blocker>,
    evasions: usize,
    blocked_moves: usize,
    expanded: usize,
) -> String {
    match blocker {
        Some(b) if evasions == 0 => format!(
            "target unreachable: {b}, and no evading point, wait or blocker move avoids it"
        ),
        Some(b) => format!(
            "target unreachable: {b}; the {evasions} ways around it lead only to dead ends ({blocked_moves} blocked moves, {expanded} waypoints tried)"
        ),
        None => "target unreachable".into(),
    }
}

/// What blocks a straight move of the route search.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Blocker {
    /// A collision.
    #[error("{0}")]
    Collision(Box<Collision>),
    /// No straight move could even be formed (a profile or detection error).
    #[error("no straight move possible: {0}")]
    NoStraightMove(Box<InternalError>),
}

/// Why a request is refused in the deck's present state, or not done at all
/// ([`EngineError::Refused`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Rejection {
    /// Reaching the target needs several bodies of a chain to move on one axis together.
    #[error("reaching {axis} = {goal} needs several bodies of the chain to move on {axis} together, which the engine does not split yet; address the ancestor directly")]
    SeveralDrivers {
        /// The axis.
        axis: Axis,
        /// The absolute target on it.
        goal: f64,
    },
    /// `take`: the gripper holds something already.
    #[error("`{gripper}` already holds `{object}`; free it first (`free {gripper}`)")]
    AlreadyHolds {
        /// The gripper.
        gripper: String,
        /// What it holds.
        object: String,
    },
    /// A tip statement (`take liha/1 tips200_1:A1`, `free liha/1 diti_waste_1`) that the state of
    /// the deck refuses when it is planned (issue 17).
    #[error("{0}")]
    Tip(TipRefusal),
    /// The object is held by a gripper.
    #[error("`{object}` is held by `{gripper}`")]
    HeldBy {
        /// The object.
        object: String,
        /// Its gripper.
        gripper: String,
    },
    /// `take`: the gripper cannot reach the object.
    #[error("cannot grip `{object}` with `{gripper}`: {reach}")]
    CannotGrip {
        /// The object.
        object: String,
        /// The gripper.
        gripper: String,
        /// Why not.
        reach: Reach,
    },
    /// `free`: the gripper holds nothing.
    #[error("`{gripper}` holds nothing to free")]
    HoldsNothing {
        /// The gripper.
        gripper: String,
    },
    /// `free`: the gripper holds another object than the one named.
    #[error("`{gripper}` holds `{held}`, not `{named}`")]
    HoldsOther {
        /// The gripper.
        gripper: String,
        /// What it holds.
        held: String,
        /// What the request named.
        named: String,
    },
    /// `free`: the object would be left without support.
    #[error("{}, or bring it somewhere with `move {}, <destination>`", .0, .0.object)]
    NoSupport(LeftInTheAir),
    /// `move o, o`.
    #[error("`{object}` cannot be put on itself; name another object as the destination")]
    OntoItself {
        /// The object.
        object: String,
    },
    /// The destination is held by a gripper.
    #[error("the destination `{destination}` is held by `{gripper}`; free it first")]
    DestinationHeld {
        /// The destination.
        destination: String,
        /// Its gripper.
        gripper: String,
    },
    /// The gripper cannot set the object down on the destination.
    #[error("cannot set `{object}` down on `{destination}`: {reach}")]
    CannotPlace {
        /// The object.
        object: String,
        /// The destination.
        destination: String,
        /// Why not.
        reach: Reach,
    },
    /// The scene has no gripper at all.
    #[error("the scene has no gripper (a body with `gripper = true`)")]
    NoGripper,
    /// No gripper can carry the object to the destination.
    #[error("no gripper can bring `{object}` to `{destination}`: {}", join(.why))]
    NoGripperCan {
        /// The object.
        object: String,
        /// The destination.
        destination: String,
        /// Why each gripper cannot.
        why: Vec<GripperUnfit>,
    },
    /// The place on the destination is taken.
    #[error("the place for `{object}` on `{destination}` is taken by `{by}`; move it away first")]
    PlaceTaken {
        /// The object.
        object: String,
        /// The destination.
        destination: String,
        /// What stands there.
        by: String,
    },
    /// An outside change names an object the scene does not have.
    #[error("unknown object `{name}`{}", .suggestion.as_ref().map(|s| format!("; did you mean `{s}`?")).unwrap_or_default())]
    UnknownObject {
        /// The name given.
        name: String,
        /// The closest known name, if one is close.
        suggestion: Option<String>,
    },
    /// An outside change gives a box that is not finite or has min > max.
    #[error("the new box must be finite with min <= max on every axis")]
    InvalidBox,
    /// An outside change of an object a gripper holds.
    #[error("`{object}` is held by `{gripper}`; free it before changing it")]
    ChangeWhileHeld {
        /// The object.
        object: String,
        /// Its gripper.
        gripper: String,
    },
    /// An outside change of an object a gripper has moved in this timeline.
    #[error("`{object}` has been moved by a gripper in this timeline; changing it from outside is not supported (move it with `move {object}, <destination>`)")]
    MovedByGripper {
        /// The object.
        object: String,
    },
}

fn join(why: &[GripperUnfit]) -> String {
    why.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Why a gripper cannot be used to carry an object ([`Rejection::NoGripperCan`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GripperUnfit {
    /// It holds another object.
    #[error("`{gripper}` holds `{object}`")]
    Holds {
        /// The gripper.
        gripper: String,
        /// What it holds.
        object: String,
    },
    /// It cannot reach the object or the destination.
    #[error("{0}")]
    Reach(Reach),
}

/// Why a gripper cannot reach a pose.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Reach {
    /// The object's top is below the lowest grip.
    #[error("`{gripper}` reaches down only to z = {lowest} and cannot grip an object whose top is at z = {top}")]
    TooLow {
        /// The gripper.
        gripper: String,
        /// The lowest z it reaches.
        lowest: f64,
        /// The object's top.
        top: f64,
    },
    /// The pose lies outside the gripper's reach on an axis.
    #[error("`{gripper}` would need {axis} = {value:.3}, outside its reach [{}, {}]", .reach[0], .reach[1])]
    Outside {
        /// The gripper.
        gripper: String,
        /// The axis.
        axis: Axis,
        /// The value the pose needs.
        value: f64,
        /// The reach on that axis.
        reach: [f64; 2],
    },
}

/// An object let go where nothing holds it up ([`Rejection::NoSupport`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("`{object}` would be left in the air: its bottom is at z = {bottom:.3}, {:.3} above {} (top z = {top}); lower it onto {} first", .bottom - .top, support(.below.as_deref()), support(.below.as_deref()))]
pub struct LeftInTheAir {
    /// The object.
    pub object: String,
    /// Its bottom.
    pub bottom: f64,
    /// The highest object below it (`None`: the deck floor).
    pub below: Option<String>,
    /// The top of what is below.
    pub top: f64,
}

fn support(below: Option<&str>) -> String {
    below.map_or("the deck floor".to_owned(), |id| format!("`{id}`"))
}

/// What can be done instead of a pause, resume or abort that does not apply
/// ([`EngineError::Control`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlHint {
    /// No statement has the id.
    #[error("no statement has this id")]
    UnknownId,
    /// Pause of an ended statement.
    #[error("it has ended; nothing to pause")]
    PauseEnded,
    /// Resume of a statement that is not paused.
    #[error("only a paused move can be resumed")]
    NotPaused,
    /// Resume while the bodies still brake.
    #[error("its bodies are still braking until t = {rest:.3} s; resume after that")]
    StillBraking {
        /// When they are at rest.
        rest: f64,
    },
    /// Abort of an ended statement.
    #[error("it has ended; nothing to abort")]
    AbortEnded,
}

/// The controllers given to a [`LiveEngine`](crate::LiveEngine) do not match the scene
/// ([`EngineError::Controllers`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControllerMismatch {
    /// The dispatcher has no device for a body that has own axes.
    #[error("the dispatcher has no device for `{device}`: {source}")]
    NoDevice {
        /// The body's id (the device name expected).
        device: String,
        /// The dispatcher's answer.
        source: gantry_dispatch::DispatchError,
    },
    /// The device's axes differ from the body's own axes.
    #[error("device `{device}` has axes {device_axes:?}; the scene gives it {scene_axes:?}")]
    Axes {
        /// The device.
        device: String,
        /// Its axis names.
        device_axes: Vec<String>,
        /// The body's own axes, by name.
        scene_axes: Vec<String>,
    },
    /// The device does not stand at the body's home.
    #[error("device `{device}` stands at {position:?}; the engine starts from the scene's home ({axis} = {home})")]
    NotHome {
        /// The device.
        device: String,
        /// Where it stands.
        position: Vec<f64>,
        /// The first axis away from home.
        axis: Axis,
        /// The home value on it.
        home: f64,
    },
}

/// A defect: a computation that must not fail did. Reported instead of a panic, with what failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum InternalError {
    /// The collision detector refused a query or an update.
    #[error(transparent)]
    Detect(#[from] gantry_detect::DetectError),
    /// A motion could not be built (segments not contiguous or continuous, …).
    #[error(transparent)]
    Motion(#[from] gantry_geometry::motion::MotionError),
    /// A motion profile could not be planned.
    #[error(transparent)]
    Profile(#[from] gantry_geometry::profile::ProfileError),
    /// The rows of the deck could not be formed.
    #[error(transparent)]
    Rows(#[from] gantry_resolve::RowError),
    /// Appending a leg to a driver's committed motion failed.
    #[error("{source} ({body} {axis})")]
    Append {
        /// The driver.
        body: String,
        /// The axis.
        axis: Axis,
        /// Why.
        source: gantry_geometry::motion::MotionError,
    },
    /// An object the detector does not know.
    #[error("object `{object}` is not known to the detector")]
    UnknownObject {
        /// The object.
        object: String,
    },
    /// A body asked to move on an axis it does not own.
    #[error("`{body}` has no own {axis} axis to be moved on")]
    NoOwnAxis {
        /// The body.
        body: String,
        /// The axis.
        axis: Axis,
    },
    /// The dispatcher could not be started or refused a device or a motion.
    #[error("dispatcher{}: {source}", .device.as_ref().map(|d| format!(" (`{d}`)")).unwrap_or_default())]
    Dispatch {
        /// The device concerned, if one.
        device: Option<String>,
        /// The dispatcher's answer.
        source: gantry_dispatch::DispatchError,
    },
    /// A simulated controller could not be made.
    #[error("simulated controller: {0}")]
    Controller(#[from] gantry_dispatch::ControllerError),
    /// The controllers refused motion planned for them.
    #[error("the controllers of `{device}` refused the motion planned for them: {source}")]
    Refused {
        /// The device.
        device: String,
        /// The dispatcher's answer.
        source: gantry_dispatch::UpdateError,
    },
    /// The dispatcher returned no move for a submitted group.
    #[error("the dispatcher returned no move")]
    NoMove,
    /// A braking stop could not be computed.
    #[error("braking of `{body}`: {source}")]
    Braking {
        /// The body.
        body: String,
        /// Why.
        source: BrakingFailure,
    },
    /// A reaction to a stop did not come to an end.
    #[error("a reaction did not settle")]
    Unsettled,
    /// The controllers refused a motion's exact start a second time at the same instant, after
    /// the engine planned it again from that refusal: planning once more would loop.
    #[error("the controllers of `{body}` refused the exact start at {start} s twice at the same instant")]
    StartRefusedAgain {
        /// The body whose move missed its start.
        body: String,
        /// The start instant (s).
        start: f64,
    },
    /// A controller reported a body off its planned position in a way no drift explains (it
    /// would have had to overshoot, or to move where the plan stood still).
    #[error("the controller of `{body}` reports {axis} at {real} at {time} s, planned {planned}, and no shortfall since it last stood still explains it")]
    Drift {
        /// The body.
        body: String,
        /// The axis.
        axis: Axis,
        /// Where the timeline has it.
        planned: f64,
        /// Where the controller reports it.
        real: f64,
        /// When.
        time: f64,
    },
    /// Replanning after a stop took longer than its lead every time.
    #[error("replanning took longer than its lead {attempts} times (the last lead was {last_lead_ms:.0} ms of clock time)")]
    Late {
        /// Attempts made.
        attempts: u32,
        /// The last lead, in milliseconds of clock time.
        last_lead_ms: f64,
    },
    /// A controller log entry starts before the previous one on its axis ended.
    #[error("executed report: axis {axis} has a segment starting at {start} s before the previous one ended at {previous_end} s")]
    LogOverlap {
        /// The axis number.
        axis: usize,
        /// The entry's start.
        start: f64,
        /// The previous entry's end.
        previous_end: f64,
    },
}

/// Why a braking stop could not be computed ([`InternalError::Braking`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BrakingFailure {
    /// The stop profile.
    #[error(transparent)]
    Stop(#[from] gantry_dispatch::BrakingError),
    /// Appending it to the motion.
    #[error(transparent)]
    Motion(#[from] gantry_geometry::motion::MotionError),
}

/// Inside the planner: a route blocked for a reason the caller is told, or a defect.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Failure {
    Blocked(Box<Blockage>),
    Internal(Box<InternalError>),
}

impl Failure {
    /// As the engine reports it for statement `request`.
    pub(crate) fn for_request(self, request: impl Into<String>) -> EngineError {
        let request = request.into();
        match self {
            Failure::Blocked(reason) => EngineError::Unreachable { request, reason },
            Failure::Internal(detail) => EngineError::Internal { request, detail },
        }
    }
}

impl From<Blockage> for Failure {
    fn from(b: Blockage) -> Failure {
        Failure::Blocked(Box::new(b))
    }
}

macro_rules! internal_from {
    ($($t:ty),*) => {$(
        impl From<$t> for Failure {
            fn from(e: $t) -> Failure {
                Failure::Internal(Box::new(e.into()))
            }
        }
    )*};
}

internal_from!(
    InternalError,
    gantry_detect::DetectError,
    gantry_geometry::motion::MotionError,
    gantry_geometry::profile::ProfileError
);

impl InternalError {
    /// As the engine reports it for statement `request`.
    pub(crate) fn for_request(self, request: impl Into<String>) -> EngineError {
        EngineError::Internal {
            request: request.into(),
            detail: Box::new(self),
        }
    }
}

/// Why a tip cannot be taken or dropped (issue 17).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TipRefusal {
    /// The body has no channel.
    #[error("`{body}` has no pipetting channel to take tips")]
    NotAChannel {
        /// The device.
        body: String,
    },
    /// The channel has a tip on.
    #[error("`{channel}` has a tip on already; drop it first")]
    AlreadyTipped {
        /// The channel.
        channel: String,
    },
    /// The channel has no tip.
    #[error("`{channel}` has no tip to drop")]
    NoTip {
        /// The channel.
        channel: String,
    },
    /// The labware holds no tips or has no openings.
    #[error("`{object}` has no tip spots")]
    NoTips {
        /// The labware.
        object: String,
    },
    /// The spot's tip was taken.
    #[error("spot {spot} of `{object}` is empty: its tip was taken")]
    SpotEmpty {
        /// The rack.
        object: String,
        /// The spot.
        spot: String,
    },
    /// The spot holds a tip.
    #[error("spot {spot} of `{object}` holds a tip")]
    SpotTaken {
        /// The rack.
        object: String,
        /// The spot.
        spot: String,
    },
    /// The labware has no openings to drop a tip into.
    #[error("`{object}` has no openings to drop a tip into")]
    NoOpenings {
        /// The labware.
        object: String,
    },
    /// A multi-channel head's tips do not line up with the labware's openings (another grid, or
    /// a spot other than A1).
    #[error("the tips of `{head}` do not line up with the openings of `{object}`; a head takes and drops a whole rack of its own grid, A1 over A1")]
    HeadNotAligned {
        /// The head.
        head: String,
        /// The labware.
        object: String,
    },
    /// A head's take from a rack that is not full.
    #[error(
        "`{object}` is not full: {empty} of its spots are empty; a head takes a whole rack at once"
    )]
    RackNotFull {
        /// The rack.
        object: String,
        /// How many spots are empty.
        empty: u64,
    },
    /// A head's drop into a rack that is not empty.
    #[error("`{object}` still holds {full} tips; a head drops into a waste or an empty rack")]
    RackNotEmpty {
        /// The rack.
        object: String,
        /// How many spots hold a tip.
        full: u64,
    },
}
