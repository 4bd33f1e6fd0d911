//! Dijkstra's algorithm (§4.1), the default strategy.
//!
//! Written here rather than taken from the `pathfinding` crate because the LMT-P-T10 bench
//! (`benches/pathfind.rs`, figures in docs/performance.md) shows this version faster than both
//! `pathfinding::dijkstra` and petgraph's on our workload. Distances and parents live in vectors:
//! indexed directly by the node on explicit graphs (no hashing, and no copy of the states where
//! the map rebuilds them from their index), by a compact id given on discovery on lazy maps. A
//! binary heap of packed `distance << 32 | id` keys with lazy deletion holds the unvisited
//! states; an entry popped with a stale distance is skipped.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::hash::Hash;

use crate::space::{Budget, Found, Nanos, SearchError, SearchSpace};
use crate::table::{Meter, StateTable};

/// Per-state labels of the search: tentative distance, parent and the state itself.
trait Labels<N> {
    /// Offers distance `dist` via `parent` to `node`; returns its id when that improves it (a new
    /// state always improves, whatever its possibly saturated distance).
    fn relax(&mut self, node: &N, dist: Nanos, parent: u32) -> Result<Option<u32>, SearchError>;
    /// The state `id` if `dist` is still its distance (not a stale heap entry).
    fn current(&self, id: u32, dist: Nanos) -> Option<N>;
    /// The states from the root to `goal`.
    fn path(&self, goal: u32) -> Vec<N>;
}

/// Parent of a state not met yet.
const UNSEEN: u32 = u32::MAX;

/// Parent of the root: out of range of any map (at most `u32::MAX - 1` states), so walking the
/// parents back stops there.
const NO_PARENT: u32 = u32::MAX - 1;

/// Labels in arrays indexed by the space's dense index. Distances, read on every relaxation, have
/// an array of their own (8 bytes a state, so more of them stay in cache); parents are written
/// only on improvements. A distance of `Nanos::MAX` with parent `UNSEEN` marks a state not met
/// yet (a saturated distance can also be `Nanos::MAX`, hence the parent check). The states
/// themselves are rebuilt from the index where the space can ([`SearchSpace::dense_node`]),
/// otherwise stored once when met.
struct Dense<'s, S: SearchSpace> {
    space: &'s S,
    dist: Vec<Nanos>,
    parent: Vec<u32>,
    /// Empty when the space rebuilds states from indices.
    nodes: Vec<Option<S::Node>>,
}

impl<S: SearchSpace> Dense<'_, S> {
    #[inline]
    fn node(&self, i: usize) -> Option<S::Node> {
        if self.nodes.is_empty() {
            self.space.dense_node(i)
        } else {
            self.nodes.get(i).cloned().flatten()
        }
    }
}

impl<S: SearchSpace> Labels<S::Node> for Dense<'_, S> {
    #[inline]
    fn relax(
        &mut self,
        node: &S::Node,
        dist: Nanos,
        parent: u32,
    ) -> Result<Option<u32>, SearchError> {
        let i = self.space.dense_index(node);
        let len = self.dist.len();
        let old = *self
            .dist
            .get(i)
            .ok_or(SearchError::DenseIndexOutOfRange { index: i, len })?;
        let unseen = old == Nanos::MAX && self.parent[i] == UNSEEN;
        if !unseen && dist >= old {
            return Ok(None);
        }
        if unseen {
            if let Some(n) = self.nodes.get_mut(i) {
                *n = Some(node.clone());
            }
        }
        self.dist[i] = dist;
        self.parent[i] = parent;
        Ok(Some(i as u32))
    }
    #[inline]
    fn current(&self, id: u32, dist: Nanos) -> Option<S::Node> {
        if dist > self.dist[id as usize] {
            None
        } else {
            self.node(id as usize)
        }
    }
    fn path(&self, goal: u32) -> Vec<S::Node> {
        let mut path = Vec::new();
        let mut at = goal as usize;
        while let (Some(&parent), Some(node)) = (self.parent.get(at), self.node(at)) {
            path.push(node);
            if path.len() > self.parent.len() {
                break;
            }
            at = parent as usize;
        }
        path.reverse();
        path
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
    fn relax(
        &mut self,
        node: &S::Node,
        dist: Nanos,
        parent: u32,
    ) -> Result<Option<u32>, SearchError> {
        let (id, new) = self.table.intern(self.space, node)?;
        if new {
            self.dist.push(dist);
            self.parent.push(parent);
        } else if dist >= self.dist[id as usize] {
            return Ok(None);
        } else {
            self.dist[id as usize] = dist;
            self.parent[id as usize] = parent;
        }
        Ok(Some(id))
    }
    #[inline]
    fn current(&self, id: u32, dist: Nanos) -> Option<S::Node> {
        (dist <= self.dist[id as usize]).then(|| self.table.node(id).clone())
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
                parent: vec![UNSEEN; len],
                // A space that rebuilds its states needs no store.
                nodes: if space.dense_node(0).is_some() {
                    Vec::new()
                } else {
                    vec![None; len]
                },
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

/// Heap entries as one 128-bit integer, distance above id: one comparison orders them.
#[inline]
fn key(dist: Nanos, id: u32) -> u128 {
    (u128::from(dist) << 32) | u128::from(id)
}

#[inline]
fn unkey(key: u128) -> (Nanos, u32) {
    ((key >> 32) as Nanos, key as u32)
}

fn run<S: SearchSpace, L: Labels<S::Node>>(
    space: &S,
    start: S::Node,
    budget: &Budget,
    mut labels: L,
) -> Result<Found<S::Node>, SearchError> {
    let mut meter = Meter::new(budget);
    let root = labels.relax(&start, 0, NO_PARENT)?.unwrap_or(0);
    let mut open = BinaryHeap::new();
    open.push(Reverse(key(0, root)));
    let mut out = Vec::new();
    while let Some(Reverse(k)) = open.pop() {
        let (d, id) = unkey(k);
        let Some(node) = labels.current(id, d) else {
            continue;
        };
        if space.is_goal(&node) {
            return Ok(Found {
                path: labels.path(id),
                cost: d,
                expanded: meter.expanded,
            });
        }
        meter.expand()?;
        out.clear();
        space.successors(&node, &mut out);
        for (next, cost) in out.drain(..) {
            let nd = d.saturating_add(cost);
            if let Some(n) = labels.relax(&next, nd, id)? {
                open.push(Reverse(key(nd, n)));
            }
        }
    }
    Err(SearchError::NoPath {
        expanded: meter.expanded,
    })
}
