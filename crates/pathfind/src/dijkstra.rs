//! Dijkstra's algorithm (§4.1), the default strategy.
//!
//! Written here rather than taken from the `pathfinding` crate because the LMT-P-T10 bench
//! (`benches/pathfind.rs`, figures in docs/performance.md) shows this version faster on our
//! workload. Distances and parents live in vectors: indexed directly by the node on explicit
//! graphs (no hashing), by a compact id given on discovery on lazy maps. A binary heap with lazy
//! deletion holds the unvisited states; an entry popped with a stale distance is skipped.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::hash::Hash;

use crate::space::{Budget, Found, Nanos, SearchError, SearchSpace};
use crate::table::{walk_back, Meter, StateTable};

/// Per-state labels of the search: tentative distance, parent and the state itself.
trait Labels<N> {
    /// The id of `node`, and whether it is new (then labelled `Nanos::MAX`, which a saturated
    /// distance can equal, hence the flag).
    fn id(&mut self, node: &N) -> Result<(u32, bool), SearchError>;
    fn dist(&self, id: u32) -> Nanos;
    fn set(&mut self, id: u32, dist: Nanos, parent: u32);
    fn node(&self, id: u32) -> Option<&N>;
    fn path(&self, goal: u32) -> Vec<N>;
}

/// Labels in arrays indexed by the space's dense index.
struct Dense<'s, S: SearchSpace> {
    space: &'s S,
    dist: Vec<Nanos>,
    parent: Vec<u32>,
    nodes: Vec<Option<S::Node>>,
}

impl<S: SearchSpace> Labels<S::Node> for Dense<'_, S> {
    #[inline]
    fn id(&mut self, node: &S::Node) -> Result<(u32, bool), SearchError> {
        let i = self.space.dense_index(node);
        let len = self.nodes.len();
        let slot = self
            .nodes
            .get_mut(i)
            .ok_or(SearchError::DenseIndexOutOfRange { index: i, len })?;
        let new = slot.is_none();
        if new {
            *slot = Some(node.clone());
        }
        Ok((i as u32, new))
    }
    #[inline]
    fn dist(&self, id: u32) -> Nanos {
        self.dist[id as usize]
    }
    #[inline]
    fn set(&mut self, id: u32, dist: Nanos, parent: u32) {
        self.dist[id as usize] = dist;
        self.parent[id as usize] = parent;
    }
    #[inline]
    fn node(&self, id: u32) -> Option<&S::Node> {
        self.nodes[id as usize].as_ref()
    }
    fn path(&self, goal: u32) -> Vec<S::Node> {
        walk_back(&self.parent, goal)
            .filter_map(|id| self.node(id).cloned())
            .collect()
    }
}

/// Labels for states met on the way, with compact ids from a [`StateTable`].
struct Hashed<'s, S: SearchSpace> {
    space: &'s S,
    table: StateTable<S::Node>,
    dist: Vec<Nanos>,
    parent: Vec<u32>,
}

impl<S: SearchSpace> Labels<S::Node> for Hashed<'_, S> {
    #[inline]
    fn id(&mut self, node: &S::Node) -> Result<(u32, bool), SearchError> {
        let (id, new) = self.table.intern(self.space, node)?;
        if new {
            self.dist.push(Nanos::MAX);
            self.parent.push(id);
        }
        Ok((id, new))
    }
    #[inline]
    fn dist(&self, id: u32) -> Nanos {
        self.dist[id as usize]
    }
    #[inline]
    fn set(&mut self, id: u32, dist: Nanos, parent: u32) {
        self.dist[id as usize] = dist;
        self.parent[id as usize] = parent;
    }
    #[inline]
    fn node(&self, id: u32) -> Option<&S::Node> {
        Some(self.table.node(id))
    }
    fn path(&self, goal: u32) -> Vec<S::Node> {
        self.table.path(&self.parent, goal)
    }
}

pub(crate) fn search<S: SearchSpace>(
    space: &S,
    start: S::Node,
    budget: &Budget,
) -> Result<Found<S::Node>, SearchError>
where
    S::Node: Hash,
{
    match space.dense_len() {
        Some(len) => run(
            space,
            start,
            budget,
            Dense {
                space,
                dist: vec![Nanos::MAX; len],
                parent: vec![u32::MAX; len],
                nodes: vec![None; len],
            },
        ),
        None => run(
            space,
            start,
            budget,
            Hashed {
                space,
                table: StateTable::new(space),
                dist: Vec::new(),
                parent: Vec::new(),
            },
        ),
    }
}

fn run<S: SearchSpace, L: Labels<S::Node>>(
    space: &S,
    start: S::Node,
    budget: &Budget,
    mut labels: L,
) -> Result<Found<S::Node>, SearchError> {
    let mut meter = Meter::new(budget);
    let (root, _) = labels.id(&start)?;
    labels.set(root, 0, root);
    let mut open = BinaryHeap::new();
    open.push(Reverse((0, root)));
    let mut out = Vec::new();
    while let Some(Reverse((d, id))) = open.pop() {
        if d > labels.dist(id) {
            continue;
        }
        let Some(node) = labels.node(id) else {
            continue;
        };
        if space.is_goal(node) {
            return Ok(Found {
                path: labels.path(id),
                cost: d,
                expanded: meter.expanded,
            });
        }
        meter.expand()?;
        out.clear();
        space.successors(node, &mut out);
        for (next, cost) in out.drain(..) {
            let nd = d.saturating_add(cost);
            let (n, new) = labels.id(&next)?;
            if new || nd < labels.dist(n) {
                labels.set(n, nd, id);
                open.push(Reverse((nd, n)));
            }
        }
    }
    Err(SearchError::NoPath {
        expanded: meter.expanded,
    })
}
