//! The scene: deck, passive objects and bodies with their own axes (thesis §2.1, §2.4.3, §3.1.13).
//!
//! Bodies form a forest: a body without parent rides the deck frame, a child rides its parent. A body's
//! absolute origin is its parent's absolute origin plus its mount plus its own axis values. Bodies are
//! stored parents-first, so one forward pass over [`Scene::bodies`] computes every absolute origin.

use gantry_units::Axis;
use serde::{Deserialize, Serialize};

use crate::{Aabb, OpeningGrid, TipGrid};

/// Index of a body in [`Scene::bodies`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct BodyId(pub u32);

impl BodyId {
    /// The index into [`Scene::bodies`].
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Index of a passive object in [`Scene::objects`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct ObjectId(pub u32);

impl ObjectId {
    /// The index into [`Scene::objects`].
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Kinematics of one own axis of a body (thesis §2.4.1 `kinematic_a`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisLimits {
    /// Allowed own-axis values `[min, max]`, relative to the body's mount.
    pub range: [f64; 2],
    /// Maximum speed (length per second), > 0.
    pub v_max: f64,
    /// Maximum acceleration and deceleration (length per second²), > 0.
    pub a_max: f64,
}

/// A movable body: an arm, a channel, a gripper (thesis "device").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// Identifier as used in requests, e.g. `liha/1`.
    pub id: String,
    /// The body it rides on; `None` = the deck frame.
    pub parent: Option<BodyId>,
    /// Its origin when its own axes are 0, relative to the parent's origin.
    pub mount: [f64; 3],
    /// Its box relative to its own origin (before clearance).
    pub shape: Aabb,
    /// Safety margin added on every side for collision checks (§2.4.6).
    pub clearance: f64,
    /// Own axes; `None` where the body has no motor on that axis.
    pub axes: [Option<AxisLimits>; 3],
    /// Own-axis values at home (0 on axes it does not own).
    pub home: [f64; 3],
    /// Whether it can take (grip) movable objects.
    pub gripper: bool,
    /// Whether it is a pipetting channel: it may enter an object's openings from straight above
    /// ([`OpeningGrid`]); every other body sees such an object as a solid box.
    #[serde(default)]
    pub channel: bool,
    /// A multi-channel head's tips (the MCA96): the body enters an object's openings with all of
    /// them at once ([`TipGrid`]); never together with `channel`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_grid: Option<TipGrid>,
    /// On a body carrying channels side by side on y (the LiHa): the largest distance on y
    /// between the origins of two neighbouring bodies riding on it, which a spread (`move
    /// liha/1-8 to …`) keeps to; `None` = no limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_spacing: Option<f64>,
    /// Reachable range of its absolute origin per axis: mounts along the chain plus the ranges of
    /// itself and every ancestor owning that axis (§2.4.3 Subaxes). Computed once at load.
    pub merged_range: [[f64; 2]; 3],
}

impl Body {
    /// Limits of an own axis, if it has one.
    pub fn axis(&self, axis: Axis) -> Option<&AxisLimits> {
        self.axes[axis.index()].as_ref()
    }

    /// Whether it may enter an object's openings at all: a channel or a body with tips.
    pub fn enters_openings(&self) -> bool {
        self.channel || self.tip_grid.is_some()
    }

    /// Whether this body, whose collision volume (shape grown by clearance, absolute) is
    /// `volume`, stands inside the openings of `grid` in the object whose box is `object` on x and
    /// y (z is not looked at): a channel's footprint strictly inside one opening, every tip of a
    /// tip grid strictly inside one; `false` for every other body.
    pub fn fits_openings(&self, grid: &OpeningGrid, object: &Aabb, volume: &Aabb) -> bool {
        if let Some(tips) = &self.tip_grid {
            let origin = [
                volume.min[0] - (self.shape.min[0] - self.clearance),
                volume.min[1] - (self.shape.min[1] - self.clearance),
            ];
            return grid.holds_tips(object, tips, origin, self.clearance);
        }
        self.channel && grid.containing(object, volume).is_some()
    }

    /// The collision box (shape grown by clearance) at a given absolute origin.
    pub fn volume_at(&self, origin: [f64; 3]) -> Aabb {
        self.shape.translated(origin).inflated(self.clearance)
    }
}

/// A passive object (labware, carrier, trough): static unless an outside actor changes it (§2.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Object {
    /// Identifier, e.g. `tiprack`.
    pub id: String,
    /// Absolute box.
    pub aabb: Aabb,
    /// Whether a gripper may take it (`take`, and the action-oriented `move a, b`).
    pub movable: bool,
    /// Its openings (wells, tip spots), relative to its box; `None` = a solid box for every body.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub openings: Option<OpeningGrid>,
}

/// Everything the engine knows about a deck: its bounds, passive objects and bodies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Human-readable name.
    pub name: String,
    /// Every body stays inside this box.
    pub deck: Aabb,
    /// Passive objects.
    pub objects: Vec<Object>,
    /// Bodies, parents before children.
    pub bodies: Vec<Body>,
}

/// Own-axis values of every body: the positional state of the deck (index = [`BodyId`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Per body, its own-axis values (0 on axes it does not own).
    pub axis_values: Vec<[f64; 3]>,
}

