//! Which catalog stars light a nebula's dust (issue 28 item 3), and how bright they are on
//! the emission's scale. The universe sees both the catalogs' stars and the nebulae; the
//! dust room ([`crate::dust`]) takes the result as plain values ([`Star`] in box space).
//!
//! **Reach.** A star lights a nebula when it is a star (not a barycenter) and
//! - it lies inside the nebula's box, whatever its magnitude; or
//! - it lies within [`REACH_RADII`] radii of the centre and the light it delivers to the
//!   box is at least [`LIGHT_FRACTION`] of the brightest such star's: its apparent
//!   magnitude seen from the centre (a star closer than one radius counting as one radius
//!   away, the light a typical voxel gets) is at most 5 magnitudes fainter.
//!
//! At most [`MAX_LIGHTS`] stars light one nebula, brightest first: each costs an
//! optical-depth volume (`gpu::optical_depth`).
//!
//! **Photometric scale.** The march's radiance is in the emission's unit (a pixel value,
//! SPEC §3); summed over solid angle it is a flux in pixel values × steradians. A star's
//! flux on that scale is [`star_flux_zero_point`] × 10^(−0.4 m): the light the star pass
//! draws for a star of the saturation magnitude (its core at full brightness,
//! [`crate::view::starlight::SATURATION_MAG`], over a disc of the default size) at the
//! default shot's pixel solid angle (640×360, 45° vertical field of view, SPEC §6). With
//! [`Star::from_absolute_magnitude`] on that zero point, the light a nebula scatters,
//! summed over all directions, is at most albedo × what its dust intercepts of that flux:
//! a reflection nebula never sends more light than its stars give it. A nebula's
//! `Intensity` scales its scattered light as it scales its emission.

use glam::{DVec3, Vec3};

use crate::astro::constants::TEN_PARSECS_LY;
use crate::catalog::stars::StarDatabase;
use crate::dust::scatter::Star;
use crate::view::NebulaPlacement;
use crate::view::starlight::{
    DEFAULT_DISC_SIZE_PX, SATURATION_MAG, apparent_magnitude, star_color,
};

/// A star outside the box lights it from at most this many radii from the centre.
pub const REACH_RADII: f64 = 3.0;
/// ... when it delivers at least this fraction of the brightest lighting star's light.
pub const LIGHT_FRACTION: f64 = 0.01;
/// The most stars that light one nebula, brightest first: all the shader holds
/// (`MAX_DUST_STARS`). Each costs an optical-depth volume and 8 texel loads per dusty
/// sample, which the frame budget weighs. The Pleiades at their cluster's distance put 21
/// stars in the Merope Nebula's reach; its brightest 16 give about 95 % of their light.
/// Lit by 16 or by 12, six interleaved runs of its tour each gave p99 within 44.9–65.3 ms
/// (medians 59.3 and 57.4 ms): the budget absorbs the extra stars.
pub const MAX_LIGHTS: usize = 16;
const _: () = assert!(MAX_LIGHTS <= crate::raymarch::gpu_data::MAX_DUST_STARS);

/// The flux of magnitude 0 in pixel values × steradians (see the module docs): the star
/// pass's saturated core, ∫(1 − (r/R)²)² dA = πR²/3 pixels with R half the default disc
/// size, times the pixel solid angle of the default shot, times 10^(0.4·SATURATION_MAG).
pub fn star_flux_zero_point() -> f32 {
    let radius_px = 0.5 * f64::from(DEFAULT_DISC_SIZE_PX);
    let core_px = std::f64::consts::PI * radius_px * radius_px / 3.0;
    let pixel_rad = 2.0 * (22.5f64).to_radians().tan() / 360.0;
    let saturated = core_px * pixel_rad * pixel_rad;
    (saturated * 10f64.powf(0.4 * f64::from(SATURATION_MAG))) as f32
}

/// One star lighting a nebula: which, how it is named, and its light in box space.
#[derive(Clone, Debug, PartialEq)]
pub struct NebulaLight {
    /// Index in the star database.
    pub star_index: usize,
    pub name: String,
    /// Its apparent magnitude seen from the nebula's centre (at least one radius away).
    pub app_mag_at_centre: f64,
    pub inside: bool,
    pub star: Star,
}

