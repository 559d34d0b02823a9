//! The camera controller: Celestia's navigation (reference part e) as pure state updates,
//! so it can be unit-tested without a window. Speed in ly/s along the view direction
//! (A/Z accelerate exponentially, S stops, Q reverses), arrow keys pitch and roll with
//! Celestia's angular acceleration and decay, mouse look and orbit, wheel dolly, and smooth
//! flights for G (goto) and C (centre) through [`crate::flight`].

use glam::{DQuat, DVec3};

use crate::flight::{CENTER_DURATION_SECS, Flight, GOTO_DURATION_SECS, goto_distance, orbit};
use crate::view::Camera;

/// Celestia's starting speed when A is pressed at rest: 0.1 km/s in ly/s.
pub const MIN_SPEED_LY_S: f64 = 0.1 / 9.460_730_472_580_8e12;
/// Angular acceleration of the arrow keys (Celestia's KeyRotationAccel), rad/s².
pub const KEY_ROTATION_ACCEL: f64 = 120.0 * std::f64::consts::PI / 180.0;
/// How fast key rotation decays once released (Celestia's RotationDecay), 1/s.
pub const ROTATION_DECAY: f64 = 2.0;

/// Keys held this frame (the window fills it from winit events or a script).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HeldKeys {
    pub accelerate: bool,
    pub decelerate: bool,
    pub pitch_up: bool,
    pub pitch_down: bool,
    pub roll_left: bool,
    pub roll_right: bool,
}

/// What the selection is, for orbit and goto.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    pub center_ly: DVec3,
    pub radius_ly: f64,
}

#[derive(Clone, Debug)]
pub struct Controller {
    pub camera: Camera,
    /// Signed speed along the view direction, ly/s.
    pub speed_ly_s: f64,
    /// Pitch and roll rates from the arrow keys, rad/s.
    angular_velocity: DVec3,
    flight: Option<(Flight, f64)>,
}

impl Controller {
    pub fn new(camera: Camera) -> Self {
        Self {
            camera,
            speed_ly_s: 0.0,
            angular_velocity: DVec3::ZERO,
            flight: None,
        }
    }

    pub fn is_flying(&self) -> bool {
        self.flight.is_some()
    }

    /// Advances by `dt_secs` with `keys` held. Never produces NaN: zero speed, zero dt and
    /// degenerate orientations are all fixed points.
    pub fn update(&mut self, dt_secs: f64, keys: HeldKeys) {
        let dt = if dt_secs.is_finite() {
            dt_secs.clamp(0.0, 1.0)
        } else {
            0.0
        };
        if let Some((flight, t)) = &mut self.flight {
            *t += dt;
            self.camera = flight.pose(*t);
            if flight.is_done(*t) {
                self.flight = None;
            }
            return;
        }
        // A/Z: ×exp(±3·dt) per frame held (Celestia's acceleration coefficient 1).
        if keys.accelerate {
            if self.speed_ly_s == 0.0 {
                self.speed_ly_s = MIN_SPEED_LY_S;
            }
            self.speed_ly_s *= (3.0 * dt).exp();
        }
        if keys.decelerate {
            self.speed_ly_s *= (-3.0 * dt).exp();
            if self.speed_ly_s.abs() < MIN_SPEED_LY_S {
                self.speed_ly_s = 0.0;
            }
        }
        // Arrow keys accelerate the rotation; released, it decays.
        let mut accel = DVec3::ZERO;
        if keys.pitch_up {
            accel.x += KEY_ROTATION_ACCEL;
        }
        if keys.pitch_down {
            accel.x -= KEY_ROTATION_ACCEL;
        }
        if keys.roll_left {
            accel.z += KEY_ROTATION_ACCEL;
        }
        if keys.roll_right {
            accel.z -= KEY_ROTATION_ACCEL;
        }
        self.angular_velocity += accel * dt;
        if accel == DVec3::ZERO {
            self.angular_velocity *= (-ROTATION_DECAY * dt).exp();
            if self.angular_velocity.length() < 1e-4 {
                self.angular_velocity = DVec3::ZERO;
            }
        }
        let angle = self.angular_velocity.length() * dt;
        if angle > 0.0 {
            let axis = self.angular_velocity.normalize();
            self.rotate_view(DQuat::from_axis_angle(axis, angle));
        }
        self.camera.position_ly += self.camera.forward() * self.speed_ly_s * dt;
    }

