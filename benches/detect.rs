//! Benches of gantry-detect side by side with parry3d (f64) on the same pairs.
//!
//! * `five_bodies/*` — the thesis' five-robot figure (§3.2.5: 3 µs to compute the collision moments
//!   with the other devices): five arms on one x rail, linear motions over 2 s. `ours_1v4` is one
//!   query of the middle arm against the four committed others; `parry_1v4` runs `cast_shapes` on the
//!   same four pairs. `ours_all` / `parry_all` do it for every arm (5 queries; 20 ordered pairs for
//!   parry). `ours_1v4_trapezoid` is the same query with time-optimal trapezoidal profiles (parry's
//!   shape cast cannot represent them).
//! * `static_boxes/*/N` — one moving tip against N static labware boxes on a grid (constant density,
//!   so the number k of boxes near the path stays the same): ours (sorted lists, binary search) against
//!   parry with a swept-box prefilter (`Aabb::intersects` on every box, `cast_shapes` on the
//!   survivors). N = 10 … 100 000 shows the growth.
//!
//! Every scenario's first contact is checked against parry before timing. RNG: SplitMix64, fixed
//! seed. Run: `cargo bench --bench detect -- --warm-up-time 1 --measurement-time 2`; figures go to
//! docs/performance.md (## detect).
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use std::hint::black_box;
use std::time::Instant;

use criterion::{criterion_group, BenchmarkId, Criterion};
use gantry_detect::{CollisionDetector, CollisionMoment, OwnMotion, SweepPrune, Window};
use gantry_geometry::motion::{AxisMotion, BodyMotion, Segment};
use gantry_geometry::profile::{Coordination, Kinematics, MultiAxisMove};
use gantry_geometry::{Aabb, AxisLimits, Body, BodyId, Object, Scene};
use parry3d_f64::bounding_volume::{Aabb as PAabb, BoundingVolume};
use parry3d_f64::na::{Isometry3, Point3, Vector3};
use parry3d_f64::query::{cast_shapes, ShapeCastOptions};
use parry3d_f64::shape::Cuboid;

const SEED: u64 = 0x0de7_ec70;

/// SplitMix64: a tiny seeded generator so the bench needs no extra dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

const LIMITS: AxisLimits = AxisLimits {
    range: [-100_000.0, 100_000.0],
    v_max: 800.0,
    a_max: 2000.0,
};

fn body(id: &str, mount: [f64; 3], size: [f64; 3]) -> Body {
    Body {
        id: id.into(),
        parent: None,
        mount,
        shape: Aabb::from_corners([0.0; 3], size),
        clearance: 0.0,
        axes: [Some(LIMITS); 3],
        home: [0.0; 3],
        gripper: false,
        channel: false,
        tip_grid: None,
        max_spacing: None,
        merged_range: [[0.0; 2]; 3],
    }
}

fn scene(objects: Vec<Object>, bodies: Vec<Body>) -> Scene {
    let mut s = Scene {
        name: "bench".into(),
        deck: Aabb::from_corners([-100_000.0; 3], [100_000.0; 3]),
        objects,
        bodies,
    };
    s.compute_merged_ranges();
    s
}

/// Own-axis linear motion from `from` to `to` over [0, T].
fn linear(from: [f64; 3], to: [f64; 3], t: f64) -> BodyMotion {
    BodyMotion::from_axes(std::array::from_fn(|i| {
        AxisMotion::new(vec![Segment::new(
            0.0,
            t,
            [from[i], (to[i] - from[i]) / t, 0.0, 0.0],
        )])
        .expect("valid segment")
    }))
}

/// A parry cuboid with its centre and velocity for a box of `size` whose min corner starts at
/// `min` and moves with `vel`.
struct PMover {
    shape: Cuboid,
    pos: Isometry3<f64>,
    vel: Vector3<f64>,
}

fn pmover(min: [f64; 3], size: [f64; 3], vel: [f64; 3]) -> PMover {
    PMover {
        shape: Cuboid::new(Vector3::new(size[0] / 2.0, size[1] / 2.0, size[2] / 2.0)),
        pos: Isometry3::translation(
            min[0] + size[0] / 2.0,
            min[1] + size[1] / 2.0,
            min[2] + size[2] / 2.0,
        ),
        vel: Vector3::new(vel[0], vel[1], vel[2]),
    }
}

