//! Openings of labware: the wells of a plate, the spots of a tip rack, the one long well of a trough
//! (issue 17). An object with an [`OpeningGrid`] is still a solid box for every body except a
//! *channel* ([`crate::Body::channel`]), which may enter an opening from straight above.
//!
//! The grid is stored relative to the object's box, so it follows the object when a gripper moves
//! it: opening `(row, column)` has its centre `first[0] + column · pitch[0]` right of the box's left
//! (min x) edge and `first[1] + row · pitch[1]` in front of its rear (max y) edge — the SBS/EVOware
//! convention of the data file (`A1_from_left`, `A1_from_rear_edge`): row A is the rear-most row,
//! rows advance to the front (−y), columns to the right (+x). Heights are above the box's bottom
//! (min z), like EVOware's heights above the carrier site.
//!
//! The rule a channel obeys, decided by detection and by the independent checker: a channel's box
//! that overlaps the object collides unless its x/y footprint lies strictly inside one opening's
//! footprint (touching a wall collides), its bottom is at or above the opening's bottom, and it
//! moves on z alone while it overlaps the object.
//!
//! A multi-channel head (the MCA96) is one body with a [`TipGrid`]: rows × columns of tips at a
//! pitch, whose box is the block of its tips. It obeys the same rule with every tip in place of the
//! channel's footprint: it may overlap such an object only while every tip's footprint lies strictly
//! inside an opening, its bottom (the tips' ends) at or above the openings' bottom, resting on x/y.

use serde::{Deserialize, Serialize};

use crate::Aabb;

/// How far (in the internal unit) below the openings' bottom a body's lowest point may be and
/// still count as resting on it: the rounding of the sums of mounts and axis values (`z=bottom`
/// on the default deck lands 1.4e-14 below it), far below the checker's 1e-6.
pub const BOTTOM_SLACK: f64 = 1e-9;

/// The largest number of rows a grid may have: every row gets one letter, `A` … `Z`.
pub const MAX_OPENING_ROWS: u32 = 26;

/// Named heights of a labware type, above the object's bottom (EVOware's `z_start`, `z_dispense`,
/// `z_travel`, converted to heights above the site); each optional.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LabwareHeights {
    /// Where a channel starts a liquid search or aspiration (EVOware Z-start).
    pub start: Option<f64>,
    /// Where a channel dispenses (EVOware Z-dispense).
    pub dispense: Option<f64>,
    /// Where a channel travels over the labware (EVOware Z-travel).
    pub travel: Option<f64>,
}

/// The disposable tip each opening of a tip rack holds at the start (issue 17): a channel that
/// takes one is longer by [`TipSpec::extension`] from then on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TipSpec {
    /// The tip's length (the data file's `tip_length`).
    pub length: f64,
    /// How far the channel's cone goes into the tip (`fitting_depth`).
    pub fitting_depth: f64,
}

impl TipSpec {
    /// How far the tip reaches below the channel's end: length minus fitting depth.
    pub fn extension(&self) -> f64 {
        self.length - self.fitting_depth
    }
}

/// A rows × columns grid of equal openings in an object (wells, tip spots, a trough's well).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OpeningGrid {
    /// Number of rows (`A` is the rear-most), 1 ..= [`MAX_OPENING_ROWS`].
    pub rows: u32,
    /// Number of columns (`1` is the left-most), ≥ 1.
    pub columns: u32,
    /// Centre-to-centre distance `[along x between columns, along y between rows]`.
    pub pitch: [f64; 2],
    /// Centre of opening A1: `[from the box's left edge, from the box's rear edge]`.
    pub first: [f64; 2],
    /// Size of each opening's footprint `[x, y]` (≤ pitch where there is more than one opening).
    pub footprint: [f64; 2],
    /// Height of the openings' bottom above the box's bottom (the lowest a channel may go).
    pub bottom: f64,
    /// Named heights above the box's bottom.
    #[serde(default)]
    pub heights: LabwareHeights,
    /// A tip rack: the tip every opening holds at the start (`None`: wells, troughs, a waste).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip: Option<TipSpec>,
}

