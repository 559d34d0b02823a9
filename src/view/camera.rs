//! The camera: an `f64` position in the universe frame (ly), an orientation
//! (world_from_view, looking down −z with +y up) and a vertical field of view. Only
//! camera-relative quantities ever leave this module as `f32`.
//!
//! [`Projection`] is the one perspective every consumer shares: the raymarcher's uniforms
//! and near plane, the sprites' pixel radii, the labels' screen positions and the pixel
//! rays of SPEC §6 all come from it.

use glam::{DMat3, DMat4, DQuat, DVec2, DVec3};

/// The default vertical field of view, in degrees (SPEC §6).
pub const DEFAULT_FOV_Y_DEG: f64 = 45.0;

/// A symmetric perspective on a `size` viewport with vertical field of view `fov_y_rad`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    pub size: [u32; 2],
    pub fov_y_rad: f64,
    /// tan(fov_y / 2).
    pub tan_half_fov: f64,
    /// width / height.
    pub aspect: f64,
}

impl Projection {
    pub fn new(fov_y_rad: f64, size: [u32; 2]) -> Self {
        let (w, h) = (size[0].max(1) as f64, size[1].max(1) as f64);
        Self {
            size,
            fov_y_rad,
            tan_half_fov: (fov_y_rad * 0.5).tan(),
            aspect: w / h,
        }
    }

    /// Pixels per unit of tan(angle) vertically: an object of radius r at depth d covers
    /// `r / d · focal_px()` pixels.
    pub fn focal_px(&self) -> f64 {
        self.size[1].max(1) as f64 * 0.5 / self.tan_half_fov
    }

    /// The view-space direction (not normalised, z = −1) through pixel centre (i, j), i from
    /// the left and j from the top (SPEC §6).
    pub fn pixel_ray_view(&self, i: f64, j: f64) -> DVec3 {
        let (w, h) = (self.size[0].max(1) as f64, self.size[1].max(1) as f64);
        let x = (2.0 * (i + 0.5) / w - 1.0) * self.tan_half_fov * self.aspect;
        let y = (1.0 - 2.0 * (j + 0.5) / h) * self.tan_half_fov;
        DVec3::new(x, y, -1.0)
    }

    /// Where the view-space point `v` lands, in pixels from the top left; `None` behind the
    /// camera. The inverse of [`Self::pixel_ray_view`].
    pub fn pixel_of_view(&self, v: DVec3) -> Option<DVec2> {
        if v.z >= 0.0 {
            return None;
        }
        let (w, h) = (self.size[0].max(1) as f64, self.size[1].max(1) as f64);
        let x = (v.x / -v.z / (self.tan_half_fov * self.aspect) + 1.0) * 0.5 * w;
        let y = (1.0 - v.y / -v.z / self.tan_half_fov) * 0.5 * h;
        Some(DVec2::new(x, y))
    }

    /// clip_from_view with an infinite far plane (right-handed, depth 0–1) and near plane
    /// `near`.
    pub fn clip_from_view(&self, near: f64) -> DMat4 {
        DMat4::perspective_infinite_rh(self.fov_y_rad, self.aspect, near)
    }

    /// cos of the angle between the view axis and a frustum corner ray.
    pub fn cos_corner(&self) -> f64 {
        let t = self.tan_half_fov;
        1.0 / (1.0 + t * t * (1.0 + self.aspect * self.aspect)).sqrt()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Camera {
    pub position_ly: DVec3,
    /// world_from_view rotation.
    pub orientation: DQuat,
    pub fov_y_rad: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            position_ly: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
            fov_y_rad: DEFAULT_FOV_Y_DEG.to_radians(),
        }
    }
}

impl Camera {
    /// A camera at `eye` looking at `target`. `up` need not be orthogonal to the view
    /// direction; if it is parallel (looking straight up), a perpendicular one is chosen
    /// so the result is never NaN.
    pub fn look_at(eye_ly: DVec3, target_ly: DVec3, up: DVec3, fov_y_rad: f64) -> Self {
        let forward = (target_ly - eye_ly).try_normalize().unwrap_or(DVec3::NEG_Z);
        let mut right = forward.cross(up);
        if right.length_squared() < 1e-24 {
            right = forward.any_orthonormal_vector();
        }
        let right = right.normalize();
        let true_up = right.cross(forward);
        let orientation = DQuat::from_mat3(&DMat3::from_cols(right, true_up, -forward)).normalize();
        Self {
            position_ly: eye_ly,
            orientation,
            fov_y_rad,
        }
    }

    pub fn forward(&self) -> DVec3 {
        self.orientation * DVec3::NEG_Z
    }

    pub fn up(&self) -> DVec3 {
        self.orientation * DVec3::Y
    }

    pub fn right(&self) -> DVec3 {
        self.orientation * DVec3::X
    }

    /// This camera's perspective on a `size` viewport.
    pub fn projection(&self, size: [u32; 2]) -> Projection {
        Projection::new(self.fov_y_rad, size)
    }

    /// view_from_world applied to a universe position: camera-relative, in view axes (ly).
    pub fn view_from_world(&self, pos_ly: DVec3) -> DVec3 {
        self.orientation.inverse() * (pos_ly - self.position_ly)
    }

    /// The world-frame direction through pixel centre (i, j) of a `size` image (SPEC §6).
    pub fn pixel_dir(&self, size: [u32; 2], i: f64, j: f64) -> DVec3 {
        (self.orientation * self.projection(size).pixel_ray_view(i, j)).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_points_forward() {
        let c = Camera::look_at(DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO, DVec3::Y, 1.0);
        assert!((c.forward() - DVec3::NEG_Z).length() < 1e-12);
        assert!((c.up() - DVec3::Y).length() < 1e-12);
    }

    #[test]
    fn projection_round_trips_pixels() {
        let p = Projection::new(DEFAULT_FOV_Y_DEG.to_radians(), [320, 180]);
        assert!((2.0 * p.tan_half_fov.atan() - p.fov_y_rad).abs() < 1e-12);
        for (i, j) in [(0.0, 0.0), (159.5, 89.5), (319.0, 179.0)] {
            let px = p.pixel_of_view(p.pixel_ray_view(i, j) * 7.0).unwrap();
            assert!((px - DVec2::new(i + 0.5, j + 0.5)).length() < 1e-9, "{px}");
        }
        assert_eq!(p.pixel_of_view(DVec3::new(0.0, 0.0, 1.0)), None);
    }

    #[test]
    fn look_straight_up_is_finite() {
        let c = Camera::look_at(DVec3::ZERO, DVec3::new(0.0, 5.0, 0.0), DVec3::Y, 1.0);
        assert!(c.orientation.is_finite());
        assert!((c.forward() - DVec3::Y).length() < 1e-12);
        let same = Camera::look_at(DVec3::ONE, DVec3::ONE, DVec3::Y, 1.0);
        assert!(same.orientation.is_finite());
    }
}