impl Scene {
    /// The body with this index.
    pub fn body(&self, id: BodyId) -> &Body {
        &self.bodies[id.index()]
    }

    /// Looks a body up by its identifier.
    pub fn body_id(&self, name: &str) -> Option<BodyId> {
        self.bodies
            .iter()
            .position(|b| b.id == name)
            .map(|i| BodyId(i as u32))
    }

    /// Looks an object up by its identifier.
    pub fn object_id(&self, name: &str) -> Option<ObjectId> {
        self.objects
            .iter()
            .position(|o| o.id == name)
            .map(|i| ObjectId(i as u32))
    }

    /// All body ids in storage (parents-first) order.
    pub fn body_ids(&self) -> impl Iterator<Item = BodyId> + '_ {
        (0..self.bodies.len() as u32).map(BodyId)
    }

    /// The chain from `id` up to its root: `id` first, then its parent, and so on.
    pub fn chain(&self, id: BodyId) -> impl Iterator<Item = BodyId> + '_ {
        std::iter::successors(Some(id), move |b| self.body(*b).parent)
    }

    /// True when `a` is `b`, an ancestor of `b` or a descendant of `b`. Such pairs never collide.
    pub fn related(&self, a: BodyId, b: BodyId) -> bool {
        self.chain(a).any(|x| x == b) || self.chain(b).any(|x| x == a)
    }

    /// The bodies of `id`'s chain that own `axis`, nearest first (itself, then ancestors). Moving `id`
    /// on an axis it does not own moves these (§2.4.3).
    pub fn owners(&self, id: BodyId, axis: Axis) -> Vec<BodyId> {
        self.chain(id)
            .filter(|b| self.body(*b).axis(axis).is_some())
            .collect()
    }

    /// The state with every body at home.
    pub fn home_state(&self) -> State {
        State {
            axis_values: self.bodies.iter().map(|b| b.home).collect(),
        }
    }

    /// Absolute origin of `id` for the given own-axis values of every body.
    pub fn absolute_origin(&self, id: BodyId, state: &State) -> [f64; 3] {
        let mut o = [0.0; 3];
        for b in self.chain(id) {
            let body = self.body(b);
            let v = state.axis_values[b.index()];
            for i in 0..3 {
                o[i] += body.mount[i] + v[i];
            }
        }
        o
    }

    /// Collision volume of `id` (shape + clearance) in the given state.
    pub fn volume(&self, id: BodyId, state: &State) -> Aabb {
        self.body(id).volume_at(self.absolute_origin(id, state))
    }

    /// Computes [`Body::merged_range`] for every body from mounts and ranges (bodies must be
    /// parents-first). Called by the loader; call it again after editing bodies by hand.
    pub fn compute_merged_ranges(&mut self) {
        for i in 0..self.bodies.len() {
            let parent = self.bodies[i]
                .parent
                .map(|p| self.bodies[p.index()].merged_range);
            let body = &self.bodies[i];
            let mut merged = [[0.0; 2]; 3];
            for (a, m) in merged.iter_mut().enumerate() {
                let base = parent.map(|p| p[a]).unwrap_or([0.0, 0.0]);
                let own = body.axes[a].map(|l| l.range).unwrap_or([0.0, 0.0]);
                *m = [
                    base[0] + body.mount[a] + own[0],
                    base[1] + body.mount[a] + own[1],
                ];
            }
            self.bodies[i].merged_range = merged;
        }
    }
}