    /// Rotates the camera by `q`, given in the camera frame.
    fn rotate_view(&mut self, q: DQuat) {
        self.camera.orientation = (self.camera.orientation * q).normalize();
    }

    /// Left-drag: look around; `dx`, `dy` in pixels on a viewport `height_px` tall. Finer at
    /// small fields of view (Celestia's coarseness = FOV / 30°).
    pub fn look(&mut self, dx: f64, dy: f64, height_px: f64) {
        let coarseness = (self.camera.fov_y_rad / 30f64.to_radians()).clamp(0.05, 1.0);
        let scale = self.camera.fov_y_rad / height_px.max(1.0) * coarseness;
        let yaw = DQuat::from_axis_angle(DVec3::Y, -dx * scale);
        let pitch = DQuat::from_axis_angle(DVec3::X, -dy * scale);
        self.rotate_view(yaw * pitch);
    }

    /// Right-drag: orbit the selection.
    pub fn orbit_drag(&mut self, target: &Target, dx: f64, dy: f64, height_px: f64) {
        let scale = std::f64::consts::PI / height_px.max(1.0);
        let c = orbit(&self.camera, target.center_ly, DVec3::Y, -dx * scale);
        self.camera = orbit(&c, target.center_ly, DVec3::X, -dy * scale);
    }

    /// The wheel: dolly towards (positive notches) or away from the selection, 0.25 of the
    /// log-distance per notch as Celestia's changeOrbitDistance; never inside 1.01 radii
    /// when approaching from outside.
    pub fn dolly(&mut self, target: &Target, notches: f64) {
        let offset = self.camera.position_ly - target.center_ly;
        let d = offset.length();
        if d == 0.0 || !notches.is_finite() {
            return;
        }
        let mut nd = d * (-0.25 * notches).exp();
        if d > 1.01 * target.radius_ly {
            nd = nd.max(1.01 * target.radius_ly);
        }
        self.camera.position_ly = target.center_ly + offset * (nd / d);
    }

    /// G: a smooth 5 s flight to Celestia's goto distance, ending looking at the target.
    pub fn goto(&mut self, target: &Target) {
        let d = self.camera.position_ly.distance(target.center_ly);
        let distance = goto_distance(d, target.radius_ly);
        self.goto_distance(target, distance, GOTO_DURATION_SECS);
    }

    /// A flight that ends `distance_ly` from the target's centre.
    pub fn goto_distance(&mut self, target: &Target, distance_ly: f64, secs: f64) {
        self.speed_ly_s = 0.0;
        self.flight = Some((
            Flight::goto(&self.camera, target.center_ly, distance_ly, secs),
            0.0,
        ));
    }

    /// C: turn to face the target over half a second.
    pub fn center(&mut self, target: &Target) {
        self.flight = Some((
            Flight::center(&self.camera, target.center_ly, CENTER_DURATION_SECS),
            0.0,
        ));
    }

    pub fn stop(&mut self) {
        self.speed_ly_s = 0.0;
        self.angular_velocity = DVec3::ZERO;
    }

    pub fn reverse(&mut self) {
        self.speed_ly_s = -self.speed_ly_s;
    }

    /// Esc: cancel any flight in progress, where it is.
    pub fn cancel_motion(&mut self) {
        self.flight = None;
        self.stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera::look_at(
            DVec3::new(0.0, 0.0, 1000.0),
            DVec3::ZERO,
            DVec3::Y,
            crate::view::DEFAULT_FOV_Y_DEG.to_radians(),
        )
    }

    fn finite(c: &Camera) -> bool {
        c.position_ly.is_finite() && c.orientation.is_finite()
    }

