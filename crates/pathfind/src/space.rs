//! The search seam: what every traversal strategy needs from a map, and what it hands back.
//!
//! A map is nothing but a successor function (§2.2.1, "the map must be built up lazily"): the
//! strategies never see a graph type, so the same code searches the explicit LMT graphs of §9.1.1
//! and the lazily built waypoint map of the engine. Edge costs are travel times in integer
//! nanoseconds, because the cheapest path must be the fastest route and the strategies need a
//! totally ordered cost.

use std::hash::Hash;
use std::time::Duration;

/// Travel time in integer nanoseconds: the cost of every edge and the arrival time of every state.
pub type Nanos = u64;

/// A map searched by a [`Traversal`](crate::Traversal): states, their successors and the goal test.
///
/// Only [`successors`](SearchSpace::successors) and [`is_goal`](SearchSpace::is_goal) are
/// required. The successor function may build the map as it is asked (the lazy map of §2.2.1)
/// and may depend on the state's arrival time (time-dependent costs).
pub trait SearchSpace {
    /// One state of the map. Its `Eq`/`Hash` identity is the state identity the strategies track
    /// (for the waypoint map: position, arrival time and how it was reached).
    type Node: Clone + Eq + Hash;

    /// Appends the states reachable in one step from `node`, each with the travel time of that
    /// step, to `out` (which the caller clears). Costs must not be negative, hence unsigned.
    fn successors(&self, node: &Self::Node, out: &mut Vec<(Self::Node, Nanos)>);

    /// Whether `node` is the goal. Checked when a state is settled, so the first goal settled is
    /// the cheapest one.
    fn is_goal(&self, node: &Self::Node) -> bool;

    /// A lower bound on the remaining travel time from `node` to the goal, used by A*, IDA* and
    /// Fringe Search. It must never overestimate (admissible), otherwise those strategies may
    /// return a slower route. The default, 0, is always admissible and turns A* into Dijkstra.
    fn heuristic(&self, node: &Self::Node) -> Nanos {
        let _ = node;
        0
    }

    /// `Some(n)` when every state has a distinct index below `n` (explicit graphs): the
    /// strategies then keep their tables in arrays instead of hashing states. `None` (default)
    /// for lazily built maps whose states are not known in advance.
    fn dense_len(&self) -> Option<usize> {
        None
    }

    /// The index of `node` below [`dense_len`](SearchSpace::dense_len); only asked when that is
    /// `Some`. An index out of range is reported as [`SearchError::DenseIndexOutOfRange`].
    fn dense_index(&self, node: &Self::Node) -> usize {
        let _ = node;
        0
    }

    /// The state with dense index `index`, if the map can rebuild it from the index alone (an
    /// explicit graph, whose states are their indices). Saves storing the states met; the default,
    /// `None`, makes the strategies store them.
    fn dense_node(&self, index: usize) -> Option<Self::Node> {
        let _ = index;
        None
    }
}

/// How much work one search may do before it gives up with an error: a search never runs
/// endlessly, whatever the map (Fig. A.5 "until the target node is found, a loop is detected or no
/// other paths are left to try out").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Most states a search may expand (ask for successors); re-expansions by IDA* count too.
    pub max_expansions: usize,
    /// Most wall-clock time a search may take; `None` for no time limit (deterministic runs).
    pub max_time: Option<Duration>,
}

impl Default for Budget {
    /// One million expansions, no time limit.
    fn default() -> Self {
        Self {
            max_expansions: 1_000_000,
            max_time: None,
        }
    }
}

/// A cheapest path found by a search.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found<N> {
    /// The states from the start to the goal, both included; just the start when it is the goal.
    pub path: Vec<N>,
    /// Sum of the travel times along `path`, 0 when the start is the goal.
    pub cost: Nanos,
    /// How many states were expanded (asked for successors), re-expansions included.
    pub expanded: usize,
}

/// Why a search returned no path.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SearchError {
    /// Every state reachable from the start was tried and none is the goal.
    #[error(
        "no path to the goal: all {expanded} reachable states were expanded without reaching it"
    )]
    NoPath {
        /// States expanded before the search ran out of states.
        expanded: usize,
    },
    /// The expansion budget ran out before the goal was settled.
    #[error("search gave up after {limit} state expansions; raise `Budget::max_expansions` or give the map fewer alternatives")]
    ExpansionBudget {
        /// The budget that was exceeded.
        limit: usize,
    },
    /// The time budget ran out before the goal was settled.
    #[error("search gave up after {limit:?} ({expanded} state expansions); raise `Budget::max_time` or give the map fewer alternatives")]
    TimeBudget {
        /// The budget that was exceeded.
        limit: Duration,
        /// States expanded until then.
        expanded: usize,
    },
    /// The search met more distinct states than its 32-bit tables can index.
    #[error("search met more than {limit} distinct states, the most it can index; lower `Budget::max_expansions` or give the map fewer alternatives")]
    StateLimit {
        /// The most states a search can index.
        limit: usize,
    },
    /// A map promised dense indices ([`SearchSpace::dense_len`]) but returned one out of range.
    #[error("state index {index} is out of range for a map of {len} states; `dense_index` must stay below `dense_len`")]
    DenseIndexOutOfRange {
        /// The index returned by `dense_index`.
        index: usize,
        /// The length returned by `dense_len`.
        len: usize,
    },
    /// The map has no nodes at all, so there is no start to search from (LMT-T01).
    #[error("the map has no nodes; add at least the start node before searching")]
    EmptyMap,
    /// The start is not a node of the map.
    #[error("start node {start} is not in the map of {nodes} nodes; use an index below {nodes}")]
    UnknownStart {
        /// The requested start node.
        start: usize,
        /// How many nodes the map has.
        nodes: usize,
    },
}
