//! LMT-P-T10 (§9.1.1): random graphs from a few to 100,000 nodes, built as the thesis describes
//! (root to first node, step-2 edges, random-step edges, random edges back to the root, random
//! costs; see `RandomGraph`). Every strategy must find the distance petgraph's Dijkstra finds on
//! the same graph, and a path whose edge costs add up to it. The petgraph distances come from
//! petgraph's own graph built from the same edge list, not from our `Graph`.

use std::time::Instant;

use gantry_pathfind::{Budget, Graph, RandomGraph, SearchError, SearchStrategy, Traversal};
use petgraph::graph::{DiGraph, NodeIndex};

/// Graph sizes and how many seeds each gets.
const SIZES: [(usize, u64); 9] = [
    (2, 4),
    (3, 8),
    (5, 8),
    (10, 8),
    (50, 8),
    (200, 4),
    (1_000, 2),
    (10_000, 1),
    (100_000, 1),
];

/// The reference distance from root to goal, by petgraph.
fn petgraph_distance(spec: &RandomGraph) -> Option<u64> {
    let mut g = DiGraph::<(), u64>::with_capacity(spec.nodes, 0);
    for _ in 0..spec.nodes {
        g.add_node(());
    }
    for (a, b, c) in spec.edges() {
        g.add_edge(NodeIndex::new(a as usize), NodeIndex::new(b as usize), c);
    }
    let goal = NodeIndex::new(spec.goal() as usize);
    petgraph::algo::dijkstra(&g, NodeIndex::new(0), Some(goal), |e| *e.weight())
        .get(&goal)
        .copied()
}

fn check(strategy: SearchStrategy, max_nodes: usize) {
    for (nodes, seeds) in SIZES {
        if nodes > max_nodes {
            continue;
        }
        for seed in 0..seeds {
            let spec = RandomGraph::new(nodes, 0x5eed_0000 + seed);
            let graph: Graph = spec.build().expect("random graph");
            let expected = petgraph_distance(&spec);
            let started = Instant::now();
            let got = graph.shortest_path(&strategy, 0, spec.goal(), &Budget::default());
            let took = started.elapsed();
            let expected = expected.expect("RandomGraph connects root and goal");
            let found = got.unwrap_or_else(|e| panic!("{} on {spec:?}: {e}", strategy.name()));
            assert_eq!(found.cost, expected, "{} on {spec:?}", strategy.name());
            let walked: u64 = found
                .path
                .windows(2)
                .map(|w| graph.edge_cost(w[0], w[1]).expect("path follows edges"))
                .sum();
            assert_eq!(walked, expected, "{} path on {spec:?}", strategy.name());
            assert!(
                took.as_secs() < 10,
                "{} took {took:?} on {spec:?}",
                strategy.name()
            );
        }
    }
}

/// Dijkstra, A* and Fringe Search keep their frontier, so every size up to 100,000 nodes.
fn all_sizes(s: SearchStrategy) {
    check(s, usize::MAX);
}

/// IDA* keeps no frontier and re-expands states by design (§4.3 "IDA* ends up re-visiting nodes
/// many times"): it is checked on every graph up to 1,000 nodes. On 10,000 nodes it needs about
/// 10^8 expansions (measured), so under the default budget it must stop with the budget error
/// instead of searching on.
fn ida_star_sizes(s: SearchStrategy) {
    check(s, 1_000);
    let spec = RandomGraph::new(10_000, 0x5eed_0000);
    let graph = spec.build().expect("random graph");
    let budget = Budget::default();
    assert_eq!(
        graph.shortest_path(&s, 0, spec.goal(), &budget),
        Err(SearchError::ExpansionBudget {
            limit: budget.max_expansions
        })
    );
}

#[test]
fn lmt_p_t10_random_graphs_dijkstra() {
    all_sizes(SearchStrategy::Dijkstra);
}

#[test]
fn lmt_p_t10_random_graphs_astar() {
    all_sizes(SearchStrategy::AStar);
}

#[test]
fn lmt_p_t10_random_graphs_ida_star() {
    ida_star_sizes(SearchStrategy::IdaStar);
}

#[test]
fn lmt_p_t10_random_graphs_fringe() {
    all_sizes(SearchStrategy::Fringe);
}

/// A graph seen through less of the seam: `dense` keeps dense indices but not `dense_node` (the
/// strategies must store the states), otherwise states are hashed as on a lazy map.
struct Veiled<'g> {
    query: gantry_pathfind::GraphQuery<'g>,
    dense: bool,
}

impl gantry_pathfind::SearchSpace for Veiled<'_> {
    type Node = u32;
    fn successors(&self, node: &u32, out: &mut Vec<(u32, u64)>) {
        self.query.successors(node, out)
    }
    fn is_goal(&self, node: &u32) -> bool {
        self.query.is_goal(node)
    }
    fn heuristic(&self, node: &u32) -> u64 {
        self.query.heuristic(node)
    }
    fn dense_len(&self) -> Option<usize> {
        self.dense.then(|| self.query.dense_len()).flatten()
    }
    fn dense_index(&self, node: &u32) -> usize {
        self.query.dense_index(node)
    }
}

#[test]
fn lmt_p_t10_random_graphs_stored_and_hashed_states() {
    for (nodes, seed) in [(10, 1), (200, 2), (1_000, 3), (10_000, 4)] {
        let spec = RandomGraph::new(nodes, seed);
        let graph = spec.build().expect("random graph");
        let expected = petgraph_distance(&spec);
        for dense in [true, false] {
            let space = Veiled {
                query: graph.to_goal(spec.goal()),
                dense,
            };
            for s in SearchStrategy::ALL {
                if s == SearchStrategy::IdaStar && nodes > 1_000 {
                    continue;
                }
                let found = s.search(&space, 0, &Budget::default());
                assert_eq!(
                    found.map(|f| f.cost).ok(),
                    expected,
                    "{} on {nodes} nodes, dense {dense}",
                    s.name()
                );
            }
        }
    }
}
