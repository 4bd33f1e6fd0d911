//! Thesis test plan §9.1.3 (CSI-T01 … CSI-P-T09) and property tests of the 1D natural cubic spline.
//!
//! CSI-T03 … T07 compare with the coefficients printed in the thesis (rounded to the 3 decimals it
//! prints); the property tests compare with a dense LU solve of the same linear system in faer.

use gantry_spline::{CubicSpline, SplineError};
use proptest::prelude::*;

/// Expected piece as printed: (x0, x1, a, b, c, d).
type Printed = (f64, f64, f64, f64, f64, f64);

fn assert_matches_print(points: &[(f64, f64)], printed: &[Printed]) {
    let spline = CubicSpline::natural(points).expect("valid points");
    let segments = spline.segments();
    assert_eq!(segments.len(), printed.len());
    for (i, (s, &(x0, x1, a, b, c, d))) in segments.iter().zip(printed).enumerate() {
        assert_eq!((s.x0, s.x1), (x0, x1), "domain of S_{i}");
        for (name, got, want) in [("a", s.a, a), ("b", s.b, b), ("c", s.c, c), ("d", s.d, d)] {
            // The thesis rounds to 3 decimals (and drops trailing zeros), so the true value lies
            // within half a unit of the last printed digit.
            assert!(
                (got - want).abs() <= 0.0005 + 1e-12,
                "S_{i} coefficient {name}: got {got}, thesis prints {want}"
            );
        }
    }
}

#[test]
fn csi_t01_no_coordinates() {
    assert_eq!(
        CubicSpline::natural(&[]),
        Err(SplineError::TooFewPoints { given: 0 })
    );
}

#[test]
fn csi_t02_too_few_coordinates() {
    let err = CubicSpline::natural(&[(1.0, 2.0)]).unwrap_err();
    assert_eq!(err, SplineError::TooFewPoints { given: 1 });
    assert!(err.to_string().contains("at least 2 points"));
}

#[test]
fn csi_t03_integer_minimum() {
    assert_matches_print(&[(1.0, 1.0), (2.0, 2.0)], &[(1.0, 2.0, 1.0, 1.0, 0.0, 0.0)]);
}

#[test]
fn csi_t04_integer_normal() {
    assert_matches_print(
        &[
            (1.0, 5.0),
            (2.0, 3.0),
            (3.0, 3.0),
            (4.0, 6.0),
            (5.0, 9.0),
            (6.0, 6.0),
        ],
        &[
            (1.0, 2.0, 5.0, -2.349, 0.0, 0.349),
            (2.0, 3.0, 3.0, -1.301, 1.048, 0.254),
            (3.0, 4.0, 3.0, 1.555, 1.809, -0.364),
            (4.0, 5.0, 6.0, 4.081, 0.718, -1.799),
            (5.0, 6.0, 9.0, 0.12, -4.679, 1.56),
        ],
    );
}

#[test]
fn csi_t05_integer_extensive() {
    let ys = [
        8.0, 9.0, 6.0, 7.0, 12.0, 13.0, 16.0, 9.0, 8.0, 13.0, 23.0, 1.0,
    ];
    let points: Vec<(f64, f64)> = ys
        .iter()
        .enumerate()
        .map(|(i, &y)| (i as f64 + 1.0, y))
        .collect();
    // (b, c, d) as printed for S_0 … S_10.
    let printed_bcd = [
        (2.254, 0.0, -1.254),
        (-1.509, -3.763, 2.272),
        (-2.219, 3.053, 0.166),
        (4.385, 3.551, -2.936),
        (2.679, -5.257, 3.578),
        (2.899, 5.477, -5.377),
        (-2.276, -10.652, 5.928),
        (-5.796, 7.132, -2.335),
        (1.461, 0.125, 3.414),
        (11.953, 10.367, -12.319),
        (-4.272, -26.592, 8.864),
    ];
    let printed: Vec<Printed> = printed_bcd
        .iter()
        .enumerate()
        .map(|(i, &(b, c, d))| (i as f64 + 1.0, i as f64 + 2.0, ys[i], b, c, d))
        .collect();
    assert_matches_print(&points, &printed);
}

const T06_POINTS: [(f64, f64); 6] = [
    (3.34, 5.11),
    (4.35, 6.12),
    (5.67, 3.02),
    (6.42, 6.12),
    (10.35, 2.01),
    (12.33, 7.03),
];

const T06_PRINTED: [Printed; 5] = [
    (3.34, 4.35, 5.11, 2.347, 0.0, -1.32),
    (4.35, 5.67, 6.12, -1.694, -4.0, 2.655),
    (5.67, 6.42, 3.02, 1.622, 6.512, -4.218),
    (6.42, 10.35, 6.12, 4.272, -2.979, 0.414),
    (10.35, 12.33, 2.01, 0.028, 1.9, -0.32),
];

