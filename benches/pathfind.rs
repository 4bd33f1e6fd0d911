//! Benches of gantry-pathfind on LMT-P-T10 graphs (§9.1.1; built by `RandomGraph`, seeded).
//!
//! `lmt_p_t10/*`: root to goal at 1k, 10k and 100k nodes with gantry's strategies side by side
//! with the peers on the same graph: `pathfinding::dijkstra`, petgraph's `dijkstra`, and a plain
//! CSR + binary-heap Dijkstra written here as the floor for any generic implementation.
//! `lmt_p_t10_interleaved/*`: the four Dijkstras at 100k nodes run in turn within each sample,
//! each timing only itself, for ratios under equal load.
//! `ida_star/*`: gantry's IDA* (ME-IDA* with controlled growth) against `pathfinding::idastar` on
//! small graphs, where the latter still finishes. Every entry's distance is checked against
//! petgraph's before timing. With `PATHFIND_ONCE=1` the binary instead runs each 100k-node Dijkstra
//! once, for callgrind (see `once`). Run: `cargo bench --bench pathfind -- --warm-up-time 1
//! --measurement-time 2`; figures go to docs/performance.md (## pathfind).

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::hint::black_box;

use criterion::{BenchmarkId, Criterion};
use gantry_pathfind::{
    AStar, Budget, Dijkstra, FringeSearch, Graph, IdaStar, NodeId, RandomGraph, Traversal,
};
use petgraph::graph::{DiGraph, NodeIndex};

const SEED: u64 = 0x5eed_0000;

fn petgraph_of(spec: &RandomGraph) -> DiGraph<(), u64> {
    let mut g = DiGraph::<(), u64>::with_capacity(spec.nodes, 0);
    for _ in 0..spec.nodes {
        g.add_node(());
    }
    for (a, b, c) in spec.edges() {
        g.add_edge(NodeIndex::new(a as usize), NodeIndex::new(b as usize), c);
    }
    g
}

fn petgraph_dijkstra(g: &DiGraph<(), u64>, goal: NodeId) -> Option<u64> {
    let goal = NodeIndex::new(goal as usize);
    petgraph::algo::dijkstra(g, NodeIndex::new(0), Some(goal), |e| *e.weight())
        .get(&goal)
        .copied()
}

fn pathfinding_dijkstra(g: &Graph, goal: NodeId) -> Option<u64> {
    pathfinding::directed::dijkstra::dijkstra(&0, |&n| g.edges_from(n), |&n| n == goal)
        .map(|(_, c)| c)
}

/// The floor: Dijkstra on the CSR graph with a binary heap, no generic layer, no path.
fn csr_heap_dijkstra(g: &Graph, goal: NodeId) -> Option<u64> {
    let mut dist = vec![u64::MAX; g.node_count()];
    let mut heap = BinaryHeap::new();
    dist[0] = 0;
    heap.push(Reverse((0u64, 0u32)));
    while let Some(Reverse((d, n))) = heap.pop() {
        if n == goal {
            return Some(d);
        }
        if d > dist[n as usize] {
            continue;
        }
        for (m, c) in g.edges_from(n) {
            let nd = d + c;
            if nd < dist[m as usize] {
                dist[m as usize] = nd;
                heap.push(Reverse((nd, m)));
            }
        }
    }
    None
}

fn gantry<T: Traversal>(t: &T, g: &Graph, goal: NodeId) -> Option<u64> {
    let budget = Budget {
        max_expansions: usize::MAX,
        max_time: None,
    };
    g.shortest_path(t, 0, goal, &budget).ok().map(|f| f.cost)
}

fn lmt_p_t10(c: &mut Criterion) {
    let mut group = c.benchmark_group("lmt_p_t10");
    for nodes in [1_000, 10_000, 100_000] {
        let spec = RandomGraph::new(nodes, SEED);
        let g = spec.build().expect("random graph");
        let pg = petgraph_of(&spec);
        let goal = spec.goal();
        let expected = petgraph_dijkstra(&pg, goal);
        assert!(expected.is_some());
        assert_eq!(gantry(&Dijkstra, &g, goal), expected);
        assert_eq!(gantry(&AStar, &g, goal), expected);
        assert_eq!(gantry(&FringeSearch, &g, goal), expected);
        assert_eq!(pathfinding_dijkstra(&g, goal), expected);
        assert_eq!(csr_heap_dijkstra(&g, goal), expected);
        group.bench_with_input(BenchmarkId::new("gantry_dijkstra", nodes), &g, |b, g| {
            b.iter(|| gantry(&Dijkstra, black_box(g), goal))
        });
        group.bench_with_input(
            BenchmarkId::new("pathfinding_dijkstra", nodes),
            &g,
            |b, g| b.iter(|| pathfinding_dijkstra(black_box(g), goal)),
        );
        group.bench_with_input(
            BenchmarkId::new("petgraph_dijkstra", nodes),
            &pg,
            |b, pg| b.iter(|| petgraph_dijkstra(black_box(pg), goal)),
        );
        group.bench_with_input(BenchmarkId::new("csr_heap_dijkstra", nodes), &g, |b, g| {
            b.iter(|| csr_heap_dijkstra(black_box(g), goal))
        });
        group.bench_with_input(BenchmarkId::new("gantry_astar", nodes), &g, |b, g| {
            b.iter(|| gantry(&AStar, black_box(g), goal))
        });
        group.bench_with_input(BenchmarkId::new("gantry_fringe", nodes), &g, |b, g| {
            b.iter(|| gantry(&FringeSearch, black_box(g), goal))
        });
    }
    group.finish();
}

