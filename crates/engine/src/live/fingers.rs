//! A gripper left inside an object's box by a stop (soak finding "a gripper inside a plate after a
//! stopped take", issue 16).
//!
//! The plan lets a gripper's chain overlap the object it grips from the start of the way down to
//! the end of the way up after letting go (the hold's `exempt` interval: boxes cannot model fingers
//! around a plate). A stop on the way down takes the grip back, and with it the hold; a stop on the
//! way up after letting go cuts the way up. Either way the braking leaves the chain where the plan
//! is no longer, possibly inside the box. The permission follows the gripper instead
//! ([`Fingers`]):
//!
//! * At the stop ([`Shared::open_fingers`], in the cascade): a grip taken back after its way down
//!   began leaves an exemption from the start of that way down; a kept release whose way up was
//!   cut ends its hold's exemption at the cut and leaves one from there; an earlier retreat cut
//!   short is opened again (a way up counts as cut only when the gripper's own motion is: a cut
//!   of an ancestor at rest, a later statement cut off where it would begin, stops nothing of it).
//!   Each is *open* (`exempt[1] = ∞`): it excuses nothing in the engine's own checks, so a motion
//!   of the chain sideways through the object is lost like any collision. It remembers when the
//!   chain came to rest (`settled`: the end of the braking of every body of the chain the stop
//!   cut while the chain still braked — a body cut later keeps motion that is no braking).
//! * Before the lost and held statements are planned again ([`Shared::fingers_out`]): for each
//!   open one whose gripper no paused statement holds still, the engine backs the gripper out
//!   straight up, z only, rest to rest, just until every body of its chain clears the box
//!   (clearances included), checked by detection with only that object exempt
//!   (`Engine::plan_fingers_out`); the exemption ends where that retreat ends. A chain that is
//!   clear where it came to rest ends its exemption there, paused or not (ending it moves
//!   nothing). A paused statement's device does not move: an exemption with the gripper inside
//!   stays open until the resume, which backs it out first and then plans the
//!   statement again from above the box (a take's own way down then has its own exemption). A
//!   retreat that cannot be planned now (something above) leaves it open and is tried again when
//!   the held statements are (every replay: a stop, a resume, an outside change).
//!
//! The report states each one (`objects[].fingers`), and the checker applies it itself, with the
//! gripper's x and y at rest throughout.

use gantry_geometry::BodyId;

use super::react::Blocking;
use super::{LiveState, Shared};
use crate::timeline::Fingers;

/// Instants closer than this are the same (s), as in the reaction.
const SAME_TIME: f64 = 1e-7;

impl Shared {
    /// When `g`'s chain lost its motion in this reaction (the earliest cut of any of its bodies).
    fn chain_cut(&self, cut: &[Option<f64>], g: BodyId) -> Option<f64> {
        let scene = self.scene();
        scene
            .body_ids()
            .filter(|&c| c == g || scene.related(c, g))
            .filter_map(|c| cut[c.index()])
            .reduce(f64::min)
    }

    /// When `g`'s chain has come to rest after the stop at `at`: the end of the braking of every
    /// body of it this reaction cut while the chain was still braking (a body cut later keeps its
    /// motion before its cut, which is no braking), at least `at`.
    fn settled(&self, st: &LiveState, cut: &[Option<f64>], g: BodyId, at: f64) -> f64 {
        let scene = self.scene();
        let mut cuts: Vec<(f64, BodyId)> = scene
            .body_ids()
            .filter(|&c| c == g || scene.related(c, g))
            .filter_map(|c| cut[c.index()].map(|t| (t, c)))
            .collect();
        cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut rest = at;
        for (t, c) in cuts {
            if t > rest + SAME_TIME {
                break;
            }
            rest = rest.max(crate::timeline::motion_end(st.tl.own(c)));
        }
        rest
    }

