//! Named scenes: a camera pose plus what it looks at, shared by the window, `nebulon shot`,
//! the tests and the benches, so a failing golden can be reproduced by name.
//!
//! The thesis shows each nebula "aus der Ferne, aus der Nähe, aus dem Inneren" (from far,
//! near and inside): [`View`] fixes those three poses relative to a nebula's own frame.

use glam::{DQuat, DVec3};

use super::{Camera, NebulaPlacement, parse_named};

/// The thesis's three views of a nebula, and the view from Earth.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum View {
    Far,
    Near,
    Inside,
    /// From the Sun's direction, framed as the nebula's photograph: the box's x–y face
    /// (which a reconstructed nebula's photograph fills) fills the field's height.
    Earth,
}

impl View {
    /// The thesis's three views (the goldens' set).
    pub const ALL: [View; 3] = [View::Far, View::Near, View::Inside];

    pub fn name(self) -> &'static str {
        match self {
            View::Far => "far",
            View::Near => "near",
            View::Inside => "inside",
            View::Earth => "earth",
        }
    }
}

impl std::str::FromStr for View {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_named(s, "view")
    }
}

/// Camera distance from a nebula's centre for the far view, in radii: the nebula spans
/// about a third of a 45° field.
pub const FAR_RADII: f64 = 6.0;
/// The near view fills most of the field.
pub const NEAR_RADII: f64 = 2.6;
/// The inside view sits this fraction of the shortest half-edge from the centre.
pub const INSIDE_FRACTION: f64 = 0.5;

/// The direction, in the nebula's own frame, that every view looks from: slightly above
/// the volume's +z axis, so bipolar nebulae laid along x show their full length.
pub fn view_direction_local() -> DVec3 {
    DVec3::new(0.0, 0.35, 1.0).normalize()
}

/// The camera for `view` (or an explicit distance in ly) of a nebula placed at `placement`
/// whose volume has `dims`.
pub fn nebula_camera(
    placement: &NebulaPlacement,
    dims: [u32; 3],
    view: View,
    distance_ly: Option<f64>,
    fov_y_rad: f64,
) -> Camera {
    let max = dims.into_iter().max().unwrap_or(1).max(1) as f64;
    let shortest_half_edge = dims.into_iter().min().unwrap_or(1) as f64 / max;
    let distance = match view {
        View::Earth => {
            return earth_camera(placement, dims[1] as f64 / max, distance_ly, fov_y_rad);
        }
        View::Far => FAR_RADII * placement.radius_ly,
        View::Near => NEAR_RADII * placement.radius_ly,
        View::Inside => INSIDE_FRACTION * shortest_half_edge * placement.radius_ly,
    };
    let distance = distance_ly.unwrap_or(distance);
    let q: DQuat = placement.orientation;
    let eye = placement.center_ly + q * view_direction_local() * distance;
    Camera::look_at(eye, placement.center_ly, q * DVec3::Y, fov_y_rad)
}

/// The view from Earth: on the line from the nebula to the Sun (the universe's origin), far
/// enough that the box's half-height `half_height` (box units) fills half the field, with
/// the box's +y as up where it is across the line of sight (celestial north otherwise).
fn earth_camera(
    placement: &NebulaPlacement,
    half_height: f64,
    distance_ly: Option<f64>,
    fov_y_rad: f64,
) -> Camera {
    let centre = placement.center_ly;
    let to_sun = (-centre)
        .try_normalize()
        .unwrap_or(placement.orientation * DVec3::Z);
    let distance = distance_ly
        .unwrap_or(half_height * placement.radius_ly / (0.5 * fov_y_rad).tan().max(1e-9));
    let across = |v: DVec3| (v - to_sun * v.dot(to_sun)).try_normalize();
    // The celestial pole in the universe frame (δ = 90°).
    let north = crate::astro::universe_from_equatorial(0.0, 90.0, 1.0);
    let up = across(placement.orientation * DVec3::Y)
        .or_else(|| across(north))
        .unwrap_or(DVec3::Y);
    Camera::look_at(centre + to_sun * distance, centre, up, fov_y_rad)
}
