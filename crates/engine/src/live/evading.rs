//! Active evading in the live engine (thesis §2.4.4): a new request may go ahead of statements
//! other requests queued whose motion has not begun, when that gets everything involved done
//! sooner than waiting would.
//!
//! The engine plans every request in submission order: a new request's motion is fitted around
//! everything committed before it, so it waits where a blocker's queued motion is in its way,
//! even when that motion is still seconds ahead and could as well come after it. The thesis'
//! *Collaborate* lets both sides correct instead; here the blocker's correction is its queued
//! statements planned again after the new request (they evade, wait for it or push it aside like
//! any motion planned around committed motion), and the decision is by cost:
//!
//! 1. The request is planned as always (A: it waits).
//! 2. If it waits or starts late, the statements it could go ahead of are picked: beginning after
//!    the request could begin and before it would end, queued (not begun, so the controllers have
//!    not started them and a cut-off stops nothing that moves),
//!    plain moves (no grip, release or tip: what they do to objects keeps its order), of no
//!    higher priority than the request (§2.4.5), on devices unrelated to the request's, starting
//!    before the request would end.
//! 3. A trial on a copy of the live state (B), never touching the dispatcher: those statements
//!    are cut off where they would begin (the reaction cascade in [`Cuts::Trial`] mode, which
//!    also loses whatever depended on them), the request is planned, then everything that lost
//!    its motion is planned again in submission order, exactly as the live path would.
//! 4. B is taken only if every statement it replanned is planned again (none held), none of
//!    them carries an object, and the latest end of the request and of those statements comes
//!    sooner than in A by at least [`super::ActiveEvading::min_gain`]. Then the live state does
//!    the same for real: the cut-offs go to the dispatcher (`Dispatcher::truncate` of a move
//!    that has not begun), the request is planned, the rest replanned and handed over.

use std::sync::Arc;

use gantry_geometry::BodyId;

use super::react::{Cuts, Planned};
use super::{handle, LiveState, Phase, Shared, Statement, SAME_TIME};
use crate::{Action, EngineError};

/// A request planned in [`Shared::plan_request`]: the timeline with its motion, each statement
/// (in the written order, with its position there) planned or held with the reason, and the
/// group's start.
pub(super) type PlannedRequest = (
    crate::timeline::Timeline,
    Vec<(usize, Statement, Result<Planned, super::MoveReason>)>,
    f64,
);

/// The decision to go ahead (indices into the live state's statements).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct GoAhead {
    /// The statements cut off where they would begin.
    pub(super) yielded: Vec<usize>,
    /// Every statement that loses its motion with them and is planned again after the request.
    pub(super) replanned: Vec<usize>,
    /// The earliest motion going ahead hands over (to tell whether the trial made it late).
    pub(super) first_start: f64,
}

/// The latest planned end of statements `ks` of `state`.
fn latest_end(state: &LiveState, ks: impl IntoIterator<Item = usize>) -> f64 {
    ks.into_iter()
        .map(|k| state.stmts[k].window[1])
        .fold(f64::NEG_INFINITY, f64::max)
}

/// [`super::ActiveEvading`] as the engine uses it: `min_gain` in seconds of clock time, `None`
/// when active evading is off.
#[derive(Clone, Copy, Debug)]
pub(super) struct Settings {
    pub(super) min_gain: Option<f64>,
    pub(super) max_replanned: usize,
}

impl Settings {
    pub(super) fn of(config: Option<&super::ActiveEvading>) -> Settings {
        Settings {
            min_gain: config.map(|a| a.min_gain.as_secs_f64()),
            max_replanned: config.map_or(0, |a| a.max_replanned),
        }
    }
}

