//! FITS world coordinates for the gnomonic (`TAN`) projection, the one telescope images
//! carry (Greisen & Calabretta 2002, "Representations of world coordinates in FITS";
//! Calabretta & Greisen 2002, "… celestial coordinates in FITS", §5.1.3).
//!
//! Pixel `p` (1-based, FITS counts pixel (1, 1) at the lower left) → intermediate world
//! coordinates `x = CD·(p − CRPIX)` in degrees, `x` towards increasing RA (east) and `y`
//! towards north at the reference point `CRVAL` → the sky direction: the gnomonic
//! projection puts the point at `(x, y)` (in radians) on the plane tangent to the sphere at
//! `CRVAL`, so its direction is `normalize(r₀ + x·ê + y·n̂)` with `r₀` the reference
//! direction and `ê`, `n̂` east and north there. This is the standard's spherical formula
//! (its `LONPOLE = 180°` default for zenithal projections) in vector form, which also holds
//! at the poles, where `ê` and `n̂` are the limits along the meridian `CRVAL1`.
//!
//! The linear part is `CDi_j`, or `CDELTi` with `PCi_j`, or `CDELTi` with `CROTA2`
//! (`CD = [[c₁ cos ρ, −c₂ sin ρ], [c₁ sin ρ, c₂ cos ρ]]`). `SIP` distortion terms, where
//! present, are ignored (a warning says so): they move a pixel by a fraction of the field's
//! edge, not its centre or scale.

use std::path::Path;

use glam::DVec3;

use super::ImageError;
use super::fits::Header;

/// A celestial `TAN` world coordinate system.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wcs {
    /// Reference point (RA°, Dec°), J2000.
    pub crval_deg: [f64; 2],
    /// Reference pixel, 1-based FITS pixel coordinates.
    pub crpix: [f64; 2],
    /// Degrees of intermediate world coordinate per pixel: `[[CD1_1, CD1_2], [CD2_1, CD2_2]]`.
    pub cd_deg: [[f64; 2]; 2],
}

/// The equatorial unit vector of (RA°, Dec°): x to (0°, 0°), z to the north pole.
pub fn unit_from_ra_dec(ra_deg: f64, dec_deg: f64) -> DVec3 {
    let (sa, ca) = ra_deg.to_radians().sin_cos();
    let (sd, cd) = dec_deg.to_radians().sin_cos();
    DVec3::new(cd * ca, cd * sa, sd)
}

/// (RA° in `[0, 360)`, Dec°) of an equatorial direction.
pub fn ra_dec_from_unit(v: DVec3) -> (f64, f64) {
    let v = v.normalize();
    let ra = v.y.atan2(v.x).to_degrees().rem_euclid(360.0);
    let dec = v.z.clamp(-1.0, 1.0).asin().to_degrees();
    (ra, dec)
}

/// East and north unit vectors on the sky at (RA°, Dec°) (at a pole, the limits along the
/// meridian `ra_deg`).
pub fn east_north(ra_deg: f64, dec_deg: f64) -> (DVec3, DVec3) {
    let (sa, ca) = ra_deg.to_radians().sin_cos();
    let (sd, cd) = dec_deg.to_radians().sin_cos();
    (DVec3::new(-sa, ca, 0.0), DVec3::new(-sd * ca, -sd * sa, cd))
}

