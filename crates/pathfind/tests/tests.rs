//! The crate's one integration-test binary (one link on a 2-core machine); each module covers one
//! area: the LMT graphs of §9.1.1, the LMT-P-T10 random graphs, the lazy waypoint map with a fake
//! collision oracle, and bounded work.

/// Defines one `#[test]` per strategy for a case `fn(SearchStrategy)`, with the names given, so every
/// strategy runs every case and the test-plan report shows each.
macro_rules! every_strategy {
    ($($case:ident => [$d:ident, $a:ident, $i:ident, $f:ident];)*) => {$(
        #[test]
        fn $d() {
            $case(gantry_pathfind::SearchStrategy::Dijkstra)
        }
        #[test]
        fn $a() {
            $case(gantry_pathfind::SearchStrategy::AStar)
        }
        #[test]
        fn $i() {
            $case(gantry_pathfind::SearchStrategy::IdaStar)
        }
        #[test]
        fn $f() {
            $case(gantry_pathfind::SearchStrategy::Fringe)
        }
    )*};
}

#[path = "suite/budget.rs"]
mod budget;
#[path = "suite/lazy_map.rs"]
mod lazy_map;
#[path = "suite/lmt.rs"]
mod lmt;
#[path = "suite/random_graphs.rs"]
mod random_graphs;
