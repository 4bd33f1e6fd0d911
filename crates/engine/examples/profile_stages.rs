//! Profiling aid: times the bench's evasion case with and without smoothing, and with each search
//! strategy, to see which stage dominates.
use gantry_engine::{Config, Engine};
use gantry_geometry::default_scene;

fn time(config: Config, label: &str) {
    let busy = Engine::new(default_scene(), config).unwrap();
    for l in ["move liha x=340mm", "move liha/1 z=20mm"] {
        busy.plan_and_commit(l, 0.0).unwrap();
    }
    let t = busy.makespan();
    busy.plan_and_commit("move roma y=600mm", t).unwrap();
    let n = 300;
    let start = std::time::Instant::now();
    let mut total = 0.0;
    for _ in 0..n {
        total += busy
            .plan_at("move liha/1 x=500mm z=80mm", t)
            .unwrap()
            .makespan();
    }
    println!(
        "{label}: {:.1} µs per plan (makespan sum {total:.3})",
        start.elapsed().as_secs_f64() * 1e6 / n as f64
    );
}

fn main() {
    time(Config::default(), "default");
    time(
        Config {
            smoothing: None,
            ..Config::default()
        },
        "no smoothing",
    );
}
