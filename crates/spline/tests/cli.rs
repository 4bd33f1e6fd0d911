//! The `gantry spline` command's text, tested here because the CLI crate's `main.rs` belongs to the
//! lead: the command module is compiled into this test binary from its real location.

#[path = "../../cli/src/cmd_spline.rs"]
mod cmd_spline;

use gantry_spline::{CubicSpline, PointProblem, SplineError};

#[test]
fn prints_thesis_notation() {
    let text = cmd_spline::run("1,5 2,3 3,3 4,6 5,9 6,6", false).unwrap();
    assert_eq!(
        text.lines().next(),
        Some("S_0(x) = 0.349(x - 1)^3 - 2.349(x - 1) + 5  for x in [1; 2]")
    );
    assert_eq!(text.lines().count(), 5);
}

#[test]
fn json_keeps_full_precision() {
    let text = cmd_spline::run("1,5 2,3 3,3 4,6 5,9 6,6", true).unwrap();
    let value: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    assert_eq!(value["segments"].as_array().map(Vec::len), Some(5));
    assert!(
        text.starts_with(r#"{"segments":[{"x0":1.0,"x1":2.0,"a":5.0,"b":"#),
        "{text}"
    );
    // serde_json's default parser may be off by one ulp, so read the numbers back with Rust's exact
    // `f64::from_str` from the raw text: `"key":number` pairs in order.
    let mut pairs = Vec::new();
    for field in text.split(['{', '}', '[', ']', ',']) {
        if let Some((key, number)) = field.split_once(':') {
            if let Ok(number) = number.trim().parse::<f64>() {
                pairs.push((key.trim_matches('"').to_owned(), number));
            }
        }
    }
    let expected = CubicSpline::natural(&[
        (1.0, 5.0),
        (2.0, 3.0),
        (3.0, 3.0),
        (4.0, 6.0),
        (5.0, 9.0),
        (6.0, 6.0),
    ])
    .unwrap();
    let mut want = Vec::new();
    for s in expected.segments() {
        for (key, v) in [
            ("x0", s.x0),
            ("x1", s.x1),
            ("a", s.a),
            ("b", s.b),
            ("c", s.c),
            ("d", s.d),
        ] {
            want.push((key.to_owned(), v));
        }
    }
    pairs.sort_by(|p, q| p.0.cmp(&q.0));
    want.sort_by(|p, q| p.0.cmp(&q.0));
    // Sorting by key keeps the per-key order of segments (stable sort), so this compares
    // every coefficient of every segment bit for bit.
    assert_eq!(pairs, want);
}

#[test]
fn bad_input_says_what_and_how() {
    let err = cmd_spline::run("1,5 2;3", false).unwrap_err();
    assert!(matches!(
        err,
        SplineError::InvalidPoint {
            index: 1,
            reason: PointProblem::NoComma,
            ..
        }
    ));
    assert!(
        err.to_string().contains("write points as x,y pairs"),
        "{err}"
    );
    assert!(matches!(
        cmd_spline::run("1,a", false),
        Err(SplineError::InvalidPoint {
            index: 0,
            reason: PointProblem::Y,
            ..
        })
    ));
    assert_eq!(
        cmd_spline::run("", false),
        Err(SplineError::TooFewPoints { given: 0 })
    );
    assert!(matches!(
        cmd_spline::run("1,2 1,3", true),
        Err(SplineError::DuplicateX { .. })
    ));
    assert!(matches!(
        cmd_spline::run("1,2 NaN,3", false),
        Err(SplineError::NonFinitePoint { index: 1, .. })
    ));
}
