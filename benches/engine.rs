//! End-to-end planning on the default EVO 150 deck (issue targets: one move with the other arms idle
//! ≤ 20 µs; one arm moving and one evasion ≤ 200 µs; a group of three arms). The thesis' per-stage
//! figures (§3.2.6) are 4 µs parsing + 3 µs detection per device + 0.8 µs resolution per obstacle.
#![allow(missing_docs)] // criterion_group! generates an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use gantry_engine::{Config, Engine};
use gantry_geometry::default_scene;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("engine");
    let idle = Engine::new(default_scene(), Config::default()).unwrap();
    g.bench_function("plan_one_move_others_idle", |b| {
        b.iter(|| idle.plan(black_box("move liha x=600mm")).unwrap())
    });
    // roma travels in y while channel 1 crosses the 1000 µl tip rack (two evading points).
    let busy = Engine::new(default_scene(), Config::default()).unwrap();
    for l in ["move liha x=340mm", "move liha/1 z=20mm"] {
        busy.plan_and_commit(l, 0.0).unwrap();
    }
    let t = busy.makespan();
    busy.plan_and_commit("move roma y=600mm", t).unwrap();
    let s = busy.plan_at("move liha/1 x=500mm z=80mm", t).unwrap();
    assert!(
        s.moves()[0].evasions >= 1,
        "the bench must include an evasion"
    );
    g.bench_function("plan_with_arm_moving_and_evasion", |b| {
        b.iter(|| {
            busy.plan_at(black_box("move liha/1 x=500mm z=80mm"), t)
                .unwrap()
        })
    });
    g.bench_function("plan_group_of_three_arms", |b| {
        b.iter(|| {
            idle.plan(black_box(
                "move liha x=300mm; move roma y=500mm; move mca96 y=100mm",
            ))
            .unwrap()
        })
    });
    // The action-oriented transfer (thesis §3.1.16): approach, grip, lift, carry, lower, release,
    // retreat — seven planned steps with the plate carried in detection.
    g.bench_function("plan_plate_transfer", |b| {
        b.iter(|| idle.plan(black_box("move plate_1, site_g23_2")).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
