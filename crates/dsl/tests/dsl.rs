//! The request language: thesis parser tests P-T01..P-T03, every bad-input class of §9.4 Data
//! Validation (each with its span), and a no-panic property over arbitrary strings.

use gantry_dsl::{
    parse, resolve, Action, BodyHandle, Catalogue, ErrorKind, MoveRequests, ObjectHandle,
    RequestConfig, RequestError,
};
use gantry_units::{Axis, InternalUnits, LengthUnit};

/// A hand-written catalogue: `dev/1` at (1, 2, 3) moving x, y, z within ±1000; `arm` moving x only
/// within [0, 500]; objects `tube_1` and `storage_8`.
struct Deck;

impl Catalogue for Deck {
    fn body(&self, name: &str) -> Option<BodyHandle> {
        match name {
            "dev/1" => Some(BodyHandle(1)),
            "arm" => Some(BodyHandle(2)),
            _ => None,
        }
    }
    fn body_names(&self) -> Vec<String> {
        vec!["dev/1".into(), "arm".into()]
    }
    fn object(&self, name: &str) -> Option<ObjectHandle> {
        match name {
            "tube_1" => Some(ObjectHandle(1)),
            "storage_8" => Some(ObjectHandle(8)),
            _ => None,
        }
    }
    fn object_names(&self) -> Vec<String> {
        vec!["tube_1".into(), "storage_8".into()]
    }
    fn movable_axes(&self, b: BodyHandle) -> [bool; 3] {
        if b.0 == 2 {
            [true, false, false]
        } else {
            [true; 3]
        }
    }
    fn position(&self, b: BodyHandle) -> [f64; 3] {
        if b.0 == 2 {
            [100.0, 0.0, 0.0]
        } else {
            [1.0, 2.0, 3.0]
        }
    }
    fn reach(&self, b: BodyHandle, _: Axis) -> [f64; 2] {
        if b.0 == 2 {
            [0.0, 500.0]
        } else {
            [-1000.0, 1000.0]
        }
    }
    fn is_gripper(&self, b: BodyHandle) -> bool {
        b.0 == 1
    }
    fn is_movable(&self, o: ObjectHandle) -> bool {
        o.0 == 1
    }
}

fn run(text: &str) -> Result<MoveRequests, RequestError> {
    resolve(&parse(text)?, text, &Deck, &RequestConfig::default())
}

fn targets(text: &str) -> [Option<f64>; 3] {
    match run(text).unwrap_or_else(|e| panic!("{e}")).remove(0).action {
        Action::Move { targets, .. } => targets,
        other => panic!("not a move: {other:?}"),
    }
}

fn close(a: [Option<f64>; 3], b: [f64; 3]) {
    for i in 0..3 {
        let v = a[i].expect("axis set");
        assert!(
            (v - b[i]).abs() <= 1e-9 * b[i].abs().max(1.0),
            "{a:?} vs {b:?}"
        );
    }
}

#[test]
fn p_t01_absolute_values() {
    close(targets("move dev/1 x=1 y=10 z=100"), [1.0, 10.0, 100.0]);
}

#[test]
fn p_t02_positive_relative_values() {
    // Existing position (1, 2, 3).
    close(targets("move dev/1 x+=1 y+=1 z+=1"), [2.0, 3.0, 4.0]);
}

#[test]
fn p_t03_negative_relative_values() {
    close(targets("move dev/1 x-=1 y-=2 z-=3"), [0.0, 0.0, 0.0]);
}

#[test]
fn units_with_and_without_space_and_negative_decimals() {
    close(
        targets("move dev/1 x=10 cm y=10cm z=-0.5mm"),
        [100.0, 100.0, -0.5],
    );
    close(
        targets("move dev/1 x+=1e1mm y=0.01m z=250um"),
        [11.0, 10.0, 0.25],
    );
    close(targets("move dev/1 x=-.5cm y=+2 z=1µm"), [-5.0, 2.0, 0.001]);
}

#[test]
fn internal_unit_is_configurable() {
    let text = "move dev/1 x=1mm";
    let cfg = RequestConfig {
        units: InternalUnits {
            length: LengthUnit::Um,
        },
        ..RequestConfig::default()
    };
    let r = resolve(&parse(text).unwrap(), text, &Deck, &cfg).unwrap();
    assert!(
        matches!(r[0].action, Action::Move { targets: [Some(v), None, None], .. } if (v - 1000.0).abs() < 1e-9)
    );
}

