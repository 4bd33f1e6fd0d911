//! Integration tests of gantry-resolve, one binary (link time on 2 cores): the thesis' collision
//! resolution tests CR-T01..CR-T31 (§9.1.2), device collaboration, brake-safe following, priorities and rows on the default
//! EVO 150 deck, sub-devices and the error paths.

#[path = "suite/collaboration.rs"]
mod collaboration;
#[path = "suite/cr.rs"]
mod cr;
#[path = "suite/following.rs"]
mod following;
#[path = "suite/function.rs"]
mod function;

/// Rest-to-rest time-optimal duration over `d` with `v_max`, `a_max`, written out independently of
/// the library: `d/v + v/a` once the cruise speed is reached (`d ≥ v²/a`), else `2 √(d/a)`.
pub fn trapezoid_time(d: f64, v: f64, a: f64) -> f64 {
    let d = d.abs();
    if d >= v * v / a {
        d / v + v / a
    } else {
        2.0 * (d / a).sqrt()
    }
}

/// Asserts `x ≈ y` to 1e-9 (absolute, values are millimetres and seconds of order 1..1000).
#[track_caller]
pub fn close(x: f64, y: f64) {
    assert!((x - y).abs() < 1e-9, "{x} != {y}");
}
