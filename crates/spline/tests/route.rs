//! Route smoothers: geometry checked against independent dense sampling and the thesis' rules.

use gantry_spline::{
    MinimumDistance, NaturalSpline, PieceShape, SharpAt, SharpCorners, SinusEdges, SmoothedRoute,
    Smoother, SmoothingConfig, SmoothingStrategy, SplineError, Waypoint3,
};

pub fn route(points: &[[f64; 3]]) -> Vec<Waypoint3> {
    points.iter().map(|&p| p.into()).collect()
}

/// Typical gantry routes: around an obstacle, a zigzag, a 3D detour with a straight-through corner.
pub fn sample_routes() -> Vec<Vec<Waypoint3>> {
    vec![
        route(&[
            [0., 0., 0.],
            [300., 0., 50.],
            [300., 200., 50.],
            [600., 250., 0.],
            [650., 500., 100.],
        ]),
        route(&[
            [0., 0., 0.],
            [100., 80., 0.],
            [200., 0., 0.],
            [300., 80., 0.],
            [400., 0., 0.],
        ]),
        route(&[
            [0., 0., 100.],
            [50., 400., 100.],
            [400., 420., 60.],
            [420., 50., 60.],
            [800., 60., 0.],
        ]),
        route(&[
            [0., 0., 0.],
            [100., 0., 0.],
            [200., 0., 0.],
            [200., 100., 10.],
        ]),
    ]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn cross_norm(a: [f64; 3], b: [f64; 3]) -> f64 {
    let c = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
}

fn norm(a: [f64; 3]) -> f64 {
    dist(a, [0.0; 3])
}

/// Pieces join in space and in `s`; at non-stop joins the tangent directions agree.
fn assert_connected_and_tangent(smoothed: &SmoothedRoute) {
    for pair in smoothed.pieces.windows(2) {
        let (p, q) = (&pair[0], &pair[1]);
        assert!((p.s1 - q.s0).abs() < 1e-9);
        assert!(
            dist(p.position(p.length()), q.position(0.0)) < 1e-9,
            "gap between pieces"
        );
        if !p.stop_after {
            let (tp, tq) = (p.tangent(p.length()), q.tangent(0.0));
            let sine = cross_norm(tp, tq) / (norm(tp) * norm(tq));
            assert!(
                sine < 1e-9,
                "tangent kink at a smoothed join: {tp:?} vs {tq:?}"
            );
        }
    }
}

#[test]
fn natural_spline_interpolates_and_is_c2_over_chord_length() {
    for waypoints in sample_routes() {
        let smoothed = NaturalSpline.smooth(&waypoints).unwrap();
        assert_eq!(smoothed.pieces.len(), waypoints.len() - 1);
        let mut s = 0.0;
        for (i, piece) in smoothed.pieces.iter().enumerate() {
            // Parameter is the cumulative chord length, computed here independently.
            assert!((piece.s0 - s).abs() < 1e-9);
            s += waypoints[i].distance(waypoints[i + 1]);
            assert!((piece.s1 - s).abs() < 1e-9);
            assert!(dist(piece.position(0.0), waypoints[i].to_array()) < 1e-9);
            assert!(dist(piece.position(piece.length()), waypoints[i + 1].to_array()) < 1e-9);
        }
        assert_connected_and_tangent(&smoothed);
        for pair in smoothed.pieces.windows(2) {
            let (a, b) = (
                pair[0].curvature_vector(pair[0].length()),
                pair[1].curvature_vector(0.0),
            );
            assert!(dist(a, b) < 1e-9, "second derivative jumps: {a:?} vs {b:?}");
        }
        let first = &smoothed.pieces[0];
        let last = smoothed.pieces.last().unwrap();
        assert!(norm(first.curvature_vector(0.0)) < 1e-12);
        assert!(norm(last.curvature_vector(last.length())) < 1e-9);
        assert!(last.stop_after);
    }
}

/// Dense sampling of the blend must stay inside the circle of radius r around the original corner
/// (thesis: "the maximum distance in which the new smoothed curve must reside").
#[test]
fn sinus_edges_stay_within_r_and_are_curvature_continuous() {
    for waypoints in sample_routes() {
        let smoothed = SinusEdges::default().smooth(&waypoints).unwrap();
        assert_connected_and_tangent(&smoothed);
        for piece in &smoothed.pieces {
            let PieceShape::SineBlend { .. } = piece.shape else {
                continue;
            };
            let k = piece.waypoints.0;
            let corner = waypoints[k].to_array();
            let r = 0.5
                * waypoints[k - 1]
                    .distance(waypoints[k])
                    .min(waypoints[k].distance(waypoints[k + 1]));
            for j in 0..=1000 {
                let p = piece.position(piece.length() * j as f64 / 1000.0);
                assert!(
                    dist(p, corner) <= r * (1.0 + 1e-12),
                    "blend leaves the circle r = {r}"
                );
            }
            // sin'' vanishes at 0 and π, so the curvature matches the straight lines.
            assert!(norm(piece.curvature_vector(0.0)) < 1e-12);
            assert!(norm(piece.curvature_vector(piece.length())) < 1e-9);
            assert_eq!(piece.corners, vec![k]);
        }
        let blended: Vec<usize> = smoothed
            .pieces
            .iter()
            .filter(|p| matches!(p.shape, PieceShape::SineBlend { .. }))
            .map(|p| p.waypoints.0)
            .collect();
        let turning: Vec<usize> = (1..waypoints.len() - 1)
            .filter(|&k| {
                let a = waypoints[k - 1].to_array();
                let m = waypoints[k].to_array();
                let b = waypoints[k + 1].to_array();
                cross_norm(
                    [m[0] - a[0], m[1] - a[1], m[2] - a[2]],
                    [b[0] - m[0], b[1] - m[1], b[2] - m[2]],
                ) > 1e-9
            })
            .collect();
        // Every turning corner has one blend; a straight corner is blended only when a moved
        // neighbour made it turn (the last sample route's first corner).
        for k in &turning {
            assert_eq!(
                blended.iter().filter(|&&b| b == *k).count(),
                1,
                "corner {k}"
            );
        }
        assert!(blended.len() <= waypoints.len() - 2);
    }
}

#[test]
fn sinus_edges_move_the_corner_by_half_the_radius() {
    // Right angle with legs 100 and 40: r = 20, the corner moves by 10 along the outer bisector, and
    // the incoming line now aims at (100 + 10/√2, -10/√2).
    let waypoints = route(&[[0., 0., 0.], [100., 0., 0.], [100., 40., 0.]]);
    let smoothed = SinusEdges::default().smooth(&waypoints).unwrap();
    let moved = [100.0 + 10.0 / 2f64.sqrt(), -10.0 / 2f64.sqrt(), 0.0];
    let line_in = &smoothed.pieces[0];
    let dir = line_in.tangent(0.0);
    let to_moved = [moved[0], moved[1], 0.0];
    assert!(
        cross_norm(dir, to_moved) / norm(to_moved) < 1e-12,
        "incoming line aims at the moved point"
    );
    let PieceShape::SineBlend { start, chord, .. } = smoothed.pieces[1].shape else {
        panic!("blend expected")
    };
    let end = [
        start[0] + chord[0],
        start[1] + chord[1],
        start[2] + chord[2],
    ];
    // Both blend ends are equally far from the moved point; the nearer circle intersection is on
    // the circle r = 20, the other end inside it.
    assert!((dist(start, moved) - dist(end, moved)).abs() < 1e-9);
    let corner = waypoints[1].to_array();
    let (near, far) = (
        dist(start, corner).min(dist(end, corner)),
        dist(start, corner).max(dist(end, corner)),
    );
    assert!(
        (far - 20.0).abs() < 1e-9,
        "one blend end lies on the circle: {far}"
    );
    assert!(near < 20.0);
}

#[test]
fn reversal_becomes_a_stop() {
    let waypoints = route(&[[0., 0., 0.], [100., 0., 0.], [50., 0., 0.]]);
    let smoothed = SinusEdges::default().smooth(&waypoints).unwrap();
    assert!(smoothed
        .pieces
        .iter()
        .all(|p| matches!(p.shape, PieceShape::Cubic { .. })));
    assert!(smoothed.pieces[0].stop_after);
}

#[test]
fn bounding_boxes_are_exact() {
    for waypoints in sample_routes() {
        for smoothed in [
            NaturalSpline.smooth(&waypoints).unwrap(),
            SinusEdges::default().smooth(&waypoints).unwrap(),
        ] {
            for piece in &smoothed.pieces {
                let (low, high) = piece.bounding_box();
                let mut seen_low = [f64::INFINITY; 3];
                let mut seen_high = [f64::NEG_INFINITY; 3];
                for j in 0..=20_000 {
                    let p = piece.position(piece.length() * j as f64 / 20_000.0);
                    for a in 0..3 {
                        assert!(
                            p[a] >= low[a] - 1e-9 && p[a] <= high[a] + 1e-9,
                            "sample outside the box"
                        );
                        seen_low[a] = seen_low[a].min(p[a]);
                        seen_high[a] = seen_high[a].max(p[a]);
                    }
                }
                for a in 0..3 {
                    // Tight: the dense samples reach the box up to the sampling resolution.
                    let tol = 1e-5 * (1.0 + high[a].abs());
                    assert!(
                        seen_low[a] - low[a] < tol && high[a] - seen_high[a] < tol,
                        "box not tight on axis {a}"
                    );
                }
            }
        }
    }
}

/// Thesis Fig. 2.21: two close waypoints make a natural spline overshoot far beyond the waypoints;
/// the minimum distance rule keeps the curve near the polyline.
#[test]
fn minimum_distance_rule_prevents_overshoot() {
    let waypoints = route(&[
        [0., 0., 0.],
        [400., 0., 0.],
        [405., 5., 0.],
        [405., 400., 0.],
    ]);
    let overshoot = |smoothed: &SmoothedRoute| {
        smoothed
            .pieces
            .iter()
            .map(|p| {
                let (low, high) = p.bounding_box();
                (high[0] - 405.0).max(-low[1]).max(0.0)
            })
            .fold(0.0, f64::max)
    };
    let plain = NaturalSpline.smooth(&waypoints).unwrap();
    let ruled = MinimumDistance {
        inner: NaturalSpline,
        fallback: SinusEdges::default(),
        min_distance: 50.0,
    }
    .smooth(&waypoints)
    .unwrap();
    assert!(
        overshoot(&plain) > 20.0,
        "the plain spline overshoots: {}",
        overshoot(&plain)
    );
    assert!(
        overshoot(&ruled) < 1e-9,
        "the rule keeps the curve inside: {}",
        overshoot(&ruled)
    );
    // The short leg 1–2 went to the fallback; its ends are stops.
    let short: Vec<_> = ruled
        .pieces
        .iter()
        .filter(|p| p.waypoints.0 >= 1 && p.waypoints.1 <= 2)
        .collect();
    assert!(!short.is_empty());
    assert!(ruled
        .pieces
        .iter()
        .any(|p| p.stop_after && p.waypoints.1 == 1));
    assert_connected_and_tangent(&ruled);
}

#[test]
fn sharp_at_straightens_the_pieces_of_a_corner() {
    let waypoints = sample_routes().remove(0);
    let smoothed = NaturalSpline.smooth(&waypoints).unwrap();
    let pieces = smoothed.pieces_of_corner(2);
    assert_eq!(pieces, vec![1, 2]);
    let corners: Vec<usize> = pieces
        .iter()
        .flat_map(|&i| smoothed.pieces[i].corners.clone())
        .collect();
    let fallback = SharpAt {
        inner: NaturalSpline,
        corners,
    }
    .smooth(&waypoints)
    .unwrap();
    // Legs 1–2 and 2–3 are now straight lines (zero curvature) that stop at their corners.
    for piece in fallback
        .pieces
        .iter()
        .filter(|p| p.waypoints == (1, 2) || p.waypoints == (2, 3))
    {
        assert!(
            norm(piece.curvature_vector(0.0)) < 1e-12
                && norm(piece.curvature_vector(piece.length())) < 1e-12
        );
        assert!(piece.stop_after);
    }
    // All corners sharp gives back the polyline.
    let all = SharpAt {
        inner: NaturalSpline,
        corners: (1..waypoints.len() - 1).collect(),
    }
    .smooth(&waypoints)
    .unwrap();
    let polyline = SharpCorners.smooth(&waypoints).unwrap();
    for (p, q) in all.pieces.iter().zip(&polyline.pieces) {
        assert_eq!(p.waypoints, q.waypoints);
        for j in 0..=10 {
            let sigma = p.length() * j as f64 / 10.0;
            assert!(dist(p.position(sigma), q.position(sigma)) < 1e-9);
        }
    }
}

#[test]
fn strategies_are_selected_through_the_config() {
    let waypoints = sample_routes().remove(0);
    let count_blends = |config: SmoothingConfig| {
        config
            .smoother()
            .smooth(&waypoints)
            .unwrap()
            .pieces
            .iter()
            .filter(|p| matches!(p.shape, PieceShape::SineBlend { .. }))
            .count()
    };
    let sinus = SmoothingConfig {
        strategy: SmoothingStrategy::SinusEdges,
        ..SmoothingConfig::default()
    };
    assert_eq!(count_blends(sinus), 3);
    assert_eq!(count_blends(SmoothingConfig::default()), 0);
    let smoothers: Vec<Box<dyn Smoother>> = vec![
        Box::new(NaturalSpline),
        Box::new(SinusEdges::default()),
        Box::new(SharpCorners),
    ];
    for smoother in &smoothers {
        let smoothed = smoother.smooth(&waypoints).unwrap();
        let end = smoothed.position(smoothed.length());
        assert!(dist(end, waypoints.last().unwrap().to_array()) < 1e-9);
    }
}

#[test]
fn bad_routes_are_rejected() {
    assert_eq!(
        NaturalSpline.smooth(&[]),
        Err(SplineError::TooFewWaypoints { given: 0 })
    );
    let repeated = route(&[[0., 0., 0.], [1., 1., 1.], [1., 1., 1.]]);
    for smoother in [
        &NaturalSpline as &dyn Smoother,
        &SinusEdges::default(),
        &SharpCorners,
    ] {
        let err = smoother.smooth(&repeated).unwrap_err();
        assert!(
            matches!(
                err,
                SplineError::RepeatedWaypoint {
                    first: 1,
                    second: 2,
                    ..
                }
            ),
            "{err:?}"
        );
    }
    let nan = route(&[[0., 0., 0.], [1., f64::NAN, 1.]]);
    assert!(matches!(
        SinusEdges::default().smooth(&nan),
        Err(SplineError::NonFiniteWaypoint { index: 1, .. })
    ));
    assert!(matches!(
        SinusEdges { move_fraction: 1.5 }.smooth(&sample_routes()[0]),
        Err(SplineError::InvalidConfig {
            field: "move_fraction",
            ..
        })
    ));
}

/// The blind-smoothing loop of thesis §2.4.7 as a caller runs it: test each piece against an
/// obstacle (exact box first, then dense samples), make the corners of colliding pieces sharp, and
/// smooth again until the route is clear.
#[test]
fn collision_fallback_corner_by_corner() {
    // An L-shaped route; a wall just right of the second leg (x = 100) that the polyline clears
    // but the spline's overshoot past x = 100 would hit.
    let waypoints = route(&[
        [0., 0., 0.],
        [100., 0., 0.],
        [100., 100., 0.],
        [0., 200., 0.],
    ]);
    let wall = ([101.0, -50.0, -10.0], [200.0, 150.0, 10.0]);
    let hits = |smoothed: &SmoothedRoute| -> Vec<usize> {
        (0..smoothed.pieces.len())
            .filter(|&i| {
                let piece = &smoothed.pieces[i];
                let (low, high) = piece.bounding_box();
                let boxes_meet = (0..3).all(|a| low[a] <= wall.1[a] && high[a] >= wall.0[a]);
                boxes_meet
                    && (0..=1000).any(|j| {
                        let p = piece.position(piece.length() * j as f64 / 1000.0);
                        (0..3).all(|a| p[a] >= wall.0[a] && p[a] <= wall.1[a])
                    })
            })
            .collect()
    };
    let mut sharp: Vec<usize> = Vec::new();
    let mut smoothed = NaturalSpline.smooth(&waypoints).unwrap();
    let first_hits = hits(&smoothed);
    assert!(
        !first_hits.is_empty(),
        "the plain spline overshoots into the wall"
    );
    for _ in 0..waypoints.len() {
        let colliding = hits(&smoothed);
        if colliding.is_empty() {
            break;
        }
        for i in colliding {
            sharp.extend(smoothed.pieces[i].corners.iter().copied());
        }
        sharp.sort_unstable();
        sharp.dedup();
        smoothed = SharpAt {
            inner: NaturalSpline,
            corners: sharp.clone(),
        }
        .smooth(&waypoints)
        .unwrap();
    }
    assert!(
        hits(&smoothed).is_empty(),
        "clear after making corners {sharp:?} sharp"
    );
    assert!(
        sharp.len() < waypoints.len() - 2 || sharp == vec![1, 2],
        "{sharp:?}"
    );
}

/// Routes on a coarse integer grid: many straight corners, reversals and short legs.
fn grid_route() -> impl proptest::strategy::Strategy<Value = Vec<Waypoint3>> {
    use proptest::prelude::*;
    prop::collection::vec((-3i32..=3, -3i32..=3, -1i32..=1), 2..9)
        .prop_filter("consecutive waypoints must differ", |p| {
            p.windows(2).all(|w| w[0] != w[1])
        })
        .prop_map(|p| {
            p.into_iter()
                .map(|(x, y, z)| Waypoint3::new(x as f64 * 50.0, y as f64 * 50.0, z as f64 * 50.0))
                .collect()
        })
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// Every smoother and wrapper handles degenerate corners: the pieces join, smoothed joins are
    /// tangent, the route ends at the goal, and the time scaling accepts the result.
    #[test]
    fn smoothers_handle_degenerate_corners(waypoints in grid_route()) {
        let config = gantry_spline::TimeScalingConfig::new(crate::axes::gantry_axes());
        let smoothers: [&dyn Smoother; 5] = [
            &NaturalSpline,
            &SinusEdges::default(),
            &SharpCorners,
            &MinimumDistance { inner: NaturalSpline, fallback: SinusEdges::default(), min_distance: 80.0 },
            &SharpAt { inner: SinusEdges::default(), corners: vec![2, 4] },
        ];
        for smoother in smoothers {
            let smoothed = smoother.smooth(&waypoints).unwrap();
            assert_connected_and_tangent(&smoothed);
            let end = smoothed.position(smoothed.length());
            proptest::prop_assert!(dist(end, waypoints.last().unwrap().to_array()) < 1e-9);
            let motion = gantry_spline::apply_to_axes(&smoothed, &config).unwrap();
            proptest::prop_assert!(motion.limit_ratio(&config.axes) <= 1.0);
        }
        // Sine blends stay within r of their corner on any route.
        for piece in &SinusEdges::default().smooth(&waypoints).unwrap().pieces {
            let PieceShape::SineBlend { .. } = piece.shape else { continue };
            let k = piece.waypoints.0;
            let r = 0.5 * waypoints[k - 1].distance(waypoints[k]).min(waypoints[k].distance(waypoints[k + 1]));
            for j in 0..=100 {
                let p = piece.position(piece.length() * j as f64 / 100.0);
                proptest::prop_assert!(dist(p, waypoints[k].to_array()) <= r * (1.0 + 1e-12));
            }
        }
    }
}
