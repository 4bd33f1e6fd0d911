//! gantry-detect: exact collision detection between moving bodies over time (thesis §2.3, §3.1.5).
//!
//! Given a proposed motion of one body, [`CollisionDetector::sorted_collision_moments`] says exactly
//! when and where it would first touch any passive object or any other body whose motion is already
//! committed, and when they separate again. The thesis' Algorithm 2 compares axis values only at the
//! start and end of a move and so misses crossings in the middle; here each axis is solved exactly:
//! motions are piecewise polynomials of time ([`gantry_geometry::motion`]), so "the boxes overlap on
//! this axis" is a polynomial inequality whose solution set is computed from closed-form derivative
//! roots and bracketed crossings, intersected over the three axes. No time sampling, so nothing slips
//! through between two samples. Algorithm 2's start/end sign test survives only where it is exact: on
//! monotone pieces, and to skip axes on which two boxes provably overlap (or are apart) throughout.
//!
//! * [`SweepPrune`] — the implementation: static objects in sorted per-axis lists culled by binary
//!   search (§2.3.1), committed motions of bodies compared through their time functions (§2.3.2),
//!   sub-devices checked body by body (§2.4.3), dynamic box dimensions (Fig. A.6) included.
//! * [`CollisionMoment`] — what a resolver needs: contact and separation time, obstacle, contact axes,
//!   and the state of both parties at contact.
//! * Carried objects — [`SweepPrune::attach_object`] / [`SweepPrune::detach_object`]: a gripper takes
//!   a passive object, which then moves rigidly with it (derived from the carrier's committed motion,
//!   again after every re-commit) and collides as part of it; a moment where the carried object
//!   touches names the carrier as `body`, the object in [`CollisionMoment::carried`].
//!
//! Touching is not colliding: boxes that only share a face never produce a moment.
//!
//! Typical use by a planner: build one [`SweepPrune`] from the scene and the current state; for each
//! proposed move, query with the own-axis motions of the addressed body and of the ancestors that move
//! with it ([`OwnMotion`]); once a move is accepted, [`SweepPrune::commit`] it so that later queries of
//! other bodies see it. Every body whose absolute motion a proposal changes — the addressed body, its
//! moved ancestors and whatever rides on them — is checked on its own (§2.4.3).
//!
//! ```
//! use gantry_detect::{CollisionDetector, Obstacle, OwnMotion, SweepPrune, Window};
//! use gantry_geometry::profile::{Coordination, Kinematics, MultiAxisMove};
//! use gantry_geometry::{Aabb, AxisLimits, Body, Object, ObjectId, Scene};
//!
//! let x = AxisLimits { range: [0.0, 900.0], v_max: 800.0, a_max: 2000.0 };
//! let mut scene = Scene {
//!     name: "one arm, one rack".into(),
//!     deck: Aabb::from_corners([0.0; 3], [1000.0, 500.0, 500.0]),
//!     objects: vec![Object {
//!         id: "rack".into(),
//!         aabb: Aabb::from_corners([500.0, 0.0, 0.0], [600.0, 100.0, 100.0]),
//!         movable: false,
//!         openings: None,
//!     }],
//!     bodies: vec![Body {
//!         id: "arm".into(),
//!         parent: None,
//!         mount: [0.0; 3],
//!         shape: Aabb::from_corners([0.0; 3], [100.0, 100.0, 100.0]),
//!         clearance: 0.0,
//!         axes: [Some(x), None, None],
//!         home: [0.0; 3],
//!         gripper: false,
//!         channel: false,
//!         tip_grid: None,
//!         max_spacing: None,
//!         merged_range: [[0.0; 2]; 3],
//!     }],
//! };
//! scene.compute_merged_ranges();
//! let detector = SweepPrune::new(&scene, &scene.home_state()).unwrap();
//!
//! // Drive the arm from x = 0 to x = 800 through the rack.
//! let arm = scene.body_id("arm").unwrap();
//! let limits = scene.body(arm).axes.map(|a| a.map(Kinematics::from));
//! let plan = MultiAxisMove::plan([0.0; 3], [800.0, 0.0, 0.0], limits, Coordination::StraightLine, 0.0)
//!     .unwrap();
//! let moments = detector
//!     .sorted_collision_moments(arm, &[OwnMotion::new(arm, plan.body_motion())], Window::from(0.0))
//!     .unwrap();
//! assert_eq!(moments.len(), 1);
//! let m = &moments[0];
//! assert_eq!(m.obstacle, Obstacle::Object(ObjectId(0)));
//! // First contact when the arm's right face reaches x = 500, i.e. its origin is at 400.
//! assert!((m.body_state.origin[0] - 400.0).abs() < 1e-9);
//! assert!((plan.body_motion().position(m.contact)[0] - 400.0).abs() < 1e-9);
//! assert!(m.axes.contains(gantry_geometry::Axis::X));
//! // It never leaves the rack's x range before stopping at 800 (origin 800 > 600: it does).
//! assert!(m.separation < plan.duration());
//! ```

