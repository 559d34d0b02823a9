//! The bundled star catalog, made from the Hipparcos New Reduction (van Leeuwen 2007, CDS
//! I/311, `hip2.dat`; `shared/data/stars/SOURCE.md`) in Celestia's CELSTARS 0x0100 format
//! ([`super::celstars`]), so that one reader serves it and Celestia's own `stars.dat`.
//!
//! Choices, each as Celestia's `buildstardb.pl` (version 1.2, A. Tribick, which reads the
//! same `hip2.dat`) makes it unless said otherwise:
//! - **Which stars**: a star is dropped when its parallax is below 0.2 mas, not larger
//!   than its error, or its position error `√(σα*² + σδ²)` exceeds 25 mas (`TestDubious`).
//!   Celestia drops them rather than guessing a distance; so does Nebulon.
//! - **Magnitude**: Hp is not Johnson V. `buildstardb.pl` takes V from the old Hipparcos
//!   main catalogue, which is not shipped here, so V = Hp + (V − Hp)(B − V) from Bessell
//!   (2000), PASP 112, 961, Table 2 (B–G main-sequence stars and K–M giants): the table
//!   gives V − Hp against BT − VT together with Δ(B − V) = (B − V) − (BT − VT), so each row
//!   is a point (B − V, V − Hp); between rows the relation is interpolated linearly, and
//!   outside them (B − V < −0.22 or > 1.66) the end values hold.
//! - **Epoch**: positions are moved from J1991.25 to J2000.0 along their proper motion
//!   (8.75 years, linear on the sphere); ICRS is taken as the J2000 equator (they agree to
//!   0.02″). Celestia's script keeps J1991.25.
//! - **Spectral type**: `hip2.dat` has none, so it is guessed from B − V with the table of
//!   Lang (1991) that `buildstardb.pl` uses for stars without one (`GuessSpType`): the
//!   nearest B − V, luminosity class unknown.
//! - **Distance** 1000/ϖ pc, absolute magnitude `V − 5·log10(d / 32.6156 ly)` (SPEC §1.3),
//!   stored ×256 and rounded, positions as `f32` light-years in the universe frame.
//! - Records are written in HIP order: the same input gives the same bytes.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::Serialize;

use super::abs_mag;
use super::celstars::{self, StarRecord};
use super::spectral::SpectralType;
use crate::catalog::astro::{LY_PER_PARSEC, universe_from_equatorial};

/// Years from the Hipparcos epoch J1991.25 to J2000.0.
pub const EPOCH_YEARS: f64 = 8.75;
/// `TestDubious`: the smallest parallax kept, mas.
pub const MIN_PARALLAX_MAS: f64 = 0.2;
/// `TestDubious`: the largest position error kept, mas.
pub const MAX_POSITION_ERROR_MAS: f64 = 25.0;

#[derive(Debug, thiserror::Error)]
pub enum HipparcosError {
    #[error("cannot read the Hipparcos catalog: {source}: {}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{} has no star lines that parse ({bad} bad lines): {}", path.display(), first)]
    Empty {
        path: PathBuf,
        bad: usize,
        first: String,
    },
}

/// The fields of one `hip2.dat` line that the catalog uses.
#[derive(Clone, Debug, PartialEq)]
pub struct HipEntry {
    pub hip: u32,
    pub ra_rad: f64,
    pub dec_rad: f64,
    pub parallax_mas: f64,
    /// Proper motion in RA·cos(Dec), mas/yr.
    pub pm_ra_mas_yr: f64,
    pub pm_dec_mas_yr: f64,
    pub e_ra_mas: f64,
    pub e_dec_mas: f64,
    pub e_parallax_mas: f64,
    pub hp_mag: f64,
    pub b_v: f64,
}

