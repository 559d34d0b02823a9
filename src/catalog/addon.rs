//! A photograph as a Celestia add-on: the `.dsc` Nebula entry that places an image's
//! reconstructed volume where the image lies on the sky (`nebulon addon photo`).
//!
//! Given where the image lies ([`SkyFrame`]: from its FITS WCS or from the user's RA, Dec,
//! field and rotation) and the distance, the box is oriented so that it looks from the Sun
//! as the photograph does (SPEC §2, world_from_local = `T · R(q) · S(Radius)`):
//! - box +z points from the nebula to the Sun, box +y along the image's up on the sky and
//!   box +x along its right (`R = [right | up | to_sun]` in the universe frame, a proper
//!   rotation because the prepared image has the sky's parity);
//! - `Radius` is half the field across the image's longest side at that distance (the
//!   reconstruction puts the longest side across the box's longest axis, `2·Radius`);
//! - the object's position is the central star where the reconstruction found one (else the
//!   image's centre), at the given distance, and `CentralStar` is that point in box units,
//!   so the box is shifted to put it there.
//!
//! The image itself is the entry's `Mesh`; the universe reconstructs it on first use
//! (`crate::volume::VolumeLocation::Reconstructed`).

use glam::{DMat3, DQuat, DVec3};

use super::astro::J2000_OBLIQUITY_DEG;
use crate::imagery::SkyFrame;
use crate::imagery::wcs::ra_dec_from_unit;

/// Distances an add-on may give, in light-years: beyond the Solar System, within the
/// observable universe.
pub const DISTANCE_RANGE_LY: std::ops::RangeInclusive<f64> = 1e-3..=1e11;
/// Fields across the image's width, in arcseconds: from a hundredth of an arcsecond to
/// 10° (the gnomonic projection and a flat box stop being a fair model beyond).
pub const FIELD_RANGE_ARCSEC: std::ops::RangeInclusive<f64> = 1e-2..=36_000.0;

/// The universe-frame direction of an equatorial (J2000) one: SPEC §2's rotation by the
/// obliquity, the same as [`super::astro::universe_from_equatorial`].
pub fn universe_from_equatorial_dir(v: DVec3) -> DVec3 {
    let (s, c) = J2000_OBLIQUITY_DEG.to_radians().sin_cos();
    DVec3::new(v.x, c * v.z - s * v.y, -(s * v.z + c * v.y))
}

/// Where an image's nebula goes: the `.dsc` values.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PhotoPlacement {
    pub ra_hours: f64,
    pub dec_deg: f64,
    pub distance_ly: f64,
    pub radius_ly: f64,
    /// Unit axis and angle (degrees, in `[0, 180]`) of `q`.
    pub axis: [f64; 3],
    pub angle_deg: f64,
    /// The object's point in box units (the image's longest half-side is 1).
    pub central_star: [f64; 3],
    /// The box centre in the universe frame (ly), for reports and tests.
    pub center_ly: [f64; 3],
}

