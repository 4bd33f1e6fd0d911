//! Typed quantities. Each stores its magnitude in SI base units (metres, litres, m/s, m/s²), so a
//! conversion between any two units is one multiplication and one division by exact powers of ten.

use serde::{Deserialize, Serialize};

use crate::{Dimension, LengthUnit, UnitSpec, VolumeUnit};

macro_rules! length_based {
    ($(#[$doc:meta])* $name:ident, $per:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
        pub struct $name {
            si: f64,
        }

        impl $name {
            /// A quantity of `value` in `unit` (per second powers implied by the type).
            pub fn new(value: f64, unit: LengthUnit) -> Self {
                Self { si: value * unit.metres() }
            }

            /// The magnitude expressed in `unit`.
            pub fn in_unit(self, unit: LengthUnit) -> f64 {
                self.si / unit.metres()
            }

            #[doc = concat!("The magnitude in metres", $per, ".")]
            pub fn si(self) -> f64 {
                self.si
            }
        }
    };
}

length_based!(
    /// A length or position.
    Length,
    ""
);
length_based!(
    /// A speed, length per second.
    Speed,
    " per second"
);
length_based!(
    /// An acceleration, length per second².
    Acceleration,
    " per second squared"
);

impl Length {
    /// Kilometres.
    pub fn km(v: f64) -> Self {
        Self::new(v, LengthUnit::Km)
    }
    /// Metres.
    pub fn m(v: f64) -> Self {
        Self::new(v, LengthUnit::M)
    }
    /// Decimetres.
    pub fn dm(v: f64) -> Self {
        Self::new(v, LengthUnit::Dm)
    }
    /// Centimetres.
    pub fn cm(v: f64) -> Self {
        Self::new(v, LengthUnit::Cm)
    }
    /// Millimetres.
    pub fn mm(v: f64) -> Self {
        Self::new(v, LengthUnit::Mm)
    }
    /// Micrometres.
    pub fn um(v: f64) -> Self {
        Self::new(v, LengthUnit::Um)
    }
}

/// A volume.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
pub struct Volume {
    litres: f64,
}

impl Volume {
    /// A volume of `value` in `unit`.
    pub fn new(value: f64, unit: VolumeUnit) -> Self {
        Volume {
            litres: value * unit.litres(),
        }
    }

    /// The magnitude expressed in `unit`.
    pub fn in_unit(self, unit: VolumeUnit) -> f64 {
        self.litres / unit.litres()
    }
}

/// Any quantity the request language can write, tagged with its dimension.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Quantity {
    /// A length.
    Length(Length),
    /// A volume.
    Volume(Volume),
    /// A speed.
    Speed(Speed),
    /// An acceleration.
    Acceleration(Acceleration),
}

impl Quantity {
    /// `value` written with `unit`.
    pub fn new(value: f64, unit: UnitSpec) -> Self {
        match unit {
            UnitSpec::Length(u) => Quantity::Length(Length::new(value, u)),
            UnitSpec::Volume(u) => Quantity::Volume(Volume::new(value, u)),
            UnitSpec::Speed(u) => Quantity::Speed(Speed::new(value, u)),
            UnitSpec::Acceleration(u) => Quantity::Acceleration(Acceleration::new(value, u)),
        }
    }

    /// Its dimension.
    pub fn dimension(&self) -> Dimension {
        match self {
            Quantity::Length(_) => Dimension::Length,
            Quantity::Volume(_) => Dimension::Volume,
            Quantity::Speed(_) => Dimension::Speed,
            Quantity::Acceleration(_) => Dimension::Acceleration,
        }
    }
}