/// Splits a line on whitespace (every field is present, SOURCE.md) and reads fields 1, 5–14,
/// 20 and 24 (1-based).
pub fn parse_line(line: &str) -> Result<HipEntry, String> {
    let f: Vec<&str> = line.split_whitespace().collect();
    if f.len() < 26 {
        return Err(format!("{} fields, expected at least 26", f.len()));
    }
    let num = |i: usize, name: &str| -> Result<f64, String> {
        f[i].parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{name} `{}` is not a number", f[i]))
    };
    Ok(HipEntry {
        hip: f[0]
            .parse()
            .map_err(|_| format!("HIP `{}` is not a number", f[0]))?,
        ra_rad: num(4, "RArad")?,
        dec_rad: num(5, "DErad")?,
        parallax_mas: num(6, "Plx")?,
        pm_ra_mas_yr: num(7, "pmRA")?,
        pm_dec_mas_yr: num(8, "pmDE")?,
        e_ra_mas: num(9, "e_RArad")?,
        e_dec_mas: num(10, "e_DErad")?,
        e_parallax_mas: num(11, "e_Plx")?,
        hp_mag: num(19, "Hpmag")?,
        b_v: num(23, "B-V")?,
    })
}

/// Bessell (2000) Table 2: (BT − VT, Δ(B − V), V − Hp), in thousandths of a magnitude.
const BESSELL_TABLE_2: [(i16, i16, i16); 46] = [
    (-250, 31, 66),
    (-200, 21, 51),
    (-150, 11, 36),
    (-100, 5, 21),
    (-50, 2, 6),
    (0, -5, -11),
    (50, -10, -25),
    (100, -17, -38),
    (150, -20, -48),
    (200, -21, -58),
    (250, -23, -69),
    (300, -25, -79),
    (350, -25, -87),
    (400, -26, -94),
    (450, -30, -101),
    (500, -35, -108),
    (550, -45, -114),
    (600, -51, -120),
    (650, -60, -127),
    (700, -68, -131),
    (750, -76, -134),
    (800, -85, -137),
    (850, -94, -142),
    (900, -104, -147),
    (950, -113, -151),
    (1000, -122, -155),
    (1050, -131, -158),
    (1100, -142, -157),
    (1150, -154, -160),
    (1200, -166, -162),
    (1250, -178, -164),
    (1300, -189, -166),
    (1350, -199, -166),
    (1400, -210, -165),
    (1450, -222, -164),
    (1500, -234, -161),
    (1550, -245, -157),
    (1600, -256, -153),
    (1650, -266, -148),
    (1700, -277, -143),
    (1750, -288, -137),
    (1800, -299, -131),
    (1850, -309, -125),
    (1900, -320, -119),
    (1950, -331, -112),
    (2000, -342, -106),
];

/// V − Hp for a colour B − V (see the module docs).
pub fn v_minus_hp(b_v: f64) -> f64 {
    let point = |r: &(i16, i16, i16)| (f64::from(r.0 + r.1) / 1000.0, f64::from(r.2) / 1000.0);
    let first = point(&BESSELL_TABLE_2[0]);
    if b_v.is_nan() || b_v <= first.0 {
        return first.1;
    }
    for w in BESSELL_TABLE_2.windows(2) {
        let (x0, y0) = point(&w[0]);
        let (x1, y1) = point(&w[1]);
        if b_v <= x1 {
            return y0 + (y1 - y0) * (b_v - x0) / (x1 - x0);
        }
    }
    point(&BESSELL_TABLE_2[45]).1
}

/// Johnson V from Hp and B − V.
pub fn v_from_hp(hp: f64, b_v: f64) -> f64 {
    hp + v_minus_hp(b_v)
}

/// Lang (1991) B − V by spectral type, as in `buildstardb.pl`'s `%SpBV`.
const LANG_B_V: [(&str, f64); 41] = [
    ("O5", -0.33),
    ("O8", -0.32),
    ("O9", -0.31),
    ("B0", -0.30),
    ("B1", -0.265),
    ("B2", -0.24),
    ("B3", -0.205),
    ("B5", -0.17),
    ("B6", -0.15),
    ("B7", -0.135),
    ("B8", -0.11),
    ("B9", -0.075),
    ("A0", -0.02),
    ("A1", 0.01),
    ("A2", 0.05),
    ("A3", 0.08),
    ("A5", 0.15),
    ("A7", 0.20),
    ("A8", 0.25),
    ("F0", 0.30),
    ("F2", 0.35),
    ("F5", 0.44),
    ("F8", 0.52),
    ("G0", 0.58),
    ("G2", 0.63),
    ("G5", 0.68),
    ("G8", 0.74),
    ("K0", 0.81),
    ("K1", 0.86),
    ("K2", 0.91),
    ("K3", 0.96),
    ("K5", 1.15),
    ("K7", 1.33),
    ("M0", 1.40),
    ("M1", 1.46),
    ("M2", 1.49),
    ("M3", 1.51),
    ("M4", 1.54),
    ("M5", 1.64),
    ("M6", 1.73),
    ("M7", 1.80),
];