/// Places the image at `frame` at `distance_ly`; `star_px` is the central star in the
/// prepared plane (pixel units, centres at `+0.5`), if one was found.
pub fn place(frame: &SkyFrame, distance_ly: f64, star_px: Option<[f64; 2]>) -> PhotoPlacement {
    let (w, h) = (frame.width as f64, frame.height as f64);
    let longest = w.max(h);
    let point = star_px.unwrap_or([w / 2.0, h / 2.0]);
    let dir = frame.direction(point[0], point[1]);
    let (ra_deg, dec_deg) = ra_dec_from_unit(dir);
    let central_star = [
        (point[0] - w / 2.0) * 2.0 / longest,
        (h / 2.0 - point[1]) * 2.0 / longest,
        0.0,
    ];
    let radius_ly = distance_ly * (0.5 * longest * frame.rad_per_px).tan();
    let to_sun = -universe_from_equatorial_dir(frame.centre);
    let up = universe_from_equatorial_dir(frame.up);
    // Exactly orthonormal: up across the line of sight, right completing the frame.
    let up = (up - to_sun * up.dot(to_sun)).normalize();
    let right = up.cross(to_sun);
    let q = DQuat::from_mat3(&DMat3::from_cols(right, up, to_sun)).normalize();
    let (mut axis, mut angle) = q.to_axis_angle();
    if angle > std::f64::consts::PI {
        axis = -axis;
        angle = 2.0 * std::f64::consts::PI - angle;
    }
    if angle.abs() < 1e-12 {
        axis = DVec3::Y;
        angle = 0.0;
    }
    let position = universe_from_equatorial_dir(dir) * distance_ly;
    let star = DVec3::from_array(central_star);
    let center = position - q * (star * radius_ly);
    PhotoPlacement {
        ra_hours: ra_deg / 15.0,
        dec_deg,
        distance_ly,
        radius_ly,
        axis: axis.to_array(),
        angle_deg: angle.to_degrees(),
        central_star,
        center_ly: center.to_array(),
    }
}

/// A number with about `sig` significant digits, never in a form the `.dsc` lexer rejects.
fn num(x: f64, decimals: usize) -> String {
    if x != 0.0 && x.abs() < 1e-2 {
        format!("{x:.6e}")
    } else {
        format!("{x:.decimals$}")
    }
}

