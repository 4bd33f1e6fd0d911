//! Parse + resolve of one request against the default deck (thesis §3.2.6: 4 µs per request on a
//! 2005 Pentium D; target here ≤ 0.3 µs). Figures in docs/performance.md.
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use gantry_dsl::{parse, resolve, ResolveConfig};
use gantry_engine::SceneCatalogue;
use gantry_geometry::default_scene;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let scene = default_scene();
    let state = scene.home_state();
    let catalogue = SceneCatalogue::new(&scene, &state);
    let cfg = ResolveConfig::default();
    // The request; x = 1 cm is outside liha/1's reach on this deck, so the bench measures the
    // same text with an x target inside the reach (x=30cm) as the success path and `x=1cm` as the
    // error path (which renders no message: the error value only).
    let ok = "move liha/1 x=30cm y+=-0.03m";
    let out_of_reach = "move liha/1 x=1cm y+=0.3m";
    assert!(resolve(&parse(ok).unwrap(), ok, &catalogue, &cfg).is_ok());
    assert!(resolve(
        &parse(out_of_reach).unwrap(),
        out_of_reach,
        &catalogue,
        &cfg
    )
    .is_err());
    let mut g = c.benchmark_group("parse");
    g.bench_function("parse_resolve_ok", |b| {
        b.iter(|| {
            let text = black_box(ok);
            resolve(&parse(text).unwrap(), text, &catalogue, &cfg).unwrap()
        })
    });
    g.bench_function("parse_resolve_out_of_reach", |b| {
        b.iter(|| {
            let text = black_box(out_of_reach);
            resolve(&parse(text).unwrap(), text, &catalogue, &cfg).unwrap_err()
        })
    });
    g.bench_function("parse_only", |b| b.iter(|| parse(black_box(ok)).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