fn cast(a: &PMover, b: &PMover, t: f64) -> Option<f64> {
    let options = ShapeCastOptions {
        max_time_of_impact: t,
        target_distance: 0.0,
        stop_at_penetration: true,
        compute_impact_geometry_on_penetration: false,
    };
    cast_shapes(&a.pos, &a.vel, &a.shape, &b.pos, &b.vel, &b.shape, options)
        .ok()
        .flatten()
        .map(|h| h.time_of_impact)
}

/// Interleaved timing of ours against the peer: alternating batches of about 2 ms each, so that load
/// from other processes on the shared machine hits both alike. Prints the best and median time per
/// call of each and the median of the per-round ratios (peer / ours). Under `cargo test --benches`
/// (no `--bench` flag) each closure just runs once.
fn paired(name: &str, mut ours: impl FnMut(), mut peer: impl FnMut()) {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if !args.iter().any(|a| a == "--bench") {
        ours();
        peer();
        return;
    }
    // Honour a criterion name filter (plain substring; `$` and `^` ignored).
    let mut skip_value = false;
    for a in &args {
        if skip_value {
            skip_value = false;
            continue;
        }
        if a.starts_with("--") {
            skip_value = !a.contains('=') && a != "--bench";
            continue;
        }
        let f = a.trim_start_matches('^').trim_end_matches('$');
        if !name.contains(f) {
            return;
        }
    }
    let per_call = |f: &mut dyn FnMut(), n: usize| {
        let t = Instant::now();
        for _ in 0..n {
            f();
        }
        t.elapsed().as_nanos() as f64 / n as f64
    };
    let batch = |f: &mut dyn FnMut()| ((2e6 / per_call(f, 10).max(1.0)) as usize).max(1);
    let (na, nb) = (batch(&mut ours), batch(&mut peer));
    let (mut a, mut b, mut r) = (vec![], vec![], vec![]);
    for _ in 0..41 {
        let ta = per_call(&mut ours, na);
        let tb = per_call(&mut peer, nb);
        a.push(ta);
        b.push(tb);
        r.push(tb / ta);
    }
    for v in [&mut a, &mut b, &mut r] {
        v.sort_by(f64::total_cmp);
    }
    println!(
        "paired {name}: ours best {:.0} ns, median {:.0} ns | peer best {:.0} ns, median {:.0} ns | peer/ours median {:.1}x",
        a[0], a[20], b[0], b[20], r[20]
    );
}

const T: f64 = 2.0;
const ARM: [f64; 3] = [100.0, 500.0, 200.0];

/// Five arms on one rail, 300 apart; start and end x of each over [0, T]. The middle one (2) runs
/// into arm 3; arm 1 follows it without catching up (their swept ranges overlap, so the exact solve
/// runs); arms 0 and 4 are culled by the swept-box test.
const RAIL: [(f64, f64); 5] = [
    (0.0, 100.0),
    (300.0, 520.0),
    (600.0, 800.0),
    (900.0, 750.0),
    (1200.0, 1300.0),
];

fn five_arms() -> (Scene, Vec<BodyMotion>) {
    let bodies = (0..5)
        .map(|i| body(&format!("arm{i}"), [0.0; 3], ARM))
        .collect();
    let motions = RAIL
        .iter()
        .enumerate()
        .map(|(i, &(a, b))| {
            let y = 10.0 * i as f64;
            linear([a, y, 0.0], [b, y + 5.0, 0.0], T)
        })
        .collect();
    (scene(vec![], bodies), motions)
}

/// The five arms as parry movers (linear motions only).
fn five_arms_parry() -> Vec<PMover> {
    RAIL.iter()
        .enumerate()
        .map(|(i, &(a, b))| {
            let y = 10.0 * i as f64;
            pmover([a, y, 0.0], ARM, [(b - a) / T, 5.0 / T, 0.0])
        })
        .collect()
}

fn five_arms_trapezoid() -> Vec<BodyMotion> {
    let k = Some(Kinematics::from(LIMITS));
    RAIL.iter()
        .enumerate()
        .map(|(i, &(a, b))| {
            let y = 10.0 * i as f64;
            MultiAxisMove::plan(
                [a, y, 0.0],
                [b, y + 5.0, 0.0],
                [k; 3],
                Coordination::StraightLine,
                0.0,
            )
            .expect("valid move")
            .body_motion()
        })
        .collect()
}

