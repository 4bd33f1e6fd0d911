//! The random graphs of LMT-P-T10 (§9.1.1), shared by the tests and the bench so both walk the
//! same graph.
//!
//! §9.1.1: "The root node is connected to the first node in a list of nodes (black connection).
//! First the brown connections are set up by using a fixed step length ... Second the purple
//! connections are set up with a random step length and last the orange connections are set up,
//! which point directly to the root node and are set up randomly, too." Edge costs are random.
//! The numbers come from SplitMix64 seeded by [`RandomGraph::seed`], so a graph is reproducible
//! from its settings alone and the crate needs no random-number dependency.

use crate::graph::{Graph, GraphError, NodeId};
use crate::space::Nanos;

/// Most nodes a [`Graph`] holds.
const MAX_NODES: usize = u32::MAX as usize - 1;

/// Settings of an LMT-P-T10 graph. Node 0 is the root, nodes `1..nodes` are the list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RandomGraph {
    /// Number of nodes, root included.
    pub nodes: usize,
    /// Step of the brown edges `i -> i + step` along the list (2 in the thesis' figure).
    pub step: usize,
    /// Largest step of the purple edges `i -> i + k`, `k` uniform in `1..=max_random_step`
    /// (shortened near the end of the list so the edge stays in it; 0: no purple edges). With
    /// purple edges the goal is always reachable from the root.
    pub max_random_step: usize,
    /// Each list node gets an orange edge back to the root with probability `1 / back_one_in`
    /// (0: none).
    pub back_one_in: u64,
    /// Edge costs are uniform in `1..=max_cost` nanoseconds.
    pub max_cost: Nanos,
    /// Seed of the random numbers.
    pub seed: u64,
}

impl RandomGraph {
    /// The thesis' shape with `nodes` nodes: step 2, random steps up to 8, one node in 10 linked
    /// back to the root, costs 1..=100.
    pub fn new(nodes: usize, seed: u64) -> Self {
        Self {
            nodes,
            step: 2,
            max_random_step: 8,
            back_one_in: 10,
            max_cost: 100,
            seed,
        }
    }

    /// The last node of the list, the goal of LMT-P-T10 (the root when there is no list).
    pub fn goal(&self) -> NodeId {
        self.nodes.saturating_sub(1) as NodeId
    }

    /// The edges `(from, to, cost)`: black, brown, purple, then orange. A list longer than a
    /// [`Graph`] can hold is cut to the first `u32::MAX - 1` nodes.
    pub fn edges(&self) -> Vec<(NodeId, NodeId, Nanos)> {
        let mut rng = SplitMix64(self.seed);
        let n = self.nodes.min(MAX_NODES);
        let max_cost = self.max_cost.max(1);
        let cost = |rng: &mut SplitMix64| 1 + rng.below(max_cost);
        let mut edges = Vec::with_capacity(n.saturating_mul(3).min(1 << 24));
        if n >= 2 {
            edges.push((0, 1, cost(&mut rng)));
        }
        if self.step > 0 {
            for i in 1..n.saturating_sub(self.step) {
                edges.push((i as NodeId, (i + self.step) as NodeId, cost(&mut rng)));
            }
        }
        if self.max_random_step > 0 {
            // The step is drawn so it stays inside the list: every list node but the last has
            // one purple edge forward, so following them always ends at the goal.
            for i in 1..n.saturating_sub(1) {
                let longest = self.max_random_step.min(n - 1 - i) as u64;
                let k = 1 + rng.below(longest) as usize;
                edges.push((i as NodeId, (i + k) as NodeId, cost(&mut rng)));
            }
        }
        if self.back_one_in > 0 {
            for i in 1..n {
                if rng.below(self.back_one_in) == 0 {
                    edges.push((i as NodeId, 0, cost(&mut rng)));
                }
            }
        }
        edges
    }

    /// Builds the graph; [`GraphError::TooLarge`] beyond `u32::MAX - 1` nodes.
    pub fn build(&self) -> Result<Graph, GraphError> {
        if self.nodes > MAX_NODES {
            return Graph::from_edges(self.nodes, &[]);
        }
        Graph::from_edges(self.nodes, &self.edges())
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): tiny, fast and well mixed; enough for test graphs.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform-enough in `0..n` for `n > 0` (multiply-shift; bias below 2^-32 for small `n`).
    fn below(&mut self, n: u64) -> u64 {
        ((u128::from(self.next()) * u128::from(n.max(1))) >> 64) as u64
    }
}
