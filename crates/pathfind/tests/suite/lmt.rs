//! LMT-T01..LMT-T09 (§9.1.1) on explicit graphs, every strategy on every case.
//!
//! The thesis' figures with the edge weights did not survive in the text, so each graph here is
//! built to yield exactly the stated shortest paths and distances, with decoy edges that are
//! strictly (or, for the tie cases, equally) worse; crates/pathfind/test-plan.toml lists them.
//! Each result is checked three ways: the cost equals the thesis' distance, the path is one the
//! thesis lists, and the edge costs along the returned path, looked up in the graph, add up to
//! the returned cost.

use gantry_pathfind::{Budget, Graph, NodeId, SearchError, SearchStrategy};

/// Node id of a letter: 'A' is 0.
fn id(name: char) -> NodeId {
    name as NodeId - 'A' as NodeId
}

/// A graph over the nodes `A..=last` from lettered edges.
fn graph(last: char, edges: &[(char, char, u64)]) -> Graph {
    let edges: Vec<_> = edges.iter().map(|&(a, b, c)| (id(a), id(b), c)).collect();
    Graph::from_edges(id(last) as usize + 1, &edges).expect("valid LMT graph")
}

fn letters(path: &[NodeId]) -> String {
    path.iter()
        .map(|&n| char::from_u32('A' as u32 + n).unwrap_or('?'))
        .collect()
}

/// Runs `strategy` from `start` to `goal` and checks distance and path as described above.
fn expect_path(
    g: &Graph,
    strategy: SearchStrategy,
    start: char,
    goal: char,
    distance: u64,
    paths: &[&str],
) {
    let found = g
        .shortest_path(&strategy, id(start), id(goal), &Budget::default())
        .unwrap_or_else(|e| panic!("{strategy:?}: {e}"));
    let got = letters(&found.path);
    assert_eq!(found.cost, distance, "{strategy:?}: distance of {got}");
    assert!(
        paths.contains(&got.as_str()),
        "{strategy:?}: path {got} is none of {paths:?}"
    );
    let walked: u64 = found
        .path
        .windows(2)
        .map(|w| g.edge_cost(w[0], w[1]).expect("path follows edges"))
        .sum();
    assert_eq!(walked, found.cost, "{strategy:?}: edge costs along {got}");
}

fn expect_no_path(g: &Graph, strategy: SearchStrategy, start: char, goal: char) {
    let result = g.shortest_path(&strategy, id(start), id(goal), &Budget::default());
    assert!(
        matches!(result, Err(SearchError::NoPath { .. })),
        "{strategy:?}: expected no path, got {result:?}"
    );
}

/// LMT-T05's graph (also used by LMT-T04). Shortest: C 3 (A-C), D 7 (A-D), G 9 (A-C-G),
/// B 18 (A-C-G-B), E 19 (A-D-E), F 30 (A-D-E-F). Decoys, each strictly worse: A-B 20,
/// A-G 10, D-B 12 (19), C-E 17 (20), G-F 22 (31), B-F 13 (31), E-C 1 (back edge).
fn t05_graph() -> Graph {
    graph(
        'G',
        &[
            ('A', 'C', 3),
            ('A', 'D', 7),
            ('C', 'G', 6),
            ('G', 'B', 9),
            ('D', 'E', 12),
            ('E', 'F', 11),
            ('A', 'B', 20),
            ('A', 'G', 10),
            ('D', 'B', 12),
            ('C', 'E', 17),
            ('G', 'F', 22),
            ('B', 'F', 13),
            ('E', 'C', 1),
        ],
    )
}

fn t01(s: SearchStrategy) {
    let empty = Graph::from_edges(0, &[]).expect("empty graph");
    assert_eq!(
        empty.shortest_path(&s, 0, 0, &Budget::default()),
        Err(SearchError::EmptyMap)
    );
}

fn t02(s: SearchStrategy) {
    // One waypoint A; the goal B is not part of the map.
    expect_no_path(&graph('A', &[]), s, 'A', 'B');
}

