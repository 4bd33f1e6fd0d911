//! Addressing wells (issue 17): `move ch/1 to plate:A1 z=bottom+2mm`, named heights, spreads of
//! channels over a column, and every error of it with its span. Expected values are hand
//! arithmetic on the catalogue below, never the resolver's output.

use gantry_dsl::{
    parse, resolve, Action, BodyHandle, Catalogue, ErrorKind, MoveRequests, ObjectHandle,
    RequestConfig, RequestError, WellGrid,
};
use gantry_units::Axis;

/// Channels `ch/1` … `ch/4` (handles 1 … 4) at x = 100, y = 500 − 9·(k − 1), z = 150, each moving
/// x, y, z within [0, 1000] (z within [0, 200]); `ch/3` carries a tip reaching 47.5 below its
/// origin; neighbours need 9 apart on y. Objects: `plate` (96 wells, A1 at (414.38, 174.24),
/// bottom 66.4, top 76.85, start = dispense = 75.7, no travel), `trough` (one well at (150, 300),
/// bottom 14.5, top 101, travel 124.2, 80 long on y), `p384` (16 × 24 at 4.5), `box` (no wells);
/// `narrow` (one well at (600, 300), 30 long), `long` (one well at (700, 300), 200 long), `wide`
/// (4 rows at 40 mm, A1 at (800, 400)). Neighbours stand at most 38 apart (the LiHa's limit).
struct Deck;

const PLATE: WellGrid = WellGrid {
    rows: 8,
    columns: 12,
    pitch: [9.0, 9.0],
    a1: [414.38, 174.24],
    bottom: 66.4,
    top: 76.85,
    footprint: [5.76, 5.76],
    start: Some(75.7),
    dispense: Some(75.7),
    travel: None,
};

impl Catalogue for Deck {
    fn body(&self, name: &str) -> Option<BodyHandle> {
        let k: u32 = name.strip_prefix("ch/")?.parse().ok()?;
        (1..=4).contains(&k).then_some(BodyHandle(k))
    }
    fn body_names(&self) -> Vec<String> {
        (1..=4).map(|k| format!("ch/{k}")).collect()
    }
    fn object(&self, name: &str) -> Option<ObjectHandle> {
        [
            "plate", "trough", "p384", "box", "here", "narrow", "long", "wide",
        ]
        .iter()
        .position(|o| *o == name)
        .map(|i| ObjectHandle(i as u32 + 1))
    }
    fn object_names(&self) -> Vec<String> {
        ["plate", "trough", "p384", "box"]
            .map(String::from)
            .to_vec()
    }
    fn movable_axes(&self, _: BodyHandle) -> [bool; 3] {
        [true; 3]
    }
    fn position(&self, b: BodyHandle) -> [f64; 3] {
        [100.0, 500.0 - 9.0 * (f64::from(b.0) - 1.0), 150.0]
    }
    fn reach(&self, _: BodyHandle, axis: Axis) -> [f64; 2] {
        if axis == Axis::Z {
            [0.0, 200.0]
        } else {
            [0.0, 1000.0]
        }
    }
    fn wells(&self, o: ObjectHandle) -> Option<WellGrid> {
        match o.0 {
            1 => Some(PLATE),
            2 => Some(WellGrid {
                rows: 1,
                columns: 1,
                pitch: [24.0, 84.0],
                a1: [150.0, 300.0],
                bottom: 14.5,
                top: 101.0,
                footprint: [15.0, 80.0],
                start: None,
                dispense: None,
                travel: Some(124.2),
            }),
            3 => Some(WellGrid {
                rows: 16,
                columns: 24,
                pitch: [4.5, 4.5],
                a1: [810.72, 191.99],
                bottom: 66.6,
                top: 77.05,
                footprint: [3.0, 3.0],
                start: None,
                dispense: None,
                travel: None,
            }),
            // One well whose centre is 0.5 µm off where ch/2 stands (100, 491).
            5 => Some(WellGrid {
                rows: 1,
                columns: 1,
                pitch: [10.0, 10.0],
                a1: [100.0005, 491.0],
                bottom: 20.0,
                top: 40.0,
                footprint: [5.0, 5.0],
                start: None,
                dispense: None,
                travel: None,
            }),
            6 | 7 => Some(WellGrid {
                rows: 1,
                columns: 1,
                pitch: [20.0, 200.0],
                a1: [if o.0 == 6 { 600.0 } else { 700.0 }, 300.0],
                bottom: 10.0,
                top: 50.0,
                footprint: [10.0, if o.0 == 6 { 30.0 } else { 200.0 }],
                start: None,
                dispense: None,
                travel: None,
            }),
            8 => Some(WellGrid {
                rows: 4,
                columns: 1,
                pitch: [40.0, 40.0],
                a1: [800.0, 400.0],
                bottom: 10.0,
                top: 50.0,
                footprint: [20.0, 20.0],
                start: None,
                dispense: None,
                travel: None,
            }),
            _ => None,
        }
    }
    fn max_spacing(&self, _: BodyHandle, _: BodyHandle) -> f64 {
        38.0
    }
    fn depth_below_origin(&self, b: BodyHandle) -> f64 {
        if b.0 == 3 {
            47.5
        } else {
            0.0
        }
    }
    fn min_spacing(&self, _: BodyHandle, _: BodyHandle) -> f64 {
        9.0
    }
}

