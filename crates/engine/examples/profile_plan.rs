//! Profiling aid: plans the bench's evasion case many times (run under `perf record`).
use gantry_engine::{Config, Engine};
use gantry_geometry::default_scene;

fn main() {
    let busy = Engine::new(default_scene(), Config::default()).unwrap();
    for l in ["move liha x=340mm", "move liha/1 z=20mm"] {
        busy.plan_and_commit(l, 0.0).unwrap();
    }
    let t = busy.makespan();
    busy.plan_and_commit("move roma y=600mm", t).unwrap();
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(200);
    let mut total = 0.0;
    for _ in 0..n {
        total += busy
            .plan_at("move liha/1 x=500mm z=80mm", t)
            .unwrap()
            .makespan();
    }
    println!("{total}");
}