fn t03(s: SearchStrategy) {
    expect_path(&graph('A', &[]), s, 'A', 'A', 0, &["A"]);
}

fn t04(s: SearchStrategy) {
    // The goal H is not one of A..G.
    expect_no_path(&t05_graph(), s, 'A', 'H');
}

fn t05_b(s: SearchStrategy) {
    expect_path(&t05_graph(), s, 'A', 'B', 18, &["ACGB"]);
}
fn t05_c(s: SearchStrategy) {
    expect_path(&t05_graph(), s, 'A', 'C', 3, &["AC"]);
}
fn t05_d(s: SearchStrategy) {
    expect_path(&t05_graph(), s, 'A', 'D', 7, &["AD"]);
}
fn t05_e(s: SearchStrategy) {
    expect_path(&t05_graph(), s, 'A', 'E', 19, &["ADE"]);
}
fn t05_f(s: SearchStrategy) {
    expect_path(&t05_graph(), s, 'A', 'F', 30, &["ADEF"]);
}
fn t05_g(s: SearchStrategy) {
    expect_path(&t05_graph(), s, 'A', 'G', 9, &["ACG"]);
}

fn t06(s: SearchStrategy) {
    // C is only entered from A; F reaches D and E, and F-E-D-F is a loop.
    let g = graph(
        'F',
        &[
            ('A', 'B', 2),
            ('A', 'C', 4),
            ('B', 'D', 1),
            ('C', 'D', 5),
            ('D', 'F', 3),
            ('F', 'E', 2),
            ('E', 'D', 1),
        ],
    );
    expect_no_path(&g, s, 'F', 'C');
    // The same graph does connect A to C, so the failure above is about reachability only.
    expect_path(&g, s, 'A', 'C', 4, &["AC"]);
}

fn t07(s: SearchStrategy) {
    let g = graph(
        'D',
        &[
            ('A', 'B', 2),
            ('B', 'D', 3),
            ('A', 'C', 1),
            ('C', 'D', 4),
            ('A', 'D', 6),
            ('B', 'C', 2),
        ],
    );
    expect_path(&g, s, 'A', 'D', 5, &["ABD", "ACD"]);
}

fn t08(s: SearchStrategy) {
    // Five routes of 9 to J; decoys A-J 10, B-H 3 (10), G-I 1 (10).
    let g = graph(
        'J',
        &[
            ('A', 'B', 3),
            ('B', 'G', 3),
            ('G', 'J', 3),
            ('A', 'C', 2),
            ('C', 'H', 3),
            ('A', 'D', 1),
            ('D', 'H', 4),
            ('A', 'E', 3),
            ('E', 'H', 2),
            ('H', 'J', 4),
            ('A', 'F', 4),
            ('F', 'I', 2),
            ('I', 'J', 3),
            ('A', 'J', 10),
            ('B', 'H', 3),
            ('G', 'I', 1),
        ],
    );
    expect_path(
        &g,
        s,
        'A',
        'J',
        9,
        &["ABGJ", "ACHJ", "ADHJ", "AEHJ", "AFIJ"],
    );
}

/// LMT-T09: five parallel routes of four hops, A -> B..F -> G..K -> L..P -> Q, every edge 2
/// (8 per route) except one edge of 1 on the route `cheap` (the column 0..5), which alone costs
/// 7. Cross edges `G..K -> L..P` to the neighbouring column (cost 2) add more routes of equal
/// hop count, none through the cheap edge.
fn t09_graph(cheap: usize) -> Graph {
    let layer = |l: usize, col: usize| (b'B' + (5 * l + col) as u8) as char;
    let mut edges = Vec::new();
    for col in 0..5 {
        edges.push(('A', layer(0, col), 2));
        edges.push((layer(0, col), layer(1, col), 2));
        edges.push((
            layer(1, col),
            layer(2, col),
            if col == cheap { 1 } else { 2 },
        ));
        edges.push((layer(2, col), 'Q', 2));
        if col + 1 < 5 {
            edges.push((layer(1, col + 1), layer(2, col), 2));
        }
    }
    graph('Q', &edges)
}

