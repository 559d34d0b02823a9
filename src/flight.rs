//! Smooth camera flights: the motion behind the window's `G` (goto) and `C` (centre) keys
//! and behind every timed step of a [`tour`](crate::tour).
//!
//! A [`Flight`] is a pure function of time: the window samples it with its frame clock, a
//! movie with `t = i / fps`, and both get the same pose for the same `t`. Every flight eases
//! with smootherstep (C2), so speed and acceleration are zero at both ends and flights,
//! waits and tour steps chain without a jerk. Positions stay `f64` in the universe frame
//! and are only ever combined as differences, so a flight 2·10⁹ ly from the origin is as
//! smooth as one next to the Sun (SPEC §2).
//!
//! The free functions give the end poses of Celestia's navigation commands (reference
//! `celestia-dsc.md` part e): [`goto_distance`] is `getOrbitDistance`, [`goto_pose`] the
//! end of a goto, [`center_pose`] the end of a centre, [`orbit`] a rotation about the
//! selection.

use glam::{DMat3, DQuat, DVec3};

use crate::view::Camera;

/// Celestia's `G` flight time, in seconds.
pub const GOTO_DURATION_SECS: f64 = 5.0;
/// Celestia's `C` (centre the selection) turn time, in seconds.
pub const CENTER_DURATION_SECS: f64 = 0.5;

/// A flight from one pose to another over `duration_secs`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flight {
    pub from: Camera,
    pub to: Camera,
    pub duration_secs: f64,
    /// The point the flight heads for (the selection's centre for a goto). Its distance
    /// from the camera is interpolated geometrically, so a flight from 2000 ly to 2 ly
    /// spends as long on each decade. `None`: the camera moves along the line with plain
    /// smootherstep easing.
    pub target_ly: Option<DVec3>,
}

impl Flight {
    /// An eased flight along the straight line, with no target point.
    pub fn new(from: Camera, to: Camera, duration_secs: f64) -> Self {
        Self {
            from,
            to,
            duration_secs,
            target_ly: None,
        }
    }

    /// A flight whose distance to `target_ly` is interpolated geometrically.
    pub fn towards(from: Camera, to: Camera, target_ly: DVec3, duration_secs: f64) -> Self {
        Self {
            from,
            to,
            duration_secs,
            target_ly: Some(target_ly),
        }
    }

    /// Celestia's `G`: fly to `distance_ly` from `center_ly` (usually
    /// [`goto_distance`]), ending looking at it.
    pub fn goto(camera: &Camera, center_ly: DVec3, distance_ly: f64, duration_secs: f64) -> Self {
        let to = goto_pose(camera, center_ly, distance_ly);
        Self::towards(*camera, to, center_ly, duration_secs)
    }

    /// Celestia's `C`: turn in place until `center_ly` is in the middle of the view.
    pub fn center(camera: &Camera, center_ly: DVec3, duration_secs: f64) -> Self {
        Self::new(*camera, center_pose(camera, center_ly), duration_secs)
    }

    /// The pose at `t_secs` seconds after the start (clamped to [0, duration]).
    ///
    /// The position moves along the straight line from `from` to `to`. With a target
    /// point, the fraction of the line covered is the fraction of the change in
    /// distance to the target, and that distance is interpolated geometrically; for a
    /// goto (start, end and target on one line) the distance is exactly geometric. The
    /// orientation slerps. Both use the same smootherstep easing, so velocity and
    /// acceleration are zero at both ends. The end poses are returned bit for bit, so a
    /// following step starts exactly where this one stopped.
    pub fn pose(&self, t_secs: f64) -> Camera {
        let s = progress(t_secs, self.duration_secs);
        if s <= 0.0 {
            return self.from;
        }
        if s >= 1.0 {
            return self.to;
        }
        let e = smootherstep(s);
        let u = match self.target_ly {
            Some(target) => geometric_fraction(
                (self.from.position_ly - target).length(),
                (self.to.position_ly - target).length(),
                e,
            ),
            None => e,
        };
        Camera {
            position_ly: lerp_exact(self.from.position_ly, self.to.position_ly, u),
            orientation: self
                .from
                .orientation
                .slerp(self.to.orientation, e)
                .normalize(),
            fov_y_rad: self.from.fov_y_rad + (self.to.fov_y_rad - self.from.fov_y_rad) * e,
        }
    }