#[test]
fn thesis_listing_3_1_and_keywords() {
    let r = run("move dev/1 x+=10 cm; move dev/1 y=100 cm z=10mm; move dev/1 y=1 cm accel=2cm^2 speed=5cm/s priority=3").unwrap();
    assert_eq!(r.len(), 3, "one group of three statements");
    assert_eq!(r[2].accel, Some(20.0));
    assert_eq!(r[2].speed, Some(50.0));
    assert_eq!(r[2].priority, 3);
    assert_eq!(r[0].priority, 0);
    let r = run("move dev/1 x=1 accel=3mm/s^2").unwrap();
    assert_eq!(r[0].accel, Some(3.0));
}

#[test]
fn identifier_forms() {
    // `ID=name` (§3.2.6) and `name_index` = `name/index`.
    close(targets("move ID=dev/1 x=1 y=1 z=1"), [1.0, 1.0, 1.0]);
    close(targets("move dev_1 x=1 y=1 z=1"), [1.0, 1.0, 1.0]);
}

#[test]
fn transfer_take_and_free() {
    let r = run("move tube_1, storage_8").unwrap();
    assert_eq!(
        r[0].action,
        Action::Transfer {
            object: ObjectHandle(1),
            destination: ObjectHandle(8)
        }
    );
    let r = run("take dev/1 tube_1; free dev/1").unwrap();
    assert_eq!(
        r[0].action,
        Action::Take {
            body: BodyHandle(1),
            object: ObjectHandle(1)
        }
    );
    assert_eq!(
        r[1].action,
        Action::Free {
            body: BodyHandle(1),
            object: None
        }
    );
}

/// The error kind and the text under the caret.
fn bad(text: &str) -> (ErrorKind, String) {
    let e = run(text).expect_err(text);
    let shown = e.to_string();
    assert!(shown.contains('^'), "caret missing: {shown}");
    (e.kind.clone(), text[e.span].to_owned())
}

#[test]
fn rejects_empty_input() {
    assert_eq!(bad("").0, ErrorKind::Empty);
    assert_eq!(bad("   ").0, ErrorKind::Empty);
}

#[test]
fn rejects_only_move() {
    let (k, at) = bad("move");
    assert!(matches!(k, ErrorKind::MissingTarget { .. }));
    assert_eq!(at, "move");
}

#[test]
fn rejects_unknown_and_malformed_identifiers() {
    let (k, at) = bad("move dve/1 x=1");
    assert_eq!(
        k,
        ErrorKind::UnknownBody {
            name: "dve/1".into(),
            suggestion: Some("dev/1".into())
        }
    );
    assert_eq!(at, "dve/1");
    let (k, at) = bad("move dev//1 x=1");
    assert!(matches!(k, ErrorKind::MalformedIdentifier { .. }), "{k:?}");
    assert_eq!(at, "dev//1");
    let (k, _) = bad("move dev/ x=1");
    assert!(matches!(k, ErrorKind::MalformedIdentifier { .. }), "{k:?}");
    let (k, _) = bad("move 3dev x=1");
    assert!(matches!(k, ErrorKind::Expected { .. }), "{k:?}");
    let (k, _) = bad("mvoe dev/1 x=1");
    assert_eq!(
        k,
        ErrorKind::UnknownCommand {
            found: "mvoe".into(),
            suggestion: Some("move".into())
        }
    );
}

#[test]
fn rejects_no_parameters() {
    let (k, _) = bad("move dev/1");
    assert!(matches!(k, ErrorKind::NoParameters { .. }));
}

#[test]
fn rejects_unknown_axis_for_that_body() {
    let (k, at) = bad("move arm y=5mm");
    assert_eq!(
        k,
        ErrorKind::UnknownAxis {
            axis: "y".into(),
            body: "arm".into(),
            movable: "x".into()
        }
    );
    assert_eq!(at, "y");
    let (k, at) = bad("move dev/1 r=5mm");
    assert!(matches!(k, ErrorKind::UnknownAxis { .. }));
    assert_eq!(at, "r");
}

