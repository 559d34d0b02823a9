//! Stars as points of light, with no device: how bright a star looks from the camera
//! (SPEC §1.3), what that brightness draws as (Celestia's mapping, [`star_look`]), its
//! colour ([`colour`]), the instances the star pass draws ([`StarInstance`], built by
//! [`StarView`]) and the CPU reference of that pass ([`cpu`]). `gpu::stars` uploads the
//! instances and draws them with `shaders/stars.wgsl`; the catalogs and the octree decide
//! which stars are worth building an instance for.
//!
//! What a magnitude draws as follows Celestia's "fuzzy points" (`Renderer::
//! calculatePointSize`): a star's brightness is linear in magnitude between the faintest
//! visible magnitude (`[` / `]` in Celestia) and a saturation magnitude, spread over at
//! least six magnitudes; a star brighter than saturation keeps full brightness, and grows:
//! its core by 2^(0.3·Δm) (Celestia's scaled discs, at most [`MAX_DISC_SCALE`] times),
//! and it gains a glare whose size and opacity grow with Δm (capped at
//! [`MAX_GLARE_SCALE`] and [`GLARE_OPACITY`]).
//!
//! The floating origin (SPEC §2): the CPU subtracts the camera in `f64` and hands the GPU
//! a unit direction in view space, so a star 2·10⁹ ly away draws exactly like one 100 ly
//! away in the same direction at the same apparent magnitude. A star at the camera's own
//! position has no direction and is not drawn; a star closer than [`MIN_STAR_DISTANCE_LY`]
//! is as bright as one at that distance, which the caps above keep to a bright star with a
//! glare, never a full-screen one.

pub mod colour;
pub mod cpu;

use glam::{DMat3, DVec3};

use super::{Camera, Projection};

pub use colour::star_color;

/// Ten parsecs in light-years: the distance at which apparent equals absolute magnitude.
pub use crate::astro::constants::TEN_PARSECS_LY;
/// Distances below this count as this in the magnitude law: 1e-7 ly is about 950 000 km,
/// 1.4 solar radii, so a camera any closer would be inside a Sun-like star. It keeps the
/// magnitude finite (M = −30 gives m ≈ −72.6, which [`star_look`]'s caps draw as the
/// brightest possible star).
pub const MIN_STAR_DISTANCE_LY: f64 = 1e-7;

/// Celestia's saturation magnitude: stars brighter than this draw at full brightness and
/// start to grow.
pub const SATURATION_MAG: f32 = 1.0;
/// Brightness runs linearly over at least this many magnitudes (Celestia).
pub const MIN_MAGNITUDE_RANGE: f32 = 6.0;
/// A saturated star's core grows by 2^(this · Δm) (Celestia's scaled discs)…
pub const DISC_SCALE_PER_MAG: f32 = 0.3;
/// …up to this factor (Celestia's `MaxScaledDiscStarSize`).
pub const MAX_DISC_SCALE: f32 = 8.0;
/// The glare's peak opacity never exceeds this (Celestia's `GlareOpacity`).
pub const GLARE_OPACITY: f32 = 0.65;
/// The glare's radius is at most this many disc sizes (Celestia allows 100; 12 keeps the
/// brightest glare at 60 pixels with the default disc, so no star floods the view).
pub const MAX_GLARE_SCALE: f32 = 12.0;
/// The default disc size in pixels (Celestia's `BaseStarDiscSize` at 96 dpi).
pub const DEFAULT_DISC_SIZE_PX: f32 = 5.0;

/// The faintest apparent magnitude drawn: Celestia's limiting magnitude, changed with `[`
/// and `]`. Holds only values inside [`Self::MIN`, `Self::MAX`].
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct FaintestMag(f32);

impl FaintestMag {
    pub const MIN: f32 = 1.0;
    pub const MAX: f32 = 15.0;
    /// Celestia's default (about what a dark sky shows the naked eye).
    pub const DEFAULT: f32 = 6.5;
    /// One press of `[` or `]` (Celestia's step).
    pub const STEP: f32 = 0.2;

