//! Closed-form roots of quadratics, the one implementation behind every "where does this cubic
//! turn" question in the workspace (motion extrema in geometry and detect, route bounding boxes and
//! time scaling in spline, limit checks in dispatch).

/// Real roots of `a x² + b x + c` in ascending order, without cancellation (the `q` form of the
/// quadratic formula: `q = −(b + sign(b)·√disc)/2`, roots `q/a` and `c/q`). A double root is
/// reported once; a degenerate linear equation gives one root; an identically zero or a constant
/// equation none.
///
/// ```
/// use gantry_units::poly::quadratic_roots;
///
/// // (x − 1)(x − 3) = x² − 4x + 3
/// assert_eq!(quadratic_roots(1.0, -4.0, 3.0), [Some(1.0), Some(3.0)]);
/// // The naive formula loses the small root of x² − 10⁸x + 1 to cancellation; this one does not.
/// let [small, _] = quadratic_roots(1.0, -1e8, 1.0);
/// assert!((small.unwrap() - 1e-8).abs() < 1e-22);
/// assert_eq!(quadratic_roots(0.0, 2.0, -1.0), [Some(0.5), None]);
/// assert_eq!(quadratic_roots(1.0, 0.0, 1.0), [None, None]);
/// ```
pub fn quadratic_roots(a: f64, b: f64, c: f64) -> [Option<f64>; 2] {
    if a == 0.0 {
        if b == 0.0 {
            return [None, None];
        }
        return [Some(-c / b), None];
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return [None, None];
    }
    if disc == 0.0 {
        return [Some(-b / (2.0 * a)), None];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        // Only when b == 0 and c == 0, where disc == 0 returned above; kept so no path divides by 0.
        return [Some(0.0), None];
    }
    let (r0, r1) = (q / a, c / q);
    if r0 <= r1 {
        [Some(r0), Some(r1)]
    } else {
        [Some(r1), Some(r0)]
    }
}

/// Real roots of the derivative `c1 + 2 c2 τ + 3 c3 τ²` of the cubic `c0 + c1 τ + c2 τ² + c3 τ³`
/// (its turning points), ascending, as [`quadratic_roots`] reports them.
pub fn derivative_roots(c: &[f64; 4]) -> [Option<f64>; 2] {
    quadratic_roots(3.0 * c[3], 2.0 * c[2], c[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Roots recovered from coefficients built out of known roots: the product form is the
    /// independent reference.
    #[test]
    fn roots_of_factored_quadratics() {
        let cases = [
            (1.0, -2.0, 5.0),
            (-3.0, 0.25, 0.5),
            (2.0, 1e-3, 1e3),
            (0.5, -7.0, -6.5),
        ];
        for (a, r, s) in cases {
            let (lo, hi) = if r < s { (r, s) } else { (s, r) };
            let got = quadratic_roots(a, -a * (r + s), a * r * s);
            let (g0, g1) = (got[0].unwrap(), got[1].unwrap());
            assert!(
                (g0 - lo).abs() <= 1e-12 * lo.abs().max(1.0),
                "{got:?} vs {lo}"
            );
            assert!(
                (g1 - hi).abs() <= 1e-12 * hi.abs().max(1.0),
                "{got:?} vs {hi}"
            );
        }
    }

    #[test]
    fn double_linear_and_empty_cases() {
        // (x − 2)² = x² − 4x + 4: once.
        assert_eq!(quadratic_roots(1.0, -4.0, 4.0), [Some(2.0), None]);
        assert_eq!(quadratic_roots(0.0, 4.0, -2.0), [Some(0.5), None]);
        assert_eq!(quadratic_roots(0.0, 0.0, 1.0), [None, None]);
        assert_eq!(quadratic_roots(0.0, 0.0, 0.0), [None, None]);
        assert_eq!(quadratic_roots(2.0, 0.0, 0.0), [Some(0.0), None]);
    }

    /// 1 + 0·τ − 3τ² + τ³ has derivative −6τ + 3τ², zero at τ = 0 and τ = 2.
    #[test]
    fn turning_points_of_a_cubic() {
        assert_eq!(
            derivative_roots(&[1.0, 0.0, -3.0, 1.0]),
            [Some(0.0), Some(2.0)]
        );
    }
}
