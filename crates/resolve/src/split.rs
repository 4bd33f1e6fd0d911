//! Division of cost (thesis §2.4.4) and sub-devices (§2.4.3, Fig. A.10): when several bodies can
//! move along the evading axis — a main arm and a sub-arm that magnifies its x movement, or the
//! requester and the blocker correcting together — the required offset is split between them.
//!
//! All bodies start together and move rest to rest with their own time-optimal trapezoid, so the
//! evasion takes as long as the slowest share. [`Division::TimeOptimal`] (the default) finds the split
//! that minimises that time exactly: the farthest distance an axis covers in time `T` is
//! `a T²/4` while `T ≤ 2v/a` and `v T − v²/a` afterwards, capped by its remaining range, so the total
//! reach is piecewise quadratic in `T`; the minimal `T` with total reach = distance is a quadratic root
//! on one piece. While no share reaches its top speed this is the thesis' rule "distributed to the
//! devices according to their corresponding axis acceleration factors" (equal factors: half each,
//! Fig. A.10). [`Division::Acceleration`] applies that rule literally (shares ∝ `a_max`, a share that
//! hits its range end passes the rest on).
//!
//! Durations come from [`gantry_geometry::profile::minimum_duration`], the generator the planner uses.

use gantry_geometry::profile::{minimum_duration, Kinematics};

/// How an offset is split between bodies that can all move along the axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Division {
    /// The split that finishes soonest (closed form); equals [`Division::Acceleration`] while no share
    /// reaches its speed limit.
    #[default]
    TimeOptimal,
    /// Shares proportional to the acceleration limits (thesis §2.4.4 as written).
    Acceleration,
}

/// One body that can take a share: its kinematics on the axis and how far it can go in the needed
/// direction before its range ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capability {
    /// Speed and acceleration limits on the axis.
    pub kinematics: Kinematics,
    /// Distance left to its range end in the direction of the move, ≥ 0.
    pub capacity: f64,
}

/// A split: the distance per body (same order as the capabilities) and the time it takes.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// Distance each body moves (≥ 0, ≤ its capacity).
    pub shares: Vec<f64>,
    /// Time until the last share arrives (s), from [`minimum_duration`].
    pub duration: f64,
}

/// Farthest rest-to-rest distance in time `t` under `k`, capped at `cap`.
fn reach(t: f64, c: &Capability) -> f64 {
    let k = c.kinematics;
    let free = if t <= 2.0 * k.v_max / k.a_max {
        0.25 * k.a_max * t * t
    } else {
        k.v_max * t - k.v_max * k.v_max / k.a_max
    };
    free.min(c.capacity)
}

fn usable(c: &Capability) -> bool {
    let k = c.kinematics;
    c.capacity > 0.0
        && c.capacity.is_finite()
        && k.v_max.is_finite()
        && k.v_max > 0.0
        && k.a_max.is_finite()
        && k.a_max > 0.0
}

/// Splits `distance` (≥ 0) between the bodies. `None` when their capacities together fall short of
/// the distance (a range end) or an input is not finite.
pub fn divide(distance: f64, bodies: &[Capability], division: Division) -> Option<Split> {
    if !distance.is_finite() || distance < 0.0 {
        return None;
    }
    let total: f64 = bodies
        .iter()
        .filter(|c| usable(c))
        .map(|c| c.capacity)
        .sum();
    if distance == 0.0 {
        return Some(Split {
            shares: vec![0.0; bodies.len()],
            duration: 0.0,
        });
    }
    // Rounding slack: a distance equal to the capacity up to 1e-12 relative is within reach.
    if total < distance * (1.0 - 1e-12) {
        return None;
    }
    let distance = distance.min(total);
    let mut shares = match division {
        Division::TimeOptimal => time_optimal(distance, bodies),
        Division::Acceleration => by_acceleration(distance, bodies),
    };
    // Make the shares add up to the distance exactly (they do up to rounding).
    let sum: f64 = shares.iter().sum();
    if sum > 0.0 {
        for (s, c) in shares.iter_mut().zip(bodies) {
            *s = (*s * distance / sum).min(c.capacity.max(0.0));
        }
    }
    let duration = shares
        .iter()
        .zip(bodies)
        .filter(|(s, _)| **s > 0.0)
        .map(|(s, c)| minimum_duration(*s, c.kinematics))
        .fold(0.0, f64::max);
    Some(Split { shares, duration })
}