    /// Whether the flight has arrived at `t_secs`.
    pub fn is_done(&self, t_secs: f64) -> bool {
        progress(t_secs, self.duration_secs) >= 1.0
    }
}

/// Progress through a step of `duration_secs` at `t_secs`, in [0, 1]. A zero (or
/// negative, or non-finite) duration is already complete, so zero-length steps jump to
/// their end instead of dividing by zero. A NaN time counts as the start.
pub fn progress(t_secs: f64, duration_secs: f64) -> f64 {
    if t_secs.is_nan() {
        return if duration_secs > 0.0 { 0.0 } else { 1.0 };
    }
    if duration_secs.is_nan()
        || duration_secs <= 0.0
        || duration_secs.is_infinite()
        || t_secs >= duration_secs
    {
        1.0
    } else if t_secs <= 0.0 {
        0.0
    } else {
        t_secs / duration_secs
    }
}

/// Smootherstep `6s⁵ − 15s⁴ + 10s³` on [0, 1]: value 0 and 1 at the ends, first and
/// second derivatives zero there. Exactly 0 at 0 and 1 at 1.
pub fn smootherstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (s * (s * 6.0 - 15.0) + 10.0)
}

/// The fraction `u` of the way from a point at distance `d0` to one at `d1` (both from
/// the target) for easing `e`, such that `d0 + u (d1 − d0)` is the geometric
/// interpolation `d0^(1−e) d1^e`. Written as `expm1(r e) / expm1(r)` with
/// `r = ln(d1 / d0)`, which stays accurate as `d1 → d0` (limit `u = e`).
///
/// A geometric interpolation cannot reach distance zero: when one end is at the target,
/// the distances are offset by a millionth of the other, so at most about six decades are
/// spent and the last millionth is covered linearly.
fn geometric_fraction(d0: f64, d1: f64, e: f64) -> f64 {
    let big = d0.max(d1);
    if big.is_nan() || big <= 0.0 || big.is_infinite() {
        return e;
    }
    let floor = if d0.min(d1) > 0.0 { 0.0 } else { 1e-6 * big };
    let r = ((d1 + floor) / (d0 + floor)).ln();
    if r.abs() < 1e-12 {
        return e;
    }
    let u = (r * e).exp_m1() / r.exp_m1();
    if u.is_finite() { u.clamp(0.0, 1.0) } else { e }
}

/// `a + (b − a) u`, computed from the nearer end so that `u = 0` gives `a` and `u = 1`
/// gives `b` exactly, and the step stays a small difference even 2·10⁹ ly out.
fn lerp_exact(a: DVec3, b: DVec3, u: f64) -> DVec3 {
    if u <= 0.5 {
        a + (b - a) * u
    } else {
        b - (b - a) * (1.0 - u)
    }
}

/// Celestia's `getOrbitDistance` for an object of `radius_ly` seen from `distance_ly`
/// (its centre's distance): its preferred distance, 5 radii, if the camera is further than
/// 10 times that; otherwise 10 times closer than now; never below 1.01 radii.
pub fn goto_distance(distance_ly: f64, radius_ly: f64) -> f64 {
    let radius = if radius_ly.is_finite() {
        radius_ly.abs()
    } else {
        0.0
    };
    let distance = if distance_ly.is_finite() {
        distance_ly.abs()
    } else {
        0.0
    };
    let preferred = 5.0 * radius;
    let d = if distance > 10.0 * preferred {
        preferred
    } else {
        0.1 * distance
    };
    d.max(1.01 * radius)
}

/// The end pose of a goto: on the line from `center_ly` towards the camera, `distance_ly`
/// from the centre, looking at it, keeping the camera's up as far as possible. Never NaN:
/// a camera at the centre backs away along its own view line, and a zero distance keeps
/// the direction the camera came from.
pub fn goto_pose(camera: &Camera, center_ly: DVec3, distance_ly: f64) -> Camera {
    let distance = if distance_ly.is_finite() {
        distance_ly.max(0.0)
    } else {
        0.0
    };
    // From the centre towards the camera; a camera at the centre has no such line, so it
    // backs off along the way it looks and keeps looking the same way.
    let outward = (camera.position_ly - center_ly)
        .try_normalize()
        .unwrap_or(-camera.forward());
    Camera {
        position_ly: center_ly + outward * distance,
        orientation: look_towards(camera, -outward),
        fov_y_rad: camera.fov_y_rad,
    }
}