    /// Opens the exemptions a stop leaves behind (see the module documentation); `taken_back` are
    /// the holds [`Shared::take_back_carries`] has just removed.
    pub(super) fn open_fingers(
        &self,
        st: &mut LiveState,
        cut: &[Option<f64>],
        taken_back: Vec<crate::timeline::Carry>,
    ) {
        let mut opened = Vec::new();
        for c in taken_back {
            let Some(at) = cut[c.gripper.index()].or(self.chain_cut(cut, c.gripper)) else {
                continue;
            };
            if c.exempt[0] <= at + SAME_TIME {
                opened.push(Fingers {
                    object: c.object,
                    gripper: c.gripper,
                    exempt: [c.exempt[0], f64::INFINITY],
                    settled: self.settled(st, cut, c.gripper, at),
                    opened_by: at,
                });
            }
        }
        for k in 0..st.tl.carries.len() {
            let c = st.tl.carries[k].clone();
            let Some(until) = c.until else { continue };
            // Only a cut of the gripper's own motion cuts its way up (a cut of an ancestor at
            // rest, e.g. a later statement cut off where it would begin, stops nothing of it).
            let Some(at) = cut[c.gripper.index()] else {
                continue;
            };
            if until <= at + SAME_TIME && c.exempt[1] > at + SAME_TIME {
                let from = at.max(until);
                st.tl.carries[k].exempt[1] = from;
                opened.push(Fingers {
                    object: c.object,
                    gripper: c.gripper,
                    exempt: [from, f64::INFINITY],
                    settled: self.settled(st, cut, c.gripper, at),
                    opened_by: at,
                });
            }
        }
        // A later cut of the gripper's own motion, earlier than the one that opened an exemption
        // and at or before the exemption begins (a way down still ahead, a release not made),
        // leaves a chain that never goes in: the exemption, closed at the first cut's rest, would
        // excuse what is planned there next (soak seed 5, case 16131: a later round of the same
        // cascade cut a take where its way down begins, and the arm then moved sideways through
        // the plate). One opened exactly at its cut (a release whose way up was cut) stays, and
        // so does one whose gripper only an ancestor's cut reaches (seed 6, case 18622).
        st.tl.fingers.retain(|f| {
            !cut[f.gripper.index()]
                .is_some_and(|at| at < f.opened_by - SAME_TIME && at <= f.exempt[0] + SAME_TIME)
        });
        for k in 0..st.tl.fingers.len() {
            let g = st.tl.fingers[k].gripper;
            let Some(at) = cut[g.index()] else {
                continue;
            };
            let settled = self.settled(st, cut, g, at);
            let f = &mut st.tl.fingers[k];
            if f.exempt[1].is_finite() && f.exempt[1] > at + SAME_TIME {
                f.exempt[1] = f64::INFINITY;
            }
            if !f.exempt[1].is_finite() {
                f.settled = f.settled.max(settled);
            }
        }
        st.tl.fingers.extend(opened);
    }

    /// Backs every gripper left inside an object out straight up, unless a paused statement holds
    /// its device still, and closes the exemptions (see the module documentation).
    pub(super) fn fingers_out(&self, st: &mut LiveState, now: f64, blocked: &[(BodyId, Blocking)]) {
        for k in 0..st.tl.fingers.len() {
            let f = st.tl.fingers[k].clone();
            if f.exempt[1].is_finite() {
                continue;
            }
            // Clear where it came to rest: the exemption ends there, paused or not (ending it
            // moves nothing).
            let rest = f.settled.max(f.exempt[0]);
            if self.engine.fingers_depth(&st.tl, f.gripper, f.object, rest) <= 0.0 {
                st.tl.fingers[k].exempt[1] = rest;
                continue;
            }
            if self.blocking_reason(blocked, Some(f.gripper)).is_some() {
                continue;
            }
            let records = st.tl.moves.len();
            let mut tl = st.tl.clone();
            match self
                .engine
                .plan_fingers_out(&mut tl, f.gripper, f.object, now)
            {
                Ok(Some(up)) => {
                    tl.moves.truncate(records);
                    st.tl = tl;
                    st.tl.fingers[k].exempt[1] = up.record.end.max(f.exempt[0]);
                }
                // Inside where it came to rest, yet clear where its chain's committed motion
                // ends: a motion the reaction should have lost took it out. The exemption ends
                // at the rest, so that motion's overlap is not hidden (the checker sees it).
                Ok(None) => st.tl.fingers[k].exempt[1] = f.settled.max(f.exempt[0]),
                // Left open; tried again at the next replay, with the held statements.
                Err(_) => {}
            }
        }
    }
}
