//! Parse + resolve of one request against the default deck (thesis §3.2.6: 4 µs per request on a
//! 2005 Pentium D; target here ≤ 0.3 µs). Figures in docs/performance.md.
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, Criterion};
use gantry_dsl::{parse, resolve, RequestConfig};
use gantry_engine::SceneCatalogue;
use gantry_geometry::default_scene;
use std::hint::black_box;
use std::time::Instant;

/// The request with an x target inside liha/1's reach on the default deck (the success path).
const OK: &str = "move liha/1 x=30cm y+=-0.03m";
/// The issue's own text: x = 1 cm is outside liha/1's reach on this deck (the error path; it renders
/// no message, the error value only).
const OUT_OF_REACH: &str = "move liha/1 x=1cm y+=0.3m";

fn bench(c: &mut Criterion) {
    let scene = default_scene();
    let state = scene.home_state();
    let catalogue = SceneCatalogue::new(&scene, &state);
    let cfg = RequestConfig::default();
    let (ok, out_of_reach) = (OK, OUT_OF_REACH);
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

/// One timed call, kept out of line so that `valgrind --tool=callgrind --toggle-collect='*measured*'`
/// counts exactly the instructions of the calls (see [`profile`]).
#[inline(never)]
fn measured(f: &mut dyn FnMut()) {
    f()
}

/// `PARSE_PROFILE=<case>` runs one case `PROFILE_CALLS` times through [`measured`] instead of the
/// benches, for instruction counts independent of the machine's load:
/// `PARSE_PROFILE=ok valgrind --tool=callgrind --toggle-collect='*measured*' <bench binary>`, then the
/// total `Ir` divided by the number of calls (`PARSE_PROFILE_CALLS` overrides it; the time per call is
/// printed too). Cases: `ok` (parse + resolve of [`OK`]), `out_of_reach` (parse + resolve of
/// [`OUT_OF_REACH`]), `parse` (parse of [`OK`] only).
const PROFILE_CALLS: usize = 10_000;

fn profile(case: &str) {
    let calls = std::env::var("PARSE_PROFILE_CALLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(PROFILE_CALLS);
    let scene = default_scene();
    let state = scene.home_state();
    let catalogue = SceneCatalogue::new(&scene, &state);
    let cfg = RequestConfig::default();
    let run = |f: &mut dyn FnMut()| {
        let t = Instant::now();
        for _ in 0..calls {
            measured(f);
        }
        let ns = t.elapsed().as_nanos() as f64 / calls as f64;
        eprintln!("{case}: {calls} calls, {ns:.1} ns per call");
    };
    match case {
        "ok" => run(&mut || {
            let text = black_box(OK);
            black_box(resolve(&parse(text).unwrap(), text, &catalogue, &cfg).unwrap());
        }),
        "out_of_reach" => run(&mut || {
            let text = black_box(OUT_OF_REACH);
            black_box(resolve(&parse(text).unwrap(), text, &catalogue, &cfg).unwrap_err());
        }),
        "parse" => run(&mut || {
            black_box(parse(black_box(OK)).unwrap());
        }),
        _ => eprintln!("unknown PARSE_PROFILE case {case} (ok, out_of_reach, parse)"),
    }
}

criterion_group!(benches, bench);

fn main() {
    if let Ok(case) = std::env::var("PARSE_PROFILE") {
        profile(&case);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