fn run(text: &str) -> Result<MoveRequests, RequestError> {
    resolve(&parse(text)?, text, &Deck, &RequestConfig::default())
}

/// The (body, targets) of each resolved move.
fn moves(text: &str) -> Vec<(u32, [Option<f64>; 3])> {
    run(text)
        .unwrap_or_else(|e| panic!("{e}"))
        .into_iter()
        .map(|r| match r.action {
            Action::Move { body, targets } => (body.0, targets),
            other => panic!("not a move: {other:?}"),
        })
        .collect()
}

fn near(a: Option<f64>, b: f64) -> bool {
    a.is_some_and(|a| (a - b).abs() <= 1e-9 * (1.0 + b.abs()))
}

fn assert_targets(got: [Option<f64>; 3], want: [Option<f64>; 3]) {
    for i in 0..3 {
        match want[i] {
            Some(w) => assert!(near(got[i], w), "axis {i}: {got:?} vs {want:?}"),
            None => assert_eq!(got[i], None, "axis {i}: {got:?} vs {want:?}"),
        }
    }
}

/// The error of `text`, and the text under its span.
fn error(text: &str) -> (ErrorKind, String) {
    let e = run(text).expect_err(text);
    let under = text[e.span.range()].to_owned();
    (e.kind, under)
}

#[test]
fn a_well_puts_the_channel_over_its_centre() {
    let m = moves("move ch/1 to plate:A1");
    assert_eq!(m.len(), 1);
    assert_eq!(m[0].0, 1);
    assert_targets(m[0].1, [Some(414.38), Some(174.24), None]);
    // H12: 11 columns right (+99), 7 rows to the front (−63).
    let m = moves("move ch/1 to plate:H12");
    assert_targets(m[0].1, [Some(513.38), Some(111.24), None]);
    // Lower-case well names read the same.
    assert_eq!(moves("move ch/1 to plate:h12"), m);
    // A trough's one well needs no name.
    let m = moves("move ch/2 to trough");
    assert_targets(m[0].1, [Some(150.0), Some(300.0), None]);
}

#[test]
fn named_heights_place_the_lowest_point() {
    let z = |text: &str| moves(text)[0].1[2];
    assert!(near(z("move ch/1 to plate:A1 z=bottom"), 66.4));
    assert!(near(z("move ch/1 to plate:A1 z=bottom+2mm"), 68.4));
    assert!(near(z("move ch/1 to plate:A1 z=bottom+0.2cm"), 68.4));
    assert!(near(z("move ch/1 to plate:A1 z=top"), 76.85));
    assert!(near(z("move ch/1 to plate:A1 z=top-1mm"), 75.85));
    assert!(near(z("move ch/1 to plate:A1 z=start"), 75.7));
    assert!(near(z("move ch/1 to plate:A1 z=dispense-1"), 74.7));
    assert!(near(z("move ch/1 to trough z=travel"), 124.2));
    // A tip reaching 47.5 below the origin: the origin goes 47.5 higher.
    assert!(near(
        z("move ch/3 to plate:B2 z=bottom+2mm"),
        66.4 + 2.0 + 47.5
    ));
    // Plain numbers and relative z still mean the origin.
    assert!(near(z("move ch/1 to plate:A1 z=80mm"), 80.0));
    assert!(near(z("move ch/1 to plate:A1 z-=80mm"), 70.0));
}