/// The tips of a multi-channel head (the MCA96's 8 × 12 at 9 mm, issue 17): a body with a tip grid
/// enters an object's openings with all its tips at once. Rows advance to the front (−y) from `A`,
/// columns to the right (+x) from `1`, as in an [`OpeningGrid`]; `first` is relative to the body's
/// origin. Its box (loading checks this) is on x and y exactly the block its tips span.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TipGrid {
    /// Number of rows (`A` is the rear-most), 1 ..= [`MAX_OPENING_ROWS`].
    pub rows: u32,
    /// Number of columns (`1` is the left-most), ≥ 1.
    pub columns: u32,
    /// Centre-to-centre distance `[along x between columns, along y between rows]`.
    pub pitch: [f64; 2],
    /// Centre of tip A1 relative to the body's origin `[x, y]`.
    pub first: [f64; 2],
    /// Size of each tip's footprint `[x, y]` (before the body's clearance).
    pub footprint: [f64; 2],
    /// Whether the head takes its tips from racks (`take mca96/1 mca_tips_1`, a whole rack at
    /// once) and drops them (`free mca96/1 …`): the body is then the block of its bare cones and a
    /// tip lengthens it as one on a channel does. `false`: the tips are fixed on the head and the
    /// body is the tips' block.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub takes_tips: bool,
}

impl TipGrid {
    /// Absolute x/y centre of tip `at` for a body whose absolute origin is `origin`.
    pub fn centre(&self, origin: [f64; 2], at: OpeningIndex) -> [f64; 2] {
        [
            origin[0] + self.first[0] + f64::from(at.column) * self.pitch[0],
            origin[1] + self.first[1] - f64::from(at.row) * self.pitch[1],
        ]
    }

    /// The x/y footprint of tip `at` grown by `clearance` (z is left 0..0).
    pub fn tip_box(&self, origin: [f64; 2], at: OpeningIndex, clearance: f64) -> Aabb {
        let [cx, cy] = self.centre(origin, at);
        let [hw, hd] = [
            self.footprint[0] / 2.0 + clearance,
            self.footprint[1] / 2.0 + clearance,
        ];
        Aabb {
            min: [cx - hw, cy - hd, 0.0],
            max: [cx + hw, cy + hd, 0.0],
        }
    }

    /// The x/y block all tips span, relative to the body's origin: `[[min x, min y], [max x,
    /// max y]]`.
    pub fn block(&self) -> [[f64; 2]; 2] {
        let last = OpeningIndex {
            row: self.rows.saturating_sub(1),
            column: self.columns.saturating_sub(1),
        };
        let [ax, ay] = self.centre([0.0, 0.0], OpeningIndex { row: 0, column: 0 });
        let [lx, ly] = self.centre([0.0, 0.0], last);
        let [hw, hd] = [self.footprint[0] / 2.0, self.footprint[1] / 2.0];
        [[ax - hw, ly - hd], [lx + hw, ay + hd]]
    }

    /// Every tip position, row by row.
    pub fn indices(&self) -> impl Iterator<Item = OpeningIndex> + '_ {
        (0..self.rows)
            .flat_map(move |row| (0..self.columns).map(move |column| OpeningIndex { row, column }))
    }
}

/// One opening of a grid: row (0 = `A`) and column (0 = `1`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct OpeningIndex {
    /// Row, 0-based (0 = `A`, the rear-most).
    pub row: u32,
    /// Column, 0-based (0 = `1`, the left-most).
    pub column: u32,
}

impl OpeningIndex {
    /// The well name, `A1` … `Z<n>`.
    ///
    /// ```
    /// use gantry_geometry::OpeningIndex;
    /// assert_eq!(OpeningIndex { row: 7, column: 11 }.name(), "H12");
    /// ```
    pub fn name(&self) -> String {
        let letter = char::from(b'A' + (self.row.min(MAX_OPENING_ROWS - 1) as u8));
        format!("{letter}{}", self.column + 1)
    }

