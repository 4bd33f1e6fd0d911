//! Strategies taken from the `pathfinding` crate, wrapped so they honour our [`Budget`] and never
//! overflow.
//!
//! `pathfinding`'s functions take successor closures, which fits a lazily built map directly.
//! They cannot be interrupted, so the wrapper stops the search from the inside once the budget is
//! spent: it returns no more successors and no state counts as the goal, so the library drains
//! what it already holds and returns; the wrapper then reports the budget error. Costs are passed
//! as [`Sat`], nanoseconds with saturating addition, so an adversarial map cannot overflow them.

use std::cell::{Cell, RefCell};
use std::ops::Add;

use pathfinding::num_traits::{Bounded, Zero};

use crate::space::{Budget, Found, Nanos, SearchError, SearchSpace};
use crate::table::Meter;

/// Nanoseconds with saturating addition: the cost type handed to `pathfinding`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub(crate) struct Sat(pub(crate) Nanos);

impl Add for Sat {
    type Output = Sat;
    #[inline]
    fn add(self, rhs: Sat) -> Sat {
        Sat(self.0.saturating_add(rhs.0))
    }
}

impl Zero for Sat {
    fn zero() -> Sat {
        Sat(0)
    }
    fn is_zero(&self) -> bool {
        self.0 == 0
    }
}

impl Bounded for Sat {
    fn min_value() -> Sat {
        Sat(0)
    }
    fn max_value() -> Sat {
        Sat(Nanos::MAX)
    }
}

/// A search space seen through the budget: expansions are counted, and once the budget is spent
/// the space looks empty.
pub(crate) struct Guarded<'a, S> {
    space: &'a S,
    meter: RefCell<Meter>,
    stopped: Cell<Option<SearchError>>,
}

impl<'a, S: SearchSpace> Guarded<'a, S> {
    pub(crate) fn new(space: &'a S, budget: &Budget) -> Self {
        Self {
            space,
            meter: RefCell::new(Meter::new(budget)),
            stopped: Cell::new(None),
        }
    }

    fn is_stopped(&self) -> bool {
        let e = self.stopped.take();
        let stopped = e.is_some();
        self.stopped.set(e);
        stopped
    }

    pub(crate) fn successors(&self, node: &S::Node) -> Vec<(S::Node, Sat)> {
        if self.is_stopped() {
            return Vec::new();
        }
        let step = self.meter.borrow_mut().expand();
        if let Err(e) = step {
            self.stopped.set(Some(e));
            return Vec::new();
        }
        let mut out = Vec::new();
        self.space.successors(node, &mut out);
        out.into_iter().map(|(n, c)| (n, Sat(c))).collect()
    }

    pub(crate) fn heuristic(&self, node: &S::Node) -> Sat {
        Sat(self.space.heuristic(node))
    }

    pub(crate) fn is_goal(&self, node: &S::Node) -> bool {
        !self.is_stopped() && self.space.is_goal(node)
    }

    pub(crate) fn finish(
        self,
        found: Option<(Vec<S::Node>, Sat)>,
    ) -> Result<Found<S::Node>, SearchError> {
        let expanded = self.meter.borrow().expanded;
        if let Some(e) = self.stopped.take() {
            return Err(e);
        }
        match found {
            Some((path, cost)) => Ok(Found {
                path,
                cost: cost.0,
                expanded,
            }),
            None => Err(SearchError::NoPath { expanded }),
        }
    }
}

/// A* (§4.2) by `pathfinding::astar`.
pub(crate) fn astar<S: SearchSpace>(
    space: &S,
    start: S::Node,
    budget: &Budget,
) -> Result<Found<S::Node>, SearchError> {
    let g = Guarded::new(space, budget);
    let found = pathfinding::directed::astar::astar(
        &start,
        |n| g.successors(n),
        |n| g.heuristic(n),
        |n| g.is_goal(n),
    );
    g.finish(found)
}

/// Fringe Search (§4.4) by `pathfinding::fringe`.
pub(crate) fn fringe<S: SearchSpace>(
    space: &S,
    start: S::Node,
    budget: &Budget,
) -> Result<Found<S::Node>, SearchError> {
    let g = Guarded::new(space, budget);
    let found = pathfinding::directed::fringe::fringe(
        &start,
        |n| g.successors(n),
        |n| g.heuristic(n),
        |n| g.is_goal(n),
    );
    g.finish(found)
}
