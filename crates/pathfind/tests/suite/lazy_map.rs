//! The lazily built waypoint map (§2.2.1, Fig. A.1–A.5) against fake collision oracles: the five
//! map states, a detour around one box, a long free detour against a short wait, a dead end that
//! needs backtracking, loops and dominated arrivals. Every test runs every strategy.
//!
//! The fakes model one gantry arm in the plane, positions in whole millimetres, each axis at
//! 1 mm/ms and both axes moving at once, so a straight move takes max(|dx|, |dy|) ms (the slower
//! axis is slowed to keep the move straight). Expected travel times are worked out by hand in
//! each test from that rule.

use std::cell::RefCell;

use gantry_pathfind::{
    plan, Blocked, Budget, Detour, Leg, MapOracle, Nanos, PlanConfig, PlanError, Route,
    SearchError, SearchStrategy, Straight, Waypoint,
};

const MS: Nanos = 1_000_000;

type P = (i64, i64);

fn travel(a: P, b: P) -> Nanos {
    a.0.abs_diff(b.0).max(a.1.abs_diff(b.1)) * MS
}

fn at(position: P, time_ms: u64) -> Waypoint<P> {
    Waypoint {
        position,
        time: time_ms * MS,
    }
}

fn config(strategy: SearchStrategy) -> PlanConfig {
    PlanConfig {
        strategy,
        budget: Budget {
            max_expansions: 10_000,
            max_time: None,
        },
    }
}

fn positions(route: &Route<P>) -> Vec<P> {
    route.stops.iter().map(|s| s.waypoint.position).collect()
}

