//! The scene seen through the request language's [`Catalogue`] seam.

use gantry_dsl::{
    parse, resolve, BodyHandle, Catalogue, MoveRequests, ObjectHandle, RequestConfig, RequestError,
    WellGrid,
};
use gantry_geometry::{Aabb, Axis, BodyId, ObjectId, OpeningIndex, Scene, State};

/// A scene in a given state, as a catalogue of devices and objects for [`gantry_dsl::resolve`].
///
/// Handles are the scene's indices: `BodyHandle(i)` is `BodyId(i)`, `ObjectHandle(i)` is `ObjectId(i)`.
#[derive(Clone, Copy, Debug)]
pub struct SceneCatalogue<'a> {
    scene: &'a Scene,
    state: &'a State,
    /// Where objects are, by index, where it differs from the scene (moved by a gripper or from
    /// outside); `None` entries and a missing list mean the scene's box.
    boxes: Option<&'a [Option<Aabb>]>,
    /// How far below each body's box a tip reaches (issue 17), by body index; missing = no tips.
    tips: Option<&'a [f64]>,
    /// Tip spots emptied or filled since the start, in order (the latest entry for a spot wins).
    spots: &'a [(ObjectId, OpeningIndex, bool)],
}

impl<'a> SceneCatalogue<'a> {
    /// A catalogue of `scene` whose positions come from `state`.
    pub fn new(scene: &'a Scene, state: &'a State) -> Self {
        SceneCatalogue {
            scene,
            state,
            boxes: None,
            tips: None,
            spots: &[],
        }
    }

    /// The same catalogue with objects where `boxes` puts them (by object index; `None` = the
    /// scene's box): wells are addressed where their labware is now.
    pub fn with_object_boxes(mut self, boxes: &'a [Option<Aabb>]) -> Self {
        self.boxes = Some(boxes);
        self
    }

    /// The same catalogue with tips on channels — `extension[i]` is how far below body `i`'s box
    /// its tip reaches (0 = none) — and tip spots emptied or filled: `(rack, spot, holds a tip)`
    /// in order, the latest entry for a spot winning (a spot without one holds its rack's tip).
    pub fn with_tips(
        mut self,
        extension: &'a [f64],
        spots: &'a [(ObjectId, OpeningIndex, bool)],
    ) -> Self {
        self.tips = Some(extension);
        self.spots = spots;
        self
    }

    /// The box of object `i` as this catalogue sees it.
    fn object_box(&self, i: usize) -> Option<Aabb> {
        let moved = self.boxes.and_then(|b| b.get(i).copied().flatten());
        moved.or_else(|| self.scene.objects.get(i).map(|o| o.aabb))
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

    fn wells(&self, object: ObjectHandle) -> Option<WellGrid> {
        let i = object.0 as usize;
        let grid = self.scene.objects.get(i)?.openings?;
        let aabb = self.object_box(i)?;
        let a1 = grid.centre(&aabb, gantry_geometry::OpeningIndex { row: 0, column: 0 });
        let above = |h: Option<f64>| h.map(|h| aabb.min[2] + h);
        Some(WellGrid {
            rows: grid.rows,
            columns: grid.columns,
            pitch: grid.pitch,
            a1,
            bottom: grid.bottom_z(&aabb),
            top: aabb.max[2],
            footprint: grid.footprint,
            start: above(grid.heights.start),
            dispense: above(grid.heights.dispense),
            travel: above(grid.heights.travel),
        })
    }

    fn depth_below_origin(&self, body: BodyHandle) -> f64 {
        let Some(b) = self.valid_body(body) else {
            return 0.0;
        };
        let origin = self.scene.absolute_origin(b, self.state)[2];
        let tip = |d: BodyId| {
            self.tips
                .and_then(|t| t.get(d.index()).copied())
                .unwrap_or(0.0)
        };
        let lowest = self
            .scene
            .body_ids()
            .filter(|d| *d == b || self.scene.chain(*d).any(|c| c == b))
            .map(|d| {
                let x = self.scene.body(d);
                self.scene.absolute_origin(d, self.state)[2] + x.shape.min[2] - x.clearance - tip(d)
            })
            .fold(origin, f64::min);
        origin - lowest
    }

    fn well_offset(&self, body: BodyHandle) -> [f64; 2] {
        let Some(b) = self.valid_body(body) else {
            return [0.0, 0.0];
        };
        let Some((head, tips)) = crate::tips::tip_grid_of(self.scene, b) else {
            return [0.0, 0.0];
        };
        let at = |d: BodyId| self.scene.absolute_origin(d, self.state);
        let (h, o) = (at(head), at(b));
        [h[0] + tips.first[0] - o[0], h[1] + tips.first[1] - o[1]]
    }

    fn takes_tips(&self, body: BodyHandle) -> bool {
        self.valid_body(body)
            .is_some_and(|b| crate::tips::tip_taker_of(self.scene, b).is_some())
    }

    fn head_tips(&self, body: BodyHandle) -> Option<([u32; 2], [f64; 2])> {
        let b = self.valid_body(body)?;
        let c = crate::tips::tip_taker_of(self.scene, b)?;
        let g = self.scene.body(c).tip_grid?;
        Some(([g.rows, g.columns], g.pitch))
    }

    fn has_tip(&self, body: BodyHandle) -> bool {
        let Some(c) = self
            .valid_body(body)
            .and_then(|b| crate::tips::tip_taker_of(self.scene, b))
        else {
            return false;
        };
        self.tips
            .and_then(|t| t.get(c.index()))
            .is_some_and(|e| *e > 0.0)
    }

    fn tip_spot(&self, object: ObjectHandle, row: u32, column: u32) -> Option<bool> {
        let o = self.scene.objects.get(object.0 as usize)?;
        o.openings?.tip?;
        let at = OpeningIndex { row, column };
        let changed = self
            .spots
            .iter()
            .rev()
            .find(|(k, s, _)| k.0 == object.0 && *s == at)
            .map(|(_, _, full)| *full);
        Some(changed.unwrap_or(true))
    }

    fn max_spacing(&self, rear: BodyHandle, front: BodyHandle) -> f64 {
        let (Some(r), Some(f)) = (self.valid_body(rear), self.valid_body(front)) else {
            return f64::INFINITY;
        };
        // Siblings riding on a body that limits their spacing (the LiHa's channels).
        match (self.scene.body(r).parent, self.scene.body(f).parent) {
            (Some(p), Some(q)) if p == q => self.scene.body(p).max_spacing.unwrap_or(f64::INFINITY),
            _ => f64::INFINITY,
        }
    }

    fn min_spacing(&self, rear: BodyHandle, front: BodyHandle) -> f64 {
        let (Some(r), Some(f)) = (self.valid_body(rear), self.valid_body(front)) else {
            return 0.0;
        };
        // Their boxes (clearances included) touch on y when rear's bottom-y edge meets front's
        // top-y edge: rear.y + rear.min_y − c_r = front.y + front.max_y + c_f.
        let (a, b) = (self.scene.body(r), self.scene.body(f));
        (b.shape.max[1] + b.clearance) - (a.shape.min[1] - a.clearance)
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