/// The same 100k-node comparison with the four Dijkstras interleaved: each sample runs all four
/// on the graph in turn and times only its own, so every entry sees the same machine load (the
/// bench machine is shared; sequential entries can land in calm and busy stretches).
fn lmt_p_t10_interleaved(c: &mut Criterion) {
    let mut group = c.benchmark_group("lmt_p_t10_interleaved");
    let spec = RandomGraph::new(100_000, SEED);
    let g = spec.build().expect("random graph");
    let pg = petgraph_of(&spec);
    let goal = spec.goal();
    let runs: [(&str, &dyn Fn() -> Option<u64>); 4] = [
        ("gantry_dijkstra", &|| {
            gantry(&Dijkstra, black_box(&g), goal)
        }),
        ("pathfinding_dijkstra", &|| {
            pathfinding_dijkstra(black_box(&g), goal)
        }),
        ("petgraph_dijkstra", &|| {
            petgraph_dijkstra(black_box(&pg), goal)
        }),
        ("csr_heap_dijkstra", &|| {
            csr_heap_dijkstra(black_box(&g), goal)
        }),
    ];
    for (i, (name, _)) in runs.iter().enumerate() {
        group.bench_function(BenchmarkId::new(*name, 100_000), |b| {
            b.iter_custom(|iters| {
                let mut own = std::time::Duration::ZERO;
                for _ in 0..iters {
                    for (j, (_, run)) in runs.iter().enumerate() {
                        let t = std::time::Instant::now();
                        black_box(run());
                        if i == j {
                            own += t.elapsed();
                        }
                    }
                }
                own
            })
        });
    }
    group.finish();
}

fn pathfinding_idastar(g: &Graph, goal: NodeId) -> Option<u64> {
    let q = g.to_goal(goal);
    pathfinding::directed::idastar::idastar(
        &0,
        |&n| g.edges_from(n),
        |n| gantry_pathfind::SearchSpace::heuristic(&q, n),
        |&n| n == goal,
    )
    .map(|(_, c)| c)
}

fn ida_star(c: &mut Criterion) {
    let mut group = c.benchmark_group("ida_star");
    for nodes in [20, 30, 40] {
        let spec = RandomGraph::new(nodes, SEED);
        let g = spec.build().expect("random graph");
        let goal = spec.goal();
        let expected = petgraph_dijkstra(&petgraph_of(&spec), goal);
        assert_eq!(gantry(&IdaStar, &g, goal), expected);
        assert_eq!(pathfinding_idastar(&g, goal), expected);
        group.bench_with_input(BenchmarkId::new("gantry_ida_star", nodes), &g, |b, g| {
            b.iter(|| gantry(&IdaStar, black_box(g), goal))
        });
        group.bench_with_input(
            BenchmarkId::new("pathfinding_idastar", nodes),
            &g,
            |b, g| b.iter(|| pathfinding_idastar(black_box(g), goal)),
        );
    }
    let spec = RandomGraph::new(1_000, SEED);
    let g = spec.build().expect("random graph");
    let goal = spec.goal();
    group.bench_with_input(BenchmarkId::new("gantry_ida_star", 1_000), &g, |b, g| {
        b.iter(|| gantry(&IdaStar, black_box(g), goal))
    });
    group.finish();
}

/// criterion's macro generates a public function without docs; inside a private module it needs
/// none.
mod group {
    use super::{ida_star, lmt_p_t10, lmt_p_t10_interleaved};
    criterion::criterion_group!(benches, lmt_p_t10, lmt_p_t10_interleaved, ida_star);
}
/// One run of each Dijkstra on the 100k-node graph, each in its own never-inlined function, for
/// instruction counts that do not depend on machine load:
/// `PATHFIND_ONCE=1 valgrind --tool=callgrind --toggle-collect='*once_gantry*'
/// --toggle-collect='*once_pathfinding*' --toggle-collect='*once_petgraph*'
/// --toggle-collect='*once_floor*' target/release/deps/pathfind-<hash>`, then
/// `callgrind_annotate --inclusive=yes`.
fn once() {
    #[inline(never)]
    fn once_gantry(g: &Graph, goal: NodeId) -> Option<u64> {
        gantry(&Dijkstra, g, goal)
    }
    #[inline(never)]
    fn once_pathfinding(g: &Graph, goal: NodeId) -> Option<u64> {
        pathfinding_dijkstra(g, goal)
    }
    #[inline(never)]
    fn once_petgraph(g: &DiGraph<(), u64>, goal: NodeId) -> Option<u64> {
        petgraph_dijkstra(g, goal)
    }
    #[inline(never)]
    fn once_floor(g: &Graph, goal: NodeId) -> Option<u64> {
        csr_heap_dijkstra(g, goal)
    }
    let spec = RandomGraph::new(100_000, SEED);
    let g = spec.build().expect("random graph");
    let pg = petgraph_of(&spec);
    let goal = spec.goal();
    let d = [
        once_gantry(black_box(&g), goal),
        once_pathfinding(black_box(&g), goal),
        once_petgraph(black_box(&pg), goal),
        once_floor(black_box(&g), goal),
    ];
    assert!(d.iter().all(|x| *x == d[0] && x.is_some()), "{d:?}");
    println!("distance {:?} from all four", d[0]);
}

fn main() {
    if std::env::var_os("PATHFIND_ONCE").is_some() {
        once();
        return;
    }
    group::benches();
    Criterion::default().configure_from_args().final_summary();
}
