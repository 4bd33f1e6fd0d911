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

/// The wells (openings) of a piece of labware where it is when a request is resolved, absolute and
/// in the internal length unit: what `move liha/1 to plate_1:A1 z=bottom+2mm` is resolved against.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WellGrid {
    /// Rows (`A` the rear-most; rows advance to −y).
    pub rows: u32,
    /// Columns (`1` the left-most; columns advance to +x).
    pub columns: u32,
    /// Centre-to-centre distance `[between columns on x, between rows on y]`.
    pub pitch: [f64; 2],
    /// Absolute x/y centre of well A1.
    pub a1: [f64; 2],
    /// Absolute z of the wells' bottom.
    pub bottom: f64,
    /// Absolute z of the labware's top.
    pub top: f64,
    /// Size `[x, y]` of each well's footprint: a range of channels spreads along a well of a
    /// one-row labware (a trough) over its y size.
    pub footprint: [f64; 2],
    /// Absolute z of the labware's `start`, `dispense` and `travel` heights, where declared.
    pub start: Option<f64>,
    /// See [`WellGrid::start`].
    pub dispense: Option<f64>,
    /// See [`WellGrid::start`].
    pub travel: Option<f64>,
}

impl WellGrid {
    /// Absolute x/y centre of the well in `row` and `column` (0-based).
    pub fn centre(&self, row: u32, column: u32) -> [f64; 2] {
        [
            self.a1[0] + f64::from(column) * self.pitch[0],
            self.a1[1] - f64::from(row) * self.pitch[1],
        ]
    }
}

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
    /// The object's wells, if it has any. Default: no object has wells.
    fn wells(&self, _object: ObjectHandle) -> Option<WellGrid> {
        None
    }
    /// How far the body's lowest point (its box grown by its clearance, a tip it carries, the
    /// bodies riding on it) lies below its origin on z: a well height (`z=bottom+2mm`) places that
    /// point. Default 0.
    fn depth_below_origin(&self, _body: BodyHandle) -> f64 {
        0.0
    }
    /// Where `move body to plate_1:A1` puts the well's centre, relative to the body's origin on x
    /// and y: 0 for a channel; for a multi-channel head (the MCA96), or a body carrying one, the
    /// offset of its A1 tip, so the head's A1 tip goes over the well and its grid over the
    /// labware. Default 0.
    fn well_offset(&self, _body: BodyHandle) -> [f64; 2] {
        [0.0, 0.0]
    }
    /// The least distance on y between the origins of `rear` and of `front` standing in front of
    /// it (their boxes and clearances just touching), for spreading channels over a column
    /// (`move liha/1-8 to plate_1:A1`). Default 0.
    fn min_spacing(&self, _rear: BodyHandle, _front: BodyHandle) -> f64 {
        0.0
    }
    /// The largest distance on y between the origins of `rear` and of `front` in front of it
    /// (the LiHa's 38 mm), which a spread keeps to. Default: no limit (infinity).
    fn max_spacing(&self, _rear: BodyHandle, _front: BodyHandle) -> f64 {
        f64::INFINITY
    }
    /// Whether the body is, or carries, a pipetting channel that takes tips (`take liha/1
    /// tips200_1:A1`). Default: none is.
    fn takes_tips(&self, _body: BodyHandle) -> bool {
        false
    }
    /// Whether the body's channel has a tip on. Default: no.
    fn has_tip(&self, _body: BodyHandle) -> bool {
        false
    }
    /// For a multi-channel head that takes its tips from racks (the MCA96, or a body carrying
    /// it): its tip grid as `([rows, columns], pitch)`. Such a head takes and drops a whole rack's
    /// tips at once (`take mca96/1 mca_tips_1`, no spot: its A1 tip over the rack's A1). `None`
    /// (the default) for channels, fixed-tip heads and other bodies.
    fn head_tips(&self, _body: BodyHandle) -> Option<([u32; 2], [f64; 2])> {
        None
    }
    /// A spot of a tip rack: `Some(true)` when it holds a tip, `Some(false)` when it is empty,
    /// `None` when the object holds no tips (a plate, a waste). Default: `None`.
    fn tip_spot(&self, _object: ObjectHandle, _row: u32, _column: u32) -> Option<bool> {
        None
    }
    /// Whether [`Catalogue::has_tip`] and [`Catalogue::tip_spot`]'s full or empty answers are
    /// known; when not (a script checked before it runs), tip statements are checked for names
    /// and wells only. Default: known.
    fn tip_state_known(&self) -> bool {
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
    fn wells(&self, object: ObjectHandle) -> Option<WellGrid> {
        (**self).wells(object)
    }
    fn depth_below_origin(&self, body: BodyHandle) -> f64 {
        (**self).depth_below_origin(body)
    }
    fn min_spacing(&self, rear: BodyHandle, front: BodyHandle) -> f64 {
        (**self).min_spacing(rear, front)
    }
    fn well_offset(&self, body: BodyHandle) -> [f64; 2] {
        (**self).well_offset(body)
    }
    fn max_spacing(&self, rear: BodyHandle, front: BodyHandle) -> f64 {
        (**self).max_spacing(rear, front)
    }
    fn takes_tips(&self, body: BodyHandle) -> bool {
        (**self).takes_tips(body)
    }
    fn has_tip(&self, body: BodyHandle) -> bool {
        (**self).has_tip(body)
    }
    fn head_tips(&self, body: BodyHandle) -> Option<([u32; 2], [f64; 2])> {
        (**self).head_tips(body)
    }
    fn tip_spot(&self, object: ObjectHandle, row: u32, column: u32) -> Option<bool> {
        (**self).tip_spot(object, row, column)
    }
    fn tip_state_known(&self) -> bool {
        (**self).tip_state_known()
    }
}