/// A candidate star as plain values.
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    pub index: usize,
    pub pos_ly: DVec3,
    pub abs_mag: f64,
    pub colour: [f32; 3],
}

/// The box-space position of universe point `pos_ly` for a nebula at `placement` (SPEC
/// §2–3: local = R(q)⁻¹ (p − centre) / Radius, path-length units are half of that).
pub fn box_point(placement: &NebulaPlacement, pos_ly: DVec3) -> DVec3 {
    placement.orientation.inverse() * (pos_ly - placement.center_ly) / placement.radius_ly * 0.5
}

/// The stars of `candidates` that light a nebula at `placement` whose volume has `dims`
/// (the criterion of the module docs), brightest first, with their box-space light.
/// `name` names a chosen star.
pub fn select(
    placement: &NebulaPlacement,
    dims: [u32; 3],
    candidates: impl IntoIterator<Item = Candidate>,
    name: impl Fn(usize) -> String,
) -> Vec<NebulaLight> {
    let radius = placement.radius_ly;
    if !(radius > 0.0 && radius.is_finite()) {
        return Vec::new();
    }
    let longest = f64::from(dims.into_iter().max().unwrap_or(1).max(1));
    let half =
        DVec3::new(f64::from(dims[0]), f64::from(dims[1]), f64::from(dims[2])) / longest * 0.5;
    let mut near: Vec<(Candidate, f64, bool)> = candidates
        .into_iter()
        .filter(|c| c.pos_ly.is_finite() && c.abs_mag.is_finite())
        .filter_map(|c| {
            let d = c.pos_ly.distance(placement.center_ly);
            if d > REACH_RADII * radius {
                return None;
            }
            let inside = box_point(placement, c.pos_ly).abs().cmple(half).all();
            Some((c, apparent_magnitude(c.abs_mag, d.max(radius)), inside))
        })
        .collect();
    let brightest = near.iter().map(|n| n.1).fold(f64::INFINITY, f64::min);
    let faintest = brightest - 2.5 * LIGHT_FRACTION.log10();
    near.retain(|n| n.2 || n.1 <= faintest);
    near.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.index.cmp(&b.0.index)));
    if near.len() > MAX_LIGHTS {
        log::info!(
            "{} stars reach a nebula of {radius} ly; the {MAX_LIGHTS} brightest light it",
            near.len()
        );
        near.truncate(MAX_LIGHTS);
    }
    let zero_point = star_flux_zero_point();
    let ten_parsecs_box = (TEN_PARSECS_LY / (2.0 * radius)) as f32;
    near.into_iter()
        .map(|(c, m, inside)| NebulaLight {
            star_index: c.index,
            name: name(c.index),
            app_mag_at_centre: m,
            inside,
            star: Star::from_absolute_magnitude(
                box_point(placement, c.pos_ly).as_vec3(),
                c.abs_mag as f32,
                Vec3::from_array(c.colour),
                zero_point,
                ten_parsecs_box,
            ),
        })
        .collect()
}

