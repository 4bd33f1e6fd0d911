//! Function resolution (thesis §2.4.3, Fig. 2.5–2.7): where on each axis a body could stand instead,
//! so that its volume no longer overlaps the obstacle.
//!
//! The thesis models the axis allocation as a function of the axis value (the origin plus half the
//! body's size on each side), applies the obstacle to it and reads off the free sub-ranges `[0, o_a1)`
//! and `(o_a2, 1]` of the normalised axis range. For boxes that function is linear, so the intersection
//! points have a closed form: the body's volume `[x + r_min, x + r_max]` (origin `x`, `r` = volume
//! corners relative to the origin, clearance included) overlaps the obstacle `[q_min, q_max]` exactly
//! for `x ∈ (q_min − r_max, q_max − r_min)`, an open interval because touching boxes do not collide.
//!
//! * Clearances (§2.4.6) are in the volumes already (shape grown by the clearance, both for the moving
//!   body and a body obstacle), so the evading point on the interval's border really clears; an extra
//!   minimal distance between objects can be asked for with [`Probe::margin`].
//! * Surrounding obstacles that overlap the body on the other two axes ("obstacles whose dimension
//!   embraces the moving device … reduce the solution space", §2.4.3) forbid their own intervals: the
//!   evading point is pushed past every interval chained to the obstacle's, and the free sub-range
//!   ends at the next one.
//! * Everything is clipped to the reachable range (the merged range of §2.4.3 Subaxes).
//!
//! Nothing here allocates unless more than 16 surrounding obstacles overlap the body across the axis:
//! [`evade_axis`] is the inner loop the bench measures.

use gantry_geometry::{Aabb, Axis};

use crate::AxisSet;

/// The moving body as function resolution sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Probe {
    /// Its collision volume at the collision moment (shape grown by its clearance).
    pub volume: Aabb,
    /// Its absolute origin at the collision moment.
    pub origin: [f64; 3],
    /// Reachable absolute origin per axis `[min, max]` (e.g. [`gantry_geometry::Body::merged_range`]).
    pub reach: [[f64; 2]; 3],
    /// Axes it can move along (and has not evaded on yet).
    pub axes: AxisSet,
    /// Extra distance to keep from every obstacle beyond the clearances (thesis §16.2.5 "minimal
    /// distance between objects"), ≥ 0.
    pub margin: f64,
}

/// One side of an axis evasion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Side {
    /// The nearest origin value on this side at which the volume clears the obstacle and every
    /// surrounding obstacle chained to it.
    pub point: f64,
    /// Whether `point` lies within the reachable range.
    pub reachable: bool,
    /// The free sub-range `point` opens (origin values, clipped to the reachable range; the far end is
    /// the next obstacle or the range end). Meaningless when not reachable.
    pub free: [f64; 2],
}

/// The evading points of one axis: the obstacle's forbidden interval and the nearest free value on
/// each side of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisEvasion {
    /// The axis.
    pub axis: Axis,
    /// The body's origin on this axis at the collision moment.
    pub current: f64,
    /// Reachable origin range on this axis.
    pub reach: [f64; 2],
    /// Open interval of origin values at which the body overlaps the obstacle (with the margin).
    pub forbidden: [f64; 2],
    /// Evading toward smaller values.
    pub below: Side,
    /// Evading toward larger values.
    pub above: Side,
}

impl AxisEvasion {
    /// The thesis' normalised form (Fig. 2.7): the body may stand in `[0, o_a1)` and `(o_a2, 1]` of the
    /// reachable range without colliding with the obstacle. Returns `(o_a1, o_a2)`; values outside
    /// `[0, 1]` mean that side is out of reach. A degenerate range (no travel) gives `(0, 0)`.
    pub fn normalised(&self) -> (f64, f64) {
        let span = self.reach[1] - self.reach[0];
        if span <= 0.0 {
            return (0.0, 0.0);
        }
        (
            (self.below.point - self.reach[0]) / span,
            (self.above.point - self.reach[0]) / span,
        )
    }
}