    /// Parses a well name (`A1`, `p24`; letter case does not matter, no leading zeros); `None` when
    /// it is not a well name at all. Whether the grid has that opening is [`OpeningGrid::index`]'s
    /// question.
    ///
    /// ```
    /// use gantry_geometry::OpeningIndex;
    /// assert_eq!(OpeningIndex::parse("P24"), Some(OpeningIndex { row: 15, column: 23 }));
    /// assert_eq!(OpeningIndex::parse("A0"), None);
    /// assert_eq!(OpeningIndex::parse("A01"), None);
    /// ```
    pub fn parse(name: &str) -> Option<OpeningIndex> {
        let mut chars = name.chars();
        let letter = chars.next()?.to_ascii_uppercase();
        if !letter.is_ascii_uppercase() {
            return None;
        }
        let digits = chars.as_str();
        if digits.is_empty()
            || digits.len() > 9
            || digits.starts_with('0')
            || !digits.chars().all(|c| c.is_ascii_digit())
        {
            return None;
        }
        let column: u32 = digits.parse().ok()?;
        Some(OpeningIndex {
            row: u32::from(letter as u8 - b'A'),
            column: column - 1,
        })
    }
}

impl OpeningGrid {
    /// Every opening, row by row.
    pub fn indices(&self) -> impl Iterator<Item = OpeningIndex> + '_ {
        (0..self.rows)
            .flat_map(move |row| (0..self.columns).map(move |column| OpeningIndex { row, column }))
    }

    /// Number of openings.
    pub fn len(&self) -> usize {
        self.rows as usize * self.columns as usize
    }

    /// True when the grid has no opening (a loaded scene never has such a grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The opening named `name`, if the grid has it.
    pub fn index(&self, name: &str) -> Option<OpeningIndex> {
        OpeningIndex::parse(name).filter(|i| i.row < self.rows && i.column < self.columns)
    }

    /// Absolute x/y centre of opening `at` in an object whose box is `object`.
    pub fn centre(&self, object: &Aabb, at: OpeningIndex) -> [f64; 2] {
        [
            object.min[0] + self.first[0] + f64::from(at.column) * self.pitch[0],
            object.max[1] - self.first[1] - f64::from(at.row) * self.pitch[1],
        ]
    }

    /// Absolute z of the openings' bottom in an object whose box is `object`.
    pub fn bottom_z(&self, object: &Aabb) -> f64 {
        object.min[2] + self.bottom
    }

    /// The prism of opening `at` (its footprint, from its bottom to the object's top), absolute.
    pub fn opening_box(&self, object: &Aabb, at: OpeningIndex) -> Aabb {
        let [cx, cy] = self.centre(object, at);
        let [hw, hd] = [self.footprint[0] / 2.0, self.footprint[1] / 2.0];
        Aabb {
            min: [cx - hw, cy - hd, self.bottom_z(object)],
            max: [cx + hw, cy + hd, object.max[2]],
        }
    }

    /// The opening whose footprint contains `footprint`'s x/y extent strictly (no shared wall), in an
    /// object whose box is `object`; `None` when there is none. z is not looked at.
    pub fn containing(&self, object: &Aabb, footprint: &Aabb) -> Option<OpeningIndex> {
        // Openings are no wider than the pitch, so only the one nearest the footprint's centre can
        // contain it.
        let nearest = |centre: f64, origin: f64, pitch: f64, count: u32| -> Option<u32> {
            let k = ((centre - origin) / pitch).round();
            (k >= 0.0 && k < f64::from(count)).then_some(k as u32)
        };
        let cx = (footprint.min[0] + footprint.max[0]) / 2.0;
        let cy = (footprint.min[1] + footprint.max[1]) / 2.0;
        let column = nearest(
            cx,
            object.min[0] + self.first[0],
            self.pitch[0],
            self.columns,
        )?;
        let row = nearest(object.max[1] - self.first[1], cy, self.pitch[1], self.rows)?;
        let at = OpeningIndex { row, column };
        let b = self.opening_box(object, at);
        (b.min[0] < footprint.min[0]
            && footprint.max[0] < b.max[0]
            && b.min[1] < footprint.min[1]
            && footprint.max[1] < b.max[1])
            .then_some(at)
    }

    /// Whether every tip of `tips` (each grown by `clearance`), on a body whose absolute origin is
    /// `origin` (x, y), lies strictly inside an opening of this grid in an object whose box is
    /// `object` (several tips may share one opening: a trough). z is not looked at.
    pub fn holds_tips(
        &self,
        object: &Aabb,
        tips: &TipGrid,
        origin: [f64; 2],
        clearance: f64,
    ) -> bool {
        tips.indices().all(|at| {
            self.containing(object, &tips.tip_box(origin, at, clearance))
                .is_some()
        })
    }
}