fn detector_with(scene: &Scene, motions: &[BodyMotion]) -> SweepPrune {
    let mut d = SweepPrune::new(scene, &scene.home_state()).expect("valid scene");
    for (i, m) in motions.iter().enumerate() {
        d.commit(BodyId(i as u32), m.clone()).expect("known body");
    }
    d
}

/// One timed query: the moments of `proposal` for `body` within `window` into `out` (cleared first);
/// returns how many.
fn moments(
    d: &SweepPrune,
    body: usize,
    proposal: &[OwnMotion],
    window: Window,
    out: &mut Vec<CollisionMoment>,
) -> usize {
    out.clear();
    d.collision_moments_into(BodyId(body as u32), black_box(proposal), window, out)
        .expect("valid query");
    out.len()
}

fn query(d: &SweepPrune, body: usize, m: &BodyMotion, out: &mut Vec<CollisionMoment>) {
    let proposal = OwnMotion::new(BodyId(body as u32), m.clone());
    moments(
        d,
        body,
        std::slice::from_ref(&proposal),
        Window::new(0.0, T),
        out,
    );
}

fn bench_five(c: &mut Criterion) {
    let (scene, motions) = five_arms();
    let d = detector_with(&scene, &motions);
    let proposals: Vec<Vec<OwnMotion>> = (0..5)
        .map(|i| vec![OwnMotion::new(BodyId(i as u32), motions[i].clone())])
        .collect();
    let pm = five_arms_parry();
    // Check agreement on every pair before timing.
    for i in 0..5 {
        let mut out = Vec::new();
        query(&d, i, &motions[i], &mut out);
        for j in (0..5).filter(|&j| j != i) {
            let ours = out
                .iter()
                .filter(|m| m.obstacle == gantry_detect::Obstacle::Body(BodyId(j as u32)))
                .map(|m| m.contact)
                .next();
            let theirs = cast(&pm[i], &pm[j], T);
            match (ours, theirs) {
                (None, None) => {}
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-6, "pair {i}-{j}: {a} vs {b}"),
                _ => panic!("pair {i}-{j}: ours {ours:?} parry {theirs:?}"),
            }
        }
    }
    let mut g = c.benchmark_group("five_bodies");
    let mut out = Vec::with_capacity(8);
    g.bench_function("ours_1v4", |b| {
        b.iter(|| black_box(moments(&d, 2, &proposals[2], Window::new(0.0, T), &mut out)))
    });
    g.bench_function("parry_1v4", |b| {
        b.iter(|| {
            let mut hits = 0;
            for j in [0, 1, 3, 4] {
                hits += usize::from(cast(black_box(&pm[2]), &pm[j], T).is_some());
            }
            black_box(hits)
        })
    });
    g.bench_function("ours_all", |b| {
        b.iter(|| {
            let mut n = 0;
            for (i, p) in proposals.iter().enumerate() {
                n += moments(&d, i, p, Window::new(0.0, T), &mut out);
            }
            black_box(n)
        })
    });
    g.bench_function("parry_all", |b| {
        b.iter(|| {
            let mut hits = 0;
            for i in 0..5 {
                for j in (0..5).filter(|&j| j != i) {
                    hits += usize::from(cast(black_box(&pm[i]), &pm[j], T).is_some());
                }
            }
            black_box(hits)
        })
    });
    paired(
        "five_bodies/1v4",
        || {
            black_box(moments(&d, 2, &proposals[2], Window::new(0.0, T), &mut out));
        },
        || {
            for j in [0, 1, 3, 4] {
                black_box(cast(black_box(&pm[2]), &pm[j], T));
            }
        },
    );
    paired(
        "five_bodies/all",
        || {
            for (i, p) in proposals.iter().enumerate() {
                black_box(moments(&d, i, p, Window::new(0.0, T), &mut out));
            }
        },
        || {
            for i in 0..5 {
                for j in (0..5).filter(|&j| j != i) {
                    black_box(cast(black_box(&pm[i]), &pm[j], T));
                }
            }
        },
    );
    let trap = five_arms_trapezoid();
    let dt = detector_with(&scene, &trap);
    let tp = vec![OwnMotion::new(BodyId(2), trap[2].clone())];
    let window = Window::new(
        0.0,
        trap.iter().map(BodyMotion::end_time).fold(0.0, f64::max),
    );
    g.bench_function("ours_1v4_trapezoid", |b| {
        b.iter(|| black_box(moments(&dt, 2, &tp, window, &mut out)))
    });
    g.finish();
}

