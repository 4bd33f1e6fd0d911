//! Taking, freeing and carrying passive objects (thesis §3.1.3 `take`/`free`, §3.1.16 action-oriented
//! moves).
//!
//! * `take roma/1 plate_1`: the gripper goes to the object's grip pose (up to travel height, over the
//!   object's centre, straight down to its mid-height), closes, and from then on the object moves
//!   rigidly with it and collides as part of it (the detector carries it). Already at the grip pose,
//!   it just closes.
//! * `free roma/1` (or `free roma/1 plate_1`): opens where it is — refused unless the object rests
//!   on something (a box top or the deck floor within [`Config::placement_tolerance`]) — and goes
//!   straight up to travel height.
//! * `move plate_1, site_g23_2`: picks the first gripper (scene order) that reaches both the grip
//!   pose and the place, takes the object, lifts it to travel height, carries it over the
//!   destination, lowers it onto the destination's top (centred on its footprint) and frees it.
//!
//! Boxes cannot model fingers closing around a plate: the hand's box overlaps the plate's while it
//! grips. The way down to grip and the way up after letting go are therefore planned as if the
//! object were not there for the gripper's chain ([`Leg::exempt`]); every other body sees it all the
//! time, and the trajectory report names the interval so an independent checker can apply the same
//! rule (`docs/trajectory-format.md`).
//!
//! [`Config::placement_tolerance`]: crate::Config::placement_tolerance

use std::collections::BTreeMap;

use gantry_geometry::{Aabb, Axis, BodyId, ObjectId};

use crate::error::{GripperUnfit, InternalError, LeftInTheAir, Reach, Rejection};
use crate::report::MoveJson;
use crate::timeline::{Carry, Timeline};
use crate::{Conduct, Engine, EngineError, MoveSummary};

/// One motion to plan: a `move` statement or a step of take/free/transfer.
pub(crate) struct Leg<'a> {
    /// The statement's text (for records and errors).
    pub statement: &'a str,
    pub body: BodyId,
    /// Absolute targets of `body`'s origin (`None` = stay).
    pub targets: [Option<f64>; 3],
    /// Its priority and the statement's speed and acceleration limits.
    pub conduct: Conduct,
    /// Earliest start.
    pub t0: f64,
    /// An object the body's chain may overlap during this leg (the one it grips or just let go).
    pub exempt: Option<ObjectId>,
    /// Which step of a take/free/transfer this is.
    pub step: Option<&'static str>,
}

/// Positions closer than this are the same pose (mm).
const SAME: f64 = 1e-6;

/// A transfer sets an object down this far (mm) above the destination's top: a carried object's
/// track is its carrier's motion summed piece by piece, and a rounding error of 1e-14 mm below the top
/// would read as pressing into it. A nanometre is nothing to a plate and far above that rounding.
const SET_DOWN_GAP: f64 = 1e-6;

impl Engine {
    fn object_name(&self, o: ObjectId) -> &str {
        &self.scene.objects[o.index()].id
    }

    fn body_name(&self, b: BodyId) -> &str {
        &self.scene.body(b).id
    }

    fn origin_at(&self, tl: &Timeline, b: BodyId, t: f64) -> [f64; 3] {
        self.scene.absolute_origin(b, &tl.state_at(t))
    }

    /// Where the object is at `t`, or an internal error naming it.
    fn box_at(&self, tl: &Timeline, o: ObjectId, t: f64, stmt: &str) -> Result<Aabb, EngineError> {
        tl.detector.object_box_at(o, t).ok_or_else(|| {
            InternalError::UnknownObject {
                object: self.object_name(o).to_owned(),
            }
            .for_request(stmt)
        })
    }

