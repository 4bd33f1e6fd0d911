//! The exchangeable traversal strategy (§3.1.4: "in order to keep the traversal implementation
//! exchangeable ... the path selection strategy can be changed easier like this").
//!
//! Four strategies from chapter 4 implement [`Traversal`]; [`SearchStrategy`] names them for
//! configuration files and runtime choice. All four return a cheapest path; they differ in
//! memory and in how much work they repeat, which the bench measures.

use crate::space::{Budget, Found, SearchError, SearchSpace};
use crate::{adapter, dijkstra, ida_star};

/// A way to find the cheapest path through a [`SearchSpace`].
///
/// Implementations must return a path of least total cost whenever one exists within the
/// budget, [`SearchError::NoPath`] when none exists, and a budget error instead of running on.
pub trait Traversal {
    /// Short name for reports and test names, e.g. `"dijkstra"`.
    fn name(&self) -> &'static str;

    /// Searches from `start` until a goal state is settled.
    fn search<S: SearchSpace>(
        &self,
        space: &S,
        start: S::Node,
        budget: &Budget,
    ) -> Result<Found<S::Node>, SearchError>;
}

/// Dijkstra's algorithm (§4.1): settles states in order of travel time; ignores the heuristic.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Dijkstra;

/// A* (§4.2): best first on travel time plus the admissible heuristic (`pathfinding::astar`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AStar;

/// Iterative Deepening A* (§4.3) with a transposition table (ME-IDA*): depth first below a
/// rising threshold on travel time plus heuristic.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct IdaStar;

/// Fringe Search (§4.4): IDA*'s thresholds with the frontier kept between iterations
/// (`pathfinding::fringe`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FringeSearch;

/// Implements [`Traversal`] for a strategy type by naming it and its search function.
macro_rules! strategy {
    ($type:ty, $name:literal, $search:path) => {
        impl Traversal for $type {
            fn name(&self) -> &'static str {
                $name
            }
            fn search<S: SearchSpace>(
                &self,
                space: &S,
                start: S::Node,
                budget: &Budget,
            ) -> Result<Found<S::Node>, SearchError> {
                $search(space, start, budget)
            }
        }
    };
}

strategy!(Dijkstra, "dijkstra", dijkstra::search);
strategy!(AStar, "astar", adapter::astar);
strategy!(IdaStar, "ida_star", ida_star::search);
strategy!(FringeSearch, "fringe", adapter::fringe);

/// The strategies by name, for configuration; [`SearchStrategy::Dijkstra`] is the default, as in the
/// thesis' implementation (§9.1.1).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SearchStrategy {
    /// [`Dijkstra`].
    #[default]
    Dijkstra,
    /// [`AStar`].
    AStar,
    /// [`IdaStar`].
    IdaStar,
    /// [`FringeSearch`].
    Fringe,
}

impl SearchStrategy {
    /// Every strategy, default first.
    pub const ALL: [SearchStrategy; 4] = [
        SearchStrategy::Dijkstra,
        SearchStrategy::AStar,
        SearchStrategy::IdaStar,
        SearchStrategy::Fringe,
    ];
}

impl Traversal for SearchStrategy {
    fn name(&self) -> &'static str {
        match self {
            SearchStrategy::Dijkstra => Dijkstra.name(),
            SearchStrategy::AStar => AStar.name(),
            SearchStrategy::IdaStar => IdaStar.name(),
            SearchStrategy::Fringe => FringeSearch.name(),
        }
    }
    fn search<S: SearchSpace>(
        &self,
        space: &S,
        start: S::Node,
        budget: &Budget,
    ) -> Result<Found<S::Node>, SearchError> {
        match self {
            SearchStrategy::Dijkstra => Dijkstra.search(space, start, budget),
            SearchStrategy::AStar => AStar.search(space, start, budget),
            SearchStrategy::IdaStar => IdaStar.search(space, start, budget),
            SearchStrategy::Fringe => FringeSearch.search(space, start, budget),
        }
    }
}

impl<T: Traversal> Traversal for &T {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn search<S: SearchSpace>(
        &self,
        space: &S,
        start: S::Node,
        budget: &Budget,
    ) -> Result<Found<S::Node>, SearchError> {
        (**self).search(space, start, budget)
    }
}