impl Wcs {
    /// The WCS of the header of a `width`×`height` image: `None` when it has no
    /// `CTYPE1`/`CTYPE2`; an error when it has them but they are not RA/Dec `TAN`, a key the
    /// projection needs is missing, the pixel matrix is singular, or a point of the image
    /// maps to no place on the sky ([`Wcs::check_mapping`]).
    pub fn from_header(
        h: &Header,
        width: usize,
        height: usize,
        path: &Path,
    ) -> Result<Option<Wcs>, ImageError> {
        let err = |reason: String| ImageError::Wcs {
            reason,
            path: path.to_owned(),
        };
        let (Some(c1), Some(c2)) = (h.str("CTYPE1"), h.str("CTYPE2")) else {
            return Ok(None);
        };
        let (c1, c2) = (
            c1.trim().to_ascii_uppercase(),
            c2.trim().to_ascii_uppercase(),
        );
        let proj = |c: &str, axis: &str| -> Option<String> {
            let rest = c.strip_prefix(axis)?;
            Some(rest.trim_start_matches('-').to_owned())
        };
        let (Some(p1), Some(p2)) = (proj(&c1, "RA"), proj(&c2, "DEC")) else {
            return Err(err(format!(
                "CTYPE1 '{c1}', CTYPE2 '{c2}': RA---TAN and DEC--TAN expected (RA first)"
            )));
        };
        for p in [&p1, &p2] {
            match p.as_str() {
                "TAN" => {}
                "TAN-SIP" => log::warn!(
                    "{}: the WCS's SIP distortion terms are ignored (TAN is used)",
                    path.display()
                ),
                other => {
                    return Err(err(format!(
                        "CTYPE1 '{c1}', CTYPE2 '{c2}': the projection is {other}, only TAN \
                         (gnomonic) is read"
                    )));
                }
            }
        }
        let need = |k: &str| {
            h.f64(k)
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(format!("{k} is missing or not a number")))
        };
        // An optional card: its default when absent, an error when it is not a finite number.
        let opt = |k: &str, default: f64| match h.get(k) {
            None => Ok(default),
            Some(v) => h
                .f64(k)
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(format!("{k} = {v}: a finite number expected"))),
        };
        let crval_deg = [need("CRVAL1")?, need("CRVAL2")?];
        let crpix = [need("CRPIX1")?, need("CRPIX2")?];
        let has_cd = ["CD1_1", "CD1_2", "CD2_1", "CD2_2"]
            .iter()
            .any(|k| h.f64(k).is_some());
        // The cards each matrix entry comes from, for messages.
        let mut cd_cards = [["CD1_1", "CD1_2"], ["CD2_1", "CD2_2"]];
        let cd_deg = if has_cd {
            [
                [opt("CD1_1", 0.0)?, opt("CD1_2", 0.0)?],
                [opt("CD2_1", 0.0)?, opt("CD2_2", 0.0)?],
            ]
        } else {
            let d = [need("CDELT1")?, need("CDELT2")?];
            let has_pc = ["PC1_1", "PC1_2", "PC2_1", "PC2_2"]
                .iter()
                .any(|k| h.f64(k).is_some());
            if has_pc {
                cd_cards = [["CDELT1"; 2], ["CDELT2"; 2]];
                [
                    [d[0] * opt("PC1_1", 1.0)?, d[0] * opt("PC1_2", 0.0)?],
                    [d[1] * opt("PC2_1", 0.0)?, d[1] * opt("PC2_2", 1.0)?],
                ]
            } else {
                cd_cards = [["CDELT1", "CDELT2"]; 2];
                let (s, c) = opt("CROTA2", 0.0)?.to_radians().sin_cos();
                [[d[0] * c, -d[1] * s], [d[0] * s, d[1] * c]]
            }
        };
        let det = cd_deg[0][0] * cd_deg[1][1] - cd_deg[0][1] * cd_deg[1][0];
        if !(det.is_finite() && det != 0.0) {
            return Err(err(format!(
                "the pixel matrix {cd_deg:?} is singular (determinant {det})"
            )));
        }
        if !(-90.0..=90.0).contains(&crval_deg[1]) {
            return Err(err(format!("CRVAL2 {} is outside [-90, 90]", crval_deg[1])));
        }
        let wcs = Wcs {
            crval_deg,
            crpix,
            cd_deg,
        };
        wcs.check_mapping(width, height, cd_cards).map_err(err)?;
        Ok(Some(wcs))
    }

    /// Every point of a `width`×`height` image must map to a real place on the sky: its
    /// four corners and its centre map to finite directions, and a step of one pixel from
    /// the centre to a different one (the image's up and right there, `SkyFrame`). A card
    /// with an absurd value (`CRPIX1 = 1E308`, `CD1_1 = 1E-200`) fails this; the message
    /// names it, with the point and where it went. `cd_cards` names the cards each entry
    /// of the matrix came from.
    pub fn check_mapping(
        &self,
        width: usize,
        height: usize,
        cd_cards: [[&str; 2]; 2],
    ) -> Result<(), String> {
        let (w, h) = (width as f64, height as f64);
        let centre = [(w + 1.0) / 2.0, (h + 1.0) / 2.0];
        let points = [
            ([0.5, 0.5], "corner"),
            ([w + 0.5, 0.5], "corner"),
            ([0.5, h + 0.5], "corner"),
            ([w + 0.5, h + 0.5], "corner"),
            (centre, "centre"),
        ];
        let cd = self.cd_deg;
        // The card to blame for point `p`: the largest term of `CD·(p − CRPIX)`, and of its
        // two factors the one further from a sane value (offsets of about the image's size,
        // entries of about a degree or less).
        let culprit = |p: [f64; 2]| -> String {
            let d = [p[0] - self.crpix[0], p[1] - self.crpix[1]];
            let size = w.max(h).max(1.0);
            let mut worst = (0, 0, f64::NEG_INFINITY);
            for (r, row) in cd.iter().enumerate() {
                for (c, &m) in row.iter().enumerate() {
                    let t = (m * d[c]).abs();
                    let t = if t.is_nan() { f64::INFINITY } else { t };
                    if t > worst.2 {
                        worst = (r, c, t);
                    }
                }
            }
            let (r, c, _) = worst;
            if !d[c].is_finite() || d[c].abs() / size > cd[r][c].abs() {
                format!("CRPIX{} = {:e}", c + 1, self.crpix[c])
            } else {
                format!("{} = {:e}", cd_cards[r][c], cd[r][c])
            }
        };
        for (p, what) in points {
            // A direction is a finite unit vector: one on a tangent plane so far out that
            // its length overflows normalises to zero instead.
            let v = self.pixel_to_unit(p);
            if !(v.is_finite() && (v.length() - 1.0).abs() < 1e-9) {
                let d = [p[0] - self.crpix[0], p[1] - self.crpix[1]];
                let x = cd[0][0] * d[0] + cd[0][1] * d[1];
                let y = cd[1][0] * d[0] + cd[1][1] * d[1];
                return Err(format!(
                    "{}: the image's {what} pixel ({}, {}) maps to no place on the sky \
                     ({x:e}°, {y:e}° from CRVAL on the tangent plane)",
                    culprit(p),
                    p[0],
                    p[1]
                ));
            }
        }
        let c = self.pixel_to_unit(centre);
        for (axis, step) in [(0, [1.0, 0.0]), (1, [0.0, 1.0])] {
            let p = [centre[0] + step[0], centre[1] + step[1]];
            if self.pixel_to_unit(p) == c {
                // Even the larger entry of that column moves the point by less than an
                // f64 resolves: that one is named.
                let r = if cd[0][axis].abs() >= cd[1][axis].abs() {
                    0
                } else {
                    1
                };
                return Err(format!(
                    "{} = {:e}: one pixel at the image's centre spans no angle on the sky \
                     (the pixel matrix is {cd:?} degrees a pixel)",
                    cd_cards[r][axis], cd[r][axis]
                ));
            }
        }
        Ok(())
    }

    /// The equatorial unit vector of FITS pixel `p` (1-based; fractional positions allowed).
    pub fn pixel_to_unit(&self, p: [f64; 2]) -> DVec3 {
        let d = [p[0] - self.crpix[0], p[1] - self.crpix[1]];
        let cd = self.cd_deg;
        let x = (cd[0][0] * d[0] + cd[0][1] * d[1]).to_radians();
        let y = (cd[1][0] * d[0] + cd[1][1] * d[1]).to_radians();
        let r0 = unit_from_ra_dec(self.crval_deg[0], self.crval_deg[1]);
        let (e, n) = east_north(self.crval_deg[0], self.crval_deg[1]);
        (r0 + e * x + n * y).normalize()
    }

    /// (RA°, Dec°) of FITS pixel `p`.
    pub fn pixel_to_sky(&self, p: [f64; 2]) -> (f64, f64) {
        ra_dec_from_unit(self.pixel_to_unit(p))
    }

    /// The FITS pixel of an equatorial direction; `None` on the far hemisphere, where the
    /// gnomonic projection has no image.
    pub fn unit_to_pixel(&self, v: DVec3) -> Option<[f64; 2]> {
        let r0 = unit_from_ra_dec(self.crval_deg[0], self.crval_deg[1]);
        let (e, n) = east_north(self.crval_deg[0], self.crval_deg[1]);
        let w = v.dot(r0);
        if w <= 1e-12 {
            return None;
        }
        let x = (v.dot(e) / w).to_degrees();
        let y = (v.dot(n) / w).to_degrees();
        let cd = self.cd_deg;
        let det = cd[0][0] * cd[1][1] - cd[0][1] * cd[1][0];
        let dx = (cd[1][1] * x - cd[0][1] * y) / det;
        let dy = (-cd[1][0] * x + cd[0][0] * y) / det;
        Some([self.crpix[0] + dx, self.crpix[1] + dy])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The standard's own spherical formulas for TAN (Calabretta & Greisen 2002, eqs. 2,
    /// 14, 54 with φp = 180°), written out independently of the vector form.
    fn reference(crval: [f64; 2], x_deg: f64, y_deg: f64) -> (f64, f64) {
        let r = x_deg.hypot(y_deg);
        let phi = x_deg.atan2(-y_deg);
        let theta = if r == 0.0 {
            std::f64::consts::FRAC_PI_2
        } else {
            (180.0 / std::f64::consts::PI / r).atan()
        };
        let (ap, dp) = (crval[0].to_radians(), crval[1].to_radians());
        let dphi = phi - std::f64::consts::PI;
        let ra = ap
            + (-theta.cos() * dphi.sin())
                .atan2(theta.sin() * dp.cos() - theta.cos() * dp.sin() * dphi.cos());
        let dec = (theta.sin() * dp.sin() + theta.cos() * dp.cos() * dphi.cos()).asin();
        (ra.to_degrees().rem_euclid(360.0), dec.to_degrees())
    }

    fn wcs(crval: [f64; 2], cd: [[f64; 2]; 2]) -> Wcs {
        Wcs {
            crval_deg: crval,
            crpix: [10.0, 20.0],
            cd_deg: cd,
        }
    }

    fn close(a: (f64, f64), b: (f64, f64), what: &str) {
        let dra = ((a.0 - b.0 + 180.0).rem_euclid(360.0) - 180.0) * b.1.to_radians().cos();
        assert!(
            dra.abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9,
            "{what}: {a:?} vs {b:?}"
        );
    }

    #[test]
    fn tan_matches_the_standards_spherical_formulas() {
        let cds = [
            [[-1e-3, 0.0], [0.0, 1e-3]],
            // Rotated by 30° and flipped, non-square.
            [[-0.8e-3, 0.5e-3], [0.6e-3, 0.9e-3]],
            [[2e-2, 1e-3], [-3e-3, 1.5e-2]],
        ];
        for crval in [
            [0.0, 0.0],
            [120.0, -35.0],
            [300.0, 89.5],
            [15.0, 90.0],
            [200.0, -90.0],
        ] {
            for cd in cds {
                let w = wcs(crval, cd);
                for p in [[10.0, 20.0], [1.0, 1.0], [250.0, -30.0], [-80.0, 400.0]] {
                    let d = [p[0] - 10.0, p[1] - 20.0];
                    let x = cd[0][0] * d[0] + cd[0][1] * d[1];
                    let y = cd[1][0] * d[0] + cd[1][1] * d[1];
                    let got = w.pixel_to_sky(p);
                    close(
                        got,
                        reference(crval, x, y),
                        &format!("{crval:?} {cd:?} {p:?}"),
                    );
                    let back = w.unit_to_pixel(w.pixel_to_unit(p)).expect("near side");
                    assert!(
                        (back[0] - p[0]).abs() < 1e-6 && (back[1] - p[1]).abs() < 1e-6,
                        "{back:?} vs {p:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn hand_computed_cases() {
        // On the tangent plane a point x = 1° (π/180 in radians) from the reference lies
        // atan(π/180) = 0.999 90° away on the sky.
        let want = (std::f64::consts::PI / 180.0).atan().to_degrees();
        // At (0°, 0°), x = 1° east along the equator: RA = 0.999 90°.
        let w = wcs([0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]]);
        close(w.pixel_to_sky([11.0, 20.0]), (want, 0.0), "east");
        // y = 1° north along the meridian.
        close(w.pixel_to_sky([10.0, 21.0]), (0.0, want), "north");
        // CDELT1 < 0 (RA to the left, the usual sky image): a pixel to the right is west.
        let w = wcs([100.0, 0.0], [[-1.0, 0.0], [0.0, 1.0]]);
        close(w.pixel_to_sky([11.0, 20.0]), (100.0 - want, 0.0), "west");
        // x = y = 1° at (0°, 0°): the point (1, tan 1°, tan 1°) normalised, by hand:
        // RA = atan(tan 1°) = 0.999 90°, Dec = atan(tan 1° / √(1 + tan² 1°)).
        let w = wcs([0.0, 0.0], [[1.0, 0.0], [0.0, 1.0]]);
        let t = std::f64::consts::PI / 180.0;
        let dec = (t / (1.0 + t * t).sqrt()).atan().to_degrees();
        close(w.pixel_to_sky([11.0, 21.0]), (want, dec), "diagonal");
        // At the north pole with CRVAL1 = 0: "north" of the reference (y < 0) is the
        // meridian 0°, a step along +x (east) is the meridian 90°.
        let w = wcs([0.0, 90.0], [[1.0, 0.0], [0.0, 1.0]]);
        close(
            w.pixel_to_sky([10.0, 19.0]),
            (0.0, 90.0 - want),
            "pole, y<0",
        );
        close(
            w.pixel_to_sky([11.0, 20.0]),
            (90.0, 90.0 - want),
            "pole, x>0",
        );
        close(
            w.pixel_to_sky([10.0, 21.0]),
            (180.0, 90.0 - want),
            "pole, y>0",
        );
        // The south pole: +y (north) leads to the meridian CRVAL1, +x to CRVAL1 + 90°.
        let w = wcs([30.0, -90.0], [[1.0, 0.0], [0.0, 1.0]]);
        close(
            w.pixel_to_sky([10.0, 21.0]),
            (30.0, -90.0 + want),
            "south, y>0",
        );
        close(
            w.pixel_to_sky([11.0, 20.0]),
            (120.0, -90.0 + want),
            "south, x>0",
        );
    }
}
