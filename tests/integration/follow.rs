//! Pushed bodies lead and the mover follows at a brake-safe distance (issue 14 item 1, issue 16).
//!
//! Each case is planned by the engine and run live by the [`Twin`] (checker on the plan and on what
//! ran, the same motion); its makespan is compared with the mover's own travel time computed here
//! from the scene's axis limits (trapezoid or triangle), and the plan is checked for brake-safe
//! following independently: at braking instants every 2 ms both neighbours of each pair brake from
//! their states in the report at their `a_max` (simulated step by step), and their volumes
//! (widths and clearances written out from the scene) must never overlap.

use gantry_geometry::default_scene;
use serde_json::Value;

use crate::checker::{assert_valid, position};
use crate::scenarios::report_json;
use crate::twin::Twin;

/// Rest-to-rest time over `d` with `v`, `a`: `d/v + v/a` once cruise is reached (`d ≥ v²/a`),
/// else `2 √(d/a)`.
fn travel(d: f64, v: f64, a: f64) -> f64 {
    let d = d.abs();
    if d >= v * v / a {
        d / v + v / a
    } else {
        2.0 * (d / a).sqrt()
    }
}

/// One pair of row neighbours to check: the upper and lower body on `axis`, the least distance of
/// their origins, and each one's braking deceleration (its axis' `a_max`).
struct Pair<'a> {
    upper: &'a str,
    lower: &'a str,
    axis: &'a str,
    sep: f64,
    a_upper: f64,
    a_lower: f64,
}

/// Position and velocity (central difference) of `id` on `axis` at `t`.
fn state(report: &Value, id: &str, axis: &str, t: f64) -> (f64, f64) {
    let p = |t: f64| position(report, id, axis, t).expect("body in the report");
    let h = 1e-5;
    (p(t), (p(t + h) - p(t - h)) / (2.0 * h))
}

/// The smallest gap while both brake from `(x, v)` at `a` (time steps of 10 µs, each exact for a
/// constant deceleration, the velocity clamped at rest).
fn braking_gap(u: (f64, f64), au: f64, l: (f64, f64), al: f64, sep: f64) -> f64 {
    let dt: f64 = 1e-5;
    let ((mut xu, mut vu), (mut xl, mut vl)) = (u, l);
    let mut min = xu - xl - sep;
    let step = |x: &mut f64, v: &mut f64, a: f64| {
        if v.abs() < 1e-9 {
            *v = 0.0;
            return;
        }
        let s = v.signum();
        let tau = dt.min(v.abs() / a);
        *x += *v * tau - 0.5 * s * a * tau * tau;
        *v -= s * a * tau;
        if tau < dt {
            *v = 0.0;
        }
    };
    while vu != 0.0 || vl != 0.0 {
        step(&mut xu, &mut vu, au);
        step(&mut xl, &mut vl, al);
        min = min.min(xu - xl - sep);
    }
    min
}