    /// `v` brought into the range; a non-finite value becomes the default.
    pub fn clamped(v: f32) -> Self {
        let v = if v.is_finite() { v } else { Self::DEFAULT };
        Self(v.clamp(Self::MIN, Self::MAX))
    }

    pub fn get(self) -> f32 {
        self.0
    }

    /// One step fainter (`]`: more stars), kept in range.
    pub fn fainter(self) -> Self {
        Self::clamped(self.0 + Self::STEP)
    }

    /// One step brighter (`[`: fewer stars), kept in range.
    pub fn brighter(self) -> Self {
        Self::clamped(self.0 - Self::STEP)
    }
}

impl Default for FaintestMag {
    fn default() -> Self {
        Self(Self::DEFAULT)
    }
}

/// How the star pass turns magnitudes into pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StarLight {
    pub faintest_mag: FaintestMag,
    /// The disc size of a star that is not saturated, in pixels (scale it with the
    /// display's DPI as Celestia does).
    pub disc_size_px: f32,
}

impl Default for StarLight {
    fn default() -> Self {
        Self {
            faintest_mag: FaintestMag::default(),
            disc_size_px: DEFAULT_DISC_SIZE_PX,
        }
    }
}

impl StarLight {
    /// Brightness per magnitude: 1 / (faintest − saturation), over at least
    /// [`MIN_MAGNITUDE_RANGE`] magnitudes (Celestia's `brightnessScale`).
    pub fn brightness_per_mag(&self) -> f32 {
        1.0 / (self.faintest_mag.get() - SATURATION_MAG).max(MIN_MAGNITUDE_RANGE)
    }
}

/// m = M + 5·log10(d / 10 pc) for a star of absolute magnitude `abs_mag` at `distance_ly`
/// (SPEC §1.3). Distances below [`MIN_STAR_DISTANCE_LY`] (including 0 and NaN) count as
/// that distance, so the result is finite for any finite `abs_mag`.
pub fn apparent_magnitude(abs_mag: f64, distance_ly: f64) -> f64 {
    let d = distance_ly.max(MIN_STAR_DISTANCE_LY);
    abs_mag + 5.0 * (d / TEN_PARSECS_LY).log10()
}

/// What one star draws as: a core and, for saturated stars, a glare, both centred on the
/// star. A peak is the profile's value at the centre, multiplied by the star's colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StarLook {
    pub core_peak: f32,
    pub core_radius_px: f32,
    /// 0 when the star has no glare.
    pub glare_peak: f32,
    /// 0 when the star has no glare.
    pub glare_radius_px: f32,
}

impl StarLook {
    /// Half the side of the square that holds everything the star draws.
    pub fn extent_px(&self) -> f32 {
        self.core_radius_px.max(self.glare_radius_px)
    }
}

/// How a star of apparent magnitude `app_mag` draws under `light`, or `None` when it is
/// at or below the faintest visible magnitude (or the magnitude is not finite).
pub fn star_look(app_mag: f32, light: &StarLight) -> Option<StarLook> {
    if !app_mag.is_finite() {
        return None;
    }
    let brightness = (light.faintest_mag.get() - app_mag) * light.brightness_per_mag();
    if brightness <= 0.0 {
        return None;
    }
    let disc_radius_px = 0.5 * light.disc_size_px;
    if brightness <= 1.0 {
        return Some(StarLook {
            core_peak: brightness,
            core_radius_px: disc_radius_px,
            glare_peak: 0.0,
            glare_radius_px: 0.0,
        });
    }
    let over = SATURATION_MAG - app_mag;
    let disc_scale = (DISC_SCALE_PER_MAG * over)
        .exp2()
        .clamp(1.0, MAX_DISC_SCALE);
    let glare_scale = (over + 2.0).min(MAX_GLARE_SCALE);
    let glare_peak = ((glare_scale - 2.0) / 4.0).clamp(0.0, GLARE_OPACITY);
    Some(StarLook {
        core_peak: 1.0,
        core_radius_px: disc_radius_px * disc_scale,
        glare_peak,
        glare_radius_px: if glare_peak > 0.0 {
            glare_scale * light.disc_size_px
        } else {
            0.0
        },
    })
}