    #[test]
    fn goto_ends_at_the_intended_distance_looking_at_the_target() {
        let target = Target {
            center_ly: DVec3::new(10.0, -5.0, 3.0),
            radius_ly: 0.7,
        };
        let mut c = Controller::new(cam());
        c.goto(&target);
        // Far away (> 10× the preferred 5 radii): Celestia flies to 5 radii.
        for _ in 0..400 {
            c.update(1.0 / 60.0, HeldKeys::default());
        }
        assert!(!c.is_flying());
        let d = c.camera.position_ly.distance(target.center_ly);
        assert!((d - 5.0 * 0.7).abs() < 1e-9, "ended {d} ly away");
        let to_target = (target.center_ly - c.camera.position_ly).normalize();
        assert!(c.camera.forward().dot(to_target) > 1.0 - 1e-9);
        // From there a second G goes 10× closer, but never below 1.01 radii.
        c.goto(&target);
        for _ in 0..400 {
            c.update(1.0 / 60.0, HeldKeys::default());
        }
        let d2 = c.camera.position_ly.distance(target.center_ly);
        assert!(
            (d2 - 1.01 * 0.7).abs() < 1e-9,
            "second goto ended {d2} ly away"
        );
    }

    #[test]
    fn no_nan_at_zero_speed_zero_dt_or_looking_straight_up() {
        let mut c = Controller::new(Camera::look_at(DVec3::ZERO, DVec3::Y, DVec3::Y, 1.0));
        c.update(0.0, HeldKeys::default());
        c.update(
            1.0 / 60.0,
            HeldKeys {
                decelerate: true,
                ..Default::default()
            },
        );
        c.update(
            f64::NAN,
            HeldKeys {
                accelerate: true,
                ..Default::default()
            },
        );
        c.look(0.0, 0.0, 0.0);
        c.look(1e9, -1e9, 600.0);
        let t = Target {
            center_ly: DVec3::ZERO,
            radius_ly: 1.0,
        };
        c.dolly(&t, 3.0);
        c.goto(&t);
        for _ in 0..400 {
            c.update(1.0 / 60.0, HeldKeys::default());
        }
        assert!(finite(&c.camera), "{:?}", c.camera);
        c.orbit_drag(&t, 30.0, 400.0, 600.0);
        assert!(finite(&c.camera), "{:?}", c.camera);
    }

    #[test]
    fn speed_keys_follow_celestia() {
        let mut c = Controller::new(cam());
        c.update(
            0.5,
            HeldKeys {
                accelerate: true,
                ..Default::default()
            },
        );
        let expected = MIN_SPEED_LY_S * 1.5f64.exp();
        assert!((c.speed_ly_s - expected).abs() < 1e-12 * expected.abs().max(1e-30));
        c.reverse();
        assert!(c.speed_ly_s < 0.0);
        c.stop();
        assert_eq!(c.speed_ly_s, 0.0);
        // Moving at 1 ly/s for one second moves 1 ly along the view.
        c.speed_ly_s = 1.0;
        let p0 = c.camera.position_ly;
        c.update(1.0, HeldKeys::default());
        assert!((c.camera.position_ly - p0 - c.camera.forward()).length() < 1e-9);
    }

    #[test]
    fn arrow_keys_pitch_and_decay() {
        let mut c = Controller::new(cam());
        let f0 = c.camera.forward();
        for _ in 0..30 {
            c.update(
                1.0 / 60.0,
                HeldKeys {
                    pitch_up: true,
                    ..Default::default()
                },
            );
        }
        let f1 = c.camera.forward();
        assert!(f1.y > f0.y, "pitch up raises the view");
        for _ in 0..600 {
            c.update(1.0 / 60.0, HeldKeys::default());
        }
        let f2 = c.camera.forward();
        c.update(1.0 / 60.0, HeldKeys::default());
        assert!(
            (c.camera.forward() - f2).length() < 1e-9,
            "the rotation has decayed to rest"
        );
    }

    #[test]
    fn dolly_stops_outside_the_object() {
        let t = Target {
            center_ly: DVec3::ZERO,
            radius_ly: 10.0,
        };
        let mut c = Controller::new(cam());
        c.dolly(&t, 100.0);
        let d = c.camera.position_ly.length();
        assert!((d - 10.1).abs() < 1e-9, "{d}");
    }
}