#[test]
fn a_range_spreads_channels_down_a_column_at_the_row_pitch() {
    let m = moves("move ch/1-4 to plate:A3 z=dispense");
    let bodies: Vec<u32> = m.iter().map(|(b, _)| *b).collect();
    assert_eq!(bodies, [1, 2, 3, 4]);
    // Column 3: x = 414.38 + 18; rows A..D: y = 174.24 − 9·k; x only on the first (one arm).
    assert_targets(m[0].1, [Some(432.38), Some(174.24), Some(75.7)]);
    assert_targets(m[1].1, [None, Some(165.24), Some(75.7)]);
    assert_targets(m[2].1, [None, Some(156.24), Some(75.7 + 47.5)]);
    assert_targets(m[3].1, [None, Some(147.24), Some(75.7)]);
    // Every statement of the spread carries the statement's span.
    let r = run("move ch/1-2 to plate:A1").unwrap();
    assert_eq!(r[0].span, r[1].span);
    // Rows E..H are the last four.
    assert_eq!(moves("move ch/1-4 to plate:E1").len(), 4);
}

#[test]
fn unknown_wells_and_labware_point_at_their_name() {
    for (text, well) in [
        ("move ch/1 to plate:I1", "I1"),
        ("move ch/1 to plate:A13", "A13"),
        ("move ch/1 to plate:A01", "A01"),
        ("move ch/1 to plate:A0", "A0"),
        ("move ch/1 to plate:AA1", "AA1"),
    ] {
        let (kind, under) = error(text);
        assert_eq!(
            kind,
            ErrorKind::UnknownWell {
                object: "plate".into(),
                well: well.into(),
                last: "H12".into()
            },
            "{text}"
        );
        assert_eq!(under, well);
    }
    let (kind, under) = error("move ch/1 to plat:A1");
    assert_eq!(
        kind,
        ErrorKind::UnknownObject {
            name: "plat".into(),
            suggestion: Some("plate".into())
        }
    );
    assert_eq!(under, "plat");
    let (kind, under) = error("move ch/1 to box:A1");
    assert_eq!(
        kind,
        ErrorKind::NoWells {
            object: "box".into()
        }
    );
    assert_eq!(under, "box");
    let (kind, under) = error("move ch/1 to plate");
    assert_eq!(
        kind,
        ErrorKind::WellNeeded {
            object: "plate".into(),
            count: 96
        }
    );
    assert_eq!(under, "plate");
    // The caret sits under the well.
    let e = run("move ch/1 to plate:Q5").unwrap_err().to_string();
    assert!(
        e.ends_with("  move ch/1 to plate:Q5\n                     ^^"),
        "{e}"
    );
}

#[test]
fn heights_below_the_bottom_are_refused() {
    let below = |text: &str, value: f64| {
        let (kind, under) = error(text);
        match kind {
            ErrorKind::BelowBottom {
                body,
                object,
                value: v,
                bottom,
            } => {
                assert_eq!((body.as_str(), object.as_str()), ("ch/1", "plate"));
                assert!((v - value).abs() < 1e-9 && (bottom - 66.4).abs() < 1e-12);
            }
            other => panic!("{text}: {other:?}"),
        }
        under
    };
    assert_eq!(
        below("move ch/1 to plate:A1 z=bottom-0.1mm", 66.3),
        "z=bottom-0.1mm"
    );
    assert_eq!(below("move ch/1 to plate:A1 z=60mm", 60.0), "z=60mm");
    assert_eq!(below("move ch/1 to plate:A1 z-=90mm", 60.0), "z-=90mm");
    // With a tip, a number that leaves the origin above the bottom still puts the tip below it.
    let (kind, _) = error("move ch/3 to plate:A1 z=100mm");
    assert!(matches!(kind, ErrorKind::BelowBottom { value, .. } if (value - 52.5).abs() < 1e-9));
}