/// The spectral type whose B − V is nearest (the first of equals).
pub fn guess_spectral_type(b_v: f64) -> SpectralType {
    if !b_v.is_finite() {
        return SpectralType::UNKNOWN;
    }
    let mut best = LANG_B_V[0];
    for e in LANG_B_V {
        if (e.1 - b_v).abs() < (best.1 - b_v).abs() {
            best = e;
        }
    }
    SpectralType::parse(best.0)
}

/// Unit direction at J2000 from J1991.25 RA/Dec and proper motion, as (RA hours, Dec deg).
pub fn j2000_direction(e: &HipEntry) -> (f64, f64) {
    let (sa, ca) = e.ra_rad.sin_cos();
    let (sd, cd) = e.dec_rad.sin_cos();
    let p = DVec3::new(cd * ca, cd * sa, sd);
    let east = DVec3::new(-sa, ca, 0.0);
    let north = DVec3::new(-sd * ca, -sd * sa, cd);
    let mas = std::f64::consts::PI / (180.0 * 3_600_000.0);
    let moved =
        (p + (east * e.pm_ra_mas_yr + north * e.pm_dec_mas_yr) * mas * EPOCH_YEARS).normalize();
    let ra = moved.y.atan2(moved.x).rem_euclid(std::f64::consts::TAU);
    let dec = moved.z.clamp(-1.0, 1.0).asin();
    (ra.to_degrees() / 15.0, dec.to_degrees())
}

/// Why stars were left out, and how many were kept.
#[derive(Clone, Debug, Default, Serialize)]
pub struct BuildReport {
    pub lines: usize,
    pub written: usize,
    /// Parallax below [`MIN_PARALLAX_MAS`] or not above its error.
    pub dropped_parallax: usize,
    /// Position error above [`MAX_POSITION_ERROR_MAS`].
    pub dropped_position: usize,
    /// Lines that did not parse: `(line, why)` for the first few, and their count.
    pub bad_lines: usize,
    pub first_bad: Vec<(usize, String)>,
}

/// The record of one entry, or why it is dropped.
fn record(e: &HipEntry) -> Result<StarRecord, &'static str> {
    if e.parallax_mas < MIN_PARALLAX_MAS || e.parallax_mas <= e.e_parallax_mas {
        return Err("parallax");
    }
    if e.e_ra_mas.hypot(e.e_dec_mas) > MAX_POSITION_ERROR_MAS {
        return Err("position");
    }
    let distance_ly = 1000.0 / e.parallax_mas * LY_PER_PARSEC;
    let (ra_h, dec) = j2000_direction(e);
    let p = universe_from_equatorial(ra_h, dec, distance_ly);
    let m = abs_mag(v_from_hp(e.hp_mag, e.b_v), distance_ly);
    Ok(StarRecord {
        catalog_number: e.hip,
        pos_ly: [p.x as f32, p.y as f32, p.z as f32],
        abs_mag_256: (m * 256.0).round().clamp(-32768.0, 32767.0) as i16,
        spectral_type: guess_spectral_type(e.b_v).pack_v1(),
    })
}