/// Evading points on every axis in [`Probe::axes`] (index = [`Axis::index`]; `None` for the others).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvadingPoints {
    /// Per axis.
    pub axes: [Option<AxisEvasion>; 3],
}

/// Surrounding intervals kept on the stack before [`evade_axis`] allocates.
const STACK_INTERVALS: usize = 16;

/// True when `q` overlaps the probe's volume (grown by the margin) on the two axes other than `a`.
#[inline]
pub(crate) fn overlaps_across(probe: &Probe, a: usize, q: &Aabb) -> bool {
    let v = &probe.volume;
    let m = probe.margin;
    let (b, c) = ((a + 1) % 3, (a + 2) % 3);
    v.min[b] - m < q.max[b]
        && q.min[b] < v.max[b] + m
        && v.min[c] - m < q.max[c]
        && q.min[c] < v.max[c] + m
}

/// The open interval of origin values on `axis` at which the probe's volume overlaps `q`, or `None`
/// when `q` does not overlap the volume on the other two axes (then it never matters on this axis).
#[inline]
pub fn forbidden_interval(probe: &Probe, axis: Axis, q: &Aabb) -> Option<[f64; 2]> {
    let a = axis.index();
    if !overlaps_across(probe, a, q) {
        return None;
    }
    Some(clearing_interval(
        &probe.volume,
        probe.origin[a],
        q,
        axis,
        probe.margin,
    ))
}

/// The open interval of origin values on `axis` at which `volume` (of a body whose origin is at
/// `origin` on that axis) overlaps `q` on that axis, widened by `margin` on both sides: the
/// body's origin must be at or below the first value, or at or above the second, for the volume
/// to keep `margin` from `q` along `axis`. The two values are the evading values of a colliding
/// pair on that axis (§2.4.3); unlike [`forbidden_interval`] the other two axes are not looked at.
#[inline]
pub fn clearing_interval(
    volume: &Aabb,
    origin: f64,
    q: &Aabb,
    axis: Axis,
    margin: f64,
) -> [f64; 2] {
    let a = axis.index();
    let r_min = volume.min[a] - origin;
    let r_max = volume.max[a] - origin;
    [q.min[a] - r_max - margin, q.max[a] - r_min + margin]
}

/// Function resolution on one axis: the obstacle's forbidden interval, widened through every
/// surrounding interval chained to it, and the nearest free value on each side, clipped to reach.
/// `surroundings` must not contain the obstacle itself (it would only repeat its interval).
#[inline]
pub fn evade_axis(
    probe: &Probe,
    axis: Axis,
    obstacle: &Aabb,
    surroundings: &[Aabb],
) -> AxisEvasion {
    let a = axis.index();
    let reach = probe.reach[a];
    let current = probe.origin[a];
    // An obstacle that does not overlap on the other axes forbids nothing: the body stays put.
    let forbidden = forbidden_interval(probe, axis, obstacle).unwrap_or([current, current]);
    let (mut lo, mut hi) = (forbidden[0], forbidden[1]);
    let (mut below_end, mut above_end) = (reach[0], reach[1]);
    if !surroundings.is_empty() {
        // The intervals of the surroundings that matter on this axis, computed once (on the stack
        // for the common small case).
        let mut buffer = [[0.0f64; 2]; STACK_INTERVALS];
        let mut heap = Vec::new();
        let mut n = 0;
        for q in surroundings {
            if let Some(iv) = forbidden_interval(probe, axis, q) {
                if n < STACK_INTERVALS {
                    buffer[n] = iv;
                } else {
                    if heap.is_empty() {
                        heap.extend_from_slice(&buffer);
                    }
                    heap.push(iv);
                }
                n += 1;
            }
        }
        let intervals: &[[f64; 2]] = if n <= STACK_INTERVALS {
            &buffer[..n]
        } else {
            &heap
        };
        // Walk outward: a point inside another open interval moves to that interval's end.
        loop {
            let mut moved = false;
            for &[l, h] in intervals {
                if l < lo && lo < h {
                    lo = l;
                    moved = true;
                }
                if l < hi && hi < h {
                    hi = h;
                    moved = true;
                }
            }
            if !moved {
                break;
            }
        }
        // The free sub-ranges reach from the evading points to the next interval or the range end.
        for &[l, h] in intervals {
            if h <= lo && h > below_end {
                below_end = h;
            }
            if l >= hi && l < above_end {
                above_end = l;
            }
        }
    }
    AxisEvasion {
        axis,
        current,
        reach,
        forbidden,
        below: Side {
            point: lo,
            reachable: lo >= reach[0] && lo <= reach[1],
            free: [below_end, lo],
        },
        above: Side {
            point: hi,
            reachable: hi <= reach[1] && hi >= reach[0],
            free: [hi, above_end],
        },
    }
}

