//! The sky's frames and numbers, below every room that places or measures anything: SPEC
//! §2's universe frame (Celestia's ecliptic J2000, y up, light-years) reached from
//! equatorial coordinates, and the physical constants with their sources ([`constants`]).
//! The catalogs, the camera's named poses and the star pass all build on it; it imports
//! nothing of Nebulon's.

pub mod constants;

use glam::{DMat3, DVec3};

use constants::J2000_OBLIQUITY_DEG;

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

/// universe_from_galactic: the IAU galactic axes (x towards l = 0, b = 0; y towards
/// l = 90°; z to the north galactic pole) as universe-frame unit vectors, from SPEC §1.4's
/// pole and zero of longitude (the axes as published are orthogonal to 1e-6; the pole is
/// made exactly perpendicular to l = 0). The one definition of the galactic frame: the
/// galaxy model and the whole-sky projections both use it.
pub fn universe_from_galactic() -> DMat3 {
    use constants::{L0_DEC_DEG, L0_RA_DEG, NGP_DEC_DEG, NGP_RA_DEG};
    let x = universe_from_equatorial(L0_RA_DEG / 15.0, L0_DEC_DEG, 1.0);
    let pole = universe_from_equatorial(NGP_RA_DEG / 15.0, NGP_DEC_DEG, 1.0);
    let z = (pole - pole.dot(x) * x).normalize();
    DMat3::from_cols(x, z.cross(x), z)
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
}
