//! Smoothing a route's corners (spline) and keeping the result only if it is faster than stopping
//! at the corners and collides with nothing: a collision makes that piece's corners sharp and the
//! route is tried again.

use super::screens::KnotScreen;
use super::search::PlainRoute;
use super::*;

/// Adds the corners of route piece `piece` to the sharp ones; false when that adds none (the
/// smoothing loop then gives up).
pub(super) fn sharpen(
    route: &gantry_spline::SmoothedRoute,
    piece: Option<usize>,
    sharp: &mut Vec<usize>,
) -> bool {
    let new: Vec<usize> = piece
        .and_then(|p| route.pieces.get(p))
        .map(|p| p.corners.clone())
        .unwrap_or_default()
        .into_iter()
        .filter(|c| !sharp.contains(c))
        .collect();
    sharp.extend(&new);
    !new.is_empty()
}

/// The time-scaled smoothed route as an absolute motion of the addressed body starting at `t0`.
pub(super) fn smoothed_motion(
    driven: &gantry_spline::SplineMotion,
    t0: f64,
    planner: &MovePlanner<'_>,
) -> Option<BodyMotion> {
    use gantry_geometry::motion::{AxisMotion, Segment};
    let mut axes: [AxisMotion; 3] = std::array::from_fn(|i| AxisMotion::constant(planner.start[i]));
    for a in 0..3 {
        let segs: Vec<Segment> = driven
            .segments
            .iter()
            .map(|s| Segment::new(s.t0 + t0, s.t1 + t0, s.coefficients[a]))
            .collect();
        if planner.drivers[a].is_some() && !segs.is_empty() {
            axes[a] = AxisMotion::new(segs).ok()?;
        }
    }
    Some(BodyMotion::from_axes(axes))
}

/// The smoothed route, if one is faster than `plain` and collides with nothing: the drivers'
/// motions and when they end. Only routes with corners and without waits are smoothed (a wait is a
/// stop by definition).
pub(crate) fn smooth(
    planner: &MovePlanner<'_>,
    tl: &Timeline,
    t0: f64,
    route: &Route<Pos>,
    plain: &PlainRoute,
) -> Result<Option<(Vec<OwnMotion>, f64)>, InternalError> {
    let stops = &route.stops;
    let Some(smoother) = &planner.strategies.smoother else {
        return Ok(None);
    };
    if plain.waits > 0 || stops.len() < 3 {
        return Ok(None);
    }
    let points: Vec<Waypoint3> = stops
        .iter()
        .map(|s| Waypoint3::from(planner.exact(&s.waypoint.position)))
        .collect();
    let axes = planner.drivers.map(|d| {
        d.map_or(
            Kinematics {
                v_max: 1e9,
                a_max: 1e9,
            },
            |d| Kinematics {
                v_max: d.kinematics.v_max,
                a_max: d.kinematics.a_max,
            },
        )
    });
    let mut sharp: Vec<usize> = Vec::new();
    let state0 = tl.state_at(t0);
    let attempt = Attempt {
        planner,
        tl,
        t0,
        knot_screen: KnotScreen::new(planner, tl, &state0, t0),
        state0: &state0,
        axes,
        plain_end: plain.end,
    };
    for _ in 0..=stops.len() - 2 {
        let wrapped = SharpAt {
            inner: &**smoother,
            corners: sharp.clone(),
        };
        let Ok(curve) = wrapped.smooth(&points) else {
            return Ok(None);
        };
        match attempt.try_curve(&curve)? {
            Tried::Smoothed(motions, end) => return Ok(Some((motions, end))),
            Tried::Sharpen(piece) => {
                if !sharpen(&curve, piece, &mut sharp) {
                    return Ok(None);
                }
            }
            Tried::GiveUp => return Ok(None),
        }
    }
    Ok(None)
}

/// What one smoothing attempt needs.
pub(super) struct Attempt<'p, 'a> {
    planner: &'p MovePlanner<'a>,
    tl: &'p Timeline,
    t0: f64,
    knot_screen: KnotScreen,
    state0: &'p State,
    axes: [Kinematics; 3],
    plain_end: f64,
}

/// How one smoothing attempt went.
pub(super) enum Tried {
    /// Faster and collision free: the drivers' motions and their end.
    Smoothed(Vec<OwnMotion>, f64),
    /// This route piece collides: make its corners sharp and try again.
    Sharpen(Option<usize>),
    /// Keep the plain route.
    GiveUp,
}

impl Attempt<'_, '_> {
    pub(super) fn try_curve(
        &self,
        curve: &gantry_spline::SmoothedRoute,
    ) -> Result<Tried, InternalError> {
        let (planner, tl, t0) = (self.planner, self.tl, self.t0);
        let effort = planner.config.time_scaling;
        // The time-scaled motion passes through every knot exactly, whatever its timing: a knot
        // where a moving body certainly overlaps a fixed object condemns this attempt before the
        // time scaling and the detection query are paid for.
        if let Some(piece) = self
            .knot_screen
            .first_certain_hit(planner, &time_knots(curve, effort.knots_per_piece))
        {
            return Ok(Tried::Sharpen(Some(piece)));
        }
        let scaling = TimeScalingConfig {
            knots_per_piece: effort.knots_per_piece,
            balance_rounds: effort.balance_rounds,
            max_iterations: effort.max_iterations,
            ..TimeScalingConfig::new(self.axes)
        };
        let Ok(driven) = apply_to_axes(curve, &scaling) else {
            return Ok(Tried::GiveUp);
        };
        if driven.duration() >= self.plain_end - t0 - 1e-9 {
            return Ok(Tried::GiveUp); // no faster than stopping at the corners
        }
        let Some(abs_s) = smoothed_motion(&driven, t0, planner) else {
            return Ok(Tried::GiveUp);
        };
        // Smoothing is blind to axis ranges and the deck too: the curve may overshoot a corner.
        // The exact extremes of every axis bound the curve; all eight corners of that box must fit.
        let ranges: [[f64; 2]; 3] = std::array::from_fn(|a| abs_s.axes[a].range());
        let lo: [f64; 3] = std::array::from_fn(|a| ranges[a][0]);
        let hi: [f64; 3] = std::array::from_fn(|a| ranges[a][1]);
        let fit = planner.fit_check(self.state0);
        let fits = (0..8).all(|k| {
            let c: [f64; 3] = std::array::from_fn(|a| if k >> a & 1 == 1 { hi[a] } else { lo[a] });
            fit.misfit(c).is_none()
        });
        if !fits {
            return Ok(Tried::GiveUp);
        }
        let cand = planner.own_motions(&abs_s, tl, true)?;
        let t_end = t0 + driven.duration();
        // Checked with the rest that follows, like the plain route's goal leg: the smoothed route
        // arrives earlier and then rests at the goal, where another body's committed motion may
        // come by before the plain route would have arrived (or after).
        match planner.first_collision(tl, &cand, Window::from(t0))? {
            None => Ok(Tried::Smoothed(cand, t_end)),
            Some(hit) => {
                // Make the corners of the colliding piece sharp and try again; a hit while resting
                // at the goal is the last piece's, which arrives there (sharper, it arrives later).
                let piece = driven
                    .segments
                    .iter()
                    .find(|s| s.t0 + t0 <= hit.contact && hit.contact <= s.t1 + t0)
                    .or_else(|| driven.segments.last().filter(|_| hit.contact > t_end))
                    .map(|s| s.piece);
                Ok(Tried::Sharpen(piece))
            }
        }
    }
}
