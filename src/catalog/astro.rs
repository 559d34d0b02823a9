//! The measurement units of `.dsc` files.
//!
//! The parser hands numbers with optional `<unit>` annotations to this module, which turns
//! them into light-years, hours of right ascension or degrees, with Celestia's unit table
//! (`src/celutil/parser.gperf`) and the constants of [`crate::astro::constants`]. Universe
//! positions (SPEC §2) are [`crate::astro`]'s, re-exported here for the catalog's users.

pub use crate::astro::constants::{
    EARTH_RADIUS_KM, J2000_OBLIQUITY_DEG, JUPITER_RADIUS_KM, KM_PER_AU, KM_PER_LY, LY_PER_PARSEC,
    SOLAR_RADIUS_KM,
};
pub use crate::astro::universe_from_equatorial;

/// A length unit that may appear in `<…>`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum LengthUnit {
    Kilometer,
    Meter,
    Centimeter,
    EarthRadius,
    JupiterRadius,
    SolarRadius,
    AstronomicalUnit,
    LightYear,
    Parsec,
    Kiloparsec,
    Megaparsec,
}

impl LengthUnit {
    /// How many light-years one of this unit is.
    pub fn in_ly(self) -> f64 {
        match self {
            Self::Kilometer => 1.0 / KM_PER_LY,
            Self::Meter => 1e-3 / KM_PER_LY,
            Self::Centimeter => 1e-5 / KM_PER_LY,
            Self::EarthRadius => EARTH_RADIUS_KM / KM_PER_LY,
            Self::JupiterRadius => JUPITER_RADIUS_KM / KM_PER_LY,
            Self::SolarRadius => SOLAR_RADIUS_KM / KM_PER_LY,
            Self::AstronomicalUnit => KM_PER_AU / KM_PER_LY,
            Self::LightYear => 1.0,
            Self::Parsec => LY_PER_PARSEC,
            Self::Kiloparsec => 1e3 * LY_PER_PARSEC,
            Self::Megaparsec => 1e6 * LY_PER_PARSEC,
        }
    }
}

/// An angle unit that may appear in `<…>`.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum AngleUnit {
    Milliarcsecond,
    Arcsecond,
    Arcminute,
    Degree,
    /// Hours of right ascension (15°).
    Hour,
    Radian,
}

impl AngleUnit {
    /// How many degrees one of this unit is.
    pub fn in_deg(self) -> f64 {
        match self {
            Self::Milliarcsecond => 1.0 / 3_600_000.0,
            Self::Arcsecond => 1.0 / 3600.0,
            Self::Arcminute => 1.0 / 60.0,
            Self::Degree => 1.0,
            Self::Hour => 15.0,
            Self::Radian => 180.0 / std::f64::consts::PI,
        }
    }
}

/// What a name inside `<…>` means. Time and mass units are recognised so that they are not
/// reported as unknown, but no deep-sky key uses them.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Unit {
    Length(LengthUnit),
    Angle(AngleUnit),
    Time,
    Mass,
}

impl Unit {
    /// Celestia's unit table (case-sensitive, as in `parser.gperf`).
    pub fn from_name(name: &str) -> Option<Self> {
        use AngleUnit as A;
        use LengthUnit as L;
        Some(match name {
            "km" => Self::Length(L::Kilometer),
            "m" => Self::Length(L::Meter),
            "cm" => Self::Length(L::Centimeter),
            "rE" => Self::Length(L::EarthRadius),
            "rJ" => Self::Length(L::JupiterRadius),
            "rS" => Self::Length(L::SolarRadius),
            "au" | "AU" => Self::Length(L::AstronomicalUnit),
            "ly" => Self::Length(L::LightYear),
            "pc" => Self::Length(L::Parsec),
            "kpc" => Self::Length(L::Kiloparsec),
            "Mpc" => Self::Length(L::Megaparsec),
            "mas" => Self::Angle(A::Milliarcsecond),
            "arcsec" => Self::Angle(A::Arcsecond),
            "arcmin" => Self::Angle(A::Arcminute),
            "deg" => Self::Angle(A::Degree),
            "hRA" => Self::Angle(A::Hour),
            "rad" => Self::Angle(A::Radian),
            "s" | "min" | "h" | "d" | "y" => Self::Time,
            "kg" | "mE" | "mJ" => Self::Mass,
            _ => return None,
        })
    }
}

/// The units given for one value: the last one of each dimension wins, as in Celestia's
/// `readUnits`.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct Units {
    pub length: Option<LengthUnit>,
    pub angle: Option<AngleUnit>,
    /// A time or mass unit was given (no deep-sky key can use it).
    pub other: bool,
}

impl Units {
    pub fn is_empty(&self) -> bool {
        self.length.is_none() && self.angle.is_none() && !self.other
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_table() {
        assert_eq!(
            Unit::from_name("pc"),
            Some(Unit::Length(LengthUnit::Parsec))
        );
        assert_eq!(Unit::from_name("AU"), Unit::from_name("au"));
        assert_eq!(Unit::from_name("Pc"), None, "units are case-sensitive");
        assert_eq!(Unit::from_name("y"), Some(Unit::Time));
        assert!((LengthUnit::Kiloparsec.in_ly() - 3_261.563_777).abs() < 1e-3);
        assert!((AngleUnit::Hour.in_deg() - 15.0).abs() < 1e-12);
        assert!((AngleUnit::Radian.in_deg() - 57.295_779_513).abs() < 1e-9);
    }
}