/// Whether the segment a-b meets the closed box [lo, hi] (Liang–Barsky clipping).
fn segment_hits_box(a: P, b: P, lo: P, hi: P) -> bool {
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    let d = ((b.0 - a.0) as f64, (b.1 - a.1) as f64);
    for (p, q) in [
        (-d.0, (a.0 - lo.0) as f64),
        (d.0, (hi.0 - a.0) as f64),
        (-d.1, (a.1 - lo.1) as f64),
        (d.1, (hi.1 - a.1) as f64),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    t0 <= t1
}

/// Static boxes; evading points are the box corners pushed out by 1 mm, offered when the move
/// there is itself free. The blocker is the box's name.
struct Boxes {
    boxes: Vec<(&'static str, P, P)>,
    asked: RefCell<Vec<P>>,
}

impl Boxes {
    fn new(boxes: Vec<(&'static str, P, P)>) -> Self {
        Self {
            boxes,
            asked: RefCell::new(Vec::new()),
        }
    }

    fn first_hit(&self, a: P, b: P) -> Option<&(&'static str, P, P)> {
        self.boxes
            .iter()
            .find(|(_, lo, hi)| segment_hits_box(a, b, *lo, *hi))
    }
}

impl MapOracle<P> for Boxes {
    type Blocker = &'static str;

    fn straight(&self, from: &Waypoint<P>, goal: &P) -> Straight<&'static str> {
        self.asked.borrow_mut().push(from.position);
        match self.first_hit(from.position, *goal) {
            None => Straight::Free {
                travel: travel(from.position, *goal),
            },
            Some((name, _, _)) => Straight::Blocked(Blocked {
                collision_at: from.time,
                blocker: name,
            }),
        }
    }

    fn detours(&self, at: &Waypoint<P>, _blocked: &Blocked<&'static str>) -> Vec<Detour<P>> {
        let here = at.position;
        let mut out = Vec::new();
        for (_, lo, hi) in &self.boxes {
            for corner in [
                (lo.0 - 1, lo.1 - 1),
                (lo.0 - 1, hi.1 + 1),
                (hi.0 + 1, lo.1 - 1),
                (hi.0 + 1, hi.1 + 1),
            ] {
                if corner != here && self.first_hit(here, corner).is_none() {
                    out.push(Detour::Move {
                        to: corner,
                        travel: travel(here, corner),
                    });
                }
            }
        }
        out
    }

    fn lower_bound(&self, from: &P, goal: &P) -> Nanos {
        travel(*from, *goal)
    }
}

#[test]
fn map_state_1_no_connected_nodes_is_unreachable() {
    // A wall the resolver cannot offer any evading point for: no node connects to the start.
    struct Wall;
    impl MapOracle<P> for Wall {
        type Blocker = &'static str;
        fn straight(&self, from: &Waypoint<P>, _goal: &P) -> Straight<&'static str> {
            Straight::Blocked(Blocked {
                collision_at: from.time + 5 * MS,
                blocker: "wall at x = 5 mm",
            })
        }
        fn detours(&self, _: &Waypoint<P>, _: &Blocked<&'static str>) -> Vec<Detour<P>> {
            Vec::new()
        }
    }
    for s in SearchStrategy::ALL {
        let err = plan(&Wall, at((0, 0), 0), (10, 0), &config(s)).unwrap_err();
        let PlanError::Unreachable(why) = &err else {
            panic!("{s:?}: {err:?}")
        };
        assert_eq!(why.obstructions.len(), 1, "{s:?}");
        let o = &why.obstructions[0];
        assert_eq!(
            (o.blocker, o.evasions, o.collision_at, o.at),
            ("wall at x = 5 mm", 0, 5 * MS, at((0, 0), 0))
        );
        let text = err.to_string();
        assert!(
            text.contains("wall at x = 5 mm blocks the move from (0, 0)"),
            "{text}"
        );
        assert!(text.contains("no evading point avoids it"), "{text}");
    }
}

#[test]
fn map_state_2_start_is_goal_needs_no_move() {
    for s in SearchStrategy::ALL {
        let oracle = Boxes::new(vec![("box", (-5, -5), (5, 5))]);
        let start = at((20, 30), 7);
        let route = plan(&oracle, start, (20, 30), &config(s)).unwrap();
        assert_eq!(route.travel, 0, "{s:?}");
        assert_eq!(route.stops.len(), 1, "{s:?}");
        assert_eq!(route.stops[0].waypoint, start);
        assert_eq!(route.legs().count(), 0);
        assert!(
            oracle.asked.borrow().is_empty(),
            "{s:?}: no move was needed"
        );
    }
}

#[test]
fn map_state_3_free_straight_move_is_one_edge() {
    for s in SearchStrategy::ALL {
        let oracle = Boxes::new(vec![("box", (40, 40), (60, 60))]);
        let route = plan(&oracle, at((0, 0), 3), (100, 30), &config(s)).unwrap();
        // max(100, 30) mm at 1 mm/ms.
        assert_eq!(route.travel, 100 * MS, "{s:?}");
        assert_eq!(positions(&route), [(0, 0), (100, 30)], "{s:?}");
        assert_eq!(route.stops[1].leg, Leg::Straight);
        assert_eq!(route.stops[1].waypoint.time, 103 * MS);
        assert_eq!(route.legs().count(), 1);
    }
}

#[test]
fn map_state_4_detour_around_one_box_takes_the_cheapest() {
    // Box x 40..60, y -5..150 across the line y = 0. Below: (39,-6) and (61,-6) cost
    // 39 + 22 + 39 = 100 ms (lateral moves of 6 mm are hidden in the x travel). Above: 151 mm up
    // first, at least 151 + 22 + 151 ms. Neither (39,-6) nor (61,-6) sees the goal or the start
    // past the box, so the route needs both corners.
    for s in SearchStrategy::ALL {
        let oracle = Boxes::new(vec![("box", (40, -5), (60, 150))]);
        let route = plan(&oracle, at((0, 0), 0), (100, 0), &config(s)).unwrap();
        assert_eq!(route.travel, 100 * MS, "{s:?}");
        assert_eq!(
            positions(&route),
            [(0, 0), (39, -6), (61, -6), (100, 0)],
            "{s:?}"
        );
        let legs: Vec<Leg> = route.stops.iter().map(|s| s.leg).collect();
        assert_eq!(legs, [Leg::Start, Leg::Evade, Leg::Evade, Leg::Straight]);
        let times: Vec<Nanos> = route.stops.iter().map(|s| s.waypoint.time).collect();
        assert_eq!(times, [0, 39 * MS, 61 * MS, 100 * MS], "{s:?}");
    }
}

#[test]
fn map_state_5_start_and_goal_not_connected_names_the_blockers() {
    // The goal (100, 0) sits inside a ring of boxes: every corner of the ring leads only to
    // further blocked moves, never to the goal.
    for s in SearchStrategy::ALL {
        let oracle = Boxes::new(vec![
            ("west wall", (80, -20), (85, 20)),
            ("east wall", (115, -20), (120, 20)),
            ("north wall", (80, 15), (120, 20)),
            ("south wall", (80, -20), (120, -15)),
        ]);
        let err = plan(&oracle, at((0, 0), 0), (100, 0), &config(s)).unwrap_err();
        let PlanError::Unreachable(why) = &err else {
            panic!("{s:?}: {err:?}")
        };
        assert_eq!(why.obstructions[0].blocker, "west wall", "{s:?}");
        assert!(why.obstructions[0].evasions > 0, "{s:?}");
        assert!(why.obstructions.iter().all(|o| o.blocker.ends_with("wall")));
        assert!(why.blocked_moves >= why.obstructions.len());
        let text = err.to_string();
        assert!(
            text.contains("west wall blocks the move from (0, 0)")
                && text.contains("detours lead only to dead ends"),
            "{text}"
        );
    }
}

/// Another arm parks in the corridor y = 0 at x = 50 until `free_at`; a move along the corridor
/// that would reach x = 50 earlier collides. The resolver offers to wait until the arm has gone,
/// or to evade over the bypass point (50, 100), off the corridor.
struct Corridor {
    free_at: Nanos,
}

impl MapOracle<P> for Corridor {
    type Blocker = &'static str;

    fn straight(&self, from: &Waypoint<P>, goal: &P) -> Straight<&'static str> {
        let (x, y) = from.position;
        let reach = from.time + x.abs_diff(50) * MS;
        if y == 0 && x < 50 && reach < self.free_at {
            Straight::Blocked(Blocked {
                collision_at: reach,
                blocker: "arm 2 parked at x = 50 mm",
            })
        } else {
            Straight::Free {
                travel: travel(from.position, *goal),
            }
        }
    }

    fn detours(&self, at: &Waypoint<P>, blocked: &Blocked<&'static str>) -> Vec<Detour<P>> {
        vec![
            Detour::Wait {
                duration: self.free_at - blocked.collision_at,
            },
            Detour::Move {
                to: (50, 100),
                travel: travel(at.position, (50, 100)),
            },
        ]
    }

    fn lower_bound(&self, from: &P, goal: &P) -> Nanos {
        travel(*from, *goal)
    }
}

