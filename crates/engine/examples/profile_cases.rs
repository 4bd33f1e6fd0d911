//! Profiling aid: plans the engine bench's group or transfer case N times from the idle default
//! deck, for instruction counts under callgrind (`profile_cases N group`, `profile_cases N transfer`;
//! the count of one case is the difference between N and 1 plans divided by N − 1).
use gantry_engine::{Config, Engine};
use gantry_geometry::default_scene;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10);
    let request = match std::env::args().nth(2).as_deref() {
        Some("group") => "move liha x=300mm; move roma y=500mm; move mca96 y=100mm",
        _ => "move plate_1, site_g23_2",
    };
    let idle = Engine::new(default_scene(), Config::default()).unwrap();
    let mut total = 0.0;
    for _ in 0..n {
        total += idle.plan(request).unwrap().makespan();
    }
    println!("{total}");
}