const CELL: f64 = 20.0;
const TIP: [f64; 3] = [10.0, 10.0, 100.0];

/// N labware boxes 16 × 16 × (10…60) on a 20-grid; the tip's path crosses about 4 × 2 cells.
fn labware(n: usize, rng: &mut Rng) -> (Vec<Object>, [f64; 3], [f64; 3]) {
    let side = (n as f64).sqrt().ceil() as usize;
    let objects = (0..n)
        .map(|k| {
            let (i, j) = ((k % side) as f64, (k / side) as f64);
            let h = rng.range(10.0, 60.0);
            Object {
                id: format!("box{k}"),
                aabb: Aabb::from_corners(
                    [i * CELL, j * CELL, 0.0],
                    [i * CELL + 16.0, j * CELL + 16.0, h],
                ),
                movable: false,
                openings: None,
            }
        })
        .collect();
    let rows = n.div_ceil(side) as f64;
    let centre = [0.5 * side as f64 * CELL, 0.5 * rows * CELL, 40.0];
    let from = [centre[0] - 40.0, centre[1] - 10.0, 40.0];
    let to = [centre[0] + 40.0, centre[1] + 10.0, 40.0];
    (objects, from, to)
}

struct ParryStatic {
    boxes: Vec<(PAabb, PMover)>,
    tip: PMover,
    swept: PAabb,
}

impl ParryStatic {
    fn new(objects: &[Object], from: [f64; 3], to: [f64; 3]) -> ParryStatic {
        let boxes = objects
            .iter()
            .map(|o| {
                let size = o.aabb.size();
                (
                    PAabb::new(Point3::from(o.aabb.min), Point3::from(o.aabb.max)),
                    pmover(o.aabb.min, size, [0.0; 3]),
                )
            })
            .collect();
        let start = PAabb::new(
            Point3::from(from),
            Point3::from([from[0] + TIP[0], from[1] + TIP[1], from[2] + TIP[2]]),
        );
        let end = PAabb::new(
            Point3::from(to),
            Point3::from([to[0] + TIP[0], to[1] + TIP[1], to[2] + TIP[2]]),
        );
        let vel = [
            (to[0] - from[0]) / T,
            (to[1] - from[1]) / T,
            (to[2] - from[2]) / T,
        ];
        ParryStatic {
            boxes,
            tip: pmover(from, TIP, vel),
            swept: start.merged(&end),
        }
    }

    /// First impact over all boxes.
    fn first(&self) -> Option<f64> {
        let mut best: Option<f64> = None;
        for (aabb, b) in &self.boxes {
            if aabb.intersects(&self.swept) {
                if let Some(t) = cast(&self.tip, b, T) {
                    best = Some(best.map_or(t, |x| x.min(t)));
                }
            }
        }
        best
    }
}

fn bench_static(c: &mut Criterion) {
    let mut g = c.benchmark_group("static_boxes");
    let mut rng = Rng(SEED);
    for n in [10usize, 100, 1_000, 10_000, 100_000] {
        let (objects, from, to) = labware(n, &mut rng);
        let s = scene(objects.clone(), vec![body("tip", [0.0; 3], TIP)]);
        let d = SweepPrune::new(&s, &s.home_state()).expect("valid scene");
        let proposal = vec![OwnMotion::new(BodyId(0), linear(from, to, T))];
        let p = ParryStatic::new(&objects, from, to);
        let ours = d
            .first_collision(BodyId(0), &proposal, Window::new(0.0, T))
            .expect("valid query")
            .map(|m| m.contact);
        let theirs = p.first();
        match (ours, theirs) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 1e-6, "n = {n}: {a} vs {b}"),
            (None, None) => {}
            _ => panic!("n = {n}: ours {ours:?} parry {theirs:?}"),
        }
        let mut out = Vec::with_capacity(16);
        g.bench_with_input(BenchmarkId::new("ours", n), &n, |b, _| {
            b.iter(|| black_box(moments(&d, 0, &proposal, Window::new(0.0, T), &mut out)))
        });
        g.bench_with_input(BenchmarkId::new("parry_prefilter", n), &n, |b, _| {
            b.iter(|| black_box(black_box(&p).first()))
        });
        paired(
            &format!("static_boxes/{n}"),
            || {
                black_box(moments(&d, 0, &proposal, Window::new(0.0, T), &mut out));
            },
            || {
                black_box(black_box(&p).first());
            },
        );
    }
    g.finish();
}