#[test]
fn lazy_map_short_wait_beats_long_free_detour() {
    // The corridor is free at 80 ms: reaching x = 50 at 50 ms means waiting 30 ms first, then
    // 100 ms straight: 130 ms, against 100 + 100 ms over the bypass.
    for s in SearchStrategy::ALL {
        let route = plan(
            &Corridor { free_at: 80 * MS },
            at((0, 0), 0),
            (100, 0),
            &config(s),
        );
        let route = route.unwrap();
        assert_eq!(route.travel, 130 * MS, "{s:?}");
        let stops: Vec<(P, Nanos, Leg)> = route
            .stops
            .iter()
            .map(|s| (s.waypoint.position, s.waypoint.time / MS, s.leg))
            .collect();
        assert_eq!(
            stops,
            [
                ((0, 0), 0, Leg::Start),
                ((0, 0), 30, Leg::Wait),
                ((100, 0), 130, Leg::Straight)
            ],
            "{s:?}"
        );
    }
}

#[test]
fn lazy_map_long_free_detour_beats_long_wait() {
    // Free only at 400 ms: waiting costs 350 + 100 ms, the bypass 100 + 100 ms.
    for s in SearchStrategy::ALL {
        let route = plan(
            &Corridor { free_at: 400 * MS },
            at((0, 0), 0),
            (100, 0),
            &config(s),
        );
        let route = route.unwrap();
        assert_eq!(route.travel, 200 * MS, "{s:?}");
        assert_eq!(positions(&route), [(0, 0), (50, 100), (100, 0)], "{s:?}");
        assert_eq!(route.stops[1].leg, Leg::Evade);
    }
}

#[test]
fn lazy_map_arrival_time_changes_the_answer() {
    // The same start position later in time: the corridor is already free, one straight edge.
    for s in SearchStrategy::ALL {
        let route = plan(
            &Corridor { free_at: 80 * MS },
            at((0, 0), 40),
            (100, 0),
            &config(s),
        );
        let route = route.unwrap();
        assert_eq!(route.travel, 100 * MS, "{s:?}");
        assert_eq!(positions(&route), [(0, 0), (100, 0)], "{s:?}");
    }
}

/// The cheap evading point (10, 5) is a dead end (a pit no detour avoids); only the dearer one,
/// (0, 60), sees the goal.
struct DeadEnd {
    asked: RefCell<Vec<P>>,
}

impl MapOracle<P> for DeadEnd {
    type Blocker = &'static str;

