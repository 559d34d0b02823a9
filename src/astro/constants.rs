//! Every physical and astronomical number Nebulon computes with, once, with its source.
//! Units are in the names (`KM_PER_LY`: kilometres per light-year). Numbers that only
//! describe how Celestia draws (its brightness curves, its star disc sizes) stay beside the
//! code that imitates them (`view::starlight`, `universe`); this module holds what the sky
//! itself measures.

/// The obliquity of the ecliptic at J2000, in degrees: the IAU 1976 value 23°26′21.448″
/// (Lieske et al. 1977, A&A 58, 1), Celestia's `J2000Obliquity` (`src/celastro/astro.h`)
/// and SPEC §2's ε.
pub const J2000_OBLIQUITY_DEG: f64 = 23.439_291_1;

/// Kilometres per Julian light-year: c = 299 792.458 km/s (SI, exact) times 365.25 days of
/// 86 400 s (IAU); Celestia's `KM_PER_LY`.
pub const KM_PER_LY: f64 = 9_460_730_472_580.8;

/// Kilometres per astronomical unit: exact by IAU 2012 Resolution B2; Celestia's
/// `KM_PER_AU`.
pub const KM_PER_AU: f64 = 149_597_870.7;

/// Light-years per astronomical unit (from the two above).
pub const LY_PER_AU: f64 = KM_PER_AU / KM_PER_LY;

/// Light-years per parsec: 648 000/π AU (IAU 2015 Resolution B2) in Julian light-years;
/// Celestia's `LY_PER_PARSEC`.
pub const LY_PER_PARSEC: f64 = 3.261_563_777_167_433_6;

/// Ten parsecs in light-years, where apparent equals absolute magnitude: SPEC §1.3's
/// `m = M + 5·log10(d / 32.6156)`, i.e. 10 · [`LY_PER_PARSEC`] to four decimals. The star
/// magnitudes (catalog, star pass, picking) use it.
pub const TEN_PARSECS_LY: f64 = 32.6156;

/// Celestia's "10 parsecs" for deep-sky objects, **32.6167** ly (`pc10` in
/// `src/celengine/dsorenderer.cpp`, `DSORenderer::process`): 0.0011 ly more than
/// [`TEN_PARSECS_LY`]. Used on purpose, and only, where Nebulon reproduces Celestia's
/// deep-sky brightness and labels (`universe`'s `dso_app_mag`), so that they match
/// Celestia's to the digit.
pub const CELESTIA_DSO_TEN_PARSECS_LY: f64 = 32.6167;

/// The Julian date of the epoch J2000.0 (2000 January 1, 12h TT; IAU 1976).
pub const J2000_JD: f64 = 2_451_545.0;

/// Days per Julian year (IAU): the year of light-years and of orbital periods.
pub const DAYS_PER_JULIAN_YEAR: f64 = 365.25;

/// The second radiation constant c₂ = h·c/k_B of Planck's law, in nm·K: 1.438 776 877·10⁻²
/// m·K (CODATA 2018, exact since the 2019 SI), to seven digits.
pub const SECOND_RADIATION_NM_K: f64 = 1.438_777e7;

/// The radii behind Celestia's `rE`, `rJ` and `rS` length units, in km (Celestia's
/// `units.h`): Earth's equatorial radius of the IAU 1976 system, Jupiter's 1-bar
/// equatorial radius (IAU WGCCRE), the Sun's 6.96·10¹⁰ cm (Allen, Astrophysical
/// Quantities, 3rd ed. 1973).
pub const EARTH_RADIUS_KM: f64 = 6378.14;
pub const JUPITER_RADIUS_KM: f64 = 71_492.0;
pub const SOLAR_RADIUS_KM: f64 = 696_000.0;

// --- The galactic frame (IAU 1958 system in J2000, SPEC §1.4) -------------------------

/// North galactic pole, J2000 RA (Hipparcos Catalogue, ESA SP-1200 (1997), vol. 1
/// §1.5.3; Reid & Brunthaler 2004).
pub const NGP_RA_DEG: f64 = 192.859_48;
/// North galactic pole, J2000 Dec (same source).
pub const NGP_DEC_DEG: f64 = 27.128_25;
/// Direction of l = 0, b = 0, J2000 RA (same source).
pub const L0_RA_DEG: f64 = 266.404_99;
/// Direction of l = 0, b = 0, J2000 Dec (same source).
pub const L0_DEC_DEG: f64 = -28.936_17;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_numbers_agree_with_their_definitions() {
        // c · 365.25 · 86 400 s.
        assert!((KM_PER_LY / (299_792.458 * 365.25 * 86_400.0) - 1.0).abs() < 1e-15);
        // 648 000/π AU in ly.
        let pc_ly = 648_000.0 / std::f64::consts::PI * LY_PER_AU;
        assert!((pc_ly / LY_PER_PARSEC - 1.0).abs() < 1e-12, "{pc_ly}");
        assert!((TEN_PARSECS_LY - 10.0 * LY_PER_PARSEC).abs() < 5e-5);
        // 23°26′21.448″.
        assert!((J2000_OBLIQUITY_DEG - (23.0 + 26.0 / 60.0 + 21.448 / 3600.0)).abs() < 1e-7);
    }
}
