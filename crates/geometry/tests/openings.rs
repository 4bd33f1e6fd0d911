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

/// A head body `head` with the given box and `tip_grid` line (`DECK` only).
fn head(shape: &str, line: &str) -> String {
    format!(
        "{DECK}[[device]]\nid = \"head\"\nmount = [500.0, 500.0, 500.0]\nbox = {shape}\n{line}\n"
    )
}

/// 8 × 12 tips at 9 mm, each 4 × 4, A1 at (−49.5, 31.5): the block x −49.5 − 2 … −49.5 + 99 + 2,
/// y 31.5 + 2 … 31.5 − 63 − 2.
const MCA_BOX: &str = "{ min = [-51.5, -33.5, 0.0], max = [51.5, 33.5, 47.5] }";
const MCA_TIPS: &str = "tip_grid = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [-49.5, 31.5], footprint = [4.0, 4.0] }";

#[test]
fn a_tip_grid_loads_and_every_tip_fits_the_96_wells_when_a1_is_over_a1() {
    let text = format!(
        "{}[[object]]\nid = \"plate\"\nmin = [100.0, 200.0, 10.0]\nmax = [227.76, 285.48, 24.35]\n{SBS96}\n",
        head(MCA_BOX, MCA_TIPS)
    );
    let scene = load_scene_str(&text, "mca.toml").expect("loads");
    let b = &scene.bodies[0];
    let t = b.tip_grid.expect("has tips");
    assert!(!b.channel && b.enters_openings());
    assert_eq!((t.rows, t.columns), (8, 12));
    let o = &scene.objects[0];
    let g = o.openings.unwrap();
    // The plate's A1 at (114.38, 274.24): the head's origin there minus A1's offset, (163.88,
    // 242.74). H12's tip at 163.88 − 49.5 + 99 = 213.38, 242.74 + 31.5 − 63 = 211.24: H12's well.
    let origin = [114.38 + 49.5, 274.24 - 31.5];
    let h12 = t.centre(origin, OpeningIndex { row: 7, column: 11 });
    assert!(close(h12[0], 213.38) && close(h12[1], 211.24), "{h12:?}");
    assert!(g.holds_tips(&o.aabb, &t, origin, 0.0));
    // Tips 4 wide in wells 6.4 wide: 1.2 each side; clearance 1.1 fits, 1.2 touches the walls.
    assert!(g.holds_tips(&o.aabb, &t, origin, 1.1));
    assert!(!g.holds_tips(&o.aabb, &t, origin, 1.2));
    // Half a pitch off on x or on y: every tip on a rib.
    assert!(!g.holds_tips(&o.aabb, &t, [origin[0] + 4.5, origin[1]], 0.0));
    assert!(!g.holds_tips(&o.aabb, &t, [origin[0], origin[1] - 4.5], 0.0));
    // 1.1 off on x: each tip x (cx − 0.9, cx + 3.1) inside (cx − 3.2, cx + 3.2); 1.3 off: 3.3 out.
    assert!(g.holds_tips(&o.aabb, &t, [origin[0] + 1.1, origin[1]], 0.0));
    assert!(!g.holds_tips(&o.aabb, &t, [origin[0] + 1.3, origin[1]], 0.0));
    // One column to the right: column 12 of tips is off the plate.
    assert!(!g.holds_tips(&o.aabb, &t, [origin[0] + 9.0, origin[1]], 0.0));
    // Body::fits_openings reads the origin off the volume (shape + clearance, absolute).
    let vol = b.volume_at([origin[0], origin[1], 20.0]);
    assert!(b.fits_openings(&g, &o.aabb, &vol));
    let off = b.volume_at([origin[0] + 4.5, origin[1], 20.0]);
    assert!(!b.fits_openings(&g, &o.aabb, &off));
}

