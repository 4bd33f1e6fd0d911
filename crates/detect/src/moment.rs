//! What detection reports: a [`CollisionMoment`] per contact (thesis §3.1.5 `CollisionMoment`), with
//! everything a resolver needs (§3.1.6): when contact starts and ends, with what, on which axes, and
//! where and how fast both parties are at that instant.

use gantry_geometry::{Aabb, Axis, BodyId, ObjectId};
use serde::{Deserialize, Serialize};

/// The thing a moving body runs into.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Obstacle {
    /// A passive object of the scene.
    Object(ObjectId),
    /// Another body (its committed motion, or its proposed one when it moves with the same request).
    Body(BodyId),
}

/// A set of axes (small bit set; iterate with [`AxisSet::iter`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct AxisSet {
    bits: u8,
}

impl AxisSet {
    /// No axis.
    pub const EMPTY: AxisSet = AxisSet { bits: 0 };

    /// The set with `axis` added.
    pub fn with(self, axis: Axis) -> AxisSet {
        AxisSet {
            bits: self.bits | 1 << axis.index(),
        }
    }

    /// Whether `axis` is in the set.
    pub fn contains(self, axis: Axis) -> bool {
        self.bits & (1 << axis.index()) != 0
    }

    /// Number of axes in the set.
    pub fn len(self) -> usize {
        self.bits.count_ones() as usize
    }

    /// True when no axis is in the set.
    pub fn is_empty(self) -> bool {
        self.bits == 0
    }

    /// The axes in x, y, z order.
    pub fn iter(self) -> impl Iterator<Item = Axis> {
        Axis::ALL.into_iter().filter(move |a| self.contains(*a))
    }
}

impl FromIterator<Axis> for AxisSet {
    fn from_iter<I: IntoIterator<Item = Axis>>(iter: I) -> AxisSet {
        iter.into_iter().fold(AxisSet::EMPTY, AxisSet::with)
    }
}

/// Where a body (or object) is and how it moves at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Absolute origin (for a passive object: its box's minimum corner).
    pub origin: [f64; 3],
    /// Velocity of the origin (length/s; zero for passive objects).
    pub velocity: [f64; 3],
    /// Acceleration of the origin (length/s²; zero for passive objects).
    pub acceleration: [f64; 3],
    /// Collision box at that instant: shape, dimension change and clearance included.
    pub volume: Aabb,
}

/// One predicted contact between a moving body and an obstacle.
///
/// The boxes touch at [`contact`](Self::contact) and overlap (strictly) from then until
/// [`separation`](Self::separation). Moments come chronologically sorted by `contact`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CollisionMoment {
    /// Time of first contact (s). Equals the window start when they already overlap there.
    pub contact: f64,
    /// Time of separation (s), possibly after the window; `+∞` when they never separate.
    pub separation: f64,
    /// The moving body that collides: the addressed body, one of its ancestors, or a body riding on
    /// one of them (§2.4.3: parents are checked separately from the merged function). When the part
    /// that touches is an object the body carries ([`carried`](Self::carried)), this is the carrier.
    pub body: BodyId,
    /// What it collides with.
    pub obstacle: Obstacle,
    /// Axes on which the overlap begins at `contact` (the axes whose separation closes last, §3.1.6
    /// "the axis on which the collision has been detected"). Empty when overlapping at the window
    /// start.
    pub axes: AxisSet,
    /// True when the boxes already overlap at the start of the window.
    pub overlapping_at_start: bool,
    /// The moving body at `contact` — or, when [`carried`](Self::carried) is set, the carried
    /// object (its box as `volume`, its minimum corner as `origin`), so that a resolver evades the
    /// volume that really touches.
    pub body_state: Snapshot,
    /// The obstacle at `contact`.
    pub obstacle_state: Snapshot,
    /// The passive object carried by `body` that touches the obstacle (`None` when the body itself
    /// does); see [`SweepPrune::attach_object`](crate::SweepPrune::attach_object).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub carried: Option<ObjectId>,
}

/// The time span a query looks at: `[start, end]` in seconds; `end` may be `+∞` (motions are
/// constant after their last segment). A zero-length window asks about one instant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// First instant considered (finite).
    pub start: f64,
    /// Last instant considered (`≥ start`, may be `+∞`).
    pub end: f64,
}

impl Window {
    /// The window `[start, end]`.
    pub fn new(start: f64, end: f64) -> Window {
        Window { start, end }
    }

    /// From `start` on, forever.
    pub fn from(start: f64) -> Window {
        Window {
            start,
            end: f64::INFINITY,
        }
    }

    pub(crate) fn is_valid(&self) -> bool {
        self.start.is_finite() && !self.end.is_nan() && self.end >= self.start
    }
}