/// Evading points for one collision moment on every axis of [`Probe::axes`].
#[inline]
pub fn evading_points(probe: &Probe, obstacle: &Aabb, surroundings: &[Aabb]) -> EvadingPoints {
    let mut axes = [None; 3];
    for axis in Axis::ALL {
        if probe.axes.contains(axis) {
            axes[axis.index()] = Some(evade_axis(probe, axis, obstacle, surroundings));
        }
    }
    EvadingPoints { axes }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn probe() -> Probe {
        Probe {
            volume: Aabb::from_corners([90.0, 90.0, 0.0], [110.0, 110.0, 10.0]),
            origin: [100.0, 100.0, 0.0],
            reach: [[0.0, 1000.0], [0.0, 1000.0], [0.0, 0.0]],
            axes: AxisSet::EMPTY.with(Axis::X).with(Axis::Y),
            margin: 0.0,
        }
    }

    #[test]
    fn interval_and_sides_by_hand() {
        // Obstacle x 95..150: body (half width 10) overlaps for x in (85, 160).
        let o = Aabb::from_corners([95.0, 0.0, 0.0], [150.0, 200.0, 10.0]);
        let e = evade_axis(&probe(), Axis::X, &o, &[]);
        assert_eq!(e.forbidden, [85.0, 160.0]);
        assert_eq!(e.below.point, 85.0);
        assert_eq!(e.above.point, 160.0);
        assert_eq!(e.below.free, [0.0, 85.0]);
        assert_eq!(e.above.free, [160.0, 1000.0]);
        assert!(e.below.reachable && e.above.reachable);
        let (o1, o2) = e.normalised();
        assert!((o1 - 0.085).abs() < 1e-15 && (o2 - 0.16).abs() < 1e-15);
    }

    #[test]
    fn chained_surroundings_push_the_point_and_end_the_free_range() {
        let o = Aabb::from_corners([95.0, 0.0, 0.0], [150.0, 200.0, 10.0]);
        // Touching neighbour 150..170 chains: (140, 180) contains 160 → above point 180.
        // A far one 300..310 ends the free range at 290; one off in y never matters.
        let s = [
            Aabb::from_corners([150.0, 0.0, 0.0], [170.0, 200.0, 10.0]),
            Aabb::from_corners([300.0, 0.0, 0.0], [310.0, 200.0, 10.0]),
            Aabb::from_corners([170.0, 500.0, 0.0], [400.0, 600.0, 10.0]),
        ];
        let e = evade_axis(&probe(), Axis::X, &o, &s);
        assert_eq!(e.above.point, 180.0);
        assert_eq!(e.above.free, [180.0, 290.0]);
        assert_eq!(e.below.point, 85.0);
        // With a 5 mm margin every interval grows by 5 on each side.
        let p = Probe {
            margin: 5.0,
            ..probe()
        };
        let e = evade_axis(&p, Axis::X, &o, &s);
        assert_eq!(e.forbidden, [80.0, 165.0]);
        assert_eq!(e.above.point, 185.0);
    }

    fn free(p: &Probe, axis: Axis, x: f64, boxes: &[Aabb]) -> bool {
        // Shrunk by 1e-9: an evading point on a border computed as `q.max − r_min` may touch the box
        // by a rounding error.
        let a = axis.index();
        let mut v = p.volume.inflated(-1e-9);
        v.min[a] += x - p.origin[a];
        v.max[a] += x - p.origin[a];
        boxes.iter().all(|q| !v.overlaps(q))
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 128, failure_persistence: None, ..Default::default() })]

        /// The clearing values against the geometry: with the origin moved to either value the
        /// volume keeps exactly `margin` from `q` along the axis (its gap, measured on the shifted
        /// box, equals the margin), and with the origin anywhere strictly between them (sampled)
        /// the gap is smaller than the margin.
        #[test]
        fn clearing_values_keep_the_margin(
            vmin in -200.0f64..200.0, vsize in 1.0f64..80.0, dorigin in -40.0f64..40.0,
            qmin in -200.0f64..200.0, qsize in 1.0f64..80.0, margin in 0.0f64..10.0,
        ) {
            let mk = |lo: f64, size: f64| Aabb::from_corners([lo, 0.0, 0.0], [lo + size, 1.0, 1.0]);
            let (v, q) = (mk(vmin, vsize), mk(qmin, qsize));
            let origin = vmin + dorigin;
            let [below, above] = clearing_interval(&v, origin, &q, Axis::X, margin);
            // The gap between the two boxes along x when the origin stands at x.
            let gap = |x: f64| {
                let (lo, hi) = (v.min[0] + (x - origin), v.max[0] + (x - origin));
                (q.min[0] - hi).max(lo - q.max[0])
            };
            proptest::prop_assert!((gap(below) - margin).abs() < 1e-9, "{} vs {margin}", gap(below));
            proptest::prop_assert!((gap(above) - margin).abs() < 1e-9, "{} vs {margin}", gap(above));
            for k in 1..200 {
                let x = below + (above - below) * f64::from(k) / 200.0;
                proptest::prop_assert!(gap(x) < margin + 1e-9);
            }
        }

        /// Against dense sampling with `Aabb::overlaps` directly: the evading points are free, and
        /// every sample between the obstacle's border and the point collides with something.
        #[test]
        fn evading_points_match_dense_sampling(
            boxes in proptest::collection::vec((0.0f64..400.0, 1.0f64..60.0, 60.0f64..140.0, 1.0f64..80.0), 1..24),
        ) {
            let p = probe();
            let mk = |(x, w, y, h): (f64, f64, f64, f64)| Aabb::from_corners([x, y, 0.0], [x + w, y + h, 10.0]);
            let obstacle = Aabb::from_corners([95.0, 95.0, 0.0], [105.0, 105.0, 10.0]);
            let others: Vec<Aabb> = boxes.into_iter().map(mk).collect();
            let e = evade_axis(&p, Axis::X, &obstacle, &others);
            let mut all = others.clone();
            all.push(obstacle);
            for (side, border) in [(e.below, e.forbidden[0]), (e.above, e.forbidden[1])] {
                proptest::prop_assert!(free(&p, Axis::X, side.point, &all), "{:?}", side);
                let n = 2000;
                for k in 1..n {
                    let x = border + (side.point - border) * k as f64 / n as f64;
                    if (x - side.point).abs() > 1e-6 && (x - border).abs() > 1e-6 {
                        proptest::prop_assert!(!free(&p, Axis::X, x, &all), "free at {} before {}", x, side.point);
                    }
                }
                // The free sub-range is really free (sampled), up to the range end or next box.
                if side.reachable {
                    for k in 0..=200 {
                        let x = side.free[0] + (side.free[1] - side.free[0]) * k as f64 / 200.0;
                        if x > side.free[0] + 1e-9 && x < side.free[1] - 1e-9 {
                            proptest::prop_assert!(free(&p, Axis::X, x, &all), "free range {:?} collides at {}", side.free, x);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn out_of_reach_sides_are_flagged() {
        let o = Aabb::from_corners([0.0, 0.0, 0.0], [150.0, 200.0, 10.0]);
        let e = evade_axis(&probe(), Axis::X, &o, &[]);
        assert!(!e.below.reachable, "below point {} < 0", e.below.point);
        assert!(e.above.reachable);
    }
}