    /// The gripper origin that grips `b` (centre of its footprint, mid-height), if `g` reaches it.
    fn grip_pose(&self, g: BodyId, b: &Aabb) -> Result<[f64; 3], Reach> {
        let reach = self.scene.body(g).merged_range;
        let mut pose: [f64; 3] = std::array::from_fn(|a| 0.5 * (b.min[a] + b.max[a]));
        // Below the object's mid-height the hand may not reach down so far: grip higher, but never
        // at or above the object's top.
        pose[2] = pose[2].max(reach[2][0]);
        if pose[2] >= b.max[2] {
            return Err(Reach::TooLow {
                gripper: self.body_name(g).to_owned(),
                lowest: reach[2][0],
                top: b.max[2],
            });
        }
        self.check_reach(g, pose)?;
        Ok(pose)
    }

    fn check_reach(&self, g: BodyId, pose: [f64; 3]) -> Result<(), Reach> {
        let reach = self.scene.body(g).merged_range;
        for axis in Axis::ALL {
            let a = axis.index();
            if pose[a] < reach[a][0] - SAME || pose[a] > reach[a][1] + SAME {
                return Err(Reach::Outside {
                    gripper: self.body_name(g).to_owned(),
                    axis,
                    value: pose[a],
                    reach: reach[a],
                });
            }
        }
        Ok(())
    }

    pub(crate) fn record_instant(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        g: BodyId,
        t: f64,
        step: &str,
    ) -> MoveSummary {
        let record = MoveJson {
            request: stmt.to_owned(),
            device: self.body_name(g).to_owned(),
            target: BTreeMap::new(),
            start: t,
            end: t,
            step: Some(step.to_owned()),
            outcome: None,
            reason: None,
            position: None,
            tolerance: None,
        };
        tl.moves.push(std::sync::Arc::new(record.clone()));
        MoveSummary {
            record,
            smoothed: false,
            waits: 0,
            evasions: 0,
            pushed: Vec::new(),
            screens: Default::default(),
            ahead_of: Vec::new(),
        }
    }

    /// One step of a take, free or transfer: a move of gripper `g` to `targets`, starting once its
    /// chain is free after `t`.
    #[allow(clippy::too_many_arguments)]
    fn gripper_leg(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        g: BodyId,
        targets: [Option<f64>; 3],
        conduct: Conduct,
        t: f64,
        exempt: Option<ObjectId>,
        step: &'static str,
    ) -> Result<MoveSummary, EngineError> {
        let t0 = tl.chain_free(&self.scene, g, t);
        self.plan_leg(
            tl,
            Leg {
                statement: stmt,
                body: g,
                targets,
                conduct,
                t0,
                exempt,
                step: Some(step),
            },
        )
    }

    /// What is left of a free or a transfer that stopped after letting go of `o`: gripper `g`
    /// back up to travel height, its chain still allowed to overlap the object on the way (the
    /// hold's exempt interval is extended to the new way up).
    pub(crate) fn plan_retreat(
        &self,
        tl: &mut Timeline,
        st: &crate::Statement,
        g: BodyId,
        o: ObjectId,
        t0: f64,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        let travel = self.scene.body(g).merged_range[2][1];
        let t = tl.chain_free(&self.scene, g, t0);
        if self.origin_at(tl, g, t)[2] >= travel - SAME {
            return Ok(Vec::new());
        }
        let up = self.gripper_leg(
            tl,
            &st.text,
            g,
            [None, None, Some(travel)],
            st.conduct(),
            t,
            Some(o),
            "retreat",
        )?;
        if let Some(c) = tl
            .carries
            .iter_mut()
            .rev()
            .find(|c| c.object == o && c.gripper == g && c.until.is_some())
        {
            c.exempt[1] = up.record.end;
        }
        Ok(vec![up])
    }

