//! The view, with no device: the camera and its one projection ([`camera`]), where a
//! nebula's box sits ([`NebulaPlacement`]), the tunable settings with their ranges
//! ([`settings`]), whole-sky projections ([`sky_projection`]), the frame budget's controller ([`budget`]), point stars' magnitudes,
//! colours and instances ([`starlight`]) and the named poses shared by the window,
//! `nebulon shot`, tests and benches ([`scene`]). Everything above (raymarch, GPU,
//! residency, tours, the window) builds on these; nothing here knows what draws it.

pub mod budget;
pub mod camera;
pub mod pixel;
pub mod scene;
pub mod settings;
pub mod sky_projection;
pub mod starlight;

pub use camera::{Camera, DEFAULT_FOV_Y_DEG, Projection};
pub use scene::View;
pub use settings::{
    DEFAULT_MAX_SAMPLES, Intensity, Lod, Method, Pass, PassMode, RenderSettings, Step, parse_named,
};

use glam::{DQuat, DVec3};

/// Where a nebula's box sits in the universe: world_from_local = T(center) · R(q) · S(radius).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NebulaPlacement {
    pub center_ly: DVec3,
    pub orientation: DQuat,
    pub radius_ly: f64,
}

impl NebulaPlacement {
    /// The radius of the sphere around the centre that holds the whole box: its corners
    /// reach √3·Radius. Residency and drawing both test visibility with this sphere, so
    /// they never disagree about whether a nebula is in view.
    pub fn bounding_radius_ly(&self) -> f64 {
        self.radius_ly * 3f64.sqrt()
    }
}
