//! The galactic frame inside the universe frame (SPEC §1.4, §2).
//!
//! Two sets of axes, both as universe-frame unit vectors:
//! - the IAU galactic axes seen from the Sun (x to l = 0, b = 0; y to l = 90°; z to the
//!   north galactic pole), for (l, b) of a direction from any camera;
//! - the galactocentric axes of the model: the origin at the galactic centre (a plain value,
//!   the catalog's `Milky Way` entry), z along the disk's normal, tilted from the IAU pole
//!   by asin(z☉/R0) so that the Sun sits [`SUN_ABOVE_PLANE_PC`] above the plane (as
//!   astropy's `Galactocentric` frame does), x from the centre towards the Sun's
//!   projection on the plane, y = z × x.
//!
//! If the centre moves (another catalog), the model follows it: the pole is the IAU pole
//! made perpendicular to the new centre direction, then tilted the same way.

use glam::{DMat3, DVec3};

use super::constants::{
    BUNDLED_CENTRE_DEC_DEG, BUNDLED_CENTRE_DISTANCE_LY, BUNDLED_CENTRE_RA_HOURS, LY_PER_PC,
    SUN_ABOVE_PLANE_PC,
};

/// The universe frame (SPEC §2) of an equatorial position, from the ground room that
/// every catalog uses too.
pub use crate::astro::universe_from_equatorial;

/// Cylindrical galactocentric coordinates, in parsecs and radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylindrical {
    pub r_pc: f64,
    /// Azimuth from the centre–Sun line, growing towards l = 270° as seen from the Sun
    /// (against the galaxy's rotation).
    pub phi_rad: f64,
    pub z_pc: f64,
}

/// The galactic frame of one galactic centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GalacticFrame {
    /// The galactic centre in the universe frame, ly.
    pub centre_ly: DVec3,
    /// The Sun in the universe frame (the origin: catalog positions are heliocentric).
    pub sun_ly: DVec3,
    /// IAU galactic axes (universe unit vectors): to l = 0, to l = 90°, to the pole.
    pub galactic_x: DVec3,
    pub galactic_y: DVec3,
    pub galactic_z: DVec3,
    /// Galactocentric axes (universe unit vectors), see the module docs.
    pub gc_x: DVec3,
    pub gc_y: DVec3,
    pub gc_z: DVec3,
    /// The Sun's galactocentric radius and height, pc.
    pub sun_r_pc: f64,
    pub sun_z_pc: f64,
}

impl GalacticFrame {
    /// The frame of a galactic centre at `centre_ly` (universe frame), with the Sun
    /// `sun_above_plane_pc` above the plane.
    pub fn new(centre_ly: DVec3, sun_above_plane_pc: f64) -> Self {
        let iau = crate::astro::universe_from_galactic();
        let (galactic_x, galactic_y, galactic_z) = (iau.x_axis, iau.y_axis, iau.z_axis);

        let d_ly = centre_ly.length();
        let g = if d_ly > 0.0 {
            centre_ly / d_ly
        } else {
            galactic_x
        };
        let mut n0 = galactic_z - galactic_z.dot(g) * g;
        if n0.length_squared() < 1e-12 {
            n0 = galactic_x;
        }
        let n0 = n0.normalize();
        let d_pc = d_ly / LY_PER_PC;
        let sin_t = if d_pc > 0.0 {
            (sun_above_plane_pc / d_pc).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let cos_t = (1.0 - sin_t * sin_t).sqrt();
        let gc_z = cos_t * n0 - sin_t * g;
        let sun_rel = -centre_ly;
        let in_plane = sun_rel - sun_rel.dot(gc_z) * gc_z;
        let gc_x = if in_plane.length_squared() > 0.0 {
            in_plane.normalize()
        } else {
            -g
        };
        let gc_y = gc_z.cross(gc_x);
        Self {
            centre_ly,
            sun_ly: DVec3::ZERO,
            galactic_x,
            galactic_y,
            galactic_z,
            gc_x,
            gc_y,
            gc_z,
            sun_r_pc: in_plane.length() / LY_PER_PC,
            sun_z_pc: sun_rel.dot(gc_z) / LY_PER_PC,
        }
    }

    /// The frame of the bundled `Milky Way` entry.
    pub fn bundled() -> Self {
        Self::new(
            universe_from_equatorial(
                BUNDLED_CENTRE_RA_HOURS,
                BUNDLED_CENTRE_DEC_DEG,
                BUNDLED_CENTRE_DISTANCE_LY,
            ),
            SUN_ABOVE_PLANE_PC,
        )
    }

    /// The universe direction of galactic longitude and latitude (degrees).
    pub fn direction_from_galactic(&self, l_deg: f64, b_deg: f64) -> DVec3 {
        let (sl, cl) = l_deg.to_radians().sin_cos();
        let (sb, cb) = b_deg.to_radians().sin_cos();
        cb * cl * self.galactic_x + cb * sl * self.galactic_y + sb * self.galactic_z
    }

    /// (l in [0, 360), b) in degrees of a universe direction (any length but zero).
    pub fn galactic_from_direction(&self, dir: DVec3) -> (f64, f64) {
        let d = dir.normalize_or_zero();
        let x = d.dot(self.galactic_x);
        let y = d.dot(self.galactic_y);
        let z = d.dot(self.galactic_z).clamp(-1.0, 1.0);
        (
            y.atan2(x).to_degrees().rem_euclid(360.0),
            z.asin().to_degrees(),
        )
    }

    /// The rotation that takes universe-frame vectors to galactocentric ones (rows are the
    /// galactocentric axes); the GPU pass gets it as a matrix.
    pub fn galactocentric_from_universe(&self) -> DMat3 {
        DMat3::from_cols(self.gc_x, self.gc_y, self.gc_z).transpose()
    }

    /// Galactocentric Cartesian coordinates of a universe point, pc.
    pub fn galactocentric_pc(&self, pos_ly: DVec3) -> DVec3 {
        let rel = pos_ly - self.centre_ly;
        DVec3::new(rel.dot(self.gc_x), rel.dot(self.gc_y), rel.dot(self.gc_z)) / LY_PER_PC
    }

    /// A galactocentric direction of a universe direction.
    pub fn galactocentric_dir(&self, dir: DVec3) -> DVec3 {
        DVec3::new(dir.dot(self.gc_x), dir.dot(self.gc_y), dir.dot(self.gc_z))
    }

    /// The universe point of galactocentric coordinates in pc.
    pub fn universe_from_galactocentric_pc(&self, q_pc: DVec3) -> DVec3 {
        self.centre_ly + (q_pc.x * self.gc_x + q_pc.y * self.gc_y + q_pc.z * self.gc_z) * LY_PER_PC
    }

    /// Cylindrical galactocentric coordinates of a universe point.
    pub fn cylindrical(&self, pos_ly: DVec3) -> Cylindrical {
        let q = self.galactocentric_pc(pos_ly);
        Cylindrical {
            r_pc: q.x.hypot(q.y),
            phi_rad: q.y.atan2(q.x),
            z_pc: q.z,
        }
    }
}

impl Default for GalacticFrame {
    fn default() -> Self {
        Self::bundled()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
        (a - b).length() < tol
    }

