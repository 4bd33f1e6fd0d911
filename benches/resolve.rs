#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn
//! Benches of gantry-resolve: evading points for one collision moment (the thesis reports 0.8 µs per
//! obstacle, §10; target ≤ 50 ns) and a whole resolution on the EVO 150 deck.
//!
//! * `evading_points/closed_form` — function resolution on x and y for the CR scenario (a device
//!   inside a big obstacle, §9.1.2), 64 device positions from a seeded SplitMix64, no surroundings.
//! * `evading_points/closed_form_8_surroundings` — the same with eight surrounding obstacles that
//!   narrow the solution space (§2.4.3).
//! * `evading_points/sampling_peer` — the peer measured in the same run: stepping the device 1 mm at a
//!   time along each axis and direction until its volume no longer overlaps the obstacle (what a
//!   sampling resolver does; exact only to the step).
//! * `resolve/evo150_idle_roma` — the full `FunctionResolver` for LiHa running into an idle RoMa
//!   (evading points, passive evading, rows, costs).
//!
//! Run: `cargo bench --bench resolve -- --warm-up-time 1 --measurement-time 2`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gantry_geometry::{default_scene, Aabb, Axis};
use gantry_resolve::{
    evading_points, AxisSet, BodyStatus, CollisionCase, Deck, FunctionResolver, Obstacle, Probe,
    Request, Resolver, Rows,
};
use std::hint::black_box;

/// SplitMix64: a seeded, dependency-free generator.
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

const OBSTACLE: Aabb = Aabb {
    min: [300.0, 300.0, 0.0],
    max: [700.0, 700.0, 50.0],
};

/// Devices (half size 22 with clearance) at seeded positions inside the CR obstacle.
fn probes() -> Vec<Probe> {
    let mut rng = SplitMix(5);
    (0..64)
        .map(|_| {
            let (x, y) = (310.0 + 380.0 * rng.unit(), 310.0 + 380.0 * rng.unit());
            Probe {
                volume: Aabb::from_corners([x - 22.0, y - 22.0, 0.0], [x + 22.0, y + 22.0, 20.0]),
                origin: [x, y, 0.0],
                reach: [[30.0, 970.0], [30.0, 970.0], [0.0, 0.0]],
                axes: AxisSet::EMPTY.with(Axis::X).with(Axis::Y),
                margin: 0.0,
            }
        })
        .collect()
}

/// Eight obstacles around the big one: two per side, one touching it, one further out.
fn surroundings() -> Vec<Aabb> {
    let b = |min: [f64; 3], max: [f64; 3]| Aabb::from_corners(min, max);
    vec![
        b([400.0, 700.0, 0.0], [600.0, 760.0, 50.0]),
        b([350.0, 850.0, 0.0], [650.0, 900.0, 50.0]),
        b([400.0, 240.0, 0.0], [600.0, 300.0, 50.0]),
        b([350.0, 100.0, 0.0], [650.0, 150.0, 50.0]),
        b([700.0, 400.0, 0.0], [760.0, 600.0, 50.0]),
        b([850.0, 350.0, 0.0], [900.0, 650.0, 50.0]),
        b([240.0, 400.0, 0.0], [300.0, 600.0, 50.0]),
        b([100.0, 350.0, 0.0], [150.0, 650.0, 50.0]),
    ]
}

/// The sampling peer: 1 mm steps until clear, per axis and direction; returns the four offsets.
fn sampling_evading_points(p: &Probe, obstacle: &Aabb) -> [f64; 4] {
    let mut out = [f64::NAN; 4];
    let mut k = 0;
    for a in [0usize, 1] {
        for s in [-1.0, 1.0] {
            let mut d = 0.0;
            while d < 1000.0 {
                let mut v = p.volume;
                v.min[a] += s * d;
                v.max[a] += s * d;
                if !v.overlaps(obstacle) {
                    break;
                }
                d += 1.0;
            }
            out[k] = p.origin[a] + s * d;
            k += 1;
        }
    }
    out
}

fn evading(c: &mut Criterion) {
    let probes = probes();
    let around = surroundings();
    let mut g = c.benchmark_group("evading_points");
    g.throughput(Throughput::Elements(probes.len() as u64));
    g.bench_function("closed_form", |b| {
        b.iter(|| {
            for p in &probes {
                black_box(evading_points(black_box(p), &OBSTACLE, &[]));
            }
        })
    });
    g.bench_function("closed_form_8_surroundings", |b| {
        b.iter(|| {
            for p in &probes {
                black_box(evading_points(black_box(p), &OBSTACLE, &around));
            }
        })
    });
    g.bench_function("sampling_peer", |b| {
        b.iter(|| {
            for p in &probes {
                black_box(sampling_evading_points(black_box(p), &OBSTACLE));
            }
        })
    });
    g.finish();
}

fn resolve(c: &mut Criterion) {
    let scene = default_scene();
    let liha = scene.body_id("liha").unwrap();
    let roma = scene.body_id("roma").unwrap();
    let mut state = scene.home_state();
    state.axis_values[liha.index()][0] = 451.8;
    state.axis_values[roma.index()][0] = 600.0;
    let rows = Rows::derive(&scene);
    let status = vec![BodyStatus::idle(); scene.bodies.len()];
    let deck = Deck::new(&scene, &rows, &status);
    let moment = CollisionCase {
        body: liha,
        obstacle: Obstacle::Body(roma),
        contact: 0.5,
        separation: None,
        obstacle_rests_from: None,
        carriers_rest_from: None,
        state,
        volumes: None,
    };
    let request = Request {
        goal: Some([700.0, 0.0, 400.0]),
        ..Request::default()
    };
    let resolver = FunctionResolver::default();
    c.bench_function("resolve/evo150_idle_roma", |b| {
        b.iter(|| black_box(resolver.resolve(&deck, &request, black_box(&moment))))
    });
}

criterion_group!(benches, evading, resolve);
criterion_main!(benches);