#[test]
fn impossible_spreads_are_refused() {
    // F, G, H and a fourth row the plate does not have.
    let (kind, under) = error("move ch/1-4 to plate:F1");
    assert_eq!(
        kind,
        ErrorKind::SpreadOffGrid {
            object: "plate".into(),
            first: 'F',
            count: 4,
            last: 'H'
        }
    );
    assert_eq!(under, "-4");
    // 4.5 mm rows, channels that need 9 mm.
    let (kind, under) = error("move ch/1-2 to p384:A1");
    assert_eq!(
        kind,
        ErrorKind::SpreadSpacing {
            rear: "ch/1".into(),
            front: "ch/2".into(),
            pitch: 4.5,
            min: 9.0
        }
    );
    assert_eq!(under, "p384:A1");
    // A channel past the last one, a range without an index, one that counts down.
    let (kind, under) = error("move ch/1-5 to plate:A1");
    assert!(matches!(kind, ErrorKind::UnknownBody { name, .. } if name == "ch/5"));
    assert_eq!(under, "-5");
    let (kind, under) = error("move ch/3-1 to plate:A1");
    assert_eq!(
        kind,
        ErrorKind::BadRange {
            range: "ch/3-1".into()
        }
    );
    assert_eq!(under, "ch/3-1");
    let (kind, under) = error("move ch/1-4 y=3mm");
    assert_eq!(
        kind,
        ErrorKind::RangeWithoutWell {
            range: "ch/1-4".into()
        }
    );
    assert_eq!(under, "ch/1-4");
}

#[test]
fn heights_need_a_well_and_z() {
    let (kind, under) = error("move ch/1 z=top");
    assert_eq!(
        kind,
        ErrorKind::HeightWithoutWell {
            name: "z".into(),
            height: "top"
        }
    );
    assert_eq!(under, "z=top");
    let (kind, under) = error("move ch/1 to plate:A1 x=3mm");
    assert_eq!(kind, ErrorKind::AxisFromWell { axis: "x".into() });
    assert_eq!(under, "x=3mm");
    let (kind, _) = error("move ch/1 to plate:A1 y=top");
    assert_eq!(kind, ErrorKind::AxisFromWell { axis: "y".into() });
    let (kind, under) = error("move ch/1 to plate:A1 z+=top");
    assert_eq!(kind, ErrorKind::HeightNotZ { height: "top" });
    assert_eq!(under, "z+=top");
    let (kind, under) = error("move ch/1 to plate:A1 z=travel");
    assert_eq!(
        kind,
        ErrorKind::NoSuchHeight {
            object: "plate".into(),
            height: "travel"
        }
    );
    assert_eq!(under, "travel");
    let (kind, under) = error("move ch/1 to plate:A1 z=tpo");
    assert_eq!(
        kind,
        ErrorKind::UnknownHeight {
            found: "tpo".into(),
            suggestion: Some("top".into())
        }
    );
    assert_eq!(under, "tpo");
    let (kind, under) = error("move ch/1 to plate:A1 z=bottom+2ml");
    assert!(matches!(kind, ErrorKind::WrongDimension { .. }), "{kind:?}");
    assert_eq!(under, "bottom+2ml");
}

#[test]
fn the_grammar_of_addresses() {
    for (text, under) in [
        ("move ch/1 to", ""),
        ("move ch/1 to plate:", ""),
        ("move ch/1 to plate:3", "3"),
        ("move ch/1 to plate:A1 z=bottom+", ""),
        ("move ch/1 to plate:A1 z=bottom+x", "x"),
        ("move ch/1- to plate:A1", "to"),
    ] {
        let e = parse(text).expect_err(text);
        assert!(matches!(e.kind, ErrorKind::Expected { .. }), "{text}: {e}");
        assert_eq!(&text[e.span.range()], under, "{text}");
    }
    // `to` as a parameter name is still a parameter (and no axis).
    assert!(matches!(
        error("move ch/1 to=3").0,
        ErrorKind::UnknownAxis { .. }
    ));
    // The parsed form: the range, the labware and its well, the base of a height.
    let text = "move ch/1-4 to plate:A1 z=bottom+2mm";
    let g = parse(text).unwrap();
    let s = &g.statements[0];
    assert_eq!(s.through.map(|sp| &text[sp.range()]), Some("-4"));
    assert_eq!(s.second.as_ref().map(|i| i.name), Some("plate"));
    assert_eq!(s.well.map(|sp| &text[sp.range()]), Some("A1"));
    assert!(!s.transfer);
    let p = &s.params[0];
    assert_eq!(p.base, Some(gantry_dsl::ast::Height::Bottom));
    assert_eq!((p.value, &text[p.value_span.range()]), (2.0, "bottom+2"));
}

