//! The `gantry` binary end to end: exit codes, caret errors on stderr, the scene table.

use std::process::{Command, Output};

fn gantry(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gantry"))
        .args(args)
        .output()
        .expect("gantry runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn parse_prints_resolved_requests() {
    let o = gantry(&["parse", "move liha/3 x=300mm z+=-2cm; move roma y=120mm"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    // liha/3 is at z = 171 mm at home (fully raised): 171 - 20 = 151.
    assert!(out.contains("move liha/3: x = 300 mm, z = 151 mm"), "{out}");
    assert!(out.contains("move roma: y = 120 mm"), "{out}");
    let o = gantry(&["parse", "--json", "move liha/1 x=1cm y+=0.3m"]);
    assert!(
        !o.status.success(),
        "x = 10 mm is outside liha/1's reach [100, 932.8]"
    );
    let o = gantry(&["parse", "--json", "move liha/1 x=30cm y-=10cm"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["group"][0]["device"], "liha/1");
    assert_eq!(v["group"][0]["targets"]["x"], 300.0);
    // Home y of channel 1 is 346.5 - 10.31 = 336.19; minus 100 mm.
    let y = v["group"][0]["targets"]["y"].as_f64().unwrap();
    assert!((y - 236.19).abs() < 1e-9, "{y}");
}

#[test]
fn every_bad_input_class_exits_2_with_a_caret() {
    for req in [
        "",
        "move",
        "move lhia/1 x=300mm",
        "move liha//1 x=300mm",
        "move liha/1",
        "move liha r=5mm",
        "move liha/1 y=100mm y+=1mm",
        "move liha/1 x=5ml",
        "move liha/1 x=1e999",
        "move liha/1 x=2m",
    ] {
        let o = gantry(&["parse", req]);
        assert_eq!(o.status.code(), Some(2), "{req:?}: {}", text(&o.stderr));
        let err = text(&o.stderr);
        assert!(
            err.starts_with("error: ") && err.contains('^'),
            "{req:?}: {err}"
        );
        assert!(o.stdout.is_empty(), "{req:?} printed a result");
    }
}

#[test]
fn scene_shows_merged_ranges_of_a_file() {
    let dir = std::env::temp_dir().join(format!("gantry-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("two-arms.toml");
    std::fs::write(
        &file,
        r#"
name = "two arms"
deck = { min = [0.0, 0.0, 0.0], max = [1500.0, 700.0, 800.0] }
[[object]]
id = "tiprack"
min = [400.0, 100.0, 0.0]
max = [520.0, 300.0, 120.0]
[[device]]
id = "liha"
mount = [0.0, 0.0, 600.0]
box = { min = [0.0, 0.0, 0.0], max = [120.0, 700.0, 150.0] }
clearance = 2.0
axes.x = { range = [0.0, 1300.0], v_max = 800.0, a_max = 2000.0 }
home = { x = 100.0 }
[[device]]
id = "liha/1"
parent = "liha"
mount = [60.0, 0.0, -590.0]
box = { min = [-5.0, -5.0, 0.0], max = [5.0, 5.0, 150.0] }
axes.y = { range = [50.0, 650.0], v_max = 400.0, a_max = 1500.0 }
axes.z = { range = [0.0, 590.0], v_max = 300.0, a_max = 1500.0 }
home = { y = 150.0, z = 50.0 }
"#,
    )
    .unwrap();
    let o = gantry(&["scene", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    let line = out
        .lines()
        .find(|l| l.starts_with("liha/1"))
        .expect("liha/1 row");
    assert!(line.contains("[60, 1360]"), "{line}");
    let o = gantry(&["scene", "--json", file.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v["bodies"][1]["merged_range"][0],
        serde_json::json!([60.0, 1360.0])
    );
    std::fs::write(
        &file,
        "deck = { min = [0.0, 0.0, 0.0], max = [1.0, 1.0] }\n",
    )
    .unwrap();
    let o = gantry(&["scene", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("two-arms.toml:1:"),
        "{}",
        text(&o.stderr)
    );
    let o = gantry(&["scene"]);
    assert!(text(&o.stdout).contains("liha/8"));
}

#[test]
fn spline_prints_thesis_notation() {
    let o = gantry(&["spline", "1,5 2,3 3,3 4,6 5,9 6,6"]);
    assert!(o.status.success());
    assert!(
        text(&o.stdout).contains("S_0(x) = 0.349(x - 1)^3 - 2.349(x - 1) + 5"),
        "{}",
        text(&o.stdout)
    );
    let o = gantry(&["spline", "1,5"]);
    assert_eq!(o.status.code(), Some(2));
}

fn script(name: &str, body: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gantry-cli-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(name);
    std::fs::write(&file, body).unwrap();
    file
}

/// `gantry run` executes timed lines and events through the live path; a line that cannot be
/// carried out when its time comes is reported, the run goes on, and the exit code is 3.
#[test]
fn run_executes_timed_lines_and_events() {
    let file = script(
        "events.gantry",
        "# liha goes right, is paused and resumed; roma stalls; mca96 has nothing to abort\n\
         move liha x=600mm\n\
         @0.2 pause liha\n\
         @1.0 resume liha\n\
         @1.2 move roma y=300mm\n\
         @1.3 fault roma stall\n\
         @2.0 abort mca96\n\
         wait\n",
    );
    let o = gantry(&["run", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(out.contains("move liha x=600mm: done"), "{out}");
    assert!(out.contains("move roma y=300mm: failed"), "{out}");
    assert!(out.contains("stall"), "{out}");
    assert!(
        out.contains("events.gantry:7: refused at t = 2 s: `mca96` has no current move"),
        "{out}"
    );
    let o = gantry(&["run", "--json", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let outcomes: Vec<&str> = v["moves"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["outcome"].as_str().unwrap())
        .collect();
    assert_eq!(outcomes, ["done", "failed", "refused"]);
}

/// The whole script is checked before anything moves: a misspelt device, a time that goes back,
/// an unknown fault kind exit 2 with the line and a caret.
#[test]
fn run_checks_the_whole_script_first() {
    for (body, needle) in [
        (
            "move liha x=600mm\nmove lihaa x=300mm\n",
            "line 2: unknown device `lihaa`",
        ),
        (
            "@1 move liha x=600mm\n@0.5 move roma y=300mm\n",
            "goes back in time",
        ),
        ("move liha x=600mm\n@1 fault liha melt\n", "stall"),
        ("@soon move liha x=600mm\n", "is not a clock time"),
        // Past 1e6 s the clock no longer resolves nanoseconds (fuzz finding seed-far).
        ("@1e308 move liha x=600mm\n", "is not a clock time"),
        ("@1000001 move liha x=600mm\n", "from 0 to 1e6"),
        ("@1 pause lihaa\n", "did you mean `liha`"),
    ] {
        let file = script("bad.gantry", body);
        let o = gantry(&["run", file.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{body:?}: {}", text(&o.stderr));
        let err = text(&o.stderr);
        assert!(err.contains(needle) && err.contains('^'), "{body:?}: {err}");
        assert!(o.stdout.is_empty(), "{body:?} printed a result");
    }
}

/// `plan` and `run` take the search and the smoothing by name; the exact searches agree on the
/// route's duration without smoothing; a bad name exits 2; spline points may start with a minus.
#[test]
fn strategies_are_chosen_on_the_command_line() {
    let makespan = |args: &[&str]| -> f64 {
        let mut all = vec!["plan", "--json"];
        all.extend_from_slice(args);
        all.push("move liha/1 x=500mm z=80mm");
        let o = gantry(&all);
        assert!(o.status.success(), "{args:?}: {}", text(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["makespan"].as_f64().unwrap()
    };
    let sharp: Vec<f64> = ["dijkstra", "astar", "idastar", "fringe"]
        .iter()
        .map(|s| makespan(&["--search", s, "--smoothing", "sharp"]))
        .collect();
    for t in &sharp {
        assert!((t - sharp[0]).abs() < 1e-6, "{sharp:?}");
    }
    for s in ["spline", "sinus"] {
        makespan(&["--smoothing", s]);
    }
    let o = gantry(&["plan", "--search", "bfs", "move liha x=300mm"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("dijkstra"), "{}", text(&o.stderr));
    let o = gantry(&["spline", "-5,3 0,1 2,2"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("S_0"), "{}", text(&o.stdout));
}