#[test]
fn rejects_same_axis_twice() {
    let (k, at) = bad("move dev/1 x=1 y=2 x+=3");
    assert_eq!(k, ErrorKind::Duplicate { name: "x".into() });
    assert_eq!(at, "x");
    assert!(
        run("move dev/1 x=1; move dev/1 x=2").is_ok(),
        "twice in one group is fine"
    );
}

#[test]
fn rejects_wrong_unit_dimension() {
    let (k, at) = bad("move dev/1 x=5ml");
    assert!(matches!(k, ErrorKind::WrongDimension { .. }), "{k:?}");
    assert_eq!(at, "5ml");
    let (k, _) = bad("move dev/1 x=5 speed=3mm");
    assert!(matches!(k, ErrorKind::WrongDimension { .. }), "{k:?}");
    let (k, at) = bad("move dev/1 x=5 furlongs");
    assert_eq!(
        k,
        ErrorKind::UnknownUnit {
            found: "furlongs".into()
        }
    );
    assert_eq!(at, "furlongs");
}

#[test]
fn rejects_numbers_out_of_f64_range() {
    let (k, at) = bad("move dev/1 x=1e999");
    assert!(matches!(k, ErrorKind::NumberOutOfRange { .. }));
    assert_eq!(at, "1e999");
    // 1e300 km is finite in km but not in mm.
    let (k, _) = bad("move dev/1 x=1e306km");
    assert!(matches!(k, ErrorKind::NumberOutOfRange { .. }), "{k:?}");
}

#[test]
fn rejects_targets_outside_reach() {
    let (k, at) = bad("move arm x=600mm");
    assert_eq!(
        k,
        ErrorKind::OutOfReach {
            body: "arm".into(),
            axis: "x".into(),
            value: 600.0,
            min: 0.0,
            max: 500.0
        }
    );
    assert_eq!(at, "x=600mm");
    let (k, _) = bad("move arm x-=101mm");
    assert!(matches!(k, ErrorKind::OutOfReach { value, .. } if value == -1.0));
    assert!(run("move arm x=50cm").is_ok(), "exactly at the reach end");
}

#[test]
fn rejects_other_syntax_with_spans() {
    let (_, at) = bad("move dev/1 x 5");
    assert_eq!(at, "5");
    let (k, _) = bad("move dev/1 x=1;; move dev/1 y=1");
    assert_eq!(k, ErrorKind::EmptyStatement);
    let (k, _) = bad("move dev/1 x=1 priority=1.5");
    assert!(matches!(k, ErrorKind::BadPriority { .. }));
    let (k, _) = bad("move dev/1 x=1 speed+=1");
    assert!(matches!(k, ErrorKind::RelativeKeyword { .. }));
    let (k, _) = bad("take arm tube_1");
    assert!(matches!(k, ErrorKind::NotAGripper { .. }));
    let (k, _) = bad("take dev/1 storage_8");
    assert!(matches!(k, ErrorKind::NotMovable { .. }));
    let (k, _) = bad("move tube_1, stroage_8");
    assert_eq!(
        k,
        ErrorKind::UnknownObject {
            name: "stroage_8".into(),
            suggestion: Some("storage_8".into())
        }
    );
}

#[test]
fn caret_sits_under_the_token() {
    let e = run("move arm y=5mm").unwrap_err();
    assert_eq!(
        e.to_string(),
        "`arm` cannot move on `y`; it can move on x\n  move arm y=5mm\n           ^"
    );
    let e = run("move µarm x=1").unwrap_err();
    assert!(
        e.to_string().ends_with("\n  move µarm x=1\n       ^^^^"),
        "{e}"
    );
}

mod no_panic {
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]
        #[test]
        fn arbitrary_strings(s in "\\PC{0,60}") {
            let _ = super::run(&s).map_err(|e| e.to_string());
        }

        #[test]
        fn near_miss_requests(s in "(move|take|free|mvoe|ID=)? ?(dev/1|arm|tube_1|dev_1|x|,)? ?([xyzr]|speed|accel|priority)?(=|\\+=|-=)?-?[0-9.e]{0,6} ?(mm|cm|µm|ml|mm/s\\^2|cm\\^2|km)?;? ?"){
            let _ = super::run(&s).map_err(|e| e.to_string());
        }
    }
}