mod deck;
mod error;
mod moment;
pub mod screen;
mod solve;
mod sweep;

pub use deck::DeckDetector;
pub use error::DetectError;
pub use moment::{AxisSet, CollisionMoment, Obstacle, Snapshot, Window};
pub use sweep::{OwnMotion, SweepPrune};

use gantry_geometry::BodyId;

/// Predicts collisions of a proposed motion (thesis §3.1.5 `GetSortedCollisionMoments`).
///
/// One required method; the sorted list and the first contact are provided on top of it. `()` is the
/// no-op detector (nothing ever collides), useful as a stand-in in tests of the layers above.
pub trait CollisionDetector {
    /// Appends to `out`, in any order, every collision moment within `window` if `body` moved with the
    /// proposed own-axis `motion`s (for `body` and any of its ancestors; bodies not named keep their
    /// committed motions).
    fn collision_moments_into(
        &self,
        body: BodyId,
        motion: &[OwnMotion],
        window: Window,
        out: &mut Vec<CollisionMoment>,
    ) -> Result<(), DetectError>;

    /// Every collision moment within `window`, chronologically sorted by contact time (ties by body,
    /// then obstacle, then carried object, so the order is deterministic).
    fn sorted_collision_moments(
        &self,
        body: BodyId,
        motion: &[OwnMotion],
        window: Window,
    ) -> Result<Vec<CollisionMoment>, DetectError> {
        let mut out = Vec::new();
        self.collision_moments_into(body, motion, window, &mut out)?;
        out.sort_by(|a, b| {
            a.contact
                .total_cmp(&b.contact)
                .then(a.body.cmp(&b.body))
                .then(a.obstacle.cmp(&b.obstacle))
                .then(a.carried.cmp(&b.carried))
        });
        Ok(out)
    }

    /// The earliest collision moment, if any.
    fn first_collision(
        &self,
        body: BodyId,
        motion: &[OwnMotion],
        window: Window,
    ) -> Result<Option<CollisionMoment>, DetectError> {
        Ok(self
            .sorted_collision_moments(body, motion, window)?
            .into_iter()
            .next())
    }
}

impl CollisionDetector for () {
    fn collision_moments_into(
        &self,
        _body: BodyId,
        _motion: &[OwnMotion],
        _window: Window,
        _out: &mut Vec<CollisionMoment>,
    ) -> Result<(), DetectError> {
        Ok(())
    }
}

impl<T: CollisionDetector + ?Sized> CollisionDetector for &T {
    fn collision_moments_into(
        &self,
        body: BodyId,
        motion: &[OwnMotion],
        window: Window,
        out: &mut Vec<CollisionMoment>,
    ) -> Result<(), DetectError> {
        (**self).collision_moments_into(body, motion, window, out)
    }
}

impl<T: CollisionDetector + ?Sized> CollisionDetector for Box<T> {
    fn collision_moments_into(
        &self,
        body: BodyId,
        motion: &[OwnMotion],
        window: Window,
        out: &mut Vec<CollisionMoment>,
    ) -> Result<(), DetectError> {
        (**self).collision_moments_into(body, motion, window, out)
    }
}

// The README (what crates.io shows) is compiled and run as doc tests, so its examples cannot rot;
// this item exists only under `cargo test --doc` and does not change the rendered crate docs.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