    fn straight(&self, from: &Waypoint<P>, goal: &P) -> Straight<&'static str> {
        self.asked.borrow_mut().push(from.position);
        let blocker = match from.position {
            (0, 0) => "gate",
            (10, 5) => "pit",
            _ => {
                return Straight::Free {
                    travel: travel(from.position, *goal),
                }
            }
        };
        Straight::Blocked(Blocked {
            collision_at: from.time,
            blocker,
        })
    }

    fn detours(&self, at: &Waypoint<P>, _: &Blocked<&'static str>) -> Vec<Detour<P>> {
        if at.position != (0, 0) {
            return Vec::new();
        }
        [(10, 5), (0, 60)]
            .into_iter()
            .map(|to| Detour::Move {
                to,
                travel: travel(at.position, to),
            })
            .collect()
    }

    fn lower_bound(&self, from: &P, goal: &P) -> Nanos {
        travel(*from, *goal)
    }
}

#[test]
fn lazy_map_dead_end_needs_backtracking() {
    // Via (10, 5): 10 ms, then stuck. Via (0, 60): 60 + 100 = 160 ms.
    for s in SearchStrategy::ALL {
        let oracle = DeadEnd {
            asked: RefCell::new(Vec::new()),
        };
        let route = plan(&oracle, at((0, 0), 0), (100, 0), &config(s)).unwrap();
        assert_eq!(route.travel, 160 * MS, "{s:?}");
        assert_eq!(positions(&route), [(0, 0), (0, 60), (100, 0)], "{s:?}");
        let asked = oracle.asked.borrow();
        let dead = asked.iter().position(|&p| p == (10, 5));
        let good = asked.iter().position(|&p| p == (0, 60));
        assert!(
            dead < good && dead.is_some(),
            "{s:?}: the cheap dead end is tried first and left again: {asked:?}"
        );
    }
}

/// Two evading points that only lead to each other: A = (0, 0) and B = (10, 0).
struct PingPong {
    dominance: bool,
}

impl MapOracle<P> for PingPong {
    type Blocker = &'static str;

    fn straight(&self, from: &Waypoint<P>, _goal: &P) -> Straight<&'static str> {
        Straight::Blocked(Blocked {
            collision_at: from.time,
            blocker: "fence",
        })
    }

    fn detours(&self, at: &Waypoint<P>, _: &Blocked<&'static str>) -> Vec<Detour<P>> {
        let to = if at.position == (0, 0) {
            (10, 0)
        } else {
            (0, 0)
        };
        vec![Detour::Move {
            to,
            travel: 10 * MS,
        }]
    }

    fn free_window(&self, _at: &Waypoint<P>) -> Option<u64> {
        self.dominance.then_some(0)
    }
}

#[test]
fn lazy_map_loop_is_detected_by_dominance() {
    // A@0 -> B@10 -> A@20: A@20 arrives later than the expanded A@0 and is dropped, so the
    // search ends with "unreachable" after the two real states.
    for s in SearchStrategy::ALL {
        let err = plan(
            &PingPong { dominance: true },
            at((0, 0), 0),
            (100, 0),
            &config(s),
        )
        .unwrap_err();
        let PlanError::Unreachable(why) = err else {
            panic!("{s:?}: {err:?}")
        };
        assert!(why.dominated >= 1, "{s:?}: {why:?}");
        assert!(why.expanded < 100, "{s:?}: {why:?}");
        assert!(why.obstructions.iter().all(|o| o.blocker == "fence"));
    }
}

#[test]
fn lazy_map_loop_without_dominance_ends_at_the_budget() {
    // Every arrival time is a new state, so the loop is endless; the budget ends it.
    for s in SearchStrategy::ALL {
        let err = plan(
            &PingPong { dominance: false },
            at((0, 0), 0),
            (100, 0),
            &config(s),
        )
        .unwrap_err();
        assert_eq!(
            err,
            PlanError::Search(SearchError::ExpansionBudget { limit: 10_000 }),
            "{s:?}"
        );
        assert!(err.to_string().contains("raise `Budget::max_expansions`"));
    }
}

/// From S the resolver offers a fast and a slow evading point that both lead to E.
struct TwoWays;

impl MapOracle<P> for TwoWays {
    type Blocker = &'static str;