#[test]
fn csi_t06_floating_point() {
    assert_matches_print(&T06_POINTS, &T06_PRINTED);
}

#[test]
fn csi_t07_unsorted_floating_point() {
    let shuffled = [
        T06_POINTS[3],
        T06_POINTS[0],
        T06_POINTS[5],
        T06_POINTS[2],
        T06_POINTS[4],
        T06_POINTS[1],
    ];
    assert_matches_print(&shuffled, &T06_PRINTED);
    assert_eq!(
        CubicSpline::natural(&shuffled).unwrap(),
        CubicSpline::natural(&T06_POINTS).unwrap(),
        "the order of the input must not change the spline"
    );
}

/// Checks the interpolation conditions at every knot: passes through the point, C1 and C2 at inner
/// knots, zero second derivative at both ends. Tolerances are relative to the data's scale.
fn assert_interpolation_conditions(points: &[(f64, f64)], spline: &CubicSpline) {
    let segments = spline.segments();
    let scale = points.iter().fold(1.0_f64, |m, p| m.max(p.1.abs()));
    let mut sorted = points.to_vec();
    sorted.sort_by(|p, q| p.0.total_cmp(&q.0));
    assert_eq!(segments.len(), sorted.len() - 1);
    let min_h = segments.iter().fold(f64::INFINITY, |m, s| m.min(s.width()));
    for (i, s) in segments.iter().enumerate() {
        let (p, q) = (sorted[i], sorted[i + 1]);
        assert_eq!((s.x0, s.x1), (p.0, q.0));
        assert!((s.value(p.0) - p.1).abs() <= 1e-9 * scale, "S_{i}(x_{i})");
        assert!(
            (s.value(q.0) - q.1).abs() <= 1e-9 * scale * (1.0 + 1.0 / min_h),
            "S_{i}(x_{})",
            i + 1
        );
    }
    for (i, pair) in segments.windows(2).enumerate() {
        let x = pair[1].x0;
        let (d1l, d1r) = (pair[0].first_derivative(x), pair[1].first_derivative(x));
        let (d2l, d2r) = (pair[0].second_derivative(x), pair[1].second_derivative(x));
        let slope_scale = scale / min_h;
        assert!(
            (d1l - d1r).abs() <= 1e-8 * slope_scale,
            "S' jumps at knot {}: {d1l} vs {d1r}",
            i + 1
        );
        let curvature_scale = scale / (min_h * min_h);
        assert!(
            (d2l - d2r).abs() <= 1e-8 * curvature_scale,
            "S'' jumps at knot {}: {d2l} vs {d2r}",
            i + 1
        );
    }
    let first = segments[0];
    let last = segments[segments.len() - 1];
    assert_eq!(first.second_derivative(first.x0), 0.0);
    let end_curvature = last.second_derivative(last.x1);
    assert!(
        end_curvature.abs() <= 1e-8 * scale / (min_h * min_h),
        "S''(x_n) = {end_curvature}"
    );
}

/// Seeded 64-bit generator (SplitMix64) so the large-input tests need no extra dependency.
struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn csi_p_t08_random_float() {
    let mut rng = SplitMix(8);
    // Strictly increasing x with random gaps in [0.01, 1.01), random y in [-100, 100).
    let mut x = 0.0;
    let points: Vec<(f64, f64)> = (0..100_000)
        .map(|_| {
            x += 0.01 + rng.unit();
            (x, 200.0 * rng.unit() - 100.0)
        })
        .collect();
    let spline = CubicSpline::natural(&points).unwrap();
    assert_interpolation_conditions(&points, &spline);
}

#[test]
fn csi_p_t09_random_integer() {
    let mut rng = SplitMix(9);
    // Distinct integer x (shuffled, so the sorting path runs) and integer y in [-1000, 1000].
    let mut xs: Vec<i64> = (0..100_000)
        .map(|i| 3 * i + (rng.next() % 3) as i64)
        .collect();
    for i in (1..xs.len()).rev() {
        let j = (rng.next() % (i as u64 + 1)) as usize;
        xs.swap(i, j);
    }
    let points: Vec<(f64, f64)> = xs
        .iter()
        .map(|&x| (x as f64, (rng.next() % 2001) as f64 - 1000.0))
        .collect();
    let spline = CubicSpline::natural(&points).unwrap();
    assert_interpolation_conditions(&points, &spline);
}

#[test]
fn duplicate_x_names_both_points() {
    let err = CubicSpline::natural(&[(0.0, 1.0), (2.0, 3.0), (1.0, 0.0), (2.0, 4.0)]).unwrap_err();
    assert_eq!(
        err,
        SplineError::DuplicateX {
            first: 1,
            second: 3,
            x: 2.0,
            y_first: 3.0,
            y_second: 4.0
        }
    );
    let text = err.to_string();
    assert!(text.contains("points 1 (2, 3) and 3 (2, 4)"), "{text}");
}

