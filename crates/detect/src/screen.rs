//! Screens: exact answers for translating boxes, cheap enough to ask before a full detection query.
//!
//! A planner that knows a leg is a straight translation (every driven axis moves monotonically
//! from rest to rest) can decide some queries without the time profile: the box a translated box
//! sweeps is the hull of its two end boxes ([`swept_box`]), and whether it ever overlaps a box at
//! rest is a slab test on the path parameter ([`translation_meets`]). Both are exact in the
//! geometry; the planner applies them with a margin so that rounding only ever sends a case to the
//! full query (see the engine's `planner::screens`).

use gantry_geometry::Aabb;

/// The box swept by `v` translated by every offset between `lo` and `hi` (per axis, `lo ≤ hi`)
/// on the axes in `moves`; the other axes keep `v`'s extent. For a straight or per-axis monotone
/// translation from offset `lo` to `hi` (or back) this is exactly the union of the moving box's
/// positions' hull — the moving box never leaves it and touches each of its faces.
pub fn swept_box(v: Aabb, moves: [bool; 3], lo: [f64; 3], hi: [f64; 3]) -> Aabb {
    let mut b = v;
    for k in 0..3 {
        if moves[k] {
            b.min[k] += lo[k];
            b.max[k] += hi[k];
        }
    }
    b
}

