//! Where an image lies on the sky: its centre, its up and right directions there, and its
//! pixel scale, in J2000 equatorial unit vectors. From a FITS WCS ([`SkyFrame::from_wcs`]),
//! or from what a user says ([`SkyFrame::from_flags`]: RA, Dec, the field across the
//! image's width, and the rotation of the image's up from north towards east).
//!
//! Seen from the Earth with north up, east is to the left. An image with north up and east
//! left is in the sky's own parity: its right is `centre × up`. A WCS whose right is
//! `up × centre` instead shows the sky in a mirror ([`SkyFrame::mirrored`]); its plane is
//! turned left–right before it is used (`super::Image::prepared`), after which the frame's
//! right is again `centre × up`.

use glam::DVec3;

use super::Wcs;
use super::wcs::{east_north, ra_dec_from_unit, unit_from_ra_dec};

/// An image's place on the sky.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkyFrame {
    /// The image centre's direction.
    pub centre: DVec3,
    /// The image's up on the sky at the centre (unit, across the line of sight).
    pub up: DVec3,
    /// Radians per pixel at the centre.
    pub rad_per_px: f64,
    pub width: usize,
    pub height: usize,
    /// The image, as stored, is the sky seen in a mirror (its WCS has the other parity).
    pub mirrored: bool,
    /// The WCS it came from, for exact pixel positions.
    pub wcs: Option<Wcs>,
}

impl SkyFrame {
    /// From a user's placement: the centre at `ra_hours`, `dec_deg`; `field_arcsec` across
    /// the image's width; its up turned `rotation_deg` from north towards east.
    pub fn from_flags(
        ra_hours: f64,
        dec_deg: f64,
        field_arcsec: f64,
        rotation_deg: f64,
        width: usize,
        height: usize,
    ) -> Self {
        let ra_deg = ra_hours * 15.0;
        let (east, north) = east_north(ra_deg, dec_deg);
        let (s, c) = rotation_deg.to_radians().sin_cos();
        Self {
            centre: unit_from_ra_dec(ra_deg, dec_deg),
            up: north * c + east * s,
            rad_per_px: (field_arcsec / 3600.0).to_radians() / width.max(1) as f64,
            width,
            height,
            mirrored: false,
            wcs: None,
        }
    }

    /// From a WCS, at the image's centre pixel.
    pub fn from_wcs(wcs: &Wcs, width: usize, height: usize) -> Self {
        let c = [(width as f64 + 1.0) / 2.0, (height as f64 + 1.0) / 2.0];
        let centre = wcs.pixel_to_unit(c);
        let across = |v: DVec3| (v - centre * v.dot(centre)).normalize();
        let up = across(wcs.pixel_to_unit([c[0], c[1] + 1.0]) - centre);
        let right = across(wcs.pixel_to_unit([c[0] + 1.0, c[1]]) - centre);
        // The area of a pixel at the centre, as a square: the box's voxels are cubes.
        let cd = wcs.cd_deg;
        let det = (cd[0][0] * cd[1][1] - cd[0][1] * cd[1][0]).abs();
        Self {
            centre,
            up,
            rad_per_px: det.sqrt().to_radians(),
            width,
            height,
            mirrored: right.dot(centre.cross(up)) < 0.0,
            wcs: Some(*wcs),
        }
    }

    /// The image's right on the sky, in the prepared (sky-parity) plane.
    pub fn right(&self) -> DVec3 {
        self.centre.cross(self.up)
    }

    /// The centre's (RA in hours, Dec°).
    pub fn ra_dec(&self) -> (f64, f64) {
        let (ra, dec) = ra_dec_from_unit(self.centre);
        (ra / 15.0, dec)
    }

    /// The image's up measured from north towards east, degrees in `(-180, 180]`.
    pub fn rotation_deg(&self) -> f64 {
        let (ra, dec) = ra_dec_from_unit(self.centre);
        let (east, north) = east_north(ra, dec);
        self.up.dot(east).atan2(self.up.dot(north)).to_degrees()
    }

    /// The field across the image's width, in arcseconds.
    pub fn field_arcsec(&self) -> f64 {
        (self.rad_per_px * self.width as f64).to_degrees() * 3600.0
    }

