//! Bounded work: budgets end every search with a clear error, loops end, and bad inputs give
//! errors rather than panics. Every test runs every strategy.

use std::time::Duration;

use gantry_pathfind::{
    plan, Blocked, Budget, Detour, Graph, GraphError, MapOracle, Nanos, PlanConfig, PlanError,
    RandomGraph, SearchError, SearchSpace, SearchStrategy, Straight, Traversal, Waypoint,
};

#[test]
fn expansion_budget_stops_a_large_search() {
    let spec = RandomGraph::new(10_000, 7);
    let graph = spec.build().unwrap();
    let budget = Budget {
        max_expansions: 100,
        max_time: None,
    };
    for s in SearchStrategy::ALL {
        assert_eq!(
            graph.shortest_path(&s, 0, spec.goal(), &budget),
            Err(SearchError::ExpansionBudget { limit: 100 }),
            "{s:?}"
        );
    }
}

/// Blocked everywhere, each waypoint offers a 1 ms wait, and every answer takes 2 ms: a search
/// that only a time budget can stop in reasonable time.
struct Slow;

impl MapOracle<u8> for Slow {
    type Blocker = &'static str;
    fn straight(&self, from: &Waypoint<u8>, _: &u8) -> Straight<&'static str> {
        std::thread::sleep(Duration::from_millis(2));
        Straight::Blocked(Blocked {
            collision_at: from.time,
            blocker: "slow",
        })
    }
    fn detours(&self, _: &Waypoint<u8>, _: &Blocked<&'static str>) -> Vec<Detour<u8>> {
        vec![Detour::Wait {
            duration: 1_000_000,
        }]
    }
}

#[test]
fn time_budget_stops_a_slow_search() {
    let limit = Duration::from_millis(5);
    for strategy in SearchStrategy::ALL {
        let config = PlanConfig {
            strategy,
            budget: Budget {
                max_expansions: usize::MAX,
                max_time: Some(limit),
            },
        };
        let err = plan(
            &Slow,
            Waypoint {
                position: 0,
                time: 0,
            },
            1,
            &config,
        )
        .unwrap_err();
        let PlanError::Search(SearchError::TimeBudget { limit: l, expanded }) = err else {
            panic!("{strategy:?}: {err:?}")
        };
        assert_eq!(l, limit);
        assert!(expanded >= 2, "{strategy:?}: {expanded}");
    }
}

#[test]
fn zero_cost_loop_without_goal_terminates() {
    // 0 -> 1 -> 2 -> 0 at no cost; the goal 3 has no way in.
    let graph = Graph::from_edges(4, &[(0, 1, 0), (1, 2, 0), (2, 0, 0), (3, 0, 1)]).unwrap();
    for s in SearchStrategy::ALL {
        assert!(
            matches!(
                graph.shortest_path(&s, 0, 3, &Budget::default()),
                Err(SearchError::NoPath { .. })
            ),
            "{s:?}"
        );
    }
}

#[test]
fn huge_costs_saturate_instead_of_overflowing() {
    let big = Nanos::MAX / 2 + 1;
    let graph = Graph::from_edges(3, &[(0, 1, big), (1, 2, big)]).unwrap();
    for s in SearchStrategy::ALL {
        let found = graph
            .shortest_path(&s, 0, 2, &Budget::default())
            .unwrap_or_else(|e| panic!("{s:?}: {e}"));
        assert_eq!(found.cost, Nanos::MAX, "{s:?}");
        assert_eq!(found.path, [0, 1, 2], "{s:?}");
    }
}

#[test]
fn bad_graph_inputs_are_errors() {
    assert_eq!(
        Graph::from_edges(2, &[(0, 5, 1)]),
        Err(GraphError::EdgeOutOfRange {
            from: 0,
            to: 5,
            nodes: 2
        })
    );
    let graph = Graph::from_edges(2, &[(0, 1, 1)]).unwrap();
    for s in SearchStrategy::ALL {
        assert_eq!(
            graph.shortest_path(&s, 9, 1, &Budget::default()),
            Err(SearchError::UnknownStart { start: 9, nodes: 2 })
        );
    }
    let text = SearchError::UnknownStart { start: 9, nodes: 2 }.to_string();
    assert_eq!(
        text,
        "start node 9 is not in the map of 2 nodes; use an index below 2"
    );
}

/// Claims 2 dense states but names state 5.
struct Liar;

impl SearchSpace for Liar {
    type Node = u32;
    fn successors(&self, node: &u32, out: &mut Vec<(u32, Nanos)>) {
        out.push((node + 5, 1));
    }
    fn is_goal(&self, _: &u32) -> bool {
        false
    }
    fn dense_len(&self) -> Option<usize> {
        Some(2)
    }
    fn dense_index(&self, node: &u32) -> usize {
        *node as usize
    }
}

#[test]
fn dense_index_out_of_range_is_an_error() {
    // Dijkstra and IDA* use the dense hint; A* and Fringe Search hash states and ignore it.
    for s in [SearchStrategy::Dijkstra, SearchStrategy::IdaStar] {
        assert_eq!(
            s.search(&Liar, 0, &Budget::default()),
            Err(SearchError::DenseIndexOutOfRange { index: 5, len: 2 }),
            "{s:?}"
        );
    }
}