/// A pose looking at `center_ly` from where the camera is (Celestia's `C`: centre the
/// selection), keeping the camera's up as far as possible. A camera at the centre keeps
/// its orientation.
pub fn center_pose(camera: &Camera, center_ly: DVec3) -> Camera {
    let forward = (center_ly - camera.position_ly)
        .try_normalize()
        .unwrap_or(camera.forward());
    Camera {
        orientation: look_towards(camera, forward),
        ..*camera
    }
}

/// Orbit the camera about `center_ly` by `angle_rad` around `axis_view` (an axis in the
/// camera frame; right-hand rule). Position and orientation turn together, so the
/// selection stays where it was in the view. A zero axis leaves the camera as it is.
pub fn orbit(camera: &Camera, center_ly: DVec3, axis_view: DVec3, angle_rad: f64) -> Camera {
    let Some(axis_world) = (camera.orientation * axis_view).try_normalize() else {
        return *camera;
    };
    if !angle_rad.is_finite() {
        return *camera;
    }
    let rotation = DQuat::from_axis_angle(axis_world, angle_rad);
    Camera {
        position_ly: center_ly + rotation * (camera.position_ly - center_ly),
        orientation: (rotation * camera.orientation).normalize(),
        fov_y_rad: camera.fov_y_rad,
    }
}

/// Rotate the camera in place by `angle_rad` around `axis_view` (an axis in the camera
/// frame; right-hand rule, so a positive angle about +y turns the view to the left). A
/// zero axis leaves the camera as it is.
pub fn rotate(camera: &Camera, axis_view: DVec3, angle_rad: f64) -> Camera {
    let Some(axis) = axis_view.try_normalize() else {
        return *camera;
    };
    if !angle_rad.is_finite() {
        return *camera;
    }
    Camera {
        orientation: (camera.orientation * DQuat::from_axis_angle(axis, angle_rad)).normalize(),
        ..*camera
    }
}

