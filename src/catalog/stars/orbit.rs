//! A star's `EllipticalOrbit` around its `OrbitBarycenter`, evaluated once, at J2000.0
//! (JD 2451545.0 TT).
//!
//! The elements are Celestia's (`CreateEllipticalOrbit` with star units): `Period` in
//! years, `SemiMajorAxis` (or `PericenterDistance`) in AU unless a length unit is given,
//! angles in degrees in the J2000 ecliptic, `Epoch` a Julian date (default J2000),
//! `ArgOfPericenter` or `LongOfPericenter`, `MeanAnomaly` or `MeanLongitude`. The offset
//! from the barycenter is `Rz(Ω)·Rx(i)·Rz(ω)·(a(cos E − e), a√(1−e²) sin E, 0)` in the
//! ecliptic, turned into the universe frame as Celestia's `EllipticalOrbit` does
//! (`(x, z, −y)`). Why one epoch: the sky a user sees does not move with time in Nebulon
//! (there is no simulation clock), and J2000 is the frame's own epoch.

use glam::DVec3;

use crate::catalog::astro::{KM_PER_AU, KM_PER_LY};

use crate::astro::constants::DAYS_PER_JULIAN_YEAR as DAYS_PER_YEAR;
/// Julian date of J2000.0.
pub use crate::astro::constants::J2000_JD;

#[derive(Copy, Clone, Debug, PartialEq)]
pub struct KeplerOrbit {
    pub period_days: f64,
    pub semi_major_axis_ly: f64,
    pub eccentricity: f64,
    pub inclination_deg: f64,
    pub ascending_node_deg: f64,
    pub arg_of_pericenter_deg: f64,
    pub mean_anomaly_deg: f64,
    pub epoch_jd: f64,
}

impl KeplerOrbit {
    pub fn au_to_ly(au: f64) -> f64 {
        au * KM_PER_AU / KM_PER_LY
    }

    pub fn years_to_days(years: f64) -> f64 {
        years * DAYS_PER_YEAR
    }

    /// The offset from the barycenter at Julian date `jd`, universe frame, ly. Only
    /// bound orbits (0 ≤ e < 1) are built by the loader.
    pub fn offset_ly_at(&self, jd: f64) -> DVec3 {
        let e = self.eccentricity;
        let a = self.semi_major_axis_ly;
        let mean = self.mean_anomaly_deg.to_radians()
            + std::f64::consts::TAU * (jd - self.epoch_jd) / self.period_days;
        let mean = mean.rem_euclid(std::f64::consts::TAU);
        let ecc_anomaly = solve_kepler(mean, e);
        let x = a * (ecc_anomaly.cos() - e);
        let y = a * (1.0 - e * e).sqrt() * ecc_anomaly.sin();
        let rot = glam::DQuat::from_rotation_z(self.ascending_node_deg.to_radians())
            * glam::DQuat::from_rotation_x(self.inclination_deg.to_radians())
            * glam::DQuat::from_rotation_z(self.arg_of_pericenter_deg.to_radians());
        let p = rot * DVec3::new(x, y, 0.0);
        DVec3::new(p.x, p.z, -p.y)
    }

    /// The offset at J2000.0.
    pub fn offset_ly(&self) -> DVec3 {
        self.offset_ly_at(J2000_JD)
    }
}

/// E − e·sin E = M by Newton's method from a start that converges for every 0 ≤ e < 1.
fn solve_kepler(mean: f64, e: f64) -> f64 {
    let mut ecc = if e < 0.8 { mean } else { std::f64::consts::PI };
    for _ in 0..50 {
        let f = ecc - e * ecc.sin() - mean;
        let step = f / (1.0 - e * ecc.cos());
        ecc -= step;
        if step.abs() < 1e-14 {
            break;
        }
    }
    ecc
}

#[cfg(test)]
mod tests {
    use super::*;

    fn orbit(e: f64, i: f64, node: f64, peri: f64, m: f64) -> KeplerOrbit {
        KeplerOrbit {
            period_days: 1000.0,
            semi_major_axis_ly: 2.0,
            eccentricity: e,
            inclination_deg: i,
            ascending_node_deg: node,
            arg_of_pericenter_deg: peri,
            mean_anomaly_deg: m,
            epoch_jd: J2000_JD,
        }
    }

    #[test]
    fn pericenter_and_apocenter_in_the_ecliptic() {
        // Face-on, no rotation: pericentre on the ecliptic x axis at a(1−e).
        let p = orbit(0.5, 0.0, 0.0, 0.0, 0.0).offset_ly();
        assert!((p - DVec3::new(1.0, 0.0, 0.0)).length() < 1e-12, "{p}");
        // Apocentre at a(1+e) on −x.
        let p = orbit(0.5, 0.0, 0.0, 0.0, 180.0).offset_ly();
        assert!((p - DVec3::new(-3.0, 0.0, 0.0)).length() < 1e-12, "{p}");
        // Half a period later is the apocentre too.
        let o = orbit(0.5, 0.0, 0.0, 0.0, 0.0);
        let p = o.offset_ly_at(J2000_JD + 500.0);
        assert!((p - DVec3::new(-3.0, 0.0, 0.0)).length() < 1e-9, "{p}");
    }

    #[test]
    fn angles_turn_the_ellipse_as_in_celestia() {
        // ω = 90°: the pericentre lies on ecliptic +y, which is universe −z.
        let p = orbit(0.0, 0.0, 0.0, 90.0, 0.0).offset_ly();
        assert!((p - DVec3::new(0.0, 0.0, -2.0)).length() < 1e-12, "{p}");
        // i = 90°, Ω = 0, ω = 90°: the pericentre is at the ecliptic north pole, universe +y.
        let p = orbit(0.0, 90.0, 0.0, 90.0, 0.0).offset_ly();
        assert!((p - DVec3::new(0.0, 2.0, 0.0)).length() < 1e-12, "{p}");
        // Kepler's equation: at M = 90°, e = 0.9, E − e sin E = M.
        let e = solve_kepler(std::f64::consts::FRAC_PI_2, 0.9);
        assert!((e - 0.9 * e.sin() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
