//! Unit names, their dimensions and the engine's internal calculation unit.

use std::fmt;

use serde::{Deserialize, Serialize};

/// The physical dimension of a quantity; used by validation to reject e.g. `x=5ml`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dimension {
    /// Length (positions, distances).
    Length,
    /// Volume (liquids).
    Volume,
    /// Length per second.
    Speed,
    /// Length per second squared.
    Acceleration,
}

impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Dimension::Length => "length",
            Dimension::Volume => "volume",
            Dimension::Speed => "speed",
            Dimension::Acceleration => "acceleration",
        })
    }
}

/// Metric length units (thesis §9.2: km, m, dm, cm, mm, µm).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    /// Kilometre.
    Km,
    /// Metre.
    M,
    /// Decimetre.
    Dm,
    /// Centimetre.
    Cm,
    /// Millimetre.
    Mm,
    /// Micrometre (`um` or `µm`).
    Um,
}

impl LengthUnit {
    /// All length units, largest first.
    pub const ALL: [LengthUnit; 6] = [
        LengthUnit::Km,
        LengthUnit::M,
        LengthUnit::Dm,
        LengthUnit::Cm,
        LengthUnit::Mm,
        LengthUnit::Um,
    ];

    /// How many metres one of this unit is.
    pub const fn metres(self) -> f64 {
        match self {
            LengthUnit::Km => 1e3,
            LengthUnit::M => 1.0,
            LengthUnit::Dm => 1e-1,
            LengthUnit::Cm => 1e-2,
            LengthUnit::Mm => 1e-3,
            LengthUnit::Um => 1e-6,
        }
    }

    /// The conventional symbol (`µm` for micrometres).
    pub const fn symbol(self) -> &'static str {
        match self {
            LengthUnit::Km => "km",
            LengthUnit::M => "m",
            LengthUnit::Dm => "dm",
            LengthUnit::Cm => "cm",
            LengthUnit::Mm => "mm",
            LengthUnit::Um => "µm",
        }
    }

    /// Parses a length symbol; both `um` and `µm` (micro sign or Greek mu) are micrometres.
    #[inline]
    pub fn parse(s: &str) -> Option<LengthUnit> {
        Some(match s {
            "km" => LengthUnit::Km,
            "m" => LengthUnit::M,
            "dm" => LengthUnit::Dm,
            "cm" => LengthUnit::Cm,
            "mm" => LengthUnit::Mm,
            "um" | "\u{b5}m" | "\u{3bc}m" => LengthUnit::Um,
            _ => return None,
        })
    }
}

impl fmt::Display for LengthUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

/// Metric volume units (thesis grammar V → ul | ml | cl | l).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VolumeUnit {
    /// Litre.
    L,
    /// Centilitre.
    Cl,
    /// Millilitre.
    Ml,
    /// Microlitre (`ul` or `µl`).
    Ul,
}

impl VolumeUnit {
    /// How many litres one of this unit is.
    pub const fn litres(self) -> f64 {
        match self {
            VolumeUnit::L => 1.0,
            VolumeUnit::Cl => 1e-2,
            VolumeUnit::Ml => 1e-3,
            VolumeUnit::Ul => 1e-6,
        }
    }

    /// The conventional symbol (`µl` for microlitres).
    pub const fn symbol(self) -> &'static str {
        match self {
            VolumeUnit::L => "l",
            VolumeUnit::Cl => "cl",
            VolumeUnit::Ml => "ml",
            VolumeUnit::Ul => "µl",
        }
    }

    /// Parses a volume symbol; both `ul` and `µl` are microlitres.
    pub fn parse(s: &str) -> Option<VolumeUnit> {
        Some(match s {
            "l" => VolumeUnit::L,
            "cl" => VolumeUnit::Cl,
            "ml" => VolumeUnit::Ml,
            "ul" | "\u{b5}l" | "\u{3bc}l" => VolumeUnit::Ul,
            _ => return None,
        })
    }
}

impl fmt::Display for VolumeUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

/// A unit as written after a number in a request: its dimension plus the length or volume unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum UnitSpec {
    /// `mm`, `cm`, …
    Length(LengthUnit),
    /// `ml`, `ul`, …
    Volume(VolumeUnit),
    /// `mm/s`, `cm/s`, …
    Speed(LengthUnit),
    /// `mm/s^2`, `mm/s2`, `mm/s²`, and the thesis' spelling `mm^2` (Listing 3.1: `accel=2cm^2`).
    Acceleration(LengthUnit),
}

impl UnitSpec {
    /// Parses a unit symbol; `None` if the text is no unit this language knows. Inlined (the
    /// request parser calls it for every unit it reads): a plain length unit is one match.
    #[inline]
    pub fn parse(s: &str) -> Option<UnitSpec> {
        if let Some(u) = LengthUnit::parse(s) {
            return Some(UnitSpec::Length(u));
        }
        if let Some(u) = VolumeUnit::parse(s) {
            return Some(UnitSpec::Volume(u));
        }
        for suffix in ["/s^2", "/s2", "/s\u{b2}", "/s/s", "^2", "\u{b2}"] {
            if let Some(l) = s.strip_suffix(suffix).and_then(LengthUnit::parse) {
                return Some(UnitSpec::Acceleration(l));
            }
        }
        s.strip_suffix("/s")
            .and_then(LengthUnit::parse)
            .map(UnitSpec::Speed)
    }

    /// The dimension this unit measures.
    pub const fn dimension(self) -> Dimension {
        match self {
            UnitSpec::Length(_) => Dimension::Length,
            UnitSpec::Volume(_) => Dimension::Volume,
            UnitSpec::Speed(_) => Dimension::Speed,
            UnitSpec::Acceleration(_) => Dimension::Acceleration,
        }
    }
}

impl fmt::Display for UnitSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            UnitSpec::Length(u) => write!(f, "{u}"),
            UnitSpec::Volume(u) => write!(f, "{u}"),
            UnitSpec::Speed(u) => write!(f, "{u}/s"),
            UnitSpec::Acceleration(u) => write!(f, "{u}/s^2"),
        }
    }
}

/// The engine's internal calculation unit (§16.2.5): every quantity is turned into a plain `f64` in
/// this unit once, at the system boundary, and all planning runs on those numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct InternalUnits {
    /// The unit of positions and distances; speeds are this unit per second, accelerations per second².
    pub length: LengthUnit,
}

impl Default for InternalUnits {
    /// Millimetres, the unit of scene files.
    fn default() -> Self {
        InternalUnits {
            length: LengthUnit::Mm,
        }
    }
}

impl InternalUnits {
    /// A length as an internal number.
    pub fn length(&self, l: crate::Length) -> f64 {
        l.in_unit(self.length)
    }

    /// A speed as internal length units per second.
    pub fn speed(&self, s: crate::Speed) -> f64 {
        s.in_unit(self.length)
    }

    /// An acceleration as internal length units per second².
    pub fn acceleration(&self, a: crate::Acceleration) -> f64 {
        a.in_unit(self.length)
    }

    /// An internal number back to a typed length.
    pub fn to_length(&self, v: f64) -> crate::Length {
        crate::Length::new(v, self.length)
    }
}