/// The orientation that looks along the unit vector `forward` with the camera's up kept as
/// far as possible: the up is projected onto the new view plane (no roll is added). When
/// the new view is (nearly) along the old up, the projection is meaningless, so the
/// camera is instead turned by the smallest rotation that takes its view to `forward`.
fn look_towards(camera: &Camera, forward: DVec3) -> DQuat {
    let right = forward.cross(camera.up());
    if right.length_squared() > 1e-12 {
        let right = right.normalize();
        let up = right.cross(forward);
        DQuat::from_mat3(&DMat3::from_cols(right, up, -forward)).normalize()
    } else {
        (DQuat::from_rotation_arc(camera.forward(), forward) * camera.orientation).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera_at(position_ly: DVec3, target_ly: DVec3) -> Camera {
        Camera::look_at(
            position_ly,
            target_ly,
            DVec3::Y,
            crate::view::DEFAULT_FOV_Y_DEG.to_radians(),
        )
    }

    #[test]
    fn smootherstep_has_flat_ends() {
        assert_eq!(smootherstep(0.0), 0.0);
        assert_eq!(smootherstep(1.0), 1.0);
        assert!((smootherstep(0.5) - 0.5).abs() < 1e-15);
        let h = 1e-5;
        let slope = |s: f64| (smootherstep(s + h) - smootherstep(s - h)) / (2.0 * h);
        assert!(slope(h).abs() < 1e-8 && slope(1.0 - h).abs() < 1e-8);
    }

    #[test]
    fn distance_is_geometric_on_a_goto() {
        let target = DVec3::new(10.0, -3.0, 7.0);
        let start = camera_at(target + DVec3::new(2000.0, 0.0, 0.0), target);
        let flight = Flight::goto(&start, target, 2.0, 5.0);
        // Smootherstep is symmetric, so half time is half way in decades: √(2000·2).
        let mid = (flight.pose(2.5).position_ly - target).length();
        assert!((mid - (2000.0f64 * 2.0).sqrt()).abs() < 1e-9, "{mid}");
        let quarter = smootherstep(0.25);
        let d = (flight.pose(1.25).position_ly - target).length();
        let expected = 2000.0 * (2.0f64 / 2000.0).powf(quarter);
        assert!((d - expected).abs() < 1e-9 * expected, "{d} vs {expected}");
    }

    #[test]
    fn geometric_fraction_degenerate_cases() {
        for e in [0.0, 0.3, 1.0] {
            assert_eq!(geometric_fraction(5.0, 5.0, e), e);
            assert_eq!(geometric_fraction(0.0, 0.0, e), e);
        }
        for (d0, d1) in [
            (0.0, 3.0),
            (3.0, 0.0),
            (1e-300, 1.0),
            (1.0, 1e-300),
            (2e9, 2e9),
        ] {
            let u = geometric_fraction(d0, d1, 0.5);
            assert!(u.is_finite() && (0.0..=1.0).contains(&u), "{d0} {d1} {u}");
            assert_eq!(geometric_fraction(d0, d1, 1.0), 1.0);
            assert_eq!(geometric_fraction(d0, d1, 0.0), 0.0);
        }
        // Near-equal distances approach the linear limit smoothly.
        let u = geometric_fraction(1.0, 1.0 + 1e-10, 0.25);
        assert!((u - 0.25).abs() < 1e-9);
    }

    #[test]
    fn ends_are_exact_and_zero_duration_jumps() {
        let a = camera_at(DVec3::new(1.0, 2.0, 3.0), DVec3::ZERO);
        let b = camera_at(DVec3::new(-5.0, 0.5, 9.0), DVec3::X);
        let flight = Flight::towards(a, b, DVec3::X, 4.0);
        assert_eq!(flight.pose(-1.0), a);
        assert_eq!(flight.pose(0.0), a);
        assert_eq!(flight.pose(4.0), b);
        assert_eq!(flight.pose(99.0), b);
        assert!(!flight.is_done(3.9) && flight.is_done(4.0));
        let instant = Flight::new(a, b, 0.0);
        assert_eq!(instant.pose(0.0), b);
        assert!(instant.is_done(0.0));
        assert_eq!(Flight::new(a, b, f64::NAN).pose(1.0), b);
    }

    #[test]
    fn goto_distance_follows_celestia() {
        // radius 1: preferred 5, threshold 50.
        assert_eq!(goto_distance(1000.0, 1.0), 5.0);
        assert_eq!(goto_distance(40.0, 1.0), 4.0);
        assert_eq!(goto_distance(3.0, 1.0), 1.01);
        assert_eq!(goto_distance(0.0, 0.0), 0.0);
    }

    #[test]
    fn goto_pose_is_finite_in_degenerate_cases() {
        let c = DVec3::new(0.0, 4.0, 0.0);
        let up_look = camera_at(DVec3::ZERO, c);
        let level = Camera::default();
        let at_centre = Camera {
            position_ly: c,
            ..level
        };
        for cam in [up_look, level, at_centre] {
            for d in [0.0, 1.0, f64::NAN, f64::INFINITY] {
                let p = goto_pose(&cam, c, d);
                assert!(p.position_ly.is_finite() && p.orientation.is_finite());
                assert!(p.orientation.is_normalized());
            }
            let p = center_pose(&cam, c);
            assert!(p.orientation.is_finite() && p.orientation.is_normalized());
        }
        // Level camera, object straight above: the camera pitches up, its up now
        // pointing where it looked from (minimal turn).
        let p = goto_pose(&level, c, 1.0);
        assert!((p.forward() - DVec3::Y).length() < 1e-12);
        assert!((p.up() - DVec3::Z).length() < 1e-12);
    }

    #[test]
    fn orbit_keeps_distance_and_view() {
        let c = DVec3::new(3.0, 0.0, 0.0);
        let cam = camera_at(c + DVec3::new(0.0, 0.0, 2.0), c);
        let o = orbit(&cam, c, DVec3::Y, std::f64::consts::FRAC_PI_2);
        assert!(((o.position_ly - c).length() - 2.0).abs() < 1e-12);
        assert!((o.forward() - (c - o.position_ly).normalize()).length() < 1e-12);
        assert!((o.position_ly - (c + DVec3::new(2.0, 0.0, 0.0))).length() < 1e-12);
        assert_eq!(orbit(&cam, c, DVec3::ZERO, 1.0), cam);
    }
}
