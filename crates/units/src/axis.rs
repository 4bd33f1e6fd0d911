//! The three Cartesian deck axes.
//!
//! Every crate names axes the same way, so the axis type lives in the vocabulary crate that all of them
//! already depend on. x runs along the shared rail to the right, y to the back, z up (scene convention).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A Cartesian axis of the deck frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Along the rail, to the right.
    X,
    /// Toward the back of the deck.
    Y,
    /// Up.
    Z,
}

impl Axis {
    /// All axes in index order.
    pub const ALL: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

    /// Index 0, 1, 2 for x, y, z: the position of this axis in `[f64; 3]` coordinates.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The axis with the given index, if it is 0, 1 or 2.
    pub const fn from_index(i: usize) -> Option<Axis> {
        match i {
            0 => Some(Axis::X),
            1 => Some(Axis::Y),
            2 => Some(Axis::Z),
            _ => None,
        }
    }

    /// Lower-case name as written in requests and scene files.
    pub const fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The text did not name an axis (`x`, `y` or `z`, any case).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseAxisError(pub String);

impl fmt::Display for ParseAxisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}` is not an axis; use x, y or z", self.0)
    }
}

impl std::error::Error for ParseAxisError {}

impl FromStr for Axis {
    type Err = ParseAxisError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "x" | "X" => Ok(Axis::X),
            "y" | "Y" => Ok(Axis::Y),
            "z" | "Z" => Ok(Axis::Z),
            _ => Err(ParseAxisError(s.to_owned())),
        }
    }
}