    /// The direction of a position in the *prepared* plane (pixel units, `(0, 0)` its top
    /// left corner, pixel centres at `+0.5`): through the WCS where there is one (undoing
    /// the mirror), else on the plane tangent at the centre.
    pub fn direction(&self, px: f64, py: f64) -> DVec3 {
        let (w, h) = (self.width as f64, self.height as f64);
        if let Some(wcs) = &self.wcs {
            let col = if self.mirrored { w - px } else { px };
            return wcs.pixel_to_unit([col + 0.5, h - py + 0.5]);
        }
        let x = (px - w / 2.0) * self.rad_per_px;
        let y = (h / 2.0 - py) * self.rad_per_px;
        (self.centre + self.right() * x.tan() + self.up * y.tan()).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deg_between(a: DVec3, b: DVec3) -> f64 {
        a.angle_between(b).to_degrees()
    }

    #[test]
    fn flags_turn_up_from_north_towards_east() {
        // At RA 6h, Dec 0 the centre is +y, east (−1, 0, 0), north +z.
        let f = SkyFrame::from_flags(6.0, 0.0, 3600.0, 0.0, 100, 50);
        assert!(deg_between(f.up, DVec3::Z) < 1e-9);
        // Right is west: (+1, 0, 0).
        assert!(deg_between(f.right(), DVec3::X) < 1e-9, "{}", f.right());
        let f = SkyFrame::from_flags(6.0, 0.0, 3600.0, 90.0, 100, 50);
        assert!(deg_between(f.up, -DVec3::X) < 1e-9, "up is east: {}", f.up);
        assert!((f.rotation_deg() - 90.0).abs() < 1e-9);
        assert!((f.field_arcsec() - 3600.0).abs() < 1e-9);
        // The image's top right corner from the centre: half the field right and a quarter
        // up (100×50 pixels, 36″ a pixel), on the tangent plane.
        let f = SkyFrame::from_flags(0.0, 0.0, 3600.0, 0.0, 100, 50);
        let d = f.direction(100.0, 0.0);
        let (ra, dec) = ra_dec_from_unit(d);
        // Right is west: RA goes down by atan(tan 0.5°) = 0.5°; Dec up by
        // atan(tan 0.25° · cos 0.5°).
        assert!((ra - 359.5).abs() < 1e-9, "{ra}");
        let want = (0.25f64.to_radians().tan() * 0.5f64.to_radians().cos()).atan();
        assert!((dec - want.to_degrees()).abs() < 1e-9, "{dec}");
    }

    #[test]
    fn a_wcs_frame_has_the_wcs_centre_scale_rotation_and_parity() {
        // North up, east left, 0.5″ a pixel, CRPIX at the centre of a 101×51 image.
        let s = 0.5 / 3600.0;
        let w = Wcs {
            crval_deg: [283.396, 33.029],
            crpix: [51.0, 26.0],
            cd_deg: [[-s, 0.0], [0.0, s]],
        };
        let f = SkyFrame::from_wcs(&w, 101, 51);
        let (ra, dec) = f.ra_dec();
        assert!((ra * 15.0 - 283.396).abs() < 1e-9 && (dec - 33.029).abs() < 1e-9);
        assert!(!f.mirrored);
        assert!(f.rotation_deg().abs() < 1e-6, "{}", f.rotation_deg());
        assert!((f.field_arcsec() - 50.5).abs() < 1e-9);
        // CROTA2 = 30° with CDELT1 < 0: the pixel up is (CD1_2, CD2_2) = (−sin 30°, cos 30°)
        // in (east, north), so the image's up is turned 30° towards west.
        let (sn, c) = 30f64.to_radians().sin_cos();
        let turned = Wcs {
            cd_deg: [[-s * c, -s * sn], [-s * sn, s * c]],
            ..w
        };
        let f = SkyFrame::from_wcs(&turned, 101, 51);
        assert!(
            (f.rotation_deg() + 30.0).abs() < 1e-6,
            "{}",
            f.rotation_deg()
        );
        // Mirrored (CDELT1 > 0: the pixel right is east).
        let flipped = Wcs {
            cd_deg: [[s, 0.0], [0.0, s]],
            ..w
        };
        let f = SkyFrame::from_wcs(&flipped, 101, 51);
        assert!(f.mirrored);
        // The prepared plane's left edge is the stored image's right edge: east.
        let left = f.direction(0.0, 25.5);
        let stored_right = flipped.pixel_to_unit([101.5, 26.0]);
        assert!(deg_between(left, stored_right) < 1e-9);
        // … and its sky is the normal one: the left edge lies east (RA larger).
        assert!(ra_dec_from_unit(left).0 > 283.396);
        // Upside down (CDELT2 < 0, the first row at the top): rotation 180°.
        let down = Wcs {
            cd_deg: [[s, 0.0], [0.0, -s]],
            ..w
        };
        let f = SkyFrame::from_wcs(&down, 101, 51);
        assert!(!f.mirrored);
        assert!((f.rotation_deg().abs() - 180.0).abs() < 1e-6);
    }
}
