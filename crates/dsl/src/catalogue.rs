//! The seam between the language and the scene: what the resolver needs to know about devices.
//!
//! The language crate does not depend on the scene model; whoever owns the devices (the engine, a
//! test, another lab tool) implements this small trait.

use gantry_units::Axis;
use serde::{Deserialize, Serialize};

/// Opaque handle of a body, chosen by the catalogue.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct BodyHandle(pub u32);

/// Opaque handle of a passive object, chosen by the catalogue.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ObjectHandle(pub u32);

/// Known bodies and objects, their axes, current positions and reachable ranges.
///
/// All numbers are in the internal length unit (see [`crate::RequestConfig::units`]).
pub trait Catalogue {
    /// The body with exactly this identifier.
    fn body(&self, name: &str) -> Option<BodyHandle>;
    /// All body identifiers (for "did you mean" hints).
    fn body_names(&self) -> Vec<String>;
    /// The passive object with exactly this identifier.
    fn object(&self, name: &str) -> Option<ObjectHandle>;
    /// All object identifiers (for hints).
    fn object_names(&self) -> Vec<String>;
    /// Per axis x, y, z: whether a request may set it on this body (own axis or an ancestor's).
    fn movable_axes(&self, body: BodyHandle) -> [bool; 3];
    /// Current absolute origin of the body.
    fn position(&self, body: BodyHandle) -> [f64; 3];
    /// Reachable range `[min, max]` of the body's absolute origin on an axis.
    fn reach(&self, body: BodyHandle, axis: Axis) -> [f64; 2];
    /// Whether the body can take objects (a gripper). Default: every body can.
    fn is_gripper(&self, _body: BodyHandle) -> bool {
        true
    }
    /// Whether a gripper may take this object. Default: every object can be taken.
    fn is_movable(&self, _object: ObjectHandle) -> bool {
        true
    }
}

impl<C: Catalogue + ?Sized> Catalogue for &C {
    fn body(&self, name: &str) -> Option<BodyHandle> {
        (**self).body(name)
    }
    fn body_names(&self) -> Vec<String> {
        (**self).body_names()
    }
    fn object(&self, name: &str) -> Option<ObjectHandle> {
        (**self).object(name)
    }
    fn object_names(&self) -> Vec<String> {
        (**self).object_names()
    }
    fn movable_axes(&self, body: BodyHandle) -> [bool; 3] {
        (**self).movable_axes(body)
    }
    fn position(&self, body: BodyHandle) -> [f64; 3] {
        (**self).position(body)
    }
    fn reach(&self, body: BodyHandle, axis: Axis) -> [f64; 2] {
        (**self).reach(body, axis)
    }
    fn is_gripper(&self, body: BodyHandle) -> bool {
        (**self).is_gripper(body)
    }
    fn is_movable(&self, object: ObjectHandle) -> bool {
        (**self).is_movable(object)
    }
}
