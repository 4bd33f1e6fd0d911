//! Axis-aligned boxes: the collision volume of every body and object (thesis §2.1: "moveable objects
//! are built in a cubicle shape").

use gantry_units::Axis;
use serde::{Deserialize, Serialize};

/// An axis-aligned box given by its minimum and maximum corner.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Minimum corner (front-left-bottom).
    pub min: [f64; 3],
    /// Maximum corner (back-right-top).
    pub max: [f64; 3],
}

impl Aabb {
    /// The box between two corners, given in any order per axis.
    pub fn from_corners(a: [f64; 3], b: [f64; 3]) -> Aabb {
        let mut min = [0.0; 3];
        let mut max = [0.0; 3];
        for i in 0..3 {
            min[i] = a[i].min(b[i]);
            max[i] = a[i].max(b[i]);
        }
        Aabb { min, max }
    }

    /// The box moved by `offset`.
    pub fn translated(&self, offset: [f64; 3]) -> Aabb {
        let mut b = *self;
        for i in 0..3 {
            b.min[i] += offset[i];
            b.max[i] += offset[i];
        }
        b
    }

    /// The box grown by `margin` on every side (safety clearance, thesis §2.4.6).
    pub fn inflated(&self, margin: f64) -> Aabb {
        let mut b = *self;
        for i in 0..3 {
            b.min[i] -= margin;
            b.max[i] += margin;
        }
        b
    }

    /// The smallest box containing this one and `other` (e.g. the box around several bodies, to
    /// cull before testing each).
    ///
    /// ```
    /// use gantry_geometry::Aabb;
    /// let a = Aabb::from_corners([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
    /// let b = Aabb::from_corners([2.0, -1.0, 0.5], [3.0, 0.5, 0.7]);
    /// assert_eq!(a.union(&b), Aabb::from_corners([0.0, -1.0, 0.0], [3.0, 1.0, 1.0]));
    /// ```
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            min: std::array::from_fn(|i| self.min[i].min(other.min[i])),
            max: std::array::from_fn(|i| self.max[i].max(other.max[i])),
        }
    }

    /// Extent `[min, max]` on one axis.
    pub fn interval(&self, axis: Axis) -> [f64; 2] {
        [self.min[axis.index()], self.max[axis.index()]]
    }

    /// Size on every axis.
    pub fn size(&self) -> [f64; 3] {
        [
            self.max[0] - self.min[0],
            self.max[1] - self.min[1],
            self.max[2] - self.min[2],
        ]
    }

    /// Centre point ("balance point" in the thesis' test plan).
    pub fn center(&self) -> [f64; 3] {
        [
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
            0.5 * (self.min[2] + self.max[2]),
        ]
    }

    /// True when the interiors overlap. Boxes that only touch (share a face, edge or corner) do not
    /// collide: exactly bordering labware is normal on a deck.
    pub fn overlaps(&self, other: &Aabb) -> bool {
        (0..3).all(|i| self.min[i] < other.max[i] && other.min[i] < self.max[i])
    }

    /// True when `other` lies inside this box (borders included).
    pub fn contains(&self, other: &Aabb) -> bool {
        (0..3).all(|i| self.min[i] <= other.min[i] && other.max[i] <= self.max[i])
    }

    /// True when every coordinate is finite and `min <= max` on every axis.
    pub fn is_valid(&self) -> bool {
        (0..3).all(|i| {
            self.min[i].is_finite() && self.max[i].is_finite() && self.min[i] <= self.max[i]
        })
    }
}
