//! The timeline: every body's committed own-axis motion (a reservation of space over time), kept
//! here, and the collision detector that is told every commit. New requests are planned against
//! it. The motions are the engine's own record: the detector is a strategy that checks against
//! them, not where they are read back from.

use std::sync::Arc;

use gantry_detect::{DeckDetector, DetectError, OwnMotion};
use gantry_geometry::motion::{AxisMotion, BodyMotion};
use gantry_geometry::{BodyId, ObjectId, Scene, State};
use gantry_resolve::{BodyStatus, Priority};

use crate::report::MoveJson;
use crate::strategies::DetectorFactory;

/// Committed motions and the detector that sees them.
#[derive(Clone, Debug)]
pub(crate) struct Timeline {
    /// Priority of each body's latest committed move.
    pub priority: Vec<i32>,
    /// Every body's committed own-axis motion (absolute time), by body index, each shared between
    /// a timeline and the copies plans make of it: a copy is a list of pointers, and a commit
    /// replaces only the motions it changes (a shared `Vec` of motions made every plan's first
    /// commit copy the whole history of every body).
    owns: Vec<Arc<BodyMotion>>,
    /// The detector with every committed motion, shared between a timeline and the copies plans
    /// make of it until one of them commits (copy on write: a plan that commits nothing, or only
    /// at the very end, never copies it).
    pub detector: Arc<Box<dyn DeckDetector>>,
    /// Builds a fresh detector (for taking back grips or releases, and for reports of what ran).
    make_detector: DetectorFactory,
    /// Statements planned so far (shared with the timeline this one was copied from: a plan copies
    /// the list of pointers, not the records).
    pub moves: Vec<Arc<MoveJson>>,
    /// Every hold of a passive object by a gripper, in the order they were planned.
    pub carries: Vec<Carry>,
    /// Exemptions without a hold: a gripper's chain inside an object's box after a stop took its
    /// grip back or cut its way up (see [`Fingers`]).
    pub fingers: Vec<Fingers>,
    /// Every tip a channel has had on, in the order they were taken (issue 17).
    pub tips: Vec<crate::tips::TipHold>,
    /// Tip spots emptied or filled, in planning order (the latest entry for a spot wins; a spot
    /// without an entry holds its rack's tip).
    pub spots: Vec<crate::tips::SpotChange>,
}

/// When a motion ends (0 for one that never moves).
pub(crate) fn motion_end(m: &BodyMotion) -> f64 {
    m.axes
        .iter()
        .filter(|a| !a.segments().is_empty())
        .map(AxisMotion::end_time)
        .fold(0.0, f64::max)
}

/// One hold of a passive object by a gripper (`take` … `free`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Carry {
    pub object: ObjectId,
    pub gripper: BodyId,
    /// When the gripper closes on it.
    pub from: f64,
    /// When the gripper lets go (`None`: still held).
    pub until: Option<f64>,
    /// When the gripper's chain may overlap the object: from the start of the way down to grip it
    /// to the end of the way up after letting go (`∞` while held).
    pub exempt: [f64; 2],
}

/// A gripper's chain allowed to overlap an object it does not hold: a take stopped on its way down
/// (its grip taken back) or a free whose way up a stop cut, from the start of that way down (or the
/// stop) until the chain has left the object's box again — the engine's retreat straight up
/// (`live/fingers.rs`). `exempt[1] = ∞` while the chain still rests inside (a paused statement's
/// device, or a retreat that cannot be planned yet); such an open exemption excuses nothing in the
/// engine's own checks, so no motion of the chain can be kept or planned through the object.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Fingers {
    pub object: ObjectId,
    pub gripper: BodyId,
    pub exempt: [f64; 2],
    /// When the chain came to rest after the stop that opened it (the end of its braking).
    pub settled: f64,
    /// The cut of the chain's motion that opened it. A later cut of the gripper's own motion,
    /// earlier than this and at or before the exemption begins, means the chain never goes in:
    /// the exemption is dropped (`live/fingers.rs`).
    pub opened_by: f64,
}

