//! Benches of gantry-spline: CSI-P-T08/T09 (natural cubic spline of random float / integer points,
//! n = 10 … 100,000) and the travel-time saving of smoothed routes over stop-and-go driving.
//!
//! Inputs come from a seeded SplitMix64 that `benches/spline_scipy.py` reproduces bit for bit, so the
//! scipy peer times the same systems. Run: `cargo bench --bench spline -- --warm-up-time 1
//! --measurement-time 2`, then `python3 benches/spline_scipy.py`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use gantry_spline::CubicSpline;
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

fn natural_spline(c: &mut Criterion) {
    for (name, make) in [
        ("csi_p_t08_float", float_points as fn(usize) -> Vec<(f64, f64)>),
        ("csi_p_t09_integer", integer_points),
    ] {
        let mut group = c.benchmark_group(name);
        for n in [10, 100, 1_000, 10_000, 100_000] {
            let points = make(n);
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::from_parameter(n), &points, |b, points| {
                b.iter(|| CubicSpline::natural(black_box(points)))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, natural_spline);
criterion_main!(benches);
