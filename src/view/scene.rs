//! Named scenes: a camera pose plus what it looks at, shared by the window, `nebulon shot`,
//! the tests and the benches, so a failing golden can be reproduced by name.
//!
//! The thesis shows each nebula "aus der Ferne, aus der Nähe, aus dem Inneren" (from far,
//! near and inside): [`View`] fixes those three poses relative to a nebula's own frame.

use glam::{DQuat, DVec3};

use super::{Camera, NebulaPlacement, parse_named};

/// The thesis's three views of a nebula.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum View {
    Far,
    Near,
    Inside,
}

impl View {
    pub const ALL: [View; 3] = [View::Far, View::Near, View::Inside];

    pub fn name(self) -> &'static str {
        match self {
            View::Far => "far",
            View::Near => "near",
            View::Inside => "inside",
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
    let distance = distance_ly.unwrap_or(match view {
        View::Far => FAR_RADII * placement.radius_ly,
        View::Near => NEAR_RADII * placement.radius_ly,
        View::Inside => INSIDE_FRACTION * shortest_half_edge * placement.radius_ly,
    });
    let q: DQuat = placement.orientation;
    let eye = placement.center_ly + q * view_direction_local() * distance;
    Camera::look_at(eye, placement.center_ly, q * DVec3::Y, fov_y_rad)
}
