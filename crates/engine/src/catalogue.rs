//! The scene seen through the request language's [`Catalogue`] seam.

use gantry_dsl::{
    parse, resolve, BodyHandle, Catalogue, MoveRequest, ObjectHandle, RequestError, ResolveConfig,
};
use gantry_geometry::{Axis, BodyId, ObjectId, Scene, State};

/// A scene in a given state, as a catalogue of devices and objects for [`gantry_dsl::resolve`].
///
/// Handles are the scene's indices: `BodyHandle(i)` is `BodyId(i)`, `ObjectHandle(i)` is `ObjectId(i)`.
#[derive(Clone, Copy, Debug)]
pub struct SceneCatalogue<'a> {
    scene: &'a Scene,
    state: &'a State,
}

impl<'a> SceneCatalogue<'a> {
    /// A catalogue of `scene` whose positions come from `state`.
    pub fn new(scene: &'a Scene, state: &'a State) -> Self {
        SceneCatalogue { scene, state }
    }

    /// The body behind a handle.
    pub fn body_id(handle: BodyHandle) -> BodyId {
        BodyId(handle.0)
    }

    /// The object behind a handle.
    pub fn object_id(handle: ObjectHandle) -> ObjectId {
        ObjectId(handle.0)
    }

    fn valid_body(&self, b: BodyHandle) -> Option<BodyId> {
        ((b.0 as usize) < self.scene.bodies.len()).then_some(BodyId(b.0))
    }
}

impl Catalogue for SceneCatalogue<'_> {
    fn body(&self, name: &str) -> Option<BodyHandle> {
        self.scene.body_id(name).map(|b| BodyHandle(b.0))
    }

    fn body_names(&self) -> Vec<String> {
        self.scene.bodies.iter().map(|b| b.id.clone()).collect()
    }

    fn object(&self, name: &str) -> Option<ObjectHandle> {
        self.scene.object_id(name).map(|o| ObjectHandle(o.0))
    }

    fn object_names(&self) -> Vec<String> {
        self.scene.objects.iter().map(|o| o.id.clone()).collect()
    }

    fn movable_axes(&self, body: BodyHandle) -> [bool; 3] {
        let Some(b) = self.valid_body(body) else {
            return [false; 3];
        };
        // Movable = the body or one of its ancestors owns the axis (§2.4.3).
        Axis::ALL.map(|a| {
            self.scene
                .chain(b)
                .any(|c| self.scene.body(c).axis(a).is_some())
        })
    }

    fn position(&self, body: BodyHandle) -> [f64; 3] {
        self.valid_body(body)
            .map_or([f64::NAN; 3], |b| self.scene.absolute_origin(b, self.state))
    }

    fn reach(&self, body: BodyHandle, axis: Axis) -> [f64; 2] {
        self.valid_body(body).map_or([f64::NAN; 2], |b| {
            self.scene.body(b).merged_range[axis.index()]
        })
    }

    fn is_gripper(&self, body: BodyHandle) -> bool {
        self.valid_body(body)
            .is_some_and(|b| self.scene.body(b).gripper)
    }

    fn is_movable(&self, object: ObjectHandle) -> bool {
        self.scene
            .objects
            .get(object.0 as usize)
            .is_some_and(|o| o.movable)
    }
}

/// Parses and resolves a request text against a scene catalogue in one call.
pub fn parse_request(
    text: &str,
    catalogue: &SceneCatalogue<'_>,
    config: &ResolveConfig,
) -> Result<Vec<MoveRequest>, RequestError> {
    resolve(&parse(text)?, text, catalogue, config)
}