fn time_optimal(distance: f64, bodies: &[Capability]) -> Vec<f64> {
    // Breakpoints of the total reach: where an axis reaches v_max and where it hits its range end.
    let mut cuts: Vec<f64> = Vec::with_capacity(2 * bodies.len() + 1);
    cuts.push(0.0);
    for c in bodies.iter().filter(|c| usable(c)) {
        let k = c.kinematics;
        cuts.push(2.0 * k.v_max / k.a_max);
        cuts.push(minimum_duration(c.capacity, k));
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let total_at = |t: f64| -> f64 {
        bodies
            .iter()
            .filter(|c| usable(c))
            .map(|c| reach(t, c))
            .sum()
    };
    // First breakpoint whose total reach covers the distance (the last one covers the capacity sum).
    let k = cuts
        .iter()
        .position(|&t| total_at(t) >= distance)
        .unwrap_or(cuts.len() - 1);
    let (t0, t1) = (cuts[k.saturating_sub(1)], cuts[k]);
    let mid = 0.5 * (t0 + t1);
    // On (t0, t1) each body is in one regime: A T² + B T + C = total reach.
    let (mut qa, mut qb, mut qc) = (0.0, 0.0, 0.0);
    for c in bodies.iter().filter(|c| usable(c)) {
        let kin = c.kinematics;
        if mid >= minimum_duration(c.capacity, kin) {
            qc += c.capacity;
        } else if mid >= 2.0 * kin.v_max / kin.a_max {
            qb += kin.v_max;
            qc -= kin.v_max * kin.v_max / kin.a_max;
        } else {
            qa += 0.25 * kin.a_max;
        }
    }
    let rhs = (distance - qc).max(0.0);
    let t = if qa > 0.0 {
        // Cancellation-free root of qa T² + qb T − rhs = 0.
        2.0 * rhs / (qb + (qb * qb + 4.0 * qa * rhs).sqrt())
    } else if qb > 0.0 {
        rhs / qb
    } else {
        t1
    };
    let t = t.clamp(t0, t1);
    bodies
        .iter()
        .map(|c| if usable(c) { reach(t, c) } else { 0.0 })
        .collect()
}

fn by_acceleration(distance: f64, bodies: &[Capability]) -> Vec<f64> {
    let mut shares = vec![0.0; bodies.len()];
    let mut open: Vec<usize> = (0..bodies.len()).filter(|&i| usable(&bodies[i])).collect();
    let mut left = distance;
    // Water filling: a share that exceeds its capacity is capped and the rest is shared again.
    while left > 0.0 && !open.is_empty() {
        let sum_a: f64 = open.iter().map(|&i| bodies[i].kinematics.a_max).sum();
        let capped: Vec<usize> = open
            .iter()
            .copied()
            .filter(|&i| left * bodies[i].kinematics.a_max / sum_a >= bodies[i].capacity)
            .collect();
        if capped.is_empty() {
            for &i in &open {
                shares[i] = left * bodies[i].kinematics.a_max / sum_a;
            }
            break;
        }
        for &i in &capped {
            shares[i] = bodies[i].capacity;
            left -= bodies[i].capacity;
        }
        open.retain(|i| !capped.contains(i));
    }
    shares
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cap(v: f64, a: f64, capacity: f64) -> Capability {
        Capability {
            kinematics: Kinematics { v_max: v, a_max: a },
            capacity,
        }
    }

    #[test]
    fn fig_a10_equal_factors_move_half_each() {
        // Two x axes v = 1000, a = 1600, 100 mm to evade: 50 each, 2·√(50/1600) = 0.353553… s
        // instead of 2·√(100/1600) = 0.5 s for one alone.
        for division in [Division::TimeOptimal, Division::Acceleration] {
            let s = divide(100.0, &[cap(1000.0, 1600.0, 500.0); 2], division).unwrap();
            assert!((s.shares[0] - 50.0).abs() < 1e-9 && (s.shares[1] - 50.0).abs() < 1e-9);
            assert!((s.duration - 2.0 * (50.0f64 / 1600.0).sqrt()).abs() < 1e-12);
        }
        let alone = divide(100.0, &[cap(1000.0, 1600.0, 500.0)], Division::TimeOptimal).unwrap();
        assert!((alone.duration - 0.5).abs() < 1e-12);
    }

    #[test]
    fn acceleration_factors_two_to_one() {
        // a = 2000 and 1000, 90 mm, no cruise: 60 and 30, both 2·√(60/2000) = 2·√(30/1000) s.
        for division in [Division::TimeOptimal, Division::Acceleration] {
            let s = divide(
                90.0,
                &[cap(1000.0, 2000.0, 500.0), cap(1000.0, 1000.0, 500.0)],
                division,
            )
            .unwrap();
            assert!((s.shares[0] - 60.0).abs() < 1e-9, "{:?}", s.shares);
            assert!((s.shares[1] - 30.0).abs() < 1e-9);
            assert!((s.duration - 2.0 * 0.03f64.sqrt()).abs() < 1e-12);
        }
    }

    #[test]
    fn range_end_passes_the_rest_on_or_fails() {
        // The first can only go 10: the second takes 90.
        let s = divide(
            100.0,
            &[cap(1000.0, 1600.0, 10.0), cap(1000.0, 1600.0, 500.0)],
            Division::Acceleration,
        )
        .unwrap();
        assert_eq!(s.shares, vec![10.0, 90.0]);
        let s = divide(
            100.0,
            &[cap(1000.0, 1600.0, 10.0), cap(1000.0, 1600.0, 500.0)],
            Division::TimeOptimal,
        )
        .unwrap();
        assert!((s.shares[0] - 10.0).abs() < 1e-9 && (s.shares[1] - 90.0).abs() < 1e-9);
        assert!(divide(
            100.0,
            &[cap(1000.0, 1600.0, 10.0), cap(1.0, 1.0, 80.0)],
            Division::TimeOptimal
        )
        .is_none());
        assert!(divide(f64::NAN, &[cap(1.0, 1.0, 1.0)], Division::TimeOptimal).is_none());
    }

    /// Independent reference: bisection on the time (every body goes as far as it can in T).
    fn brute(distance: f64, bodies: &[Capability]) -> f64 {
        let (mut lo, mut hi) = (0.0, 1.0);
        while bodies.iter().map(|c| reach(hi, c)).sum::<f64>() < distance {
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if bodies.iter().map(|c| reach(mid, c)).sum::<f64>() < distance {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hi
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 128, failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn time_optimal_matches_bisection(d in 0.1f64..800.0,
            bodies in prop::collection::vec((10.0f64..2000.0, 10.0f64..5000.0, 1.0f64..600.0), 1..4)) {
            let bodies: Vec<Capability> = bodies.into_iter().map(|(v, a, c)| cap(v, a, c)).collect();
            let total: f64 = bodies.iter().map(|c| c.capacity).sum();
            prop_assume!(total > d * 1.001);
            let s = divide(d, &bodies, Division::TimeOptimal).unwrap();
            let t = brute(d, &bodies);
            prop_assert!((s.duration - t).abs() <= 1e-7 * (1.0 + t), "{} vs {}", s.duration, t);
            prop_assert!((s.shares.iter().sum::<f64>() - d).abs() <= 1e-9 * (1.0 + d));
            for (x, c) in s.shares.iter().zip(&bodies) {
                prop_assert!(*x >= 0.0 && *x <= c.capacity + 1e-9);
            }
            // Never slower than the thesis' proportional rule.
            let p = divide(d, &bodies, Division::Acceleration).unwrap();
            prop_assert!(s.duration <= p.duration * (1.0 + 1e-9));
        }
    }
}