fn t09_1(s: SearchStrategy) {
    expect_path(&t09_graph(2), s, 'A', 'Q', 7, &["ADINQ"]);
}
fn t09_2(s: SearchStrategy) {
    expect_path(&t09_graph(1), s, 'A', 'Q', 7, &["ACHMQ"]);
}
fn t09_3(s: SearchStrategy) {
    expect_path(&t09_graph(3), s, 'A', 'Q', 7, &["AEJOQ"]);
}

every_strategy! {
    t01 => [lmt_t01_no_nodes_dijkstra, lmt_t01_no_nodes_astar, lmt_t01_no_nodes_ida_star, lmt_t01_no_nodes_fringe];
    t02 => [lmt_t02_one_node_goal_missing_dijkstra, lmt_t02_one_node_goal_missing_astar, lmt_t02_one_node_goal_missing_ida_star, lmt_t02_one_node_goal_missing_fringe];
    t03 => [lmt_t03_root_is_goal_dijkstra, lmt_t03_root_is_goal_astar, lmt_t03_root_is_goal_ida_star, lmt_t03_root_is_goal_fringe];
    t04 => [lmt_t04_goal_missing_dijkstra, lmt_t04_goal_missing_astar, lmt_t04_goal_missing_ida_star, lmt_t04_goal_missing_fringe];
    t05_b => [lmt_t05_01_goal_b_dijkstra, lmt_t05_01_goal_b_astar, lmt_t05_01_goal_b_ida_star, lmt_t05_01_goal_b_fringe];
    t05_c => [lmt_t05_02_goal_c_dijkstra, lmt_t05_02_goal_c_astar, lmt_t05_02_goal_c_ida_star, lmt_t05_02_goal_c_fringe];
    t05_d => [lmt_t05_03_goal_d_dijkstra, lmt_t05_03_goal_d_astar, lmt_t05_03_goal_d_ida_star, lmt_t05_03_goal_d_fringe];
    t05_e => [lmt_t05_04_goal_e_dijkstra, lmt_t05_04_goal_e_astar, lmt_t05_04_goal_e_ida_star, lmt_t05_04_goal_e_fringe];
    t05_f => [lmt_t05_05_goal_f_dijkstra, lmt_t05_05_goal_f_astar, lmt_t05_05_goal_f_ida_star, lmt_t05_05_goal_f_fringe];
    t05_g => [lmt_t05_06_goal_g_dijkstra, lmt_t05_06_goal_g_astar, lmt_t05_06_goal_g_ida_star, lmt_t05_06_goal_g_fringe];
    t06 => [lmt_t06_goal_unreachable_dijkstra, lmt_t06_goal_unreachable_astar, lmt_t06_goal_unreachable_ida_star, lmt_t06_goal_unreachable_fringe];
    t07 => [lmt_t07_two_equal_paths_dijkstra, lmt_t07_two_equal_paths_astar, lmt_t07_two_equal_paths_ida_star, lmt_t07_two_equal_paths_fringe];
    t08 => [lmt_t08_five_equal_paths_dijkstra, lmt_t08_five_equal_paths_astar, lmt_t08_five_equal_paths_ida_star, lmt_t08_five_equal_paths_fringe];
    t09_1 => [lmt_t09_path_1_dijkstra, lmt_t09_path_1_astar, lmt_t09_path_1_ida_star, lmt_t09_path_1_fringe];
    t09_2 => [lmt_t09_path_2_dijkstra, lmt_t09_path_2_astar, lmt_t09_path_2_ida_star, lmt_t09_path_2_fringe];
    t09_3 => [lmt_t09_path_3_dijkstra, lmt_t09_path_3_astar, lmt_t09_path_3_ida_star, lmt_t09_path_3_fringe];
}