/// Whether box `v` translated by `s·d` overlaps box `o` (strictly: open intervals on every axis,
/// as [`Aabb::overlaps`] counts it) for some `s` in `[0, 1]`. Exact slab test: on each axis the
/// overlap holds on an open interval of `s`; the box meets `o` when the intersection of those
/// intervals with `[0, 1]` is not empty.
pub fn translation_meets(v: &Aabb, d: [f64; 3], o: &Aabb) -> bool {
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for a in 0..3 {
        // v.min + s d < o.max and o.min < v.max + s d, for some s in [lo, hi].
        let (x, y) = (o.max[a] - v.min[a], o.min[a] - v.max[a]);
        if d[a] == 0.0 {
            if !(x > 0.0 && y < 0.0) {
                return false;
            }
        } else if d[a] > 0.0 {
            hi = hi.min(x / d[a]);
            lo = lo.max(y / d[a]);
        } else {
            hi = hi.min(y / d[a]);
            lo = lo.max(x / d[a]);
        }
        if lo >= hi {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::na::{Isometry3, Vector3};
    use parry3d_f64::query::{cast_shapes, ShapeCastOptions};
    use parry3d_f64::shape::Cuboid;
    use proptest::prelude::*;

    fn aabb(min: [f64; 3], size: [f64; 3]) -> Aabb {
        Aabb {
            min,
            max: std::array::from_fn(|k| min[k] + size[k]),
        }
    }

    fn shifted(v: &Aabb, d: [f64; 3], s: f64) -> Aabb {
        Aabb {
            min: std::array::from_fn(|k| v.min[k] + s * d[k]),
            max: std::array::from_fn(|k| v.max[k] + s * d[k]),
        }
    }

    /// Sizes and offsets on a 0.25 grid: sums stay exact in binary, so the sampled reference and
    /// the slab test see the same numbers.
    fn grid(lo: i32, hi: i32) -> impl Strategy<Value = f64> {
        (lo..hi).prop_map(|k| f64::from(k) * 0.25)
    }

    fn point(lo: i32, hi: i32) -> impl Strategy<Value = [f64; 3]> {
        prop::array::uniform3(grid(lo, hi))
    }

    /// Parry's time of impact of `v` moving with velocity `d` against `o` at rest, within `[0, 1]`.
    fn parry_hit(v: &Aabb, d: [f64; 3], o: &Aabb) -> Option<f64> {
        let half = |b: &Aabb| Vector3::from_fn(|k, _| 0.5 * (b.max[k] - b.min[k]));
        let centre = |b: &Aabb| {
            Isometry3::translation(
                0.5 * (b.min[0] + b.max[0]),
                0.5 * (b.min[1] + b.max[1]),
                0.5 * (b.min[2] + b.max[2]),
            )
        };
        let options = ShapeCastOptions {
            max_time_of_impact: 1.0,
            stop_at_penetration: true,
            ..ShapeCastOptions::default()
        };
        cast_shapes(
            &centre(v),
            &Vector3::new(d[0], d[1], d[2]),
            &Cuboid::new(half(v)),
            &centre(o),
            &Vector3::zeros(),
            &Cuboid::new(half(o)),
            options,
        )
        .expect("cuboids are supported")
        .map(|hit| hit.time_of_impact)
    }

    #[test]
    fn a_box_sliding_past_touches_but_does_not_meet() {
        // v = [0,1]³ sliding along +x by 5 passes o = [2,3]×[1,2]×[0,1], which it only touches (y).
        let v = aabb([0.0; 3], [1.0; 3]);
        let o = aabb([2.0, 1.0, 0.0], [1.0; 3]);
        assert!(!translation_meets(&v, [5.0, 0.0, 0.0], &o));
        // Lowered by 0.5 on y it runs into it between s = 0.2 and s = 0.6.
        let o = aabb([2.0, 0.5, 0.0], [1.0; 3]);
        assert!(translation_meets(&v, [5.0, 0.0, 0.0], &o));
        // Stopping short at x = 0.9 + 1 (s = 1, d = 0.9) it never reaches x = 2.
        assert!(!translation_meets(&v, [0.9, 0.0, 0.0], &o));
        // The swept box of the long slide is [0, 6] on x.
        let swept = swept_box(v, [true, false, false], [0.0; 3], [5.0, 0.0, 0.0]);
        assert_eq!((swept.min[0], swept.max[0]), (0.0, 6.0));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        /// Against an independent reference: the overlap of the shifted box with `o` can change
        /// only where a face of one passes a face of the other (`s = (o.max − v.min)/d` or
        /// `(o.min − v.max)/d` on some axis), so testing `s = 0`, `s = 1` and the midpoints between
        /// consecutive such values in `[0, 1]` decides it exactly; dense sampling must agree where
        /// it sees an overlap.
        #[test]
        fn agrees_with_critical_points_and_sampling(
            vmin in point(-40, 40), vsize in point(1, 40),
            omin in point(-40, 40), osize in point(1, 40),
            d in point(-80, 80),
        ) {
            let (v, o) = (aabb(vmin, vsize), aabb(omin, osize));
            let mut cuts = vec![0.0, 1.0];
            for k in 0..3 {
                if d[k] != 0.0 {
                    for c in [(o.max[k] - v.min[k]) / d[k], (o.min[k] - v.max[k]) / d[k]] {
                        if c > 0.0 && c < 1.0 {
                            cuts.push(c);
                        }
                    }
                }
            }
            cuts.sort_by(f64::total_cmp);
            let mids = cuts.windows(2).map(|w| 0.5 * (w[0] + w[1]));
            let reference = cuts.iter().copied().chain(mids).any(|s| shifted(&v, d, s).overlaps(&o));
            let meets = translation_meets(&v, d, &o);
            prop_assert_eq!(meets, reference);
            let n = 1024;
            if (0..=n).any(|i| shifted(&v, d, f64::from(i) / f64::from(n)).overlaps(&o)) {
                prop_assert!(meets, "sampling saw an overlap the slab test missed");
            }
        }

        /// Against parry3d's shape cast: no impact within the window means no meeting, and a
        /// meeting means an impact (parry counts touching as impact, so the converse is not
        /// required).
        #[test]
        fn agrees_with_parry(
            vmin in point(-40, 40), vsize in point(1, 40),
            omin in point(-40, 40), osize in point(1, 40),
            d in point(-80, 80),
        ) {
            let (v, o) = (aabb(vmin, vsize), aabb(omin, osize));
            let meets = translation_meets(&v, d, &o);
            let hit = parry_hit(&v, d, &o);
            if meets {
                prop_assert!(hit.is_some(), "the slab test meets, parry saw no impact");
            }
            if hit.is_none() {
                prop_assert!(!meets);
            }
        }

        /// Every position of a monotone translation lies inside the swept box.
        #[test]
        fn the_swept_box_holds_every_position(
            vmin in point(-40, 40), vsize in point(1, 40), d in point(-80, 80),
            s in 0.0f64..=1.0,
        ) {
            let v = aabb(vmin, vsize);
            let lo: [f64; 3] = std::array::from_fn(|k| d[k].min(0.0));
            let hi: [f64; 3] = std::array::from_fn(|k| d[k].max(0.0));
            let swept = swept_box(v, [true; 3], lo, hi);
            prop_assert!(swept.contains(&shifted(&v, d, s)));
        }
    }
}
