//! Universe positions and the measurement units of `.dsc` files.
//!
//! The parser hands numbers with optional `<unit>` annotations to this module, which turns
//! them into light-years, hours of right ascension or degrees, with Celestia's constants
//! (`src/celastro/astro.h`, `src/celutil/parser.gperf`). The frame is SPEC §2: Celestia's
//! ecliptic J2000, y-up, in light-years.

use glam::DVec3;

/// Celestia's `J2000Obliquity`, in degrees.
pub const J2000_OBLIQUITY_DEG: f64 = 23.439_291_1;
/// Kilometres per Julian light-year (Celestia's `KM_PER_LY`).
pub const KM_PER_LY: f64 = 9_460_730_472_580.8;
/// Kilometres per astronomical unit (Celestia's `KM_PER_AU`).
pub const KM_PER_AU: f64 = 149_597_870.7;
/// Light-years per parsec (Celestia's `LY_PER_PARSEC`).
pub const LY_PER_PARSEC: f64 = 3.261_563_777_167_433_6;
/// Radii used by the `rE`, `rJ` and `rS` length units, in km (Celestia's `units.h`).
const EARTH_RADIUS_KM: f64 = 6378.14;
const JUPITER_RADIUS_KM: f64 = 71492.0;
const SOLAR_RADIUS_KM: f64 = 696_000.0;

/// Universe frame from RA (hours), Dec (degrees) and distance (ly): the SPEC §2 closed form of
/// Celestia's `equatorialToCelestialCart` followed by its equatorial-to-ecliptic rotation.
pub fn universe_from_equatorial(ra_hours: f64, dec_deg: f64, distance_ly: f64) -> DVec3 {
    let alpha = (ra_hours * 15.0).to_radians();
    let delta = dec_deg.to_radians();
    let eps = J2000_OBLIQUITY_DEG.to_radians();
    let (sin_a, cos_a) = alpha.sin_cos();
    let (sin_d, cos_d) = delta.sin_cos();
    let (sin_e, cos_e) = eps.sin_cos();
    DVec3::new(
        distance_ly * cos_d * cos_a,
        distance_ly * (cos_e * sin_d - sin_e * cos_d * sin_a),
        -distance_ly * (sin_e * sin_d + cos_e * cos_d * sin_a),
    )
}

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
    fn closed_form_matches_celestias_steps() {
        // Celestia's own steps: theta = RA/24*2pi + pi, phi = (Dec/90 - 1)*pi/2,
        // (cos theta sin phi, cos phi, -sin theta sin phi)*d, then rotate by AngleAxis(-eps, X).
        let (ra, dec, d) = (5.3_f64, -33.7_f64, 1234.5_f64);
        let theta = ra / 24.0 * std::f64::consts::TAU + std::f64::consts::PI;
        let phi = (dec / 90.0 - 1.0) * std::f64::consts::FRAC_PI_2;
        let p = DVec3::new(
            theta.cos() * phi.sin() * d,
            phi.cos() * d,
            -theta.sin() * phi.sin() * d,
        );
        let rot = glam::DQuat::from_axis_angle(DVec3::X, -J2000_OBLIQUITY_DEG.to_radians());
        let expected = rot * p;
        let got = universe_from_equatorial(ra, dec, d);
        assert!((got - expected).length() < 1e-9, "{got} vs {expected}");
    }

    #[test]
    fn reference_sample_points() {
        let m31 = universe_from_equatorial(0.7122, 41.2689, 2.573e6);
        assert!(
            (m31 - DVec3::new(1_900_405.0, 1_414_487.1, -1_004_000.0))
                .abs()
                .max_element()
                < 1.0
        );
        let gc = universe_from_equatorial(17.760278, -28.936111, 27720.0);
        assert!(
            (gc - DVec3::new(-1521.5, -2674.3, 27548.7))
                .abs()
                .max_element()
                < 0.1
        );
    }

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