/// The core's profile at `r` pixels from the centre: (1 − (r/R)²)², smooth, 1 at the
/// centre and 0 from the radius `R` on. Shared by the shader and the CPU reference.
pub fn core_profile(r_px: f32, radius_px: f32) -> f32 {
    if r_px >= radius_px {
        return 0.0;
    }
    let t = r_px / radius_px;
    let s = 1.0 - t * t;
    s * s
}

/// The glare's profile: (1 − r/R)³, a sharp peak with a long soft skirt, 0 from `R` on.
pub fn glare_profile(r_px: f32, radius_px: f32) -> f32 {
    if r_px >= radius_px {
        return 0.0;
    }
    let s = 1.0 - r_px / radius_px;
    s * s * s
}

/// One star as the star pass draws it. Keep in sync with `Instance` in
/// `shaders/stars.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct StarInstance {
    /// xyz: the unit direction to the star in view space (−z ahead; `f32` after the `f64`
    /// subtraction); w: the core's radius in pixels.
    pub direction_core: [f32; 4],
    /// rgb: the star's colour (display values, largest channel 1); a: the core's peak.
    pub colour: [f32; 4],
    /// x: the glare's peak; y: its radius in pixels; z, w: 0 (the struct is 48 bytes in
    /// WGSL's layout either way).
    pub glare: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<StarInstance>() == 48);

impl StarInstance {
    /// The instance of a star in view-space direction `view_dir` (any length but zero)
    /// that draws as `look` in `colour`.
    pub fn new(view_dir: DVec3, look: StarLook, colour: [f32; 3]) -> Self {
        let d = view_dir.normalize_or_zero();
        Self {
            direction_core: [d.x as f32, d.y as f32, d.z as f32, look.core_radius_px],
            colour: [colour[0], colour[1], colour[2], look.core_peak],
            glare: [look.glare_peak, look.glare_radius_px, 0.0, 0.0],
        }
    }
}

/// Keep in sync with `Stars` in `shaders/stars.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct StarsUniforms {
    pub clip_from_view: [[f32; 4]; 4],
    /// width, height in pixels; 0; 0.
    pub viewport: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<StarsUniforms>() == 80);

/// Every instance is a unit direction, far beyond this near plane.
const STAR_NEAR_PLANE: f64 = 1e-9;

impl StarsUniforms {
    pub fn new(projection: &Projection) -> Self {
        let [w, h] = projection.size.map(|s| s.max(1) as f32);
        Self {
            clip_from_view: projection
                .clip_from_view(STAR_NEAR_PLANE)
                .as_mat4()
                .to_cols_array_2d(),
            viewport: [w, h, 0.0, 0.0],
        }
    }
}

/// Builds this frame's star instances for one camera, viewport and [`StarLight`]: the
/// one place where universe positions (`f64`) become what the GPU draws.
#[derive(Clone, Copy, Debug)]
pub struct StarView {
    camera_ly: DVec3,
    /// The camera's view_from_world rotation, as a matrix once per frame.
    view_from_world: DMat3,
    projection: Projection,
    light: StarLight,
}

impl StarView {
    pub fn new(camera: &Camera, size: [u32; 2], light: StarLight) -> Self {
        Self {
            camera_ly: camera.position_ly,
            view_from_world: DMat3::from_quat(camera.orientation.inverse()),
            projection: camera.projection(size),
            light,
        }
    }

    /// `pos_ly` relative to the camera, in view axes (the `f64` subtraction).
    fn view_from_world(&self, pos_ly: DVec3) -> DVec3 {
        self.view_from_world * (pos_ly - self.camera_ly)
    }

    pub fn light(&self) -> &StarLight {
        &self.light
    }

    /// A star of absolute magnitude `abs_mag` and effective temperature `temperature_k`
    /// at `pos_ly` (universe frame), or `None` when it is not drawn: fainter than the
    /// faintest visible magnitude, behind the camera, at the camera, or with nothing of
    /// it inside the viewport.
    pub fn star(&self, pos_ly: DVec3, abs_mag: f64, temperature_k: f32) -> Option<StarInstance> {
        let rel = self.view_from_world(pos_ly);
        let app_mag = apparent_magnitude(abs_mag, rel.length());
        self.star_in_view(rel, app_mag, || star_color(temperature_k))
    }