    #[test]
    fn the_pole_and_centre_are_the_iau_directions() {
        let f = GalacticFrame::bundled();
        // SPEC §2 written out for the pole, independently of the helper.
        let (a, d, e) = (
            crate::astro::constants::NGP_RA_DEG.to_radians(),
            crate::astro::constants::NGP_DEC_DEG.to_radians(),
            crate::astro::constants::J2000_OBLIQUITY_DEG.to_radians(),
        );
        let pole = DVec3::new(
            d.cos() * a.cos(),
            e.cos() * d.sin() - e.sin() * d.cos() * a.sin(),
            -(e.sin() * d.sin() + e.cos() * d.cos() * a.sin()),
        );
        assert!(close(f.galactic_z, pole, 1e-6));
        let (l, b) = f.galactic_from_direction(f.galactic_z);
        assert!((b - 90.0).abs() < 1e-6, "{l} {b}");
        let (l, b) = f.galactic_from_direction(f.centre_ly);
        // The catalog's centre is 0.0008° from the IAU l = 0.
        assert!(l.min(360.0 - l) < 0.01 && b.abs() < 0.01, "{l} {b}");
        // l = 90° is in Cygnus: RA 21h12m, Dec +48.3° (the IAU definition's (l, b) = (90, 0)).
        let cyg = universe_from_equatorial(21.2, 48.33, 1.0);
        let (l, b) = f.galactic_from_direction(cyg);
        assert!((l - 90.0).abs() < 0.3 && b.abs() < 0.3, "{l} {b}");
    }

    #[test]
    fn the_sun_is_65_ly_above_the_plane_at_8_5_kpc() {
        let f = GalacticFrame::bundled();
        let c = f.cylindrical(DVec3::ZERO);
        assert!((c.z_pc - SUN_ABOVE_PLANE_PC).abs() < 1e-9);
        assert!((c.z_pc * LY_PER_PC - 67.8).abs() < 0.1);
        assert!((c.r_pc * LY_PER_PC - 27_720.0).abs() < 1.0);
        assert!(c.phi_rad.abs() < 1e-12);
        let centre = f.galactocentric_pc(f.centre_ly);
        assert!(centre.length() < 1e-9);
    }

    #[test]
    fn round_trips() {
        let f = GalacticFrame::bundled();
        for (l, b) in [(0.0, 0.0), (45.0, 10.0), (200.0, -60.0), (359.0, 89.0)] {
            let (l2, b2) = f.galactic_from_direction(f.direction_from_galactic(l, b));
            let dl = (l2 - l + 180.0).rem_euclid(360.0) - 180.0;
            assert!(
                dl.abs() < 1e-9 && (b2 - b).abs() < 1e-9,
                "{l} {b} {l2} {b2}"
            );
        }
        let p = DVec3::new(1234.0, -5678.0, 91011.0);
        let q = f.galactocentric_pc(p);
        assert!(close(f.universe_from_galactocentric_pc(q), p, 1e-6));
        let m = f.galactocentric_from_universe();
        assert!(close(m * DVec3::X, f.galactocentric_dir(DVec3::X), 1e-12));
    }

    #[test]
    fn a_moved_centre_carries_the_frame() {
        let c = universe_from_equatorial(6.0, 10.0, 30_000.0);
        let f = GalacticFrame::new(c, SUN_ABOVE_PLANE_PC);
        assert!((f.cylindrical(DVec3::ZERO).z_pc - SUN_ABOVE_PLANE_PC).abs() < 1e-9);
        assert!(f.galactocentric_pc(c).length() < 1e-9);
        assert!((f.gc_x.cross(f.gc_y) - f.gc_z).length() < 1e-12);
    }
}
