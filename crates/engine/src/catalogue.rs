//! The scene seen through the request language's [`Catalogue`] seam.

use gantry_dsl::{
    parse, resolve, BodyHandle, Catalogue, MoveRequests, ObjectHandle, RequestConfig, RequestError,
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

    #[inline]
    fn valid_body(&self, b: BodyHandle) -> Option<BodyId> {
        ((b.0 as usize) < self.scene.bodies.len()).then_some(BodyId(b.0))
    }
}

// `#[inline]` on the look-ups a resolve makes every time: the resolver is generic over its
// catalogue, so they can be inlined into it across the crate boundary.
impl Catalogue for SceneCatalogue<'_> {
    #[inline]
    fn body(&self, name: &str) -> Option<BodyHandle> {
        self.scene.body_id(name).map(|b| BodyHandle(b.0))
    }

    fn body_names(&self) -> Vec<String> {
        self.scene.bodies.iter().map(|b| b.id.clone()).collect()
    }

    #[inline]
    fn object(&self, name: &str) -> Option<ObjectHandle> {
        self.scene.object_id(name).map(|o| ObjectHandle(o.0))
    }

    fn object_names(&self) -> Vec<String> {
        self.scene.objects.iter().map(|o| o.id.clone()).collect()
    }

    #[inline]
    fn movable_axes(&self, body: BodyHandle) -> [bool; 3] {
        let Some(b) = self.valid_body(body) else {
            return [false; 3];
        };
        // Movable = the body or one of its ancestors owns the axis (§2.4.3); one walk up the
        // chain answers all three axes.
        let mut movable = [false; 3];
        for c in self.scene.chain(b) {
            let owner = self.scene.body(c);
            for a in Axis::ALL {
                movable[a.index()] |= owner.axis(a).is_some();
            }
        }
        movable
    }

    #[inline]
    fn position(&self, body: BodyHandle) -> [f64; 3] {
        self.valid_body(body)
            .map_or([f64::NAN; 3], |b| self.scene.absolute_origin(b, self.state))
    }

    #[inline]
    fn reach(&self, body: BodyHandle, axis: Axis) -> [f64; 2] {
        self.valid_body(body).map_or([f64::NAN; 2], |b| {
            self.scene.body(b).merged_range[axis.index()]
        })
    }

    #[inline]
    fn is_gripper(&self, body: BodyHandle) -> bool {
        self.valid_body(body)
            .is_some_and(|b| self.scene.body(b).gripper)
    }

    #[inline]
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
    config: &RequestConfig,
) -> Result<MoveRequests, RequestError> {
    resolve(&parse(text)?, text, catalogue, config)
}