/// Asserts that no braking instant every 2 ms over the plan makes a pair overlap (by more than
/// the 1e-6 mm from which the checker calls an overlap an overlap, plus the simulation's step).
#[track_caller]
fn assert_brake_safe(report: &Value, pairs: &[Pair<'_>]) {
    let end = report["makespan"].as_f64().unwrap();
    let n = (end / 2e-3).ceil() as usize;
    for p in pairs {
        for i in 0..=n {
            let t = (i as f64 * 2e-3).min(end);
            let u = state(report, p.upper, p.axis, t);
            let l = state(report, p.lower, p.axis, t);
            let g = braking_gap(u, p.a_upper, l, p.a_lower, p.sep);
            assert!(
                g > -1e-3,
                "braking at t = {t}: `{}` and `{}` would overlap by {} mm",
                p.upper,
                p.lower,
                -g
            );
        }
    }
}

/// `move liha/1 y=200mm`: liha/1 (y 336.19) and channels 2–8 (9 mm apart, boxes ±4.5 without
/// clearance: exactly touching) all travel 136.19 mm on the same limits (350 mm/s, 2400 mm/s²), so
/// the pushed ones lead and liha/1 follows in lockstep: the whole move takes liha/1's own
/// 136.19 / 350 + 350 / 2400 = 0.535 s (before: the push, then the mover, twice that).
#[test]
fn channels_pushed_down_the_beam_lead_and_the_mover_follows_in_lockstep() {
    let e = Twin::new(default_scene());
    let plan = e.plan("move liha/1 y=200mm").unwrap();
    let report = report_json(&plan);
    assert_valid(&report);
    let own = travel(336.19 - 200.0, 350.0, 2400.0);
    let makespan = plan.makespan();
    assert!(
        makespan <= 1.1 * own && makespan >= own - 1e-9,
        "makespan {makespan} s, liha/1 alone {own} s"
    );
    assert!(plan.moves()[0].pushed.len() == 7, "{:?}", plan.moves());
    let ids: Vec<String> = (1..=8).map(|i| format!("liha/{i}")).collect();
    assert_brake_safe(&report, &beam_pairs(&ids));
    e.commit(&plan).unwrap();
}

/// Neighbouring LiHa channels on the beam (`ids` in order, rear first): 9 mm apart on y, each
/// braking at its y axis' 2400 mm/s².
fn beam_pairs(ids: &[String]) -> Vec<Pair<'_>> {
    ids.windows(2)
        .map(|w| Pair {
            upper: &w[0],
            lower: &w[1],
            axis: "y",
            sep: 9.0,
            a_upper: 2400.0,
            a_lower: 2400.0,
        })
        .collect()
}

/// Channels spread over the beam, then liha/1 sent down to y = 120: liha/2..liha/4 are pushed
/// different distances (a train whose members move at different speeds on their own profiles),
/// and every pair stays brake-safe. liha/1's own travel (336.19 → 120, 216.19 mm) takes
/// 216.19 / 350 + 350 / 2400 = 0.7635 s; with liha/4 (pushed 93 mm from 186) and the two between
/// leading it, the whole move stays within 10 % of it.
#[test]
fn a_train_of_channels_pushed_different_distances_stays_brake_safe() {
    let e = Twin::new(default_scene());
    for (i, y) in [(2, 300.0), (3, 240.0), (4, 186.0)] {
        let p = e.plan(&format!("move liha/{i} y={y}mm")).unwrap();
        e.commit(&p).unwrap();
    }
    let t0 = e.makespan();
    let plan = e.plan_at("move liha/1 y=120mm", t0).unwrap();
    let report = report_json(&plan);
    assert_valid(&report);
    let own = travel(336.19 - 120.0, 350.0, 2400.0);
    let took = plan.makespan() - t0;
    assert!(
        took <= 1.1 * own && took >= own - 1e-9,
        "took {took} s, own {own} s"
    );
    let ids: Vec<String> = (1..=8).map(|i| format!("liha/{i}")).collect();
    assert_brake_safe(&report, &beam_pairs(&ids));
    e.commit(&plan).unwrap();
}

/// `move liha x=900mm`: liha (x 104.5, 1000 mm/s, 1600 mm/s²) pushes roma (x 1000) to
/// ≥ 900 + 72.1 + 2 + 2 + 72.1 = 1048.2 and roma pushes mca96 (x 1200) to ≥ 1048.2 + 65 + 2 + 2 +
/// 85 = 1202.2. The pushed arms lead, liha follows brake-safely: within 10 % of liha's own 795.5 /
/// 1000 + 1000 / 1600 = 1.4205 s (before: the pushes first, then liha).
#[test]
fn arms_pushed_along_the_rail_lead_and_the_mover_follows() {
    let e = Twin::new(default_scene());
    let plan = e.plan("move liha x=900mm").unwrap();
    let report = report_json(&plan);
    assert_valid(&report);
    let own = travel(900.0 - 104.5, 1000.0, 1600.0);
    let makespan = plan.makespan();
    assert!(
        makespan <= 1.1 * own && makespan >= own - 1e-9,
        "makespan {makespan} s, liha alone {own} s"
    );
    assert_brake_safe(
        &report,
        &[
            Pair {
                upper: "roma",
                lower: "liha",
                axis: "x",
                sep: 148.2,
                a_upper: 1600.0,
                a_lower: 1600.0,
            },
            Pair {
                upper: "mca96",
                lower: "roma",
                axis: "x",
                sep: 154.0,
                a_upper: 1500.0,
                a_lower: 1600.0,
            },
        ],
    );
    e.commit(&plan).unwrap();
}