#[test]
fn invalid_tip_grids_name_the_key_and_the_fix() {
    let cases = [
        (
            MCA_BOX,
            "tip_grid = { rows = 0, columns = 12, pitch = [9.0, 9.0], first = [-49.5, 31.5], footprint = [4.0, 4.0] }",
            "device[0].tip_grid.rows",
            "must be a whole number in [1, 26]",
        ),
        (
            MCA_BOX,
            "tip_grid = { rows = 8, columns = 12, pitch = [9.0, -9.0], first = [-49.5, 31.5], footprint = [4.0, 4.0] }",
            "device[0].tip_grid.pitch",
            "> 0",
        ),
        (
            MCA_BOX,
            "tip_grid = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [-49.5, 31.5], footprint = [10.0, 4.0] }",
            "device[0].tip_grid.footprint",
            "x size 10 is larger than the pitch 9",
        ),
        // The box one tip wider than the block on x (a housing in the tips' body).
        (
            "{ min = [-75.0, -33.5, 0.0], max = [75.0, 33.5, 47.5] }",
            MCA_TIPS,
            "device[0].tip_grid",
            "the tips span x = [-51.5, 51.5] but the box is x = [-75, 75]",
        ),
        (
            MCA_BOX,
            "tip_grid = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [-49.5, 31.5], footprint = [4.0, 4.0] }\nchannel = true",
            "device[0].tip_grid",
            "either a channel",
        ),
        (
            MCA_BOX,
            "tip_grid = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [-49.5, 31.5], size = [4.0, 4.0] }",
            "",
            "unknown field `size`",
        ),
    ];
    for (shape, line, key, problem) in cases {
        let (l, msg) = err(&head(shape, line));
        assert_eq!(l, 6, "{msg}");
        assert!(msg.contains(key), "{key}: {msg}");
        assert!(msg.contains(problem), "{problem}: {msg}");
    }
}

#[test]
fn the_default_deck_s_mca96_has_8_by_12_tips_over_its_block() {
    let scene = gantry_geometry::default_scene();
    let heads: Vec<&str> = scene
        .bodies
        .iter()
        .filter(|b| b.tip_grid.is_some())
        .map(|b| b.id.as_str())
        .collect();
    assert_eq!(heads, ["mca96/1/tips"]);
    let tips = scene.body(scene.body_id("mca96/1/tips").unwrap());
    let t = tips.tip_grid.unwrap();
    // The data file's mca96 layout: 12 x 8 at 9.0 mm (SBS 96 format).
    assert_eq!((t.rows, t.columns, t.pitch), (8, 12, [9.0, 9.0]));
    // Centred: A1 5.5 pitches left, 3.5 to the rear of the head's origin.
    assert_eq!(t.first, [-49.5, 31.5]);
    // The housing starts where the tips end: 58.5 − 11.0 = 47.5 above the tips' ends.
    let housing = scene.body(tips.parent.unwrap());
    assert_eq!(housing.id, "mca96/1");
    assert_eq!((tips.shape.max[2], housing.shape.min[2]), (47.5, 47.5));
    // Its z reaches 40 (tips' ends), below plate_1's well bottom 66.4.
    assert_eq!(housing.axes[2].unwrap().range, [40.0, 250.0]);
}

#[test]
fn max_spacing_loads_from_the_data_file_and_a_bad_one_names_its_key() {
    // The data file's liha.y_spacing.max: 38 mm (S2: PAA ys between 90 and 380 in 1/10 mm).
    let scene = gantry_geometry::default_scene();
    let liha = scene.body(scene.body_id("liha").unwrap());
    assert_eq!(liha.max_spacing, Some(38.0));
    assert_eq!(scene.body(scene.body_id("roma").unwrap()).max_spacing, None);
    for bad in ["0.0", "-3.0", "nan"] {
        let (l, msg) = err(&head(MCA_BOX, &format!("{MCA_TIPS}\nmax_spacing = {bad}")));
        assert_eq!(l, 7, "{msg}");
        assert!(msg.contains("device[0].max_spacing"), "{msg}");
        assert!(msg.contains("must be a finite distance > 0"), "{msg}");
    }
}
