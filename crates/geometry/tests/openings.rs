//! Opening grids (issue 17): loading, validation errors, well names and the geometry of a grid.
//! Expected values are hand computations from the ANSI/SLAS 96-well facts of the data file
//! (127.76 × 85.48 mm, pitch 9 mm, A1 14.38 mm from the left and 11.24 mm from the rear edge).

use gantry_geometry::{load_scene_str, Aabb, OpeningIndex};

const DECK: &str = "deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 1000.0, 1000.0] }\n";

/// A 96-well plate at (100, 200, 10) with the given `openings` line.
fn plate(openings: &str) -> String {
    format!(
        "{DECK}[[object]]\nid = \"plate\"\nmin = [100.0, 200.0, 10.0]\nmax = [227.76, 285.48, 24.35]\n{openings}\n"
    )
}

const SBS96: &str = "openings = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [6.4, 6.4], bottom = 3.9, start = 13.2, dispense = 13.2, travel = 23.2 }";

fn err(text: &str) -> (usize, String) {
    match load_scene_str(text, "bad.toml") {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => (e.line().unwrap_or(0), e.to_string()),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn a_96_well_grid_loads_and_places_a1_and_h12() {
    let scene = load_scene_str(&plate(SBS96), "plate.toml").expect("loads");
    let o = &scene.objects[0];
    let g = o.openings.expect("has openings");
    assert_eq!((g.rows, g.columns, g.len()), (8, 12, 96));
    assert_eq!(g.heights.travel, Some(23.2));
    // A1: 100 + 14.38 = 114.38; rear edge 285.48 − 11.24 = 274.24.
    let a1 = g.centre(&o.aabb, g.index("A1").unwrap());
    assert!(close(a1[0], 114.38) && close(a1[1], 274.24), "{a1:?}");
    // H12: 114.38 + 11·9 = 213.38; 274.24 − 7·9 = 211.24.
    let h12 = g.centre(&o.aabb, g.index("h12").unwrap());
    assert!(close(h12[0], 213.38) && close(h12[1], 211.24), "{h12:?}");
    // Bottom 10 + 3.9; the prism of B3 is 6.4 wide around (114.38 + 18, 274.24 − 9).
    let b3 = g.opening_box(&o.aabb, OpeningIndex { row: 1, column: 2 });
    assert!(close(b3.min[0], 129.18) && close(b3.max[0], 135.58));
    assert!(close(b3.min[1], 262.04) && close(b3.max[1], 268.44));
    assert!(close(b3.min[2], 13.9) && close(b3.max[2], 24.35));
    assert_eq!(g.index("I1"), None);
    assert_eq!(g.index("A13"), None);
    assert_eq!(g.index("A0"), None);
}

#[test]
fn containing_is_strict_at_the_walls() {
    let scene = load_scene_str(&plate(SBS96), "plate.toml").unwrap();
    let o = &scene.objects[0];
    let g = o.openings.unwrap();
    // A1's footprint: x (111.18, 117.58), y (271.04, 277.44).
    let probe = |x0: f64, x1: f64, y0: f64, y1: f64| {
        g.containing(&o.aabb, &Aabb::from_corners([x0, y0, 0.0], [x1, y1, 50.0]))
    };
    let a1 = Some(OpeningIndex { row: 0, column: 0 });
    assert_eq!(probe(112.0, 117.0, 272.0, 277.0), a1);
    // Touching a wall (x = 111.18 exactly as computed by the grid) is not inside.
    let wall = g
        .opening_box(&o.aabb, OpeningIndex { row: 0, column: 0 })
        .min[0];
    assert_eq!(probe(wall, 117.0, 272.0, 277.0), None);
    assert_eq!(probe(112.0, 117.0, 272.0, 277.5), None);
    // Wider than the opening, or between two wells.
    assert_eq!(probe(111.0, 118.0, 272.0, 277.0), None);
    assert_eq!(probe(117.0, 121.0, 272.0, 277.0), None);
    // Outside the grid altogether (left of the plate, behind it).
    assert_eq!(probe(90.0, 95.0, 272.0, 277.0), None);
    assert_eq!(probe(112.0, 117.0, 290.0, 295.0), None);
    // H12 on the far corner.
    assert_eq!(
        probe(211.0, 215.0, 209.0, 213.0),
        Some(OpeningIndex { row: 7, column: 11 })
    );
}

#[test]
fn well_names_round_trip() {
    for (name, row, column) in [("A1", 0, 0), ("H12", 7, 11), ("P24", 15, 23), ("b7", 1, 6)] {
        let i = OpeningIndex::parse(name).unwrap();
        assert_eq!((i.row, i.column), (row, column), "{name}");
        assert_eq!(i.name(), name.to_ascii_uppercase());
    }
    for bad in [
        "",
        "A",
        "1A",
        "A-1",
        "A01",
        "AA1",
        "A1x",
        "Ä1",
        "A99999999999",
    ] {
        assert_eq!(OpeningIndex::parse(bad), None, "{bad}");
    }
}

#[test]
fn channel_flag_loads() {
    let text = format!(
        "{DECK}[[device]]\nid = \"ch\"\nbox = {{ min = [0.0, 0.0, 0.0], max = [5.0, 5.0, 5.0] }}\nchannel = true\n"
    );
    let scene = load_scene_str(&text, "ch.toml").unwrap();
    assert!(scene.bodies[0].channel);
    let text = format!(
        "{DECK}[[device]]\nid = \"arm\"\nbox = {{ min = [0.0, 0.0, 0.0], max = [5.0, 5.0, 5.0] }}\n"
    );
    assert!(!load_scene_str(&text, "arm.toml").unwrap().bodies[0].channel);
}

#[test]
fn a_trough_is_one_long_opening_touching_no_wall_twice() {
    // Trough 100 ml: 24 × 84 site, one opening, footprint equal to the box may touch its edges.
    let text = format!(
        "{DECK}[[object]]\nid = \"trough\"\nmin = [138.0, 259.2, 10.0]\nmax = [162.0, 343.2, 101.0]\nopenings = {{ rows = 1, columns = 1, pitch = [24.0, 84.0], first = [12.0, 42.0], footprint = [24.0, 84.0], bottom = 4.5 }}\n"
    );
    let scene = load_scene_str(&text, "trough.toml").unwrap();
    let g = scene.objects[0].openings.unwrap();
    let b = g.opening_box(&scene.objects[0].aabb, OpeningIndex { row: 0, column: 0 });
    assert!(close(b.min[0], 138.0) && close(b.max[1], 343.2) && close(b.min[2], 14.5));
}

#[test]
fn invalid_grids_name_the_key_and_the_fix() {
    let cases = [
        (
            "openings = { rows = 0, columns = 12, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [6.4, 6.4], bottom = 3.9 }",
            "object[0].openings.rows",
            "must be a whole number in [1, 26]",
        ),
        (
            "openings = { rows = 27, columns = 1, pitch = [9.0, 3.0], first = [14.38, 1.24], footprint = [6.4, 1.0], bottom = 3.9 }",
            "object[0].openings.rows",
            "[1, 26]",
        ),
        (
            "openings = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [9.5, 6.4], bottom = 3.9 }",
            "object[0].openings.footprint",
            "x size 9.5 is larger than the pitch 9",
        ),
        (
            "openings = { rows = 8, columns = 12, pitch = [9.0, 0.0], first = [14.38, 11.24], footprint = [6.4, 6.4], bottom = 3.9 }",
            "object[0].openings.pitch",
            "> 0",
        ),
        (
            "openings = { rows = 8, columns = 14, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [6.4, 6.4], bottom = 3.9 }",
            "object[0].openings",
            "outside the object's x",
        ),
        (
            "openings = { rows = 9, columns = 12, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [6.4, 6.4], bottom = 3.9 }",
            "object[0].openings",
            "outside the object's y",
        ),
        (
            "openings = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [1.0, 11.24], footprint = [6.4, 6.4], bottom = 3.9 }",
            "object[0].openings",
            "outside the object's x",
        ),
        (
            "openings = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [6.4, 6.4], bottom = -0.5 }",
            "object[0].openings.bottom",
            "bottom = -0.5 must be a finite height >= 0",
        ),
        (
            "openings = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [6.4, 6.4], bottom = 15.0 }",
            "object[0].openings.bottom",
            "not below the object's top",
        ),
        (
            "openings = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [6.4, 6.4], bottom = 3.9, travel = 2.0 }",
            "object[0].openings.travel",
            "travel = 2 must be a finite height >= 3.9",
        ),
        (
            "openings = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [6.4, 6.4], bottom = 3.9, depth = 2.0 }",
            "",
            "unknown field `depth`",
        ),
    ];
    for (line, key, problem) in cases {
        let (l, msg) = err(&plate(line));
        assert_eq!(l, 6, "{msg}");
        assert!(msg.contains(key), "{key}: {msg}");
        assert!(msg.contains(problem), "{problem}: {msg}");
    }
}

#[test]
fn the_default_deck_declares_wells_from_the_data_file() {
    let scene = gantry_geometry::default_scene();
    let obj = |id: &str| &scene.objects[scene.object_id(id).unwrap().index()];
    // plate_1 at min [493.12, 259.21, 62.5], max [620.88, 344.69, 76.85]: A1 at 493.12 + 14.38,
    // 344.69 − 11.24 (ANSI/SLAS, S12); H12 11 and 7 pitches of 9 mm on; bottom 62.5 + 3.9 and
    // travel 62.5 + 23.2 (EVOware, S5).
    let p1 = obj("plate_1");
    let g = p1.openings.expect("plate_1 has wells");
    let a1 = g.centre(&p1.aabb, g.index("A1").unwrap());
    assert!(close(a1[0], 507.5) && close(a1[1], 333.45), "{a1:?}");
    let h12 = g.centre(&p1.aabb, g.index("H12").unwrap());
    assert!(close(h12[0], 606.5) && close(h12[1], 270.45), "{h12:?}");
    assert!(close(g.bottom_z(&p1.aabb), 66.4));
    assert!(close(p1.aabb.min[2] + g.heights.travel.unwrap(), 85.7));
    // plate384_1 at min [798.62, 115.51, 62.7], max [926.38, 200.99, 77.05]: P24 at
    // 798.62 + 12.1 + 23 · 4.5, 200.99 − 9.0 − 15 · 4.5 (EVOware first well and pitch, S5).
    let p384 = obj("plate384_1");
    let g = p384.openings.unwrap();
    assert_eq!((g.rows, g.columns), (16, 24));
    let p24 = g.centre(&p384.aabb, g.index("P24").unwrap());
    assert!(close(p24[0], 914.22) && close(p24[1], 124.49), "{p24:?}");
    assert_eq!(g.index("Q1"), None);
    // Every plate and trough has openings.
    for id in [
        "plate_2",
        "plate_3",
        "plate_4",
        "plate_5",
        "deepwell_1",
        "pcr_1",
        "pcr_2",
    ] {
        assert_eq!(obj(id).openings.map(|g| g.len()), Some(96), "{id}");
    }
    for id in [
        "trough100_1",
        "trough100_2",
        "trough100_3",
        "trough200_1",
        "trough200_2",
    ] {
        assert_eq!(obj(id).openings.map(|g| g.len()), Some(1), "{id}");
    }
    // The channels are the eight DiTi cones under the LiHa channels: 4 x 4 mm, the lowest 11 mm
    // (the fitting depth, S10); the 9 mm channel boxes start above them.
    let channels: Vec<&str> = scene
        .bodies
        .iter()
        .filter(|b| b.channel)
        .map(|b| b.id.as_str())
        .collect();
    let cones: Vec<String> = (1..=8).map(|k| format!("liha/{k}/cone")).collect();
    assert_eq!(channels, cones);
    for k in 1..=8 {
        let cone = scene.body(scene.body_id(&format!("liha/{k}/cone")).unwrap());
        assert_eq!(cone.shape.min, [-2.0, -2.0, 0.0]);
        assert_eq!(cone.shape.max, [2.0, 2.0, 11.0]);
        let channel = scene.body(cone.parent.unwrap());
        assert_eq!(channel.id, format!("liha/{k}"));
        assert_eq!(channel.shape.min[2], 11.0);
    }
    // tips200_1 at min [201.3, 265.7, 4.5], max [328.3, 354.2, 104.5]: A1 at 201.3 + 12.2,
    // 354.2 − 13.2 (EVOware first well, S5); 200 µl tips 58.5 long, fitting 11.0 (S9, S10); their
    // ends 100 − 58.5 above the rack's base.
    let rack = obj("tips200_1");
    let g = rack.openings.unwrap();
    let a1 = g.centre(&rack.aabb, g.index("A1").unwrap());
    assert!(close(a1[0], 213.5) && close(a1[1], 341.0), "{a1:?}");
    assert!(close(g.bottom, 41.5));
    let tip = g.tip.unwrap();
    assert!(close(tip.length, 58.5) && close(tip.fitting_depth, 11.0));
    assert!(close(tip.extension(), 47.5));
    let tip = obj("tips1000_1").openings.unwrap().tip.unwrap();
    assert!(close(tip.extension(), 96.1 - 11.0));
    // The waste drops tips at EVOware's Z-dispense 125.5 above its base (S5).
    let waste = obj("diti_waste_1").openings.unwrap();
    assert_eq!(waste.len(), 1);
    assert!(waste.tip.is_none() && close(waste.heights.dispense.unwrap(), 125.5));
}
