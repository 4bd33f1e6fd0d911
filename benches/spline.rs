//! Benches of gantry-spline: CSI-P-T08/T09 (natural cubic spline of random float / integer points,
//! n = 10 … 100,000) and the travel-time saving of smoothed routes over stop-and-go driving.
//!
//! Inputs come from a seeded SplitMix64 that `benches/spline_scipy.py` reproduces bit for bit, so the
//! scipy peer times the same systems. Run: `cargo bench --bench spline -- --warm-up-time 1
//! --measurement-time 2`, then `python3 benches/spline_scipy.py`.
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_main, BenchmarkId, Criterion, Throughput};
use gantry_spline::axes::duration_lower_bound;
use gantry_spline::{
    apply_to_axes, CubicSpline, Kinematics, NaturalSpline, SharpCorners, SinusEdges, Smoother,
    TimeScalingConfig, Waypoint3,
};
use std::hint::black_box;

/// SplitMix64, identical to the generator in `spline_scipy.py`.
struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// CSI-P-T08 input: increasing x with gaps in [0.01, 1.01), y in [-100, 100).
fn float_points(n: usize) -> Vec<(f64, f64)> {
    let mut rng = SplitMix(8);
    let mut x = 0.0;
    (0..n)
        .map(|_| {
            x += 0.01 + rng.unit();
            (x, 200.0 * rng.unit() - 100.0)
        })
        .collect()
}

/// CSI-P-T09 input: increasing integer x with gaps 1..3, integer y in [-1000, 1000].
fn integer_points(n: usize) -> Vec<(f64, f64)> {
    let mut rng = SplitMix(9);
    let mut x = 0u64;
    (0..n)
        .map(|_| {
            x += 1 + rng.next() % 3;
            (x as f64, (rng.next() % 2001) as f64 - 1000.0)
        })
        .collect()
}

/// Best-of-30 wall time per call, printed next to criterion's estimates: on a 2-core machine shared
/// with other jobs the minimum is the figure least disturbed by them (same reason `timeit`
/// recommends it), and `spline_scipy.py` prints the same statistic.
fn print_best_of(name: &str, points: &[(f64, f64)]) {
    let reps = (2_000_000 / points.len()).max(10);
    let mut best = f64::INFINITY;
    for _ in 0..30 {
        let start = std::time::Instant::now();
        for _ in 0..reps {
            black_box(CubicSpline::natural(black_box(points)).ok());
        }
        best = best.min(start.elapsed().as_secs_f64() / reps as f64);
    }
    println!("best-of-30 {name}/{}: {:.3} µs", points.len(), best * 1e6);
}

fn natural_spline(c: &mut Criterion) {
    for (name, make) in [
        (
            "csi_p_t08_float",
            float_points as fn(usize) -> Vec<(f64, f64)>,
        ),
        ("csi_p_t09_integer", integer_points),
    ] {
        let mut group = c.benchmark_group(name);
        for n in [10, 100, 1_000, 10_000, 100_000] {
            let points = make(n);
            print_best_of(name, &points);
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::from_parameter(n), &points, |b, points| {
                b.iter(|| CubicSpline::natural(black_box(points)))
            });
        }
        group.finish();
    }
}

/// Limits of a typical 3-axis gantry (mm/s, mm/s²): fast x, medium y, slow z.
const AXES: [Kinematics; 3] = [
    Kinematics {
        v_max: 500.0,
        a_max: 2000.0,
    },
    Kinematics {
        v_max: 400.0,
        a_max: 1500.0,
    },
    Kinematics {
        v_max: 200.0,
        a_max: 1000.0,
    },
];

/// The routes of the travel-time comparison (mm).
fn routes() -> Vec<(&'static str, Vec<[f64; 3]>)> {
    vec![
        (
            "around an obstacle",
            vec![
                [0., 0., 0.],
                [300., 0., 50.],
                [300., 200., 50.],
                [600., 250., 0.],
                [650., 500., 100.],
            ],
        ),
        (
            "3D detour",
            vec![
                [0., 0., 100.],
                [50., 400., 100.],
                [400., 420., 60.],
                [420., 50., 60.],
                [800., 60., 0.],
            ],
        ),
        (
            "over a rack",
            vec![
                [0., 0., 0.],
                [40., 30., 120.],
                [360., 270., 120.],
                [400., 300., 0.],
            ],
        ),
        (
            "zigzag, 77° turns",
            vec![
                [0., 0., 0.],
                [100., 80., 0.],
                [200., 0., 0.],
                [300., 80., 0.],
                [400., 0., 0.],
                [500., 80., 0.],
            ],
        ),
    ]
}

/// Stop-and-go reference, computed here independently of the crate: every leg is a straight,
/// synchronised rest-to-rest trapezoid whose limits are the tightest axis limits projected on the
/// leg's direction.
fn stop_and_go(route: &[[f64; 3]]) -> f64 {
    let mut total = 0.0;
    for leg in route.windows(2) {
        let d: Vec<f64> = (0..3).map(|a| leg[1][a] - leg[0][a]).collect();
        let length = d.iter().map(|x| x * x).sum::<f64>().sqrt();
        let mut v = f64::INFINITY;
        let mut acc = f64::INFINITY;
        for a in 0..3 {
            if d[a] != 0.0 {
                v = v.min(AXES[a].v_max * length / d[a].abs());
                acc = acc.min(AXES[a].a_max * length / d[a].abs());
            }
        }
        total += if length >= v * v / acc {
            length / v + v / acc
        } else {
            2.0 * (length / acc).sqrt()
        };
    }
    total
}

fn travel_time(c: &mut Criterion) {
    let config = TimeScalingConfig::new(AXES);
    println!("travel time (s): route | stop-and-go | smoothed (saving, duration / lower bound)");
    // `SharpCorners` through the same time scaling drives the stop-and-go route itself, so its
    // excess over the closed-form trapezoids is what the cubic time law costs on straight legs.
    let smoothers: [(&str, &dyn Smoother); 3] = [
        ("natural spline", &NaturalSpline),
        ("sinus edges", &SinusEdges { move_fraction: 0.5 }),
        ("sharp corners", &SharpCorners),
    ];
    for (name, route) in routes() {
        let waypoints: Vec<Waypoint3> = route.iter().map(|&p| p.into()).collect();
        let reference = stop_and_go(&route);
        let mut line = format!("{name} | {reference:.3}");
        for (label, smoother) in smoothers {
            let motion = apply_to_axes(&smoother.smooth(&waypoints).unwrap(), &config).unwrap();
            assert!(motion.limit_ratio(&AXES) <= 1.0);
            let bound = duration_lower_bound(&motion.knots, &AXES);
            line += &format!(
                " | {label} {:.3} ({:+.1} %, {:.2}x)",
                motion.duration(),
                100.0 * (reference - motion.duration()) / reference,
                motion.duration() / bound
            );
        }
        println!("{line}");
    }
    let waypoints: Vec<Waypoint3> = routes()[0].1.iter().map(|&p| p.into()).collect();
    c.bench_function("smooth_and_time_scale_5_waypoints", |b| {
        b.iter(|| {
            apply_to_axes(
                &NaturalSpline.smooth(black_box(&waypoints)).unwrap(),
                &config,
            )
        })
    });
}

/// criterion's macro generates a public function without docs; inside a private module it needs
/// none.
mod group {
    use super::{natural_spline, travel_time};
    criterion::criterion_group!(benches, natural_spline, travel_time);
}
criterion_main!(group::benches);
