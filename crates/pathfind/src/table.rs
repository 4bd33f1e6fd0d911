//! Bookkeeping shared by the strategies: state interning and the work budget.
//!
//! States of a lazy map are only known once generated, so each strategy gives every state it
//! meets a compact id (its order of discovery) and keeps costs and parents in plain vectors
//! indexed by that id. Explicit graphs announce dense indices ([`SearchSpace::dense_len`]) and
//! skip hashing; lazy maps are hashed with the Fx hash, which is fast on small keys.

use std::collections::HashMap;
use std::hash::BuildHasherDefault;
use std::time::Instant;

use rustc_hash::FxHasher;

use crate::space::{Budget, SearchError, SearchSpace};

/// Marks an unseen dense slot.
const UNSEEN: u32 = u32::MAX;

/// Maps states to compact ids `0..len` in order of discovery and back.
pub(crate) struct StateTable<N> {
    nodes: Vec<N>,
    index: Index<N>,
}

enum Index<N> {
    Dense(Vec<u32>),
    Hashed(HashMap<N, u32, BuildHasherDefault<FxHasher>>),
}

impl<N: Clone + Eq + std::hash::Hash> StateTable<N> {
    /// An empty table suited to `space` (dense when the space has dense indices).
    pub(crate) fn new<S: SearchSpace<Node = N>>(space: &S) -> Self {
        let index = match space.dense_len() {
            Some(len) => Index::Dense(vec![UNSEEN; len]),
            None => Index::Hashed(HashMap::default()),
        };
        Self {
            nodes: Vec::new(),
            index,
        }
    }

    /// The id of `node`, and whether it was new. Fails on a dense index out of range and when
    /// more than `u32::MAX - 2` states were met (far beyond any budget; the top two ids are
    /// markers).
    #[inline]
    pub(crate) fn intern<S: SearchSpace<Node = N>>(
        &mut self,
        space: &S,
        node: &N,
    ) -> Result<(u32, bool), SearchError> {
        let next = u32::try_from(self.nodes.len())
            .ok()
            .filter(|&n| n < UNSEEN - 1)
            .ok_or(SearchError::StateLimit {
                limit: (UNSEEN - 1) as usize,
            })?;
        match &mut self.index {
            Index::Dense(slots) => {
                let i = space.dense_index(node);
                let len = slots.len();
                let slot = slots
                    .get_mut(i)
                    .ok_or(SearchError::DenseIndexOutOfRange { index: i, len })?;
                if *slot != UNSEEN {
                    return Ok((*slot, false));
                }
                *slot = next;
            }
            Index::Hashed(map) => match map.entry(node.clone()) {
                std::collections::hash_map::Entry::Occupied(e) => return Ok((*e.get(), false)),
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert(next);
                }
            },
        }
        self.nodes.push(node.clone());
        Ok((next, true))
    }

    /// The state with id `id` (ids come from [`intern`](Self::intern)).
    #[inline]
    pub(crate) fn node(&self, id: u32) -> &N {
        &self.nodes[id as usize]
    }

    /// Follows `parent` links from `goal` back to the root (parent == own id) and returns the
    /// states root first.
    pub(crate) fn path(&self, parent: &[u32], goal: u32) -> Vec<N> {
        walk_back(parent, goal)
            .map(|id| self.node(id).clone())
            .collect()
    }
}

/// Ids from `goal` back to the root, root first. The root's parent is itself or out of range;
/// the walk stops after `parent.len()` steps, so a corrupt parent cycle cannot loop.
fn walk_back(parent: &[u32], goal: u32) -> impl Iterator<Item = u32> {
    let mut ids = vec![goal];
    let mut at = goal;
    while let Some(&p) = parent.get(at as usize) {
        if p == at || p as usize >= parent.len() || ids.len() > parent.len() {
            break;
        }
        ids.push(p);
        at = p;
    }
    ids.into_iter().rev()
}

/// Counts expansions against a [`Budget`].
pub(crate) struct Meter {
    budget: Budget,
    started: Instant,
    /// Expansions so far.
    pub(crate) expanded: usize,
}

impl Meter {
    #[inline]
    pub(crate) fn new(budget: &Budget) -> Self {
        Self {
            budget: *budget,
            started: Instant::now(),
            expanded: 0,
        }
    }

    /// Records one expansion; fails when it would exceed the budget.
    #[inline]
    pub(crate) fn expand(&mut self) -> Result<(), SearchError> {
        if self.expanded >= self.budget.max_expansions {
            return Err(SearchError::ExpansionBudget {
                limit: self.budget.max_expansions,
            });
        }
        self.expanded += 1;
        if let Some(limit) = self.budget.max_time {
            if self.started.elapsed() > limit {
                return Err(SearchError::TimeBudget {
                    limit,
                    expanded: self.expanded,
                });
            }
        }
        Ok(())
    }
}
