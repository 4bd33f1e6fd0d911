//! Which owner drives each targeted axis of the addressed body (§2.4.3 merged functions): the
//! nearest owner in its chain whose own range reaches the target alone, and when the statement can
//! start — once every driver, and everything riding on it, is free.

use super::*;

/// Until when `owner` is taken: its own committed motion and that of every body riding on it (a
/// statement for a channel holds its arm until the channel's target is reached).
pub(super) fn busy_until(scene: &Scene, tl: &Timeline, owner: BodyId) -> f64 {
    scene
        .body_ids()
        .filter(|b| scene.chain(*b).any(|c| c == owner))
        .map(|b| tl.end_time(b))
        .fold(0.0, f64::max)
}

/// The nearest owner of `axis` in `body`'s chain whose own range can take the change `need` alone.
pub(super) fn choose_owner(
    scene: &Scene,
    body: BodyId,
    axis: Axis,
    state: &State,
    need: f64,
) -> Option<BodyId> {
    let a = axis.index();
    scene.owners(body, axis).into_iter().find(|o| {
        let own = state.axis_values[o.index()][a];
        let r = scene.body(*o).axes[a].map_or([own, own], |l| l.range);
        let t = own + need;
        t >= r[0] - 1e-9 && t <= r[1] + 1e-9
    })
}

/// When a statement for `body` with `targets` can start (no earlier than `t0`): once every owner
/// a target needs is free; and the deck then.
pub(super) fn start_when_free(
    scene: &Scene,
    tl: &Timeline,
    body: BodyId,
    targets: [Option<f64>; 3],
    t0: f64,
) -> (f64, State) {
    let mut t_start = t0;
    let mut state = tl.state_at(t_start);
    // Twice: the owners chosen at the later start may differ (another owner's range reaches).
    for _ in 0..2 {
        let start = scene.absolute_origin(body, &state);
        let mut latest = t_start;
        for axis in Axis::ALL {
            if let Some(target) = targets[axis.index()] {
                if let Some(o) =
                    choose_owner(scene, body, axis, &state, target - start[axis.index()])
                {
                    latest = latest.max(busy_until(scene, tl, o));
                }
            }
        }
        if latest <= t_start {
            break;
        }
        t_start = latest;
        state = tl.state_at(t_start);
    }
    (t_start, state)
}

/// The driver of every axis: for a targeted axis the owner that reaches the goal alone; for an
/// axis without a target its nearest owner if that is idle at `t_start` (usable for evading),
/// else none (it follows the owner's committed motion).
pub(super) fn choose_drivers(
    scene: &Scene,
    tl: &Timeline,
    body: BodyId,
    targets: [Option<f64>; 3],
    state: &State,
    goal: [f64; 3],
    t_start: f64,
) -> Result<[Option<Driver>; 3], Rejection> {
    let start = scene.absolute_origin(body, state);
    let mut drivers = [None; 3];
    for axis in Axis::ALL {
        let a = axis.index();
        let need = goal[a] - start[a];
        let chosen = choose_owner(scene, body, axis, state, need)
            .filter(|o| targets[a].is_some() || busy_until(scene, tl, *o) <= t_start);
        match chosen {
            Some(o) => {
                let Some(l) = scene.body(o).axes[a] else {
                    continue;
                };
                drivers[a] = Some(Driver {
                    body: o,
                    offset: start[a] - state.axis_values[o.index()][a],
                    kinematics: Kinematics::from(l),
                });
            }
            None if targets[a].is_some() && need.abs() > 1e-9 => {
                return Err(Rejection::SeveralDrivers {
                    axis,
                    goal: goal[a],
                })
            }
            None => {}
        }
    }
    Ok(drivers)
}

/// Per body (by index), the absolute axes on which it rides one of `drivers`: one walk up its
/// chain, compared with the (at most three) drivers.
pub(super) fn rides(scene: &Scene, drivers: &[Option<Driver>; 3]) -> Vec<[bool; 3]> {
    scene
        .body_ids()
        .map(|b| {
            let mut rides = [false; 3];
            for c in scene.chain(b) {
                for a in 0..3 {
                    rides[a] |= drivers[a].is_some_and(|d: Driver| d.body == c);
                }
            }
            rides
        })
        .collect()
}
