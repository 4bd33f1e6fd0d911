//! How the planner says why a move cannot be made: the detector's collision moments (ids) turned
//! into [`Collision`]s (names), and the search's "unreachable" summary as a [`Blockage`]. Names are
//! looked up only when a reason is given: the search meets many blockers and reports at most one.

use super::*;
use crate::error::{Blockage, Collision, Touched};

/// What blocks a move, for the map's "unreachable" reason, kept with ids until it is reported.
#[derive(Clone, Debug)]
pub(crate) struct Blocker<'s> {
    pub scene: &'s Scene,
    pub reason: BlockReason,
}

/// See [`Blocker`]. Almost every blocker is a collision, so boxing the moment would only add an
/// allocation per blocked move.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub(crate) enum BlockReason {
    /// The collision.
    Collision(CollisionMoment),
    /// No straight move could even be formed (e.g. a profile error).
    NoMove(InternalError),
}

impl Blocker<'_> {
    pub(super) fn moment(&self) -> Option<&CollisionMoment> {
        match &self.reason {
            BlockReason::Collision(m) => Some(m),
            BlockReason::NoMove(_) => None,
        }
    }

    /// The blocker as the engine reports it.
    pub(super) fn named(&self) -> crate::error::Blocker {
        match &self.reason {
            BlockReason::Collision(m) => {
                crate::error::Blocker::Collision(Box::new(collision(self.scene, m)))
            }
            BlockReason::NoMove(e) => crate::error::Blocker::NoStraightMove(Box::new(e.clone())),
        }
    }
}

impl fmt::Display for Blocker<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.named().fmt(f)
    }
}

/// A collision moment by name: who would hit what, when, on which axes.
pub(crate) fn collision(scene: &Scene, m: &CollisionMoment) -> Collision {
    Collision {
        body: scene.body(m.body).id.clone(),
        holding: m
            .carried
            .and_then(|o| scene.objects.get(o.index()))
            .map(|o| o.id.clone()),
        obstacle: touched(scene, m.obstacle),
        contact: m.contact,
        axes: m.axes.iter().collect(),
    }
}

/// An obstacle by name.
pub(crate) fn touched(scene: &Scene, obstacle: Obstacle) -> Touched {
    match obstacle {
        Obstacle::Object(o) => Touched::Object(
            scene
                .objects
                .get(o.index())
                .map_or("?".into(), |x| x.id.clone()),
        ),
        Obstacle::Body(b) => Touched::Body(
            scene
                .bodies
                .get(b.index())
                .map_or("?".into(), |x| x.id.clone()),
        ),
    }
}

/// The search's "unreachable" as a blockage: the first obstruction and how hard the search tried.
pub(super) fn no_route(why: &gantry_pathfind::Unreachable<Pos, Blocker<'_>>) -> Blockage {
    let first = why.obstructions.first();
    Blockage::NoRoute {
        blocker: first.map(|o| o.blocker.named()),
        evasions: first.map_or(0, |o| o.evasions),
        blocked_moves: why.blocked_moves,
        expanded: why.expanded,
    }
}
