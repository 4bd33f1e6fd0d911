//! Whether a position of the addressed body fits: every driver inside its own range, every moving
//! body inside the deck — for one position or, against one deck state, for the many candidate
//! corners a detour round offers.

use super::*;
use gantry_detect::screen::swept_box;

/// Why a position of the addressed body does not fit (see [`MovePlanner::fits`]).
pub(super) enum Misfit {
    /// A driver would leave its own range.
    Range { body: BodyId, axis: Axis, own: f64 },
    /// A moving body would leave the deck.
    Deck { body: BodyId },
}

/// [`MovePlanner::fit_check`]: the moving bodies at one deck state, ready to be moved to many
/// positions of the addressed body.
pub(super) struct FitCheck<'p, 'a> {
    planner: &'p MovePlanner<'a>,
    state: &'p State,
    /// Per set of driven axes ridden: the union of those moving bodies' boxes. The deck is a box,
    /// so a union stays inside it exactly when every member does.
    groups: Vec<([bool; 3], gantry_geometry::Aabb)>,
}

impl FitCheck<'_, '_> {
    /// Why the addressed body at absolute `pos` does not fit, or `None` when it does.
    pub(super) fn misfit(&self, pos: [f64; 3]) -> Option<Misfit> {
        let p = self.planner;
        for axis in Axis::ALL {
            let a = axis.index();
            if let Some(d) = p.drivers[a] {
                let own = pos[a] - d.offset;
                let r = p.scene.body(d.body).axes[a].map_or([own, own], |l| l.range);
                if own < r[0] - 1e-9 || own > r[1] + 1e-9 {
                    return Some(Misfit::Range {
                        body: d.body,
                        axis,
                        own,
                    });
                }
            }
        }
        let shift = p.driver_shift(self.state, pos);
        let moved =
            |b: gantry_geometry::Aabb, rides: &[bool; 3]| swept_box(b, *rides, shift, shift);
        if self
            .groups
            .iter()
            .all(|(rides, union)| p.scene.deck.contains(&moved(*union, rides)))
        {
            return None;
        }
        // Some body leaves the deck: name the first in scene order.
        p.moving
            .iter()
            .map(|&b| (b, &p.rides[b.index()]))
            .find_map(|(b, rides)| {
                let placed = p
                    .scene
                    .body(b)
                    .shape
                    .translated(p.scene.absolute_origin(b, self.state));
                (!p.scene.deck.contains(&moved(placed, rides))).then_some(Misfit::Deck { body: b })
            })
    }
}

impl<'a> MovePlanner<'a> {
    /// Whether the addressed body at absolute `pos` (drivers moved accordingly, everything else as
    /// in `state`) keeps every driver inside its own range and every moving body inside the deck.
    pub fn fits(&self, state: &State, pos: [f64; 3]) -> Result<(), Blockage> {
        match self.misfit(state, pos) {
            None => Ok(()),
            Some(Misfit::Range { body, axis, own }) => {
                let r = self.scene.body(body).axes[axis.index()].map_or([own, own], |l| l.range);
                Err(Blockage::OutOfRange {
                    body: self.scene.body(body).id.clone(),
                    axis,
                    own,
                    range: r,
                })
            }
            Some(Misfit::Deck { body }) => Err(Blockage::LeavesDeck {
                body: self.scene.body(body).id.clone(),
            }),
        }
    }

    /// What [`fits`](Self::fits) objects to, without building its message.
    pub(super) fn misfit(&self, state: &State, pos: [f64; 3]) -> Option<Misfit> {
        self.fit_check(state).misfit(pos)
    }

    /// [`fits`](Self::fits) for many positions against one `state` (detours test many candidate
    /// corners): the moving bodies' boxes at `state`, merged per set of driven axes they ride.
    /// How far each driver's own value moves from `state` when the addressed body goes to absolute
    /// `pos` (0 on axes without a driver): every body riding that driver moves as far on its axis
    /// (absolute origins are sums along the chain).
    pub(super) fn driver_shift(&self, state: &State, pos: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| {
            self.drivers[k].map_or(0.0, |d| {
                pos[k] - d.offset - state.axis_values[d.body.index()][k]
            })
        })
    }

    pub(super) fn fit_check<'p>(&'p self, state: &'p State) -> FitCheck<'p, 'a> {
        let mut groups: Vec<([bool; 3], gantry_geometry::Aabb)> = Vec::new();
        for (b, rides) in self.moving.iter().map(|&b| (b, &self.rides[b.index()])) {
            let placed = self
                .scene
                .body(b)
                .shape
                .translated(self.scene.absolute_origin(b, state));
            match groups.iter_mut().find(|(r, _)| r == rides) {
                Some((_, union)) => *union = union.union(&placed),
                None => groups.push((*rides, placed)),
            }
        }
        FitCheck {
            planner: self,
            state,
            groups,
        }
    }
}