    fn straight(&self, from: &Waypoint<P>, goal: &P) -> Straight<&'static str> {
        if from.position == (20, 20) {
            Straight::Free {
                travel: travel(from.position, *goal),
            }
        } else {
            Straight::Blocked(Blocked {
                collision_at: from.time,
                blocker: "crate",
            })
        }
    }

    fn detours(&self, at: &Waypoint<P>, _: &Blocked<&'static str>) -> Vec<Detour<P>> {
        let steps: &[(P, u64)] = match at.position {
            // (0, 10) is slow to reach: 30 ms for 10 mm (say, a slow axis).
            (0, 0) => &[((10, 0), 10), ((0, 10), 30)],
            _ => &[((20, 20), 20)],
        };
        steps
            .iter()
            .map(|&(to, ms)| Detour::Move {
                to,
                travel: ms * MS,
            })
            .collect()
    }

    fn lower_bound(&self, from: &P, goal: &P) -> Nanos {
        travel(*from, *goal)
    }
}

#[test]
fn lazy_map_later_arrival_at_same_place_is_dominated() {
    // E = (20, 20) is reached at 30 ms via (10, 0) and at 50 ms via (0, 10); from E the goal
    // (100, 0) is 80 ms away: 110 ms in all. Dijkstra settles E@50 before the goal (50 < 110)
    // and must drop it as dominated by E@30.
    for s in SearchStrategy::ALL {
        let route = plan(&TwoWays, at((0, 0), 0), (100, 0), &config(s)).unwrap();
        assert_eq!(route.travel, 110 * MS, "{s:?}");
        assert_eq!(
            positions(&route),
            [(0, 0), (10, 0), (20, 20), (100, 0)],
            "{s:?}"
        );
        if s == SearchStrategy::Dijkstra {
            assert_eq!(route.dominated, 1);
        }
    }
}

/// [`TwoWays`] with lazily checked detours: the fast way's last move, (10, 0) → E, turns out to be
/// blocked when E is expanded; every check is counted.
struct TwoWaysLazy {
    checks: std::cell::Cell<usize>,
}

impl MapOracle<P> for TwoWaysLazy {
    type Blocker = &'static str;

    fn straight(&self, from: &Waypoint<P>, goal: &P) -> Straight<&'static str> {
        TwoWays.straight(from, goal)
    }

    fn detours(&self, at: &Waypoint<P>, blocked: &Blocked<&'static str>) -> Vec<Detour<P>> {
        TwoWays.detours(at, blocked)
    }

    fn lower_bound(&self, from: &P, goal: &P) -> Nanos {
        travel(*from, *goal)
    }

    fn arrival_valid(&self, at: &Waypoint<P>) -> bool {
        self.checks.set(self.checks.get() + 1);
        // E at 30 ms is the arrival from (10, 0): that move is blocked.
        !(at.position == (20, 20) && at.time == 30 * MS)
    }
}

#[test]
fn lazy_map_invalid_arrival_does_not_dominate_a_valid_later_one() {
    // E@30 (via (10, 0)) is invalid, E@50 (via (0, 10)) is valid: the route goes the slow way,
    // 50 + 80 = 130 ms, for every strategy; with dominance E@30 must not shadow E@50.
    for s in SearchStrategy::ALL {
        let oracle = TwoWaysLazy {
            checks: std::cell::Cell::new(0),
        };
        let route = plan(&oracle, at((0, 0), 0), (100, 0), &config(s)).unwrap();
        assert_eq!(route.travel, 130 * MS, "{s:?}");
        assert_eq!(
            positions(&route),
            [(0, 0), (0, 10), (20, 20), (100, 0)],
            "{s:?}"
        );
        // Only expanded evading arrivals are checked: (10, 0), (0, 10), E@30, E@50 at most.
        assert!(
            oracle.checks.get() <= 4 || s == SearchStrategy::IdaStar,
            "{s:?}: {}",
            oracle.checks.get()
        );
    }
}

/// A time-dependent oracle drawn from a seed: on `positions` abstract places, whether the straight
/// move is free, which evading points exist and what they cost change every `period` time units,
/// until `calm` from which every straight move is free. Waits until the next change and until
/// `calm` are always offered. Dominance is off (`free_window` is `None`), so the search must be
/// exact on any such oracle.
struct Shifting {
    seed: u64,
    positions: u8,
    period: Nanos,
    calm: Nanos,
}