impl Timeline {
    pub fn new(scene: &Scene, make_detector: &DetectorFactory) -> Result<Timeline, DetectError> {
        let home = scene.home_state();
        Ok(Timeline {
            priority: vec![0; scene.bodies.len()],
            owns: home
                .axis_values
                .iter()
                .map(|v| Arc::new(BodyMotion::stationary(*v)))
                .collect(),
            detector: Arc::new(make_detector.build(scene, &home)?),
            make_detector: make_detector.clone(),
            moves: Vec::new(),
            carries: Vec::new(),
            fingers: Vec::new(),
            tips: Vec::new(),
            spots: Vec::new(),
        })
    }

    /// The detector for a change: copied first if another timeline shares it.
    pub fn detector_mut(&mut self) -> &mut dyn DeckDetector {
        &mut **Arc::make_mut(&mut self.detector)
    }

    /// Every body's committed own-axis motion, by body index.
    pub fn owns(&self) -> &[Arc<BodyMotion>] {
        &self.owns
    }

    /// The committed own-axis motion of `b` (absolute time, seconds).
    pub fn own(&self, b: BodyId) -> &BodyMotion {
        &self.owns[b.index()]
    }

    fn bodies(&self) -> impl Iterator<Item = BodyId> {
        (0..self.priority.len() as u32).map(BodyId)
    }

    /// When a body's committed motion ends (0 for a body that never moved).
    pub fn end_time(&self, b: BodyId) -> f64 {
        motion_end(self.own(b))
    }

    /// End of everything committed.
    pub fn makespan(&self) -> f64 {
        self.bodies().map(|b| self.end_time(b)).fold(0.0, f64::max)
    }

    /// Own-axis values of every body at time `t`.
    pub fn state_at(&self, t: f64) -> State {
        State {
            axis_values: self.bodies().map(|b| self.own(b).position(t)).collect(),
        }
    }

    /// Idle or moving for every body at time `t`, with the priority of its latest move: a parked
    /// body keeps it, so a request needs at least that priority to move it aside (§2.4.4).
    pub fn status_at(&self, t: f64) -> Vec<BodyStatus> {
        (0..self.priority.len())
            .map(|i| {
                let priority = Priority(self.priority[i]);
                if t < self.end_time(BodyId(i as u32)) {
                    BodyStatus::moving(priority)
                } else {
                    BodyStatus {
                        priority,
                        ..BodyStatus::idle()
                    }
                }
            })
            .collect()
    }

    /// The hold in which `gripper` has an object and has not let go yet.
    pub fn holding(&self, gripper: BodyId) -> Option<&Carry> {
        self.carries
            .iter()
            .find(|c| c.gripper == gripper && c.until.is_none())
    }

