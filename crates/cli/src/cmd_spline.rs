//! `gantry spline "x,y x,y …"`: prints the natural cubic spline through the points.
//!
//! Plain output uses the thesis' notation (§9.1.3, 3 decimals, zero terms left out) so results can be
//! compared with the test plan by eye; `--json` prints every coefficient with full f64 precision
//! (serde_json writes the shortest text that reads back to the same f64) for machines.

use gantry_spline::{parse_points, CubicSpline, SplineError};

/// Builds the text `gantry spline` prints for `points` (`"1,5 2,3 3,3"`).
///
/// # Errors
/// Unreadable points, fewer than two points, repeated x values or non-finite numbers; the error's
/// `Display` says what is wrong and how to fix it (the command exits 2 with it).
pub fn run(points: &str, json: bool) -> Result<String, SplineError> {
    let points = parse_points(points)?;
    let spline = CubicSpline::natural(&points)?;
    if json {
        let segments: Vec<serde_json::Value> = spline
            .segments()
            .iter()
            .map(|s| {
                serde_json::json!({
                    "x0": s.x0, "x1": s.x1, "a": s.a, "b": s.b, "c": s.c, "d": s.d,
                })
            })
            .collect();
        Ok(format!("{}\n", serde_json::json!({ "segments": segments })))
    } else {
        Ok(spline.to_string())
    }
}