#[test]
fn sorted_duplicate_x_is_rejected() {
    let err = CubicSpline::natural(&[(0.0, 1.0), (1.0, 3.0), (1.0, 0.0)]).unwrap_err();
    assert!(
        matches!(
            err,
            SplineError::DuplicateX {
                first: 1,
                second: 2,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn non_finite_values_are_rejected() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let err = CubicSpline::natural(&[(0.0, 1.0), (1.0, bad)]).unwrap_err();
        assert!(
            matches!(err, SplineError::NonFinitePoint { index: 1, .. }),
            "{err:?}"
        );
        let err = CubicSpline::natural(&[(bad, 1.0), (1.0, 2.0)]).unwrap_err();
        assert!(
            matches!(err, SplineError::NonFinitePoint { index: 0, .. }),
            "{err:?}"
        );
    }
    assert!(matches!(
        CubicSpline::clamped(&[(0.0, 1.0), (1.0, 2.0)], f64::NAN, 0.0),
        Err(SplineError::NonFiniteSlope { .. })
    ));
}

#[test]
fn evaluation_outside_the_domain_is_an_error() {
    let spline = CubicSpline::natural(&T06_POINTS).unwrap();
    assert!(matches!(
        spline.value(3.0),
        Err(SplineError::OutsideDomain { .. })
    ));
    assert!(matches!(
        spline.value(f64::NAN),
        Err(SplineError::OutsideDomain { .. })
    ));
    assert_eq!(
        spline.value(12.33).unwrap(),
        spline.segments()[4].value(12.33)
    );
    // 4.35 is a knot: the left piece answers, and both pieces agree there anyway.
    assert_eq!(
        spline.value(4.35).unwrap(),
        spline.segments()[0].value(4.35)
    );
    let mid = 0.5 * (5.67 + 6.42);
    assert_eq!(
        spline.first_derivative(mid).unwrap(),
        spline.segments()[2].first_derivative(mid)
    );
    assert_eq!(
        spline.second_derivative(mid).unwrap(),
        spline.segments()[2].second_derivative(mid)
    );
}

#[test]
fn thesis_notation_matches_the_printed_polynomials() {
    let spline = CubicSpline::natural(&[
        (1.0, 5.0),
        (2.0, 3.0),
        (3.0, 3.0),
        (4.0, 6.0),
        (5.0, 9.0),
        (6.0, 6.0),
    ])
    .unwrap();
    let text = spline.to_string();
    let lines: Vec<&str> = text.lines().collect();
    // Lines as printed in §9.1.3 CSI-T04 (thesis `$x \in [1; 2]$` written as `for x in [1; 2]`).
    assert_eq!(
        lines[0],
        "S_0(x) = 0.349(x - 1)^3 - 2.349(x - 1) + 5  for x in [1; 2]"
    );
    assert_eq!(
        lines[1],
        "S_1(x) = 0.254(x - 2)^3 + 1.048(x - 2)^2 - 1.301(x - 2) + 3  for x in [2; 3]"
    );
    assert_eq!(
        lines[4],
        "S_4(x) = 1.56(x - 5)^3 - 4.679(x - 5)^2 + 0.12(x - 5) + 9  for x in [5; 6]"
    );
    let t06 = CubicSpline::natural(&T06_POINTS).unwrap().to_string();
    assert!(t06.contains("S_1(x) = 2.655(x - 4.35)^3 - 4(x - 4.35)^2 - 1.694(x - 4.35) + 6.12  for x in [4.35; 5.67]"), "{t06}");
}

#[test]
fn clamped_spline_has_the_given_end_slopes() {
    let spline = CubicSpline::clamped(&T06_POINTS, 0.0, -2.5).unwrap();
    let s = spline.segments();
    assert!(s[0].first_derivative(3.34).abs() < 1e-12);
    assert!((s[4].first_derivative(12.33) + 2.5).abs() < 1e-9);
    assert_interpolation_values(&T06_POINTS, &spline);
}

fn assert_interpolation_values(points: &[(f64, f64)], spline: &CubicSpline) {
    for (i, s) in spline.segments().iter().enumerate() {
        assert!((s.value(s.x0) - points[i].1).abs() < 1e-9);
        assert!((s.value(s.x1) - points[i + 1].1).abs() < 1e-9);
    }
}

/// Builds the (n × n) system of the natural spline for the unknowns `c_i = S''(x_i)/2` directly from
/// its textbook definition, solves it densely with faer's partial-pivot LU and returns (b, c, d).
fn dense_reference(points: &[(f64, f64)]) -> Vec<(f64, f64, f64)> {
    dense_reference_with(points, None)
}

/// As [`dense_reference`], with clamped end rows `2h_0 c_0 + h_0 c_1 = 3(δ_0 − s_0)` and
/// `h c_{n−2} + 2h c_{n−1} = 3(s_n − δ_{n−2})` when `slopes` is given.
fn dense_reference_with(points: &[(f64, f64)], slopes: Option<(f64, f64)>) -> Vec<(f64, f64, f64)> {
    use faer::linalg::solvers::Solve;
    let n = points.len();
    let h: Vec<f64> = points.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let mut a = faer::Mat::<f64>::zeros(n, n);
    let mut r = faer::Mat::<f64>::zeros(n, 1);
    a[(0, 0)] = 1.0;
    a[(n - 1, n - 1)] = 1.0;
    for i in 1..n - 1 {
        a[(i, i - 1)] = h[i - 1];
        a[(i, i)] = 2.0 * (h[i - 1] + h[i]);
        a[(i, i + 1)] = h[i];
        r[(i, 0)] = 3.0
            * ((points[i + 1].1 - points[i].1) / h[i] - (points[i].1 - points[i - 1].1) / h[i - 1]);
    }
    if let Some((s0, s1)) = slopes {
        let (h0, hl) = (h[0], h[n - 2]);
        a[(0, 0)] = 2.0 * h0;
        a[(0, 1)] = h0;
        r[(0, 0)] = 3.0 * ((points[1].1 - points[0].1) / h0 - s0);
        a[(n - 1, n - 2)] = hl;
        a[(n - 1, n - 1)] = 2.0 * hl;
        r[(n - 1, 0)] = 3.0 * (s1 - (points[n - 1].1 - points[n - 2].1) / hl);
    }
    let c = a.partial_piv_lu().solve(&r);
    (0..n - 1)
        .map(|i| {
            let (ci, cn) = (c[(i, 0)], c[(i + 1, 0)]);
            let b = (points[i + 1].1 - points[i].1) / h[i] - h[i] * (2.0 * ci + cn) / 3.0;
            (b, ci, (cn - ci) / (3.0 * h[i]))
        })
        .collect()
}

/// Whether every b, c, d agrees with the reference to 1e-9 relative to the largest coefficient of
/// the same kind (so a coefficient that is zero in exact arithmetic is compared at the scale of its
/// neighbours); prints the first disagreement.
fn agrees_with(spline: &CubicSpline, reference: &[(f64, f64, f64)]) -> bool {
    let scale = |f: fn(&(f64, f64, f64)) -> f64| {
        reference
            .iter()
            .map(f)
            .fold(1e-300, |m: f64, v| m.max(v.abs()))
    };
    let (sb, sc, sd) = (scale(|r| r.0), scale(|r| r.1), scale(|r| r.2));
    spline.segments().len() == reference.len()
        && spline.segments().iter().zip(reference).all(|(s, r)| {
            let ok = (s.b - r.0).abs() <= 1e-9 * sb
                && (s.c - r.1).abs() <= 1e-9 * sc
                && (s.d - r.2).abs() <= 1e-9 * sd;
            if !ok {
                eprintln!(
                    "(b, c, d) = ({}, {}, {}) but the dense solve gives {r:?}",
                    s.b, s.c, s.d
                );
            }
            ok
        })
}

fn sorted_points() -> impl Strategy<Value = Vec<(f64, f64)>> {
    prop::collection::vec((0.05f64..10.0, -1.0e3f64..1.0e3), 2..40).prop_map(|raw| {
        let mut x = -50.0;
        raw.into_iter()
            .map(|(gap, y)| {
                x += gap;
                (x, y)
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn coefficients_agree_with_a_dense_faer_solve(points in sorted_points()) {
        let spline = CubicSpline::natural(&points).unwrap();
        prop_assert!(agrees_with(&spline, &dense_reference(&points)));
    }

    #[test]
    fn clamped_coefficients_agree_with_a_dense_faer_solve(points in sorted_points(), s0 in -50.0f64..50.0, s1 in -50.0f64..50.0) {
        let spline = CubicSpline::clamped(&points, s0, s1).unwrap();
        prop_assert!(agrees_with(&spline, &dense_reference_with(&points, Some((s0, s1)))));
    }

    #[test]
    fn spline_interpolates_and_is_c2_with_natural_ends(points in sorted_points()) {
        let spline = CubicSpline::natural(&points).unwrap();
        assert_interpolation_conditions(&points, &spline);
    }

    #[test]
    fn input_order_does_not_matter(points in sorted_points(), seed in any::<u64>()) {
        let mut shuffled = points.clone();
        let mut rng = SplitMix(seed);
        for i in (1..shuffled.len()).rev() {
            shuffled.swap(i, (rng.next() % (i as u64 + 1)) as usize);
        }
        prop_assert_eq!(CubicSpline::natural(&shuffled).unwrap(), CubicSpline::natural(&points).unwrap());
    }
}