    /// How far (mm) `g`'s chain must go straight up at `t` for every body of it to clear `o`'s box
    /// (clearances included): 0 when none of them overlaps it.
    pub(crate) fn fingers_depth(&self, tl: &Timeline, g: BodyId, o: ObjectId, t: f64) -> f64 {
        let Some(b) = tl.detector.object_box_at(o, t) else {
            return 0.0;
        };
        let state = tl.state_at(t);
        self.scene
            .body_ids()
            .filter(|&c| c == g || self.scene.related(c, g))
            .map(|c| {
                let body = self.scene.body(c);
                let own = body
                    .shape
                    .translated(self.scene.absolute_origin(c, &state))
                    .inflated(body.clearance);
                if own.overlaps(&b) {
                    b.max[2] - own.min[2]
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max)
    }

    /// After a stop left `g`'s chain inside `o`'s box (a take stopped on its way down, a free
    /// whose way up was cut): straight up on `g`'s own z from where the chain comes to rest after
    /// `t0`, rest to rest, just far enough for the chain to clear the box (clearances included),
    /// `o` exempt on the way. `None` when the chain is clear already. Refused (nothing committed)
    /// when that cannot be done without moving the gripper's x or y: the way out of a plate is up.
    pub(crate) fn plan_fingers_out(
        &self,
        tl: &mut Timeline,
        g: BodyId,
        o: ObjectId,
        t0: f64,
    ) -> Result<Option<MoveSummary>, EngineError> {
        let t = tl.chain_free(&self.scene, g, t0);
        let depth = self.fingers_depth(tl, g, o, t);
        if depth <= 0.0 {
            return Ok(None);
        }
        let text = format!(
            "(out of {} after a stop) move {} z",
            self.object_name(o),
            self.body_name(g)
        );
        let here = self.origin_at(tl, g, t);
        let top = self.scene.body(g).merged_range[2][1];
        // A micrometre above touching: the rounding of a sum of pieces must not read as inside.
        let z = (here[2] + depth + 1e-3).min(top);
        let mut scratch = tl.clone();
        let conduct = Conduct::priority(tl.priority[g.index()]);
        let up = self.gripper_leg(
            &mut scratch,
            &text,
            g,
            [None, None, Some(z)],
            conduct,
            t,
            Some(o),
            "retreat",
        )?;
        let sideways = self
            .scene
            .body_ids()
            .filter(|&c| c == g || self.scene.related(c, g))
            .any(|c| {
                [Axis::X, Axis::Y].into_iter().any(|a| {
                    scratch.own(c).axes[a.index()].segments().iter().any(|s| {
                        s.t1 > up.record.start
                            && s.t0 < up.record.end
                            && s.c[1..].iter().any(|k| k.abs() > 1e-12)
                    })
                })
            });
        if sideways {
            return Err(EngineError::unreachable(
                text,
                crate::error::Blockage::NoRoute {
                    blocker: None,
                    evasions: 0,
                    blocked_moves: 0,
                    expanded: 0,
                },
            ));
        }
        *tl = scratch;
        Ok(Some(up))
    }

    /// `take g o`: approach (if not at the grip pose already) and close.
    pub(crate) fn plan_take(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        g: BodyId,
        o: ObjectId,
        conduct: Conduct,
        t0: f64,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        let refuse = |reason: Rejection| EngineError::refused(stmt.to_owned(), reason);
        if let Some(c) = tl.holding(g) {
            return Err(refuse(Rejection::AlreadyHolds {
                gripper: self.body_name(g).to_owned(),
                object: self.object_name(c.object).to_owned(),
            }));
        }
        if let Some(c) = tl.held(o) {
            return Err(refuse(Rejection::HeldBy {
                object: self.object_name(o).to_owned(),
                gripper: self.body_name(c.gripper).to_owned(),
            }));
        }
        // An object a transfer still carries is taken once it is set down (soak finding, seed 1
        // case 1276: the take was planned from its box in mid-air and its grip fell inside the
        // transfer's hold).
        let t = tl.chain_free(&self.scene, g, t0).max(tl.released_at(o));
        let b = self.box_at(tl, o, t, stmt)?;
        let grip = self.grip_pose(g, &b).map_err(|reach| {
            refuse(Rejection::CannotGrip {
                object: self.object_name(o).to_owned(),
                gripper: self.body_name(g).to_owned(),
                reach,
            })
        })?;
        let mut out = Vec::new();
        let exempt_from = self.approach(tl, stmt, g, o, grip, conduct, t, &mut out)?;
        let t_grip = tl.chain_free(&self.scene, g, t);
        tl.detector_mut()
            .attach_object(o, g, t_grip)
            .map_err(|e| InternalError::from(e).for_request(stmt))?;
        tl.carries.push(Carry {
            object: o,
            gripper: g,
            from: t_grip,
            until: None,
            exempt: [exempt_from, f64::INFINITY],
        });
        out.push(self.record_instant(tl, stmt, g, t_grip, "grip"));
        Ok(out)
    }

    /// The way to the grip pose of `o` (up to travel height, over the grip pose, straight down),
    /// its steps pushed to `out`; returns when the way down began (from then on the gripper's
    /// chain may overlap the object), or `t` when the gripper is at the grip pose already.
    #[allow(clippy::too_many_arguments)]
    fn approach(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        g: BodyId,
        o: ObjectId,
        grip: [f64; 3],
        conduct: Conduct,
        t: f64,
        out: &mut Vec<MoveSummary>,
    ) -> Result<f64, EngineError> {
        let here = self.origin_at(tl, g, t);
        if (0..3).all(|a| (here[a] - grip[a]).abs() <= SAME) {
            return Ok(t);
        }
        let travel = self.scene.body(g).merged_range[2][1];
        let over = (0..2).any(|a| (here[a] - grip[a]).abs() > SAME);
        if over && here[2] < travel - SAME {
            out.push(self.gripper_leg(
                tl,
                stmt,
                g,
                [None, None, Some(travel)],
                conduct,
                t,
                None,
                "approach",
            )?);
        }
        if over {
            out.push(self.gripper_leg(
                tl,
                stmt,
                g,
                [Some(grip[0]), Some(grip[1]), None],
                conduct,
                t,
                None,
                "approach",
            )?);
        }
        let down = self.gripper_leg(
            tl,
            stmt,
            g,
            [None, None, Some(grip[2])],
            conduct,
            t,
            Some(o),
            "approach",
        )?;
        let exempt_from = down.record.start;
        out.push(down);
        Ok(exempt_from)
    }

    /// `free g [o]`: let go where it is (the object must rest on something) and go up to travel
    /// height.
    pub(crate) fn plan_free(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        g: BodyId,
        named: Option<ObjectId>,
        conduct: Conduct,
        t0: f64,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        let refuse = |reason: Rejection| EngineError::refused(stmt.to_owned(), reason);
        let Some(held) = tl.holding(g).cloned() else {
            return Err(refuse(Rejection::HoldsNothing {
                gripper: self.body_name(g).to_owned(),
            }));
        };
        if let Some(o) = named.filter(|o| *o != held.object) {
            return Err(refuse(Rejection::HoldsOther {
                gripper: self.body_name(g).to_owned(),
                held: self.object_name(held.object).to_owned(),
                named: self.object_name(o).to_owned(),
            }));
        }
        let o = held.object;
        let t = tl.chain_free(&self.scene, g, t0);
        let b = self.box_at(tl, o, t, stmt)?;
        self.check_support(tl, o, &b, t)
            .map_err(|r| refuse(Rejection::NoSupport(r)))?;
        tl.detector_mut()
            .detach_object(o, t)
            .map_err(|e| InternalError::from(e).for_request(stmt))?;
        let k = tl
            .carries
            .iter()
            .rposition(|c| c.object == o && c.until.is_none())
            .expect("held above");
        tl.carries[k].until = Some(t);
        tl.carries[k].exempt[1] = t;
        let mut out = vec![self.record_instant(tl, stmt, g, t, "release")];
        let travel = self.scene.body(g).merged_range[2][1];
        if self.origin_at(tl, g, t)[2] < travel - SAME {
            let up = self.gripper_leg(
                tl,
                stmt,
                g,
                [None, None, Some(travel)],
                conduct,
                t,
                Some(o),
                "retreat",
            )?;
            tl.carries[k].exempt[1] = up.record.end;
            out.push(up);
        }
        Ok(out)
    }

    /// An object let go at `b` must rest on the deck floor or on the top of another object whose
    /// footprint it overlaps.
    fn check_support(
        &self,
        tl: &Timeline,
        o: ObjectId,
        b: &Aabb,
        t: f64,
    ) -> Result<(), LeftInTheAir> {
        let tol = self.config.placement_tolerance;
        let bottom = b.min[2];
        if (bottom - self.scene.deck.min[2]).abs() <= tol {
            return Ok(());
        }
        let mut below: Option<(f64, &str)> = None;
        for (i, obj) in self.scene.objects.iter().enumerate() {
            let k = ObjectId(i as u32);
            if k == o || tl.detector.carrier_at(k, t).is_some() {
                continue;
            }
            let Some(kb) = tl.detector.object_box_at(k, t) else {
                continue;
            };
            let footprint = (0..2).all(|a| kb.min[a] < b.max[a] && b.min[a] < kb.max[a]);
            if !footprint {
                continue;
            }
            if (kb.max[2] - bottom).abs() <= tol {
                return Ok(());
            }
            if kb.max[2] < bottom && below.is_none_or(|(z, _)| kb.max[2] > z) {
                below = Some((kb.max[2], &obj.id));
            }
        }
        let (top, below) = match below {
            Some((z, id)) => (z, Some(id.to_owned())),
            None => (self.scene.deck.min[2], None),
        };
        Err(LeftInTheAir {
            object: self.object_name(o).to_owned(),
            bottom,
            below,
            top,
        })
    }

    /// `move o, dest` (§3.1.16): take `o` with a gripper that reaches it and the destination, carry
    /// it over `dest`, set it down on `dest`'s top and free it.
    pub(crate) fn plan_transfer(
        &self,
        tl: &mut Timeline,
        stmt: &str,
        o: ObjectId,
        dest: ObjectId,
        conduct: Conduct,
        t0: f64,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        let refuse = |reason: Rejection| EngineError::refused(stmt.to_owned(), reason);
        if o == dest {
            return Err(refuse(Rejection::OntoItself {
                object: self.object_name(o).to_owned(),
            }));
        }
        if let Some(c) = tl.held(dest) {
            return Err(refuse(Rejection::DestinationHeld {
                destination: self.object_name(dest).to_owned(),
                gripper: self.body_name(c.gripper).to_owned(),
            }));
        }
        let g = self.choose_gripper(tl, stmt, o, dest, t0)?;
        let mut out = Vec::new();
        if tl.held(o).is_none() {
            out.extend(self.plan_take(tl, stmt, g, o, conduct, t0)?);
        }
        let travel = self.scene.body(g).merged_range[2][1];
        let t = tl.chain_free(&self.scene, g, t0);
        let b = self.box_at(tl, o, t, stmt)?;
        let d = self.box_at(tl, dest, t, stmt)?;
        let place = place_pose(&b, &d, self.origin_at(tl, g, t));
        self.check_reach(g, place).map_err(|reach| {
            refuse(Rejection::CannotPlace {
                object: self.object_name(o).to_owned(),
                destination: self.object_name(dest).to_owned(),
                reach,
            })
        })?;
        self.check_place_free(tl, stmt, o, dest, &placed_box(&b, &d), t)?;
        let here = self.origin_at(tl, g, t);
        if (0..2).any(|a| (here[a] - place[a]).abs() > SAME) && here[2] < travel - SAME {
            out.push(self.gripper_leg(
                tl,
                stmt,
                g,
                [None, None, Some(travel)],
                conduct,
                t,
                None,
                "lift",
            )?);
        }
        out.push(self.gripper_leg(
            tl,
            stmt,
            g,
            [Some(place[0]), Some(place[1]), None],
            conduct,
            t,
            None,
            "carry",
        )?);
        out.push(self.gripper_leg(
            tl,
            stmt,
            g,
            [None, None, Some(place[2])],
            conduct,
            t,
            None,
            "lower",
        )?);
        let t = tl.chain_free(&self.scene, g, t);
        out.extend(self.plan_free(tl, stmt, g, Some(o), conduct, t)?);
        Ok(out)
    }
}

impl Engine {
    /// The gripper of a transfer of `o` to `dest`: the one already holding the object, else the
    /// first in scene order that is free and reaches both the grip pose and the place.
    fn choose_gripper(
        &self,
        tl: &Timeline,
        stmt: &str,
        o: ObjectId,
        dest: ObjectId,
        t0: f64,
    ) -> Result<BodyId, EngineError> {
        if let Some(c) = tl.held(o) {
            return Ok(c.gripper);
        }
        let mut why = Vec::new();
        for g in self
            .scene
            .body_ids()
            .filter(|b| self.scene.body(*b).gripper)
        {
            if let Some(c) = tl.holding(g) {
                why.push(GripperUnfit::Holds {
                    gripper: self.body_name(g).to_owned(),
                    object: self.object_name(c.object).to_owned(),
                });
                continue;
            }
            let t = tl.chain_free(&self.scene, g, t0);
            let b = self.box_at(tl, o, t, stmt)?;
            let d = self.box_at(tl, dest, t, stmt)?;
            let reach = self.grip_pose(g, &b).and_then(|grip| {
                let place = place_pose(&b, &d, grip);
                self.check_reach(g, place)
            });
            match reach {
                Ok(()) => return Ok(g),
                Err(r) => why.push(GripperUnfit::Reach(r)),
            }
        }
        Err(EngineError::refused(
            stmt,
            if why.is_empty() {
                Rejection::NoGripper
            } else {
                Rejection::NoGripperCan {
                    object: self.object_name(o).to_owned(),
                    destination: self.object_name(dest).to_owned(),
                    why,
                }
            },
        ))
    }

    /// The place must be free: no other object may take up the volume the object will fill.
    fn check_place_free(
        &self,
        tl: &Timeline,
        stmt: &str,
        o: ObjectId,
        dest: ObjectId,
        placed: &Aabb,
        t: f64,
    ) -> Result<(), EngineError> {
        for (i, other) in self.scene.objects.iter().enumerate() {
            let k = ObjectId(i as u32);
            if k == o || k == dest {
                continue;
            }
            let Some(kb) = tl.detector.object_box_at(k, t) else {
                continue;
            };
            if (0..3).all(|a| kb.min[a] < placed.max[a] && placed.min[a] < kb.max[a]) {
                return Err(EngineError::refused(
                    stmt,
                    Rejection::PlaceTaken {
                        object: self.object_name(o).to_owned(),
                        destination: self.object_name(dest).to_owned(),
                        by: other.id.clone(),
                    },
                ));
            }
        }
        Ok(())
    }
}

/// The object's box once set down on `dest`: centred on its footprint, bottom on its top.
fn placed_box(b: &Aabb, dest: &Aabb) -> Aabb {
    let mut min = [0.0; 3];
    let mut max = [0.0; 3];
    for a in 0..2 {
        let half = 0.5 * (b.max[a] - b.min[a]);
        let c = 0.5 * (dest.min[a] + dest.max[a]);
        min[a] = c - half;
        max[a] = c + half;
    }
    min[2] = dest.max[2] + SET_DOWN_GAP;
    max[2] = min[2] + (b.max[2] - b.min[2]);
    Aabb { min, max }
}

/// Where the gripper origin must be to set the object (now at `b`, gripped with the hand at `hand`)
/// down on `dest`.
fn place_pose(b: &Aabb, dest: &Aabb, hand: [f64; 3]) -> [f64; 3] {
    let placed = placed_box(b, dest);
    std::array::from_fn(|a| placed.min[a] + (hand[a] - b.min[a]))
}