/// [`select`] over a star database: colours from the spectral types' temperatures
/// (Celestia's tables, [`star_color`]), names as the HUD shows them.
pub fn lights_from_catalog(
    placement: &NebulaPlacement,
    dims: [u32; 3],
    stars: &StarDatabase,
) -> Vec<NebulaLight> {
    let reach = REACH_RADII * placement.radius_ly;
    let candidates = stars
        .stars()
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.is_barycenter() && s.pos_ly.distance(placement.center_ly) <= reach)
        .map(|(index, s)| Candidate {
            index,
            pos_ly: s.pos_ly,
            abs_mag: f64::from(s.abs_mag),
            colour: star_color(s.temperature_k()),
        });
    select(placement, dims, candidates, |i| stars.display_name(i))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;

    fn placement() -> NebulaPlacement {
        NebulaPlacement {
            center_ly: DVec3::new(100.0, -50.0, 20.0),
            orientation: DQuat::from_axis_angle(DVec3::Y, 0.7),
            radius_ly: 2.0,
        }
    }

    fn at(index: usize, local: DVec3, abs_mag: f64) -> Candidate {
        let p = placement();
        Candidate {
            index,
            pos_ly: p.center_ly + p.orientation * (local * p.radius_ly),
            abs_mag,
            colour: [1.0, 0.9, 0.8],
        }
    }

    #[test]
    fn inside_stars_always_light_and_outside_ones_by_their_light() {
        // Box of a 64×32×32 volume: local half extents (1, 0.5, 0.5).
        let stars = [
            at(0, DVec3::new(0.9, 0.0, 0.4), 12.0), // inside, faint: kept
            at(1, DVec3::new(0.0, 0.7, 0.0), -2.0), // outside, bright: the brightest
            at(2, DVec3::new(2.5, 0.0, 0.0), 0.0),  // 4 mag fainter at 2.5 R: kept (> 1 %)
            at(3, DVec3::new(0.0, 2.9, 0.0), 5.0),  // 7 mag fainter, 2.9 R: dropped
            at(4, DVec3::new(3.2, 0.0, 0.0), -5.0), // beyond 3 R: dropped
        ];
        let lights = select(&placement(), [64, 32, 32], stars, |i| format!("s{i}"));
        let names: Vec<&str> = lights.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["s1", "s2", "s0"]);
        assert!(lights[2].inside && !lights[0].inside);
        // Star 2's magnitude from the centre: M + 5 log10(5 ly / 32.6156 ly).
        let m2 = 5.0 * (5.0f64 / 32.6156).log10();
        assert!((lights[1].app_mag_at_centre - m2).abs() < 1e-9);
        // Box space: local / 2, in the nebula's own frame.
        let b = lights[2].star.pos_box;
        assert!((b - Vec3::new(0.45, 0.0, 0.2)).length() < 1e-5, "{b}");
    }

    #[test]
    fn a_stars_irradiance_is_its_flux_at_that_distance() {
        // E(r) = power / (4π r²) must equal F0 · 10^(−0.4 m(r)), m the magnitude seen from
        // r (SPEC §1.3), in path-length units: r_box = r_ly / (2 R).
        let lights = select(
            &placement(),
            [32, 32, 32],
            [at(0, DVec3::new(0.2, 0.1, 0.0), 1.5)],
            |_| String::new(),
        );
        let star = lights[0].star;
        let r_ly = 7.0f64;
        let r_box = (r_ly / (2.0 * placement().radius_ly)) as f32;
        let irradiance = star.power.x / (4.0 * std::f32::consts::PI * r_box * r_box);
        let m = 1.5 + 5.0 * (r_ly / 32.6156).log10();
        let flux = star_flux_zero_point() as f64 * 10f64.powf(-0.4 * m);
        assert!(
            ((irradiance as f64) / flux - 1.0).abs() < 1e-5,
            "{irradiance} vs {flux}"
        );
        // The default shot's saturated star: 2.5 px disc, 45° over 360 px.
        let px = 2.0 * 22.5f64.to_radians().tan() / 360.0;
        let saturated = std::f64::consts::PI * 2.5 * 2.5 / 3.0 * px * px;
        assert!((star_flux_zero_point() as f64 / (saturated * 10f64.powf(0.4)) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn no_star_in_reach_and_bad_radii_give_no_light() {
        assert!(
            select(
                &placement(),
                [8, 8, 8],
                [at(0, DVec3::new(5.0, 0.0, 0.0), -9.0)],
                |_| String::new()
            )
            .is_empty()
        );
        let zero = NebulaPlacement {
            radius_ly: 0.0,
            ..placement()
        };
        assert!(
            select(
                &zero,
                [8, 8, 8],
                [at(0, DVec3::ZERO, 0.0)],
                |_| String::new()
            )
            .is_empty()
        );
        let many: Vec<Candidate> = (0..40)
            .map(|i| at(i, DVec3::new(0.01 * i as f64, 0.0, 0.0), 5.0))
            .collect();
        assert_eq!(
            select(&placement(), [8, 8, 8], many, |_| String::new()).len(),
            MAX_LIGHTS
        );
    }
}