    /// A star of apparent magnitude `app_mag` and `colour` at `pos_ly` (for a caller that
    /// keeps its own magnitudes or colours); `None` as for [`Self::star`].
    pub fn star_with(&self, pos_ly: DVec3, app_mag: f64, colour: [f32; 3]) -> Option<StarInstance> {
        self.star_in_view(self.view_from_world(pos_ly), app_mag, || colour)
    }

    fn star_in_view(
        &self,
        rel: DVec3,
        app_mag: f64,
        colour: impl FnOnce() -> [f32; 3],
    ) -> Option<StarInstance> {
        // Behind the camera, or at it (no direction): nothing to draw. A star off to the
        // side is culled below by its pixel position.
        if !rel.is_finite() || rel.z >= 0.0 {
            return None;
        }
        let look = star_look(app_mag as f32, &self.light)?;
        let px = self.projection.pixel_of_view(rel)?;
        let margin = f64::from(look.extent_px()) + 1.0;
        let [w, h] = self.projection.size.map(f64::from);
        let inside =
            (-margin..=w + margin).contains(&px.x) && (-margin..=h + margin).contains(&px.y);
        inside.then(|| StarInstance::new(rel, look, colour()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn magnitudes_follow_the_distance_modulus() {
        // Closed forms: at 10 pc m = M; ten times farther is five magnitudes fainter.
        assert!(close(apparent_magnitude(0.0, 32.6156), 0.0));
        assert!(close(apparent_magnitude(0.0, 326.156), 5.0));
        assert!(close(apparent_magnitude(4.83, 3.26156), 4.83 - 5.0));
        assert!(close(apparent_magnitude(-1.0, 3261.56), 9.0));
        // The Sun (M = 4.83) seen from 1 AU (1.58125e-5 ly) is about −26.74.
        let sun = apparent_magnitude(4.83, 1.581_25e-5);
        assert!((sun - -26.74).abs() < 0.01, "{sun}");
    }

    #[test]
    fn zero_distance_and_extreme_magnitudes_stay_finite() {
        for d in [0.0, -1.0, f64::NAN, 1e-300, MIN_STAR_DISTANCE_LY] {
            let m = apparent_magnitude(-30.0, d);
            assert!(m.is_finite(), "{d}: {m}");
            assert!(
                close(m, apparent_magnitude(-30.0, MIN_STAR_DISTANCE_LY)),
                "{d}"
            );
        }
        assert!(apparent_magnitude(30.0, 2e9).is_finite());
        // The brightest possible star is still a star, not the whole screen.
        let light = StarLight::default();
        let look = star_look(apparent_magnitude(-30.0, 0.0) as f32, &light).expect("visible");
        assert!(look.extent_px() <= MAX_GLARE_SCALE * light.disc_size_px);
        assert!(look.glare_peak <= GLARE_OPACITY && look.core_peak <= 1.0);
        assert_eq!(
            star_look(apparent_magnitude(30.0, 1.0) as f32, &light),
            None
        );
        assert_eq!(star_look(f32::NAN, &light), None);
    }

    #[test]
    fn the_faintest_magnitude_is_the_limit_and_celestias_scale_applies() {
        let light = StarLight::default();
        assert_eq!(star_look(6.5, &light), None);
        assert_eq!(star_look(6.6, &light), None);
        // Celestia: faintest 6.5, saturation 1 spans 5.5 < 6 magnitudes, so the scale is
        // 1/6: a magnitude-5 star has brightness 1.5 / 6 = 0.25.
        let m5 = star_look(5.0, &light).expect("visible");
        assert!((m5.core_peak - 0.25).abs() < 1e-6, "{m5:?}");
        assert_eq!(m5.core_radius_px, 2.5);
        assert_eq!(m5.glare_peak, 0.0);
        // Sirius (−1.46): saturated; disc 2^(0.3·2.46), glare scale 4.46 (peak 0.615).
        let sirius = star_look(-1.46, &light).expect("visible");
        assert_eq!(sirius.core_peak, 1.0);
        assert!((sirius.core_radius_px - 2.5 * 2f32.powf(0.738)).abs() < 1e-4);
        assert!((sirius.glare_peak - 0.615).abs() < 1e-5, "{sirius:?}");
        assert!((sirius.glare_radius_px - 22.3).abs() < 1e-4, "{sirius:?}");
        // A wider range: faintest 9 gives 1 / 8 per magnitude.
        let deep = StarLight {
            faintest_mag: FaintestMag::clamped(9.0),
            ..light
        };
        assert!((deep.brightness_per_mag() - 0.125).abs() < 1e-7);
    }

    #[test]
    fn brighter_stars_never_draw_less() {
        let light = StarLight::default();
        let mut last: Option<StarLook> = None;
        for i in 0..=400 {
            let m = 7.0 - i as f32 * 0.05;
            let Some(look) = star_look(m, &light) else {
                assert!(m >= 6.5, "{m} should be visible");
                continue;
            };
            if let Some(prev) = last {
                assert!(look.core_peak >= prev.core_peak, "{m}");
                assert!(look.core_radius_px >= prev.core_radius_px, "{m}");
                assert!(look.glare_peak >= prev.glare_peak, "{m}");
                assert!(look.glare_radius_px >= prev.glare_radius_px, "{m}");
                assert!(look.extent_px() >= prev.extent_px(), "{m}");
            }
            last = Some(look);
        }
    }

    #[test]
    fn faintest_magnitude_steps_stay_in_range() {
        let mut f = FaintestMag::default();
        assert_eq!(f.get(), 6.5);
        for _ in 0..200 {
            f = f.fainter();
        }
        assert_eq!(f.get(), FaintestMag::MAX);
        for _ in 0..200 {
            f = f.brighter();
        }
        assert_eq!(f.get(), FaintestMag::MIN);
        assert_eq!(FaintestMag::clamped(f32::NAN).get(), 6.5);
        assert!((FaintestMag::default().fainter().get() - 6.7).abs() < 1e-6);
    }

    #[test]
    fn profiles_are_one_at_the_centre_and_zero_at_the_rim() {
        assert_eq!(core_profile(0.0, 2.5), 1.0);
        assert_eq!(glare_profile(0.0, 20.0), 1.0);
        assert_eq!(core_profile(2.5, 2.5), 0.0);
        assert_eq!(glare_profile(20.0, 20.0), 0.0);
        assert_eq!(core_profile(1.0, 0.0), 0.0);
        assert_eq!(core_profile(0.0, 0.0), 0.0);
        assert!((core_profile(1.25, 2.5) - 0.5625).abs() < 1e-7);
        assert!((glare_profile(10.0, 20.0) - 0.125).abs() < 1e-7);
    }

    #[test]
    fn the_view_culls_what_cannot_show() {
        let camera = Camera::look_at(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y, 1.0);
        let view = StarView::new(&camera, [320, 240], StarLight::default());
        let ahead = DVec3::new(0.0, 0.0, -100.0);
        assert!(view.star(ahead, 0.0, 5800.0).is_some());
        assert!(view.star(-ahead, 0.0, 5800.0).is_none(), "behind");
        assert!(
            view.star(DVec3::ZERO, 0.0, 5800.0).is_none(),
            "at the camera"
        );
        assert!(
            view.star(DVec3::new(100.0, 0.0, 0.0), -5.0, 5800.0)
                .is_none(),
            "beside"
        );
        assert!(
            view.star(DVec3::new(0.0, 0.0, -1e9), 0.0, 5800.0).is_none(),
            "too faint"
        );
        // Far off to the side, outside the viewport by more than its glare.
        assert!(
            view.star(DVec3::new(300.0, 0.0, -100.0), 0.0, 5800.0)
                .is_none()
        );
        let s = view.star(ahead, 0.0, 5800.0).expect("drawn");
        assert_eq!(s.direction_core[..3], [0.0, 0.0, -1.0]);
    }
}
