//! Profiling aid: parse + resolve of one request many times (run under `perf record`).
use gantry_dsl::{parse, resolve, RequestConfig};
use gantry_engine::SceneCatalogue;
use gantry_geometry::default_scene;

fn main() {
    let scene = default_scene();
    let state = scene.home_state();
    let catalogue = SceneCatalogue::new(&scene, &state);
    let cfg = RequestConfig::default();
    let text = "move liha/1 x=30cm y+=-0.03m";
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1_000_000);
    let mut sum = 0usize;
    let t = std::time::Instant::now();
    for _ in 0..n {
        let g = parse(std::hint::black_box(text)).unwrap();
        sum += resolve(&g, text, &catalogue, &cfg).unwrap().len();
    }
    println!(
        "{sum} {:.1} ns per request",
        t.elapsed().as_nanos() as f64 / n as f64
    );
}