impl Shared {
    /// Whether the request `text`, planned into `planned` (A, from `now`; `None` when it cannot
    /// be planned after what is queued), should go ahead of queued statements instead (see the
    /// module documentation); `None` keeps A.
    pub(super) fn go_ahead(
        &self,
        st: &LiveState,
        text: &str,
        now: f64,
        attempt: u32,
        planned: Option<&PlannedRequest>,
    ) -> Result<Option<GoAhead>, EngineError> {
        let Some(gain) = self.evading.min_gain else {
            return Ok(None);
        };
        let scene = &self.engine.scene;
        let mut new_bodies: Vec<BodyId> = Vec::new();
        let mut priority = i32::MAX;
        // A's latest end of the request: never, when it cannot be planned.
        let mut end_a = f64::INFINITY;
        let mut delayed = true;
        // When its devices are free: it cannot begin sooner whatever goes ahead of what.
        let mut free_from = now;
        match planned {
            Some((_, statements, t0)) => {
                free_from = *t0;
                end_a = f64::NEG_INFINITY;
                delayed = false;
                for (_, statement, result) in statements {
                    let Ok(done) = result else {
                        return Ok(None); // a held statement: its wait is not one of motion
                    };
                    priority = priority.min(statement.priority);
                    // Its addressed device: what it pushes aside is planned anew in the trial.
                    new_bodies.extend(statement.addressed());
                    let [start, end] = done.window();
                    end_a = end_a.max(end);
                    // Later than its devices are free (`t0`, after their own queue) or waiting.
                    delayed |= start > t0 + gain || done.waits() > 0;
                }
            }
            None => {
                let (statements, _) = self.engine.resolve_at(&st.tl, text, now)?;
                for statement in &statements {
                    priority = priority.min(statement.priority);
                    new_bodies.extend(statement.addressed());
                }
            }
        }
        if !delayed || new_bodies.is_empty() {
            return Ok(None);
        }
        let unrelated = |d: BodyId| new_bodies.iter().all(|&b| b != d && !scene.related(b, d));
        // Not begun: the dispatcher may still cut it off where it begins (half the lead is the
        // margin for handing the cut over, as in the reaction).
        let queued_after = self.now() + 0.5 * self.lead + SAME_TIME;
        let may_yield = |k: usize| {
            let s = &st.stmts[k];
            s.phase == Phase::Planned
                && s.window[0] > queued_after
                && s.statement.priority <= priority
                && matches!(s.statement.action, Action::Move { .. })
                && s.device.is_some_and(unrelated)
                && s.spans.iter().all(|sp| unrelated(sp.body))
        };
        // Those that begin after the request could and before it would end: the ones it waits
        // behind. One that begins with it or before (on a real clock, motion handed over a lead
        // ahead has not begun either) is left as it is.
        let yielded: Vec<usize> = (0..st.stmts.len())
            .filter(|&k| {
                let w = st.stmts[k].window;
                may_yield(k) && w[0] > free_from + gain && w[0] < end_a
            })
            .collect();
        if yielded.is_empty() || yielded.len() > self.evading.max_replanned {
            return Ok(None);
        }
        // B, on a copy whose handles reach no caller.
        let mut trial = st.clone();
        for s in &mut trial.stmts {
            s.cell = Arc::new(handle::Cell::default());
        }
        for &k in &yielded {
            trial.stmts[k].phase = Phase::Lost;
        }
        let reason = format!("trial: `{text}` ahead of queued statements");
        if self
            .react_in(&mut trial, Vec::new(), &reason, Cuts::Trial)?
            .is_none()
        {
            return Ok(None);
        }
        let replanned: Vec<usize> = (0..st.stmts.len())
            .filter(|&k| st.stmts[k].phase == Phase::Planned && trial.stmts[k].phase == Phase::Lost)
            .collect();
        if replanned.len() > self.evading.max_replanned
            || !replanned
                .iter()
                .all(|&k| may_yield(k) && !self.carries(st, k))
        {
            return Ok(None);
        }
        let first_new = trial.stmts.len();
        // Refused ahead too, or held: A stands (its own answer, a wait or the refusal, is the one).
        let Ok(request) = self.plan_request(&trial, text, now) else {
            return Ok(None);
        };
        if request.1.iter().any(|(_, _, r)| r.is_err()) {
            return Ok(None);
        }
        self.commit_request(&mut trial, request, now);
        self.replay(&mut trial, attempt);
        // Every one planned again, none of them moving the request's devices from their targets.
        if !replanned.iter().all(|&k| {
            trial.stmts[k].phase == Phase::Planned
                && trial.stmts[k].spans.iter().all(|sp| unrelated(sp.body))
        }) {
            return Ok(None);
        }
        let waiting_end = end_a.max(latest_end(st, replanned.iter().copied()));
        let ahead_end = latest_end(
            &trial,
            (first_new..trial.stmts.len()).chain(replanned.iter().copied()),
        );
        Ok((ahead_end + gain < waiting_end).then(|| GoAhead {
            yielded,
            first_start: super::react::earliest_new_start(st, &trial.tl),
            replanned,
        }))
    }

    /// Whether statement `k`'s bodies carry an object while it moves them.
    fn carries(&self, st: &LiveState, k: usize) -> bool {
        let scene = &self.engine.scene;
        let s = &st.stmts[k];
        st.tl.carries.iter().any(|c| {
            s.spans.iter().any(|sp| {
                scene.chain(c.gripper).any(|x| x == sp.body)
                    && c.from < sp.to
                    && c.until.is_none_or(|u| u > sp.from)
            })
        })
    }
}