#[test]
fn a_channel_over_the_centre_moves_on_z_alone() {
    // ch/2 stands at (100, 491), within 1 µm of the well's centre: x and y are left as they are.
    let m = moves("move ch/2 to here z=bottom+5mm");
    assert_targets(m[0].1, [None, None, Some(25.0)]);
    // ch/1 at (100, 500): x within 1 µm stays, y 9 mm away is set.
    let m = moves("move ch/1 to here z=bottom");
    assert_targets(m[0].1, [None, Some(491.0), Some(20.0)]);
    // 1.5 µm off is away: ch/1 to the well 1.5 µm right of plate A1 at (414.38, 174.24) would be
    // set on x; here the plate's own A1 from x = 100 is far: both set.
    let m = moves("move ch/1 to plate:A1");
    assert_targets(m[0].1, [Some(414.38), Some(174.24), None]);
}

#[test]
fn a_range_spreads_evenly_along_a_trough_s_one_well() {
    // `trough`: one well 80 long on y around y 300; 4 channels get 20 each: at 300 + 1.5·20, +0.5·20,
    // −0.5·20, −1.5·20 = 330, 310, 290, 270; x 150 on the first only.
    let m = moves("move ch/1-4 to trough");
    let want = [330.0, 310.0, 290.0, 270.0];
    assert_eq!(m.len(), 4);
    for (k, (body, targets)) in m.iter().enumerate() {
        assert_eq!(*body, k as u32 + 1);
        let x = (k == 0).then_some(150.0);
        assert_targets(*targets, [x, Some(want[k]), None]);
    }
    // `long`: 200 / 4 = 50 each, more than the 38 they can stand apart: 38 apart, centred on 300:
    // 300 + 1.5·38 = 357, 319, 281, 243; z on the bottom (10), ch/3's origin 47.5 above its tip.
    let m = moves("move ch/1-4 to long z=bottom");
    let z = [10.0, 10.0, 57.5, 10.0];
    for (k, want) in [357.0, 319.0, 281.0, 243.0].into_iter().enumerate() {
        assert_targets(m[k].1, [(k == 0).then_some(700.0), Some(want), Some(z[k])]);
    }
    // `narrow`: 30 / 4 = 7.5 each, less than the 9 they need.
    let (kind, under) = error("move ch/1-4 to narrow");
    assert_eq!(
        kind,
        ErrorKind::SpreadTooShort {
            object: "narrow".into(),
            count: 4,
            length: 30.0,
            min: 9.0
        }
    );
    assert_eq!(under, "narrow");
    // Two fit (15 each).
    let m = moves("move ch/1-2 to narrow");
    assert_targets(m[0].1, [Some(600.0), Some(307.5), None]);
    assert_targets(m[1].1, [None, Some(292.5), None]);
}

#[test]
fn a_spread_wider_than_the_channels_can_stand_is_an_error() {
    // `wide`: rows 40 apart, more than 38.
    let (kind, under) = error("move ch/1-2 to wide:A1");
    assert_eq!(
        kind,
        ErrorKind::SpreadTooWide {
            rear: "ch/1".into(),
            front: "ch/2".into(),
            pitch: 40.0,
            max: 38.0
        }
    );
    assert_eq!(under, "wide:A1");
    // One channel alone has no neighbour to keep to.
    let m = moves("move ch/1 to wide:B1");
    assert_targets(m[0].1, [Some(800.0), Some(360.0), None]);
}
