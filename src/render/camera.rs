//! The camera: an `f64` position in the universe frame (ly), an orientation
//! (world_from_view, looking down −z with +y up) and a vertical field of view. Only
//! camera-relative quantities ever leave this module as `f32`.

use glam::{DMat3, DQuat, DVec3};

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
            fov_y_rad: 45f64.to_radians(),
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

    /// The world-frame direction through pixel centre (i, j) of a `size` image (SPEC §6).
    pub fn pixel_dir(&self, size: [u32; 2], i: f64, j: f64) -> DVec3 {
        let (w, h) = (size[0].max(1) as f64, size[1].max(1) as f64);
        let t = (self.fov_y_rad * 0.5).tan();
        let x = (2.0 * (i + 0.5) / w - 1.0) * t * w / h;
        let y = (1.0 - 2.0 * (j + 0.5) / h) * t;
        (self.orientation * DVec3::new(x, y, -1.0)).normalize()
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
    fn look_straight_up_is_finite() {
        let c = Camera::look_at(DVec3::ZERO, DVec3::new(0.0, 5.0, 0.0), DVec3::Y, 1.0);
        assert!(c.orientation.is_finite());
        assert!((c.forward() - DVec3::Y).length() < 1e-12);
        let same = Camera::look_at(DVec3::ONE, DVec3::ONE, DVec3::Y, 1.0);
        assert!(same.orientation.is_finite());
    }
}