    /// When `object` is set down by the last of its holds that ends (its release instant), or −∞
    /// when no hold of it has an end. A later take waits for it: before then the object is on its
    /// way, in a gripper.
    pub fn released_at(&self, object: ObjectId) -> f64 {
        self.carries
            .iter()
            .filter(|c| c.object == object)
            .filter_map(|c| c.until)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The hold of `object` that has not ended yet.
    pub fn held(&self, object: ObjectId) -> Option<&Carry> {
        self.carries
            .iter()
            .find(|c| c.object == object && c.until.is_none())
    }

    /// When every body related to `body` (its chain and everything riding on it) has stopped, and
    /// no earlier than `t0`.
    pub fn chain_free(&self, scene: &Scene, body: BodyId, t0: f64) -> f64 {
        scene
            .body_ids()
            .filter(|c| scene.related(*c, body))
            .map(|c| self.end_time(c))
            .fold(t0, f64::max)
    }

    /// The same committed motions and carries with the detector built again from scratch: for
    /// taking back grips or releases that will not happen (the detector only adds holds). Objects
    /// keep the boxes outside actors gave them.
    pub fn rebuilt(&self, scene: &Scene) -> Result<Timeline, DetectError> {
        let owns = self.bodies().map(|b| self.own(b).clone()).collect();
        self.with_motions(scene, owns)
    }

    /// This timeline's objects and carries with other own motions (one per body, by index): a
    /// report of what ran uses the controllers' motion with the engine's holds.
    pub fn with_motions(
        &self,
        scene: &Scene,
        owns: Vec<BodyMotion>,
    ) -> Result<Timeline, DetectError> {
        let mut detector = self.make_detector.build(scene, &scene.home_state())?;
        for (i, o) in scene.objects.iter().enumerate() {
            let id = ObjectId(i as u32);
            // An object changed from outside is never carried (the engine refuses that), so a
            // static box that differs from the scene's is such a change. Where the object stood
            // before anything carried it, not where it ends: a hold taken back (a take a stop cut
            // before its grip) is no longer in `carries`, but the old detector still ends the
            // object where that hold would have set it down — read as an outside change, the
            // object stood at its destination from the start, and everything after was planned
            // around a plate that was not there (soak seed 2, case 8608: a plate carried into
            // another that the engine believed on a site it never reached).
            if self.carries.iter().any(|c| c.object == id) {
                continue;
            }
            if let Some(b) = self
                .detector
                .object_box_at(id, 0.0)
                .filter(|b| *b != o.aabb)
            {
                detector.update_object(id, b)?;
            }
        }
        // Tips are the engine's record, not the controllers': their box changes go back on.
        let mut owns = owns;
        for (i, m) in owns.iter_mut().enumerate() {
            m.dimension = crate::tips::dimension(&self.tips, BodyId(i as u32));
        }
        let motions: Vec<OwnMotion> = owns
            .iter()
            .enumerate()
            .map(|(i, m)| OwnMotion::new(BodyId(i as u32), m.clone()))
            .collect();
        detector.commit_all(&motions)?;
        for c in &self.carries {
            detector.attach_object(c.object, c.gripper, c.from)?;
            if let Some(u) = c.until {
                detector.detach_object(c.object, u)?;
            }
        }
        Ok(Timeline {
            priority: self.priority.clone(),
            owns: owns.into_iter().map(Arc::new).collect(),
            detector: Arc::new(detector),
            make_detector: self.make_detector.clone(),
            moves: self.moves.clone(),
            carries: self.carries.clone(),
            fingers: self.fingers.clone(),
            tips: self.tips.clone(),
            spots: self.spots.clone(),
        })
    }

    /// Commits several bodies' full new own motions at once (one recomputation in the detector).
    pub fn commit_all(
        &mut self,
        motions: Vec<OwnMotion>,
        priority: i32,
    ) -> Result<(), DetectError> {
        self.detector_mut().commit_all(&motions)?;
        for m in motions {
            self.priority[m.body.index()] = priority;
            self.owns[m.body.index()] = Arc::new(m.motion);
        }
        Ok(())
    }

    /// Commits a body's full new own motion.
    pub fn commit(
        &mut self,
        b: BodyId,
        motion: BodyMotion,
        priority: i32,
    ) -> Result<(), DetectError> {
        self.detector_mut()
            .commit_all(&[OwnMotion::new(b, motion.clone())])?;
        self.owns[b.index()] = Arc::new(motion);
        self.priority[b.index()] = priority;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Config, Engine};

    /// A hold taken back while its carrier's committed motion still runs the transfer (the stop
    /// that took it back cut another body of the statement first; the carrier is cut in a later
    /// round of the cascade): the old detector ends the plate on site_g23_2, where that hold would
    /// have set it down. Rebuilt without the hold, the plate is where it stood before anything
    /// carried it — the scene's box, at every instant — not an outside actor's change to the
    /// destination (soak seed 2, case 8608).
    #[test]
    fn a_detector_rebuilt_without_a_hold_keeps_the_object_where_it_stood() {
        let engine = Engine::new(gantry_geometry::default_scene(), Config::default())
            .expect("the default deck");
        let scene = &engine.scene;
        let mut tl = Timeline::new(scene, &engine.strategies.detector).expect("a timeline");
        let (statements, t0) = engine
            .resolve_at(&tl, "move plate_1, site_g23_2", 0.0)
            .expect("resolves");
        engine
            .plan_statement(&mut tl, &statements[0], t0)
            .expect("plans");
        let plate = scene.object_id("plate_1").expect("plate_1");
        let home = scene.objects[plate.0 as usize].aabb;
        assert_eq!(tl.carries.len(), 1);
        let end = tl.makespan();
        assert_ne!(tl.detector.object_box(plate), Some(home), "carried away");
        tl.carries.clear();
        let rebuilt = tl.rebuilt(scene).expect("rebuilt");
        assert_eq!(rebuilt.detector.object_box(plate), Some(home));
        for t in [0.0, 0.5 * end, end] {
            assert_eq!(
                rebuilt.detector.object_box_at(plate, t),
                Some(home),
                "at {t}"
            );
        }
    }
}