/// Builds the records from the text of `hip2.dat`.
pub fn build(text: &str) -> (Vec<StarRecord>, BuildReport) {
    let mut report = BuildReport::default();
    let mut records = Vec::with_capacity(120_000);
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        report.lines += 1;
        match parse_line(line) {
            Ok(e) => match record(&e) {
                Ok(r) => records.push(r),
                Err("parallax") => report.dropped_parallax += 1,
                Err(_) => report.dropped_position += 1,
            },
            Err(why) => {
                report.bad_lines += 1;
                if report.first_bad.len() < 5 {
                    report.first_bad.push((i + 1, why));
                }
            }
        }
    }
    records.sort_by_key(|r| r.catalog_number);
    records.dedup_by_key(|r| r.catalog_number);
    report.written = records.len();
    (records, report)
}

/// `hip2.dat` at `path` → the bytes of a CELSTARS file, and what was dropped.
pub fn build_file(path: &Path) -> Result<(Vec<u8>, BuildReport), HipparcosError> {
    let text = std::fs::read_to_string(path).map_err(|source| HipparcosError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let (records, report) = build(&text);
    if records.is_empty() && report.bad_lines > 0 {
        return Err(HipparcosError::Empty {
            path: path.to_path_buf(),
            bad: report.bad_lines,
            first: report
                .first_bad
                .first()
                .map(|(l, w)| format!("line {l}: {w}"))
                .unwrap_or_default(),
        });
    }
    Ok((celstars::write(&records), report))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The real line of HIP 32349 (Sirius), without its weight matrix.
    const SIRIUS: &str = " 32349   0 4 1  1.7678185359 -0.2916993748  379.21  -546.01 -1223.07   1.21   1.04   1.58   1.33   1.24  47  0.00  0    0.0    0 -1.0876 0.0024 0.040 0  0.009 0.007 -0.020";

    #[test]
    fn parses_a_line() {
        let e = parse_line(SIRIUS).expect("parses");
        assert_eq!(e.hip, 32349);
        assert_eq!(e.parallax_mas, 379.21);
        assert_eq!(e.hp_mag, -1.0876);
        assert_eq!(e.b_v, 0.009);
        assert!(parse_line("1 2 3").is_err());
    }

    #[test]
    fn bessell_points() {
        // Rows of the table, as (B − V, V − Hp): BT−VT 0 → (−0.005, −0.011), 1.0 → (0.878, −0.155).
        assert!((v_minus_hp(-0.005) + 0.011).abs() < 1e-12);
        assert!((v_minus_hp(0.878) + 0.155).abs() < 1e-12);
        // Half way between BT−VT 0.5 (0.465, −0.108) and 0.55 (0.505, −0.114).
        assert!((v_minus_hp(0.485) + 0.111).abs() < 1e-12);
        assert_eq!(v_minus_hp(-1.0), 0.066);
        assert_eq!(v_minus_hp(3.0), -0.106);
    }

    #[test]
    fn spectral_guess_and_drops() {
        assert_eq!(guess_spectral_type(0.63).to_string(), "G2");
        assert_eq!(guess_spectral_type(1.9).to_string(), "M7");
        let mut e = parse_line(SIRIUS).expect("parses");
        assert!(record(&e).is_ok());
        e.parallax_mas = 0.19;
        assert_eq!(record(&e), Err("parallax"));
        e.parallax_mas = 1.0;
        e.e_parallax_mas = 1.0;
        assert_eq!(record(&e), Err("parallax"));
        e.e_parallax_mas = 0.1;
        e.e_ra_mas = 20.0;
        e.e_dec_mas = 16.0;
        assert_eq!(record(&e), Err("position"));
    }

    #[test]
    fn proper_motion_moves_sirius_by_its_known_amount() {
        let e = parse_line(SIRIUS).expect("parses");
        let (ra_h, dec) = j2000_direction(&e);
        // 8.75 yr × 1.339″/yr ≈ 11.7″ in total.
        let moved = (((ra_h * 15.0).to_radians() - e.ra_rad) * e.dec_rad.cos())
            .hypot(dec.to_radians() - e.dec_rad);
        let total_mas = e.pm_ra_mas_yr.hypot(e.pm_dec_mas_yr) * EPOCH_YEARS;
        let moved_mas = moved.to_degrees() * 3_600_000.0;
        assert!(
            (moved_mas - total_mas).abs() < 0.01 * total_mas,
            "{moved_mas} vs {total_mas}"
        );
    }
}