impl Shifting {
    fn roll(&self, a: u64, b: u64, c: u64) -> u64 {
        let mut z = self.seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (b << 20) ^ (c << 40);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

impl MapOracle<u8> for Shifting {
    type Blocker = String;

    fn straight(&self, from: &Waypoint<u8>, goal: &u8) -> Straight<String> {
        let phase = from.time / self.period;
        let p = u64::from(from.position);
        if from.time >= self.calm || self.roll(p, phase, 1).is_multiple_of(6) {
            Straight::Free {
                travel: 5 + self.roll(p, u64::from(*goal), 2) % 36,
            }
        } else {
            Straight::Blocked(Blocked {
                collision_at: from.time,
                blocker: format!("obstacle {} in phase {phase}", self.roll(p, phase, 3) % 4),
            })
        }
    }

    fn detours(&self, at: &Waypoint<u8>, _: &Blocked<String>) -> Vec<Detour<u8>> {
        let phase = at.time / self.period;
        let p = u64::from(at.position);
        let mut out = vec![Detour::Wait {
            duration: self.period - at.time % self.period,
        }];
        if at.time < self.calm {
            out.push(Detour::Wait {
                duration: self.calm - at.time,
            });
        }
        for q in 0..self.positions {
            let r = self.roll(p * 31 + u64::from(q), phase, 4);
            if q != at.position && r.is_multiple_of(2) {
                out.push(Detour::Move {
                    to: q,
                    travel: 1 + (r >> 8) % 10,
                });
            }
        }
        out
    }

    fn lower_bound(&self, from: &u8, goal: &u8) -> Nanos {
        // Every move and wait takes at least 1.
        Nanos::from(from != goal)
    }

    fn free_window(&self, _: &Waypoint<u8>) -> Option<u64> {
        None
    }
}

/// The reference: every state reachable before `horizon`, expanded by the rules of §2.2.1 written
/// out again here (straight move if free, else the detours), as an explicit petgraph graph, and
/// petgraph's Dijkstra to the cheapest arrival at the goal.
fn exhaustive(oracle: &Shifting, start: Waypoint<u8>, goal: u8, horizon: Nanos) -> Option<Nanos> {
    use petgraph::graph::{DiGraph, NodeIndex};
    use std::collections::HashMap;
    let mut graph = DiGraph::<(u8, Nanos), Nanos>::new();
    let mut index: HashMap<(u8, Nanos, bool), NodeIndex> = HashMap::new();
    let root = graph.add_node((start.position, start.time));
    index.insert((start.position, start.time, false), root);
    let mut todo = vec![(start, root)];
    while let Some((here, at)) = todo.pop() {
        if here.position == goal {
            continue;
        }
        let steps: Vec<(u8, Nanos, bool)> = match oracle.straight(&here, &goal) {
            Straight::Free { travel } => vec![(goal, travel, false)],
            Straight::Blocked(b) => oracle
                .detours(&here, &b)
                .into_iter()
                .map(|d| match d {
                    Detour::Move { to, travel } => (to, travel, false),
                    Detour::Wait { duration } => (here.position, duration, true),
                })
                .collect(),
        };
        for (to, cost, wait) in steps {
            let time = here.time + cost;
            if time > horizon {
                continue;
            }
            let next = *index.entry((to, time, wait)).or_insert_with(|| {
                let n = graph.add_node((to, time));
                todo.push((Waypoint { position: to, time }, n));
                n
            });
            graph.add_edge(at, next, cost);
        }
    }
    let dist = petgraph::algo::dijkstra(&graph, root, None, |e| *e.weight());
    dist.iter()
        .filter(|(n, _)| graph[**n].0 == goal)
        .map(|(_, d)| *d)
        .min()
}

#[test]
fn lazy_map_random_time_dependent_oracles_match_exhaustive_search() {
    for seed in 0..48u64 {
        let oracle = Shifting {
            seed,
            positions: 8,
            period: 7,
            calm: 120,
        };
        let start = Waypoint {
            position: 0,
            time: seed % 5,
        };
        let goal = 7;
        // Waiting until `calm` and moving straight ends by calm + 40: nothing later can be part
        // of a cheapest route.
        let horizon = oracle.calm + 40;
        let expected = exhaustive(&oracle, start, goal, horizon).expect("calm makes it reachable");
        for s in SearchStrategy::ALL {
            let config = PlanConfig {
                strategy: s,
                budget: Budget {
                    max_expansions: 500_000,
                    max_time: None,
                },
            };
            let route = plan(&oracle, start, goal, &config)
                .unwrap_or_else(|e| panic!("{s:?}, seed {seed}: {e}"));
            assert_eq!(route.travel, expected, "{s:?}, seed {seed}");
            let last = route.stops.last().expect("a stop");
            assert_eq!(last.waypoint.time, start.time + expected);
        }
    }
}