/// One timed call, kept out of line so that `valgrind --tool=callgrind --toggle-collect='*measured*'`
/// counts exactly the instructions of the calls (see [`profile`]).
#[inline(never)]
fn measured(f: &mut dyn FnMut()) {
    f()
}

/// `DETECT_PROFILE=<case>` runs one case `PROFILE_CALLS` times through [`measured`] instead of the
/// benches, for instruction counts independent of the machine's load:
/// `DETECT_PROFILE=five_ours valgrind --tool=callgrind --toggle-collect='*measured*' <bench binary>`,
/// then the total `Ir` divided by `PROFILE_CALLS` (`DETECT_PROFILE_CALLS` overrides it; the time per
/// call is printed too). Cases: `five_ours`, `five_parry` (1 vs 4),
/// `five_trapezoid` (1 vs 4 with trapezoidal profiles), `static_ours_<N>`, `static_parry_<N>` (N of
/// the static benches).
const PROFILE_CALLS: usize = 10_000;

fn profile(case: &str) {
    let calls = std::env::var("DETECT_PROFILE_CALLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(PROFILE_CALLS);
    let run = |f: &mut dyn FnMut()| {
        let t = Instant::now();
        for _ in 0..calls {
            measured(f);
        }
        let ns = t.elapsed().as_nanos() as f64 / calls as f64;
        eprintln!("{case}: {calls} calls, {ns:.0} ns per call");
    };
    let (rail, motions) = five_arms();
    let d = detector_with(&rail, &motions);
    let proposal = vec![OwnMotion::new(BodyId(2), motions[2].clone())];
    let mut out = Vec::with_capacity(16);
    match case {
        "five_ours" => run(&mut || {
            black_box(moments(&d, 2, &proposal, Window::new(0.0, T), &mut out));
        }),
        "five_trapezoid" => {
            let trap = five_arms_trapezoid();
            let dt = detector_with(&rail, &trap);
            let tp = vec![OwnMotion::new(BodyId(2), trap[2].clone())];
            let end = trap.iter().map(BodyMotion::end_time).fold(0.0, f64::max);
            run(&mut || {
                black_box(moments(&dt, 2, &tp, Window::new(0.0, end), &mut out));
            })
        }
        "five_parry" => {
            let pm = five_arms_parry();
            run(&mut || {
                for j in [0, 1, 3, 4] {
                    black_box(cast(black_box(&pm[2]), &pm[j], T));
                }
            })
        }
        _ => {
            let Some((who, n)) = case
                .strip_prefix("static_")
                .and_then(|r| r.split_once('_'))
                .and_then(|(w, n)| Some((w, n.parse::<usize>().ok()?)))
            else {
                eprintln!("unknown DETECT_PROFILE case {case}");
                return;
            };
            let mut rng = Rng(SEED);
            // The same boxes as the bench (it draws the sizes in order, so replay the smaller ones).
            let mut drawn = None;
            for m in [10usize, 100, 1_000, 10_000, 100_000] {
                let l = labware(m, &mut rng);
                if m == n {
                    drawn = Some(l);
                    break;
                }
            }
            let Some((objects, from, to)) = drawn else {
                eprintln!("no static bench with {n} boxes");
                return;
            };
            let s = scene(objects.clone(), vec![body("tip", [0.0; 3], TIP)]);
            let d = SweepPrune::new(&s, &s.home_state()).expect("valid scene");
            let proposal = vec![OwnMotion::new(BodyId(0), linear(from, to, T))];
            let p = ParryStatic::new(&objects, from, to);
            if who == "ours" {
                run(&mut || {
                    black_box(moments(&d, 0, &proposal, Window::new(0.0, T), &mut out));
                })
            } else {
                run(&mut || {
                    black_box(black_box(&p).first());
                })
            }
        }
    }
}

criterion_group!(benches, bench_five, bench_static);

fn main() {
    if let Ok(case) = std::env::var("DETECT_PROFILE") {
        profile(&case);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
