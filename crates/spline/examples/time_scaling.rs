//! Profiling aid: how long `apply_to_axes` takes on a short evading route (the engine bench's
//! case: up, across, down) and what duration it reaches, for several scaling settings.
use gantry_spline::{
    apply_to_axes, Kinematics, NaturalSpline, Smoother, TimeScalingConfig, Waypoint3,
};

fn main() {
    let p = |x, y, z| Waypoint3 { x, y, z };
    let points = [
        p(340.0, 336.19, 20.0),
        p(340.0, 336.19, 104.502),
        p(482.8, 336.19, 104.502),
        p(500.0, 336.19, 80.0),
    ];
    let k = |v_max, a_max| Kinematics { v_max, a_max };
    let axes = [k(1000.0, 1600.0), k(350.0, 2400.0), k(400.0, 2000.0)];
    let route = NaturalSpline.smooth(&points).unwrap();
    for (knots, balance, iters) in [
        (6, 32, 64),
        (6, 32, 0),
        (3, 8, 0),
        (2, 32, 0),
        (2, 8, 0),
        (2, 4, 0),
        (2, 2, 0),
        (2, 0, 0),
        (1, 4, 0),
    ] {
        let mut cfg = TimeScalingConfig::new(axes);
        cfg.knots_per_piece = knots;
        cfg.balance_rounds = balance;
        cfg.max_iterations = iters;
        let n = 200;
        let t = std::time::Instant::now();
        let mut d = 0.0;
        for _ in 0..n {
            d = apply_to_axes(&route, &cfg).unwrap().duration();
        }
        println!(
            "knots {knots} balance {balance} iters {iters}: {:.1} µs, duration {d:.4} s",
            t.elapsed().as_secs_f64() * 1e6 / n as f64
        );
    }
}
