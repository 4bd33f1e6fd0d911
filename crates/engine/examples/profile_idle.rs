//! Profiling aid: plans one move on the idle default deck many times (run under `perf record`).
use gantry_engine::{Config, Engine};
use gantry_geometry::default_scene;

fn main() {
    let e = Engine::new(default_scene(), Config::default()).unwrap();
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(20_000);
    let t = std::time::Instant::now();
    let mut total = 0.0;
    for _ in 0..n {
        total += e.plan("move liha x=600mm").unwrap().makespan();
    }
    println!(
        "{total} {:.1} µs per plan",
        t.elapsed().as_secs_f64() * 1e6 / n as f64
    );
}
