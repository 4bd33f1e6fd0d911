//! `gantry spline "x,y x,y …"`: prints the natural cubic spline through the points.
//!
//! Plain output uses the thesis' notation (§9.1.3, 3 decimals, zero terms left out) so results can be
//! compared with the test plan by eye; `--json` prints every coefficient with full f64 precision for
//! machines, as `{"segments":[{"x0":..,"x1":..,"a":..,"b":..,"c":..,"d":..}]}` in that key order.

use gantry_spline::{parse_points, CubicSpline, SplineError};

/// Builds the text `gantry spline` prints for `points` (`"1,5 2,3 3,3"`), ending in a newline.
///
/// # Errors
/// Unreadable points, fewer than two points, repeated x values or non-finite numbers; the error's
/// `Display` says what is wrong and how to fix it (the command exits 2 with it).
pub fn run(points: &str, json: bool) -> Result<String, SplineError> {
    let points = parse_points(points)?;
    let spline = CubicSpline::natural(&points)?;
    if !json {
        return Ok(spline.to_string());
    }
    let segments: Vec<String> = spline
        .segments()
        .iter()
        .map(|s| {
            format!(
                r#"{{"x0":{},"x1":{},"a":{},"b":{},"c":{},"d":{}}}"#,
                number(s.x0),
                number(s.x1),
                number(s.a),
                number(s.b),
                number(s.c),
                number(s.d)
            )
        })
        .collect();
    Ok(format!(r#"{{"segments":[{}]}}"#, segments.join(",")) + "\n")
}

/// A JSON number with full precision: Rust prints the shortest decimal that reads back to the same
/// f64. Coefficients can only be non-finite if the input's magnitude overflows f64 arithmetic; JSON
/// has no such numbers, so they become `null` (as serde_json writes them).
fn number(value: f64) -> String {
    if value.is_finite() {
        format!("{value:?}")
    } else {
        "null".to_owned()
    }
}
