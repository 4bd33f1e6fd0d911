//! An explicit, fixed graph: the node lists of the LMT tests (§9.1.1) and of the bench.
//!
//! The engine's map is lazy ([`LazyMap`](crate::LazyMap)); this type exists so the strategies can
//! be tested and measured on graphs given in full, as the thesis' test plan does. It is stored
//! in compressed sparse rows (one offset per node into flat target/cost arrays), which is compact
//! and walks a node's edges in one cache line.

use crate::space::{Budget, Found, Nanos, SearchError, SearchSpace};
use crate::traversal::Traversal;

/// Index of a node in a [`Graph`].
pub type NodeId = u32;

/// Why a [`Graph`] could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum GraphError {
    /// An edge names a node the graph does not have.
    #[error("edge {from} -> {to} names a node outside the graph of {nodes} nodes; use indices below {nodes}")]
    EdgeOutOfRange {
        /// Source of the edge.
        from: NodeId,
        /// Target of the edge.
        to: NodeId,
        /// Number of nodes of the graph.
        nodes: usize,
    },
    /// More nodes or edges than 32-bit indices can address.
    #[error("graph of {nodes} nodes and {edges} edges is too large; at most {max} of each are supported")]
    TooLarge {
        /// Requested nodes.
        nodes: usize,
        /// Requested edges.
        edges: usize,
        /// The limit.
        max: usize,
    },
}

/// A directed graph with travel-time edge costs, in compressed sparse rows.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Graph {
    /// `offsets[n]..offsets[n + 1]` are the edges leaving node `n`.
    offsets: Vec<u32>,
    targets: Vec<NodeId>,
    costs: Vec<Nanos>,
    /// Cheapest edge leaving each node (0 for a node without edges): an admissible heuristic.
    cheapest_out: Vec<Nanos>,
}

impl Graph {
    /// Builds a graph of `nodes` nodes (ids `0..nodes`) from directed edges `(from, to, cost)`.
    /// Edges keep their given order per source node.
    pub fn from_edges(nodes: usize, edges: &[(NodeId, NodeId, Nanos)]) -> Result<Self, GraphError> {
        let max = u32::MAX as usize - 1;
        if nodes > max || edges.len() > max {
            return Err(GraphError::TooLarge {
                nodes,
                edges: edges.len(),
                max,
            });
        }
        let mut offsets = vec![0u32; nodes + 1];
        for &(from, to, _) in edges {
            if from as usize >= nodes || to as usize >= nodes {
                return Err(GraphError::EdgeOutOfRange { from, to, nodes });
            }
            offsets[from as usize + 1] += 1;
        }
        for i in 0..nodes {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut targets = vec![0; edges.len()];
        let mut costs = vec![0; edges.len()];
        let mut cheapest_out = vec![Nanos::MAX; nodes];
        for &(from, to, cost) in edges {
            let slot = &mut fill[from as usize];
            targets[*slot as usize] = to;
            costs[*slot as usize] = cost;
            *slot += 1;
            let c = &mut cheapest_out[from as usize];
            *c = (*c).min(cost);
        }
        for c in &mut cheapest_out {
            if *c == Nanos::MAX {
                *c = 0;
            }
        }
        Ok(Self {
            offsets,
            targets,
            costs,
            cheapest_out,
        })
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of edges.
    pub fn edge_count(&self) -> usize {
        self.targets.len()
    }

    /// The edges leaving `node` as `(target, cost)`; none for a node outside the graph.
    #[inline]
    pub fn edges_from(&self, node: NodeId) -> impl Iterator<Item = (NodeId, Nanos)> + '_ {
        let n = node as usize;
        let range = match (self.offsets.get(n), self.offsets.get(n + 1)) {
            (Some(&a), Some(&b)) => a as usize..b as usize,
            _ => 0..0,
        };
        self.targets[range.clone()]
            .iter()
            .copied()
            .zip(self.costs[range].iter().copied())
    }

    /// The cost of the cheapest edge `from -> to`, if there is one.
    pub fn edge_cost(&self, from: NodeId, to: NodeId) -> Option<Nanos> {
        self.edges_from(from)
            .filter(|&(t, _)| t == to)
            .map(|(_, c)| c)
            .min()
    }

    /// The search space "from anywhere to `goal`". A goal outside the graph is allowed and is
    /// simply never reached (LMT-T02, LMT-T04).
    pub fn to_goal(&self, goal: NodeId) -> GraphQuery<'_> {
        GraphQuery { graph: self, goal }
    }

    /// Cheapest path from `start` to `goal` with `traversal`.
    ///
    /// Fails with [`SearchError::EmptyMap`] on a graph without nodes (LMT-T01),
    /// [`SearchError::UnknownStart`] for a start outside the graph and [`SearchError::NoPath`]
    /// when the goal does not exist or cannot be reached (LMT-T02, T04, T06).
    pub fn shortest_path<T: Traversal>(
        &self,
        traversal: &T,
        start: NodeId,
        goal: NodeId,
        budget: &Budget,
    ) -> Result<Found<NodeId>, SearchError> {
        let nodes = self.node_count();
        if nodes == 0 {
            return Err(SearchError::EmptyMap);
        }
        if start as usize >= nodes {
            return Err(SearchError::UnknownStart {
                start: start as usize,
                nodes,
            });
        }
        traversal.search(&self.to_goal(goal), start, budget)
    }
}

/// A [`Graph`] with a goal: the [`SearchSpace`] the strategies walk. Its heuristic is the
/// cheapest edge leaving a node (0 at the goal), which is admissible and consistent because
/// every route from a node other than the goal leaves it by one of its edges.
#[derive(Debug, Clone, Copy)]
pub struct GraphQuery<'g> {
    graph: &'g Graph,
    goal: NodeId,
}

impl SearchSpace for GraphQuery<'_> {
    type Node = NodeId;

    #[inline]
    fn successors(&self, node: &NodeId, out: &mut Vec<(NodeId, Nanos)>) {
        out.extend(self.graph.edges_from(*node));
    }

    #[inline]
    fn is_goal(&self, node: &NodeId) -> bool {
        *node == self.goal
    }

    #[inline]
    fn heuristic(&self, node: &NodeId) -> Nanos {
        if *node == self.goal {
            0
        } else {
            self.graph
                .cheapest_out
                .get(*node as usize)
                .copied()
                .unwrap_or(0)
        }
    }

    fn dense_len(&self) -> Option<usize> {
        Some(self.graph.node_count())
    }

    #[inline]
    fn dense_index(&self, node: &NodeId) -> usize {
        *node as usize
    }

    #[inline]
    fn dense_node(&self, index: usize) -> Option<NodeId> {
        NodeId::try_from(index).ok()
    }
}
