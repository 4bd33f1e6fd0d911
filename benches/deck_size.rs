//! How plan time grows with the deck (issue 14 target: ≤ 1 ms per statement at 10 arms and 1,000
//! objects). Decks are generated here: `arms` root arms on one x rail, 1,200 mm of rail each, every
//! arm with two channels on z; `objects` static boxes in a grid on the deck floor, below the
//! channels' raised tips (the broad phase must see and discard them), a few of them under the moved
//! arm's path. Measured: one statement, the middle arm's channel 1 moving x and down next to a box
//! (`move arm{k}/1 x=… z=…`), planned from home.
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use gantry_engine::{Config, Engine};
use gantry_geometry::load_scene_str;
use std::fmt::Write;
use std::hint::black_box;

/// Rail length per arm (mm): each arm has its own stretch and room to move in it.
const STRETCH: f64 = 1200.0;

fn deck(arms: usize, objects: usize) -> String {
    let length = STRETCH * arms as f64;
    let mut s = format!(
        "name = \"{arms} arms, {objects} objects\"\ndeck = {{ min = [0.0, 0.0, 0.0], max = [{length}, 700.0, 800.0] }}\n"
    );
    // Objects: a grid over the whole deck, 40 × 40 mm, 60 mm tall (below the raised channels).
    let per_row = (objects as f64).sqrt().ceil().max(1.0) as usize;
    for k in 0..objects {
        let (i, j) = (k % per_row, k / per_row);
        let x = 20.0 + (length - 80.0) * i as f64 / per_row as f64;
        let y = 20.0 + 600.0 * j as f64 / per_row as f64;
        let _ = write!(
            s,
            "[[object]]\nid = \"box_{k}\"\nmin = [{x}, {y}, 0.0]\nmax = [{}, {}, 60.0]\n",
            x + 40.0,
            y + 40.0
        );
    }
    for a in 0..arms {
        let home = STRETCH * a as f64 + 200.0;
        let lo = STRETCH * a as f64 + 60.0;
        let hi = STRETCH * (a + 1) as f64 - 60.0;
        let _ = write!(
            s,
            "[[device]]\nid = \"arm{a}\"\nmount = [0.0, 0.0, 500.0]\nbox = {{ min = [-50.0, 0.0, 0.0], max = [50.0, 700.0, 100.0] }}\n\
             clearance = 1.0\naxes.x = {{ range = [{lo}, {hi}], v_max = 1000.0, a_max = 1600.0 }}\nhome = {{ x = {home} }}\n"
        );
        for c in 1..=2 {
            let y = 200.0 + 200.0 * c as f64;
            let _ = write!(
                s,
                "[[device]]\nid = \"arm{a}/{c}\"\nparent = \"arm{a}\"\nmount = [0.0, {y}, -400.0]\n\
                 box = {{ min = [-5.0, -5.0, 0.0], max = [5.0, 5.0, 300.0] }}\n\
                 axes.z = {{ range = [0.0, 330.0], v_max = 400.0, a_max = 2000.0 }}\nhome = {{ z = 330.0 }}\n"
            );
        }
    }
    s
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("deck_size");
    for arms in [1, 2, 5, 10] {
        for objects in [0, 100, 1000] {
            let scene = load_scene_str(&deck(arms, objects), "generated.toml").unwrap();
            let engine = Engine::new(scene, Config::default()).unwrap();
            let k = arms / 2;
            let x = STRETCH * k as f64 + 700.0;
            let request = format!("move arm{k}/1 x={x}mm z=150mm");
            engine
                .plan(&request)
                .unwrap_or_else(|e| panic!("{arms} arms, {objects} objects: {e}"));
            g.bench_with_input(
                BenchmarkId::new(format!("{arms}_arms"), objects),
                &request,
                |b, r| b.iter(|| engine.plan(black_box(r)).unwrap()),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