/// The `.dsc` Nebula entry (Nebulon's `CentralStar` extension included; Celestia ignores
/// it). `name` may carry aliases (`"Ring Nebula:M 57"`); `mesh` is the image's file name.
pub fn dsc_entry(name: &str, nebula_type: &str, mesh: &str, p: &PhotoPlacement) -> String {
    let esc = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
    format!(
        "Nebula \"{name}\"\n{{\n\
         \tType      \"{ty}\"\n\
         \tMesh      \"{mesh}\"   # reconstructed on first use (nebulon addon photo)\n\
         \tRA        {ra:.8}\n\
         \tDec       {dec:.7}\n\
         \tDistance  {dist}\n\
         \tRadius    {radius}   # half the image's longest side at this distance\n\
         \tAxis      [{a0:.8} {a1:.8} {a2:.8}]   # box +z to the Sun, +y the image's up\n\
         \tAngle     {angle:.6}\n\
         \tCentralStar [{s0:.5} {s1:.5} {s2:.5}]   # Nebulon extension: the position in the box\n\
         }}\n",
        name = esc(name),
        ty = esc(nebula_type),
        mesh = esc(mesh),
        ra = p.ra_hours,
        dec = p.dec_deg,
        dist = num(p.distance_ly, 4),
        radius = num(p.radius_ly, 7),
        a0 = p.axis[0],
        a1 = p.axis[1],
        a2 = p.axis[2],
        angle = p.angle_deg,
        s0 = p.central_star[0],
        s1 = p.central_star[1],
        s2 = p.central_star[2],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog::astro::universe_from_equatorial;

    #[test]
    fn the_direction_rotation_is_the_position_formulas() {
        for (ra, dec) in [
            (0.0, 0.0),
            (7.7, -14.7),
            (19.75, 50.5),
            (3.0, 90.0),
            (12.0, -89.0),
        ] {
            let v = crate::imagery::wcs::unit_from_ra_dec(ra * 15.0, dec);
            let want = universe_from_equatorial(ra, dec, 1.0);
            assert!((universe_from_equatorial_dir(v) - want).length() < 1e-12);
        }
    }

    #[test]
    fn a_north_up_image_at_the_equinox_is_turned_by_hand() {
        // RA 0, Dec 0, north up: the Sun is at −x from the nebula (which is at +x); up is
        // the celestial pole, in the universe frame (0, cos ε, −sin ε); right is west, which
        // at RA 0 is −(east) = −(0, 1, 0)_eq → universe (0, sin ε, cos ε).
        let f = SkyFrame::from_flags(0.0, 0.0, 60.0, 0.0, 100, 100);
        let p = place(&f, 1000.0, None);
        let q = DQuat::from_axis_angle(DVec3::from_array(p.axis), p.angle_deg.to_radians());
        let e = J2000_OBLIQUITY_DEG.to_radians();
        let close = |a: DVec3, b: DVec3| assert!((a - b).length() < 1e-12, "{a} vs {b}");
        close(q * DVec3::Z, -DVec3::X);
        close(q * DVec3::Y, DVec3::new(0.0, e.cos(), -e.sin()));
        close(q * DVec3::X, DVec3::new(0.0, e.sin(), e.cos()));
        // Radius: half of 60″ at 1000 ly.
        assert!((p.radius_ly - 1000.0 * (30f64 / 3600.0).to_radians().tan()).abs() < 1e-12);
        assert_eq!(p.central_star, [0.0; 3]);
        assert!(p.ra_hours.abs() < 1e-12 && p.dec_deg.abs() < 1e-12);
        assert!(p.angle_deg >= 0.0 && p.angle_deg <= 180.0);
    }

    #[test]
    fn an_off_centre_star_moves_the_position_not_the_box() {
        let f = SkyFrame::from_flags(5.5, 20.0, 100.0, 33.0, 200, 100);
        let centred = place(&f, 2000.0, None);
        let star = place(&f, 2000.0, Some([150.0, 20.0]));
        // The box centre is the same up to the sphere's second order: the star sits at the
        // distance, the box's mid-plane point under it d·(1 − cos θ) nearer, θ = 29″ from
        // the centre: 1e-8·d = 4e-5 radii here.
        let d = DVec3::from_array(centred.center_ly).distance(DVec3::from_array(star.center_ly));
        assert!(d < 1e-4 * centred.radius_ly, "{d}");
        // The star is 50 px right and 30 px up of the centre: in box units (longest side
        // 200 px = 2) (0.5, 0.3).
        assert!((star.central_star[0] - 0.5).abs() < 1e-12);
        assert!((star.central_star[1] - 0.3).abs() < 1e-12);
        // On the sky it is 0.5″·√(50² + 30²) from the centre.
        let a = crate::imagery::wcs::unit_from_ra_dec(centred.ra_hours * 15.0, centred.dec_deg);
        let b = crate::imagery::wcs::unit_from_ra_dec(star.ra_hours * 15.0, star.dec_deg);
        let sep = a.angle_between(b).to_degrees() * 3600.0;
        assert!((sep - 0.5 * 50f64.hypot(30.0)).abs() < 1e-6, "{sep}");
    }

    #[test]
    fn entries_parse_back_to_the_same_placement() {
        let f = SkyFrame::from_flags(18.8932, 33.0292, 230.0, -12.5, 300, 200);
        let p = place(&f, 2570.0, Some([160.0, 90.0]));
        let text = dsc_entry("Ring Nebula:M 57", "Planetary", "ring.png", &p);
        let mut c = super::super::Catalog::new();
        let r = c.load_str(&text, std::path::Path::new("/nowhere/ring.dsc"));
        assert_eq!(r.counts.values().sum::<usize>(), 1, "{text}");
        let o = c.get(c.find("M 57").expect("alias")).expect("object");
        let pos = universe_from_equatorial(p.ra_hours, p.dec_deg, 2570.0);
        // RA to 1e-8 h and Dec to 1e-7° in the text: within a milliarcsecond.
        let sep = o.position_ly.angle_between(pos).to_degrees() * 3600.0;
        assert!(sep < 1e-3, "{sep}\"");
        assert!((o.position_ly.length() - 2570.0).abs() < 1e-9);
        let q = DQuat::from_axis_angle(DVec3::from_array(p.axis), p.angle_deg.to_radians());
        assert!(o.orientation().angle_between(q) < 1e-7);
        assert!((o.radius_ly / p.radius_ly - 1.0).abs() < 1e-6);
    }
}