/// `move mca96 x=500mm`: mca96 (x 1200, 800 mm/s, 1500 mm/s²) pushes roma (x 1000, 1000 mm/s,
/// 1600 mm/s²) to ≤ 500 − 85 − 2 − 2 − 65 = 346; liha (x 104.5) has room. Pushed first and then
/// moved, it took roma's 654 / 1000 + 1000 / 1600 = 1.279 s and then mca96's 700 / 800 + 800 / 1500
/// = 1.408 s, 2.687 s; now mca96 follows roma, brake-safely, within 10 % of its own 1.408 s
/// (issue 14 item 1's target). Once roma ended touching mca96's target (1.813 s): mca96 kept both
/// arms' drift budgets in hand while roma moved, so it could begin its final braking only once roma
/// had stopped. The push now leaves twice the row's largest budget between them at the end (roma a
/// little further), and mca96 brakes into its target while roma still moves; see
/// docs/throughput.md.
#[test]
fn an_arm_pushed_along_the_rail_by_a_slower_one_leads_it() {
    let e = Twin::new(default_scene());
    let plan = e.plan("move mca96 x=500mm").unwrap();
    let report = report_json(&plan);
    assert_valid(&report);
    let own = travel(700.0, 800.0, 1500.0);
    let push_then_move = travel(654.0, 1000.0, 1600.0) + own;
    let makespan = plan.makespan();
    assert!(
        makespan >= own - 1e-9 && makespan <= 1.1 * own && makespan < push_then_move,
        "makespan {makespan} s, mca96 alone {own} s, push then move {push_then_move} s"
    );
    assert_brake_safe(
        &report,
        &[Pair {
            upper: "mca96",
            lower: "roma",
            axis: "x",
            sep: 154.0,
            a_upper: 1500.0,
            a_lower: 1600.0,
        }],
    );
    e.commit(&plan).unwrap();
}

/// A channel already at its `y` target whose arm's `x` brings it to its statement's target is not
/// pushed off that target by a later statement of the same request (soak seed 3 case 10783, seed 4
/// cases 7725 and 13760: `TargetMissed` in plans). `move liha/2 x=600mm y=327.19mm; move liha/1
/// y=300mm`: liha/2 stands at y = 327.19 (home), so its statement moves only the arm, over
/// 104.5 → 600 (≈ 0.93 s); liha/1 going down to 300 must push liha/2 to at most 291, which before
/// pushed it at once, while the arm was still on its way. Now liha/2 holds 327.19 until its
/// statement ends, and only then is pushed down; the plan passes the checker (TargetMissed
/// included), and what is committed runs live the same.
#[test]
fn a_later_statement_waits_to_push_a_channel_until_its_own_statement_has_ended() {
    let e = Twin::new(default_scene());
    let plan = e
        .plan("move liha/2 x=600mm y=327.19mm; move liha/1 y=300mm")
        .unwrap();
    let report = report_json(&plan);
    assert_valid(&report);
    let moves = report["moves"].as_array().expect("moves");
    let first = moves
        .iter()
        .find(|m| m["request"] == "move liha/2 x=600mm y=327.19mm")
        .expect("the first statement");
    let end = first["end"].as_f64().expect("its end");
    // Rest to rest over 495.5 mm at the arm's 1000 mm/s and 1600 mm/s².
    let arm = travel(600.0 - 104.5, 1000.0, 1600.0);
    assert!(
        (end - arm).abs() < 1e-6,
        "ends at {end}, the arm alone {arm}"
    );
    for t in [0.0, 0.25 * end, 0.5 * end, 0.75 * end, end] {
        let y = position(&report, "liha/2", "y", t).expect("liha/2");
        assert!((y - 327.19).abs() < 1e-9, "liha/2 at y = {y} at {t} s");
    }
    let y_end = position(&report, "liha/2", "y", plan.makespan()).expect("liha/2");
    assert!(y_end <= 291.0 + 1e-9, "liha/2 ends at y = {y_end}");
    e.commit(&plan).unwrap();
}
