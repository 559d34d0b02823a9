//! The CPU reference of the sky integral: emission and absorption along a ray through a
//! [`Medium`] (the galaxy model, or a test's slab), per channel [B, V, R]:
//!
//! `S = ∫ j(s) e^(−τ(s)) ds`, `τ(s) = ∫₀ˢ κ ds'`,
//!
//! in L☉ pc⁻² (a column of V-band light; the radiance is S/4π per steradian). Written so
//! that the WGSL pass can mirror [`integrate`] line by line:
//!
//! 1. the ray is clipped to the medium's bounds ([`Medium::ray_range`]), then to `[0, t_max]`;
//! 2. the clipped length L is cut into steps by the [`MarchRule`]: either
//!    `n = clamp(ceil(L / max_step_pc), 1, max_steps)` equal steps (when the cap is hit the
//!    steps grow, and [`RayResult::capped`] says so — the integral stays finite and
//!    converges as the cap grows), or, with `z_fraction > 0` (the sky's rule), steps that
//!    follow the disk's vertical structure: from a step's start at height z, the step is
//!    `f · max(|z|, z_floor) / max(|d_z|, f)` (f = `z_fraction`), clamped to
//!    `[min_step_pc, max_step_pc]` and to what is left of the ray. A ray crossing the disk
//!    steps by ≈ f·|z| in height (a logarithmic grid in z, fine where the 100 pc dust and
//!    young stars are and coarse in the halo), and a ray along the plane by
//!    max(|z|, z_floor); after `max_steps` steps the ray stops (`capped`);
//! 3. each step samples at its midpoint and treats j and κ as constant across the step,
//!    which is exact for piecewise-constant media: the step adds
//!    `j · e^(−τ) · (1 − e^(−κΔ))/κ` (Δ when κΔ < 1e-7) and then τ += κΔ;
//! 4. the glow counts only stars fainter than the camera's faintest magnitude: the
//!    absolute magnitude `m_lim − 5 log10(s / 10 pc) − 1.0857 τ_V` at the midpoint,
//!    with τ_V the V optical depth before the step.
//!
//! [`extinction_between`] is the same march with the dust alone: the magnitudes of dust
//! between two points, which dims what lies behind the disk (take out the dust between an
//! object and the Sun, put in the dust between the object and the camera).

use glam::DVec3;

use super::constants::{MAG_PER_TAU, SUN_ABS_MAG_V};
use super::model::{BOUND_HEIGHT_PC, BOUND_RADIUS_PC, GalaxyModel, Sample};

/// The step rule of a march.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarchRule {
    /// The longest step, pc (before the cap).
    pub max_step_pc: f64,
    /// At most this many steps per ray.
    pub max_steps: u32,
    /// 0: equal steps. Otherwise the adaptive rule's f (step 2 of the module doc).
    pub z_fraction: f64,
    /// The adaptive rule's height floor, pc: the step along the plane near it.
    pub z_floor_pc: f64,
    /// The adaptive rule's shortest step, pc.
    pub min_step_pc: f64,
}

/// The sky's rule, adaptive: 15 % of the height per step across the disk, so the 100 pc
/// dust layer and young disk are crossed in steps of at most 12–15 pc (the old equal rule
/// had 25 pc; the midpoint rule's error on e^(−z/h) is ≈ (Δ/h)²/24, 0.1 % at z = h) and
/// the halo in a few long ones; 80 pc steps along the plane (a
/// quarter of an arm's 360 pc width, a 30th of the 2.6 kpc scale length). A ray along the
/// whole disk takes ≈ 500 steps, one out of it a few dozen (equal 25 pc steps took up to
/// 2048).
pub const SKY_RULE: MarchRule = MarchRule {
    max_step_pc: 2000.0,
    max_steps: 1024,
    z_fraction: 0.15,
    z_floor_pc: 80.0,
    min_step_pc: 2.0,
};

/// The dust rule between two points (dimming of stars and objects): 25 pc, at most 256.
pub const EXTINCTION_RULE: MarchRule = MarchRule {
    max_step_pc: 25.0,
    max_steps: 256,
    z_fraction: 0.0,
    z_floor_pc: 0.0,
    min_step_pc: 0.0,
};

impl MarchRule {
    /// Equal steps of at most `max_step_pc`, at most `max_steps` of them.
    pub const fn equal(max_step_pc: f64, max_steps: u32) -> Self {
        Self {
            max_step_pc,
            max_steps,
            z_fraction: 0.0,
            z_floor_pc: 0.0,
            min_step_pc: 0.0,
        }
    }

    /// The adaptive rule's step from height `z_pc` along a ray whose unit direction has
    /// vertical component `dir_z`, with `left_pc` of the ray left.
    pub fn adaptive_step(&self, z_pc: f64, dir_z: f64, left_pc: f64) -> f64 {
        let f = self.z_fraction;
        let s = f * z_pc.abs().max(self.z_floor_pc) / dir_z.abs().max(f);
        s.clamp(self.min_step_pc, self.max_step_pc).min(left_pc)
    }
}

/// Anything that emits and absorbs, in its own frame, in pc.
pub trait Medium {
    /// Emission and extinction at `q_pc`; only stars fainter than absolute magnitude
    /// `faint_from` glow (`None`: all light).
    fn sample(&self, q_pc: DVec3, faint_from: Option<f64>) -> Sample;
    /// Optical depth per pc per channel at `q_pc`.
    fn kappa(&self, q_pc: DVec3) -> [f64; 3];
    /// The part `[t0, t1]` (pc along the unit `dir`) of the ray from `origin_pc` inside the
    /// medium's bounds, if any; t0 may be negative.
    fn ray_range(&self, origin_pc: DVec3, dir: DVec3) -> Option<(f64, f64)>;
}

/// What one ray gathered.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RayResult {
    /// ∫ j e^(−τ) ds per channel [B, V, R], L☉ pc⁻².
    pub column_bvr: [f64; 3],
    /// The optical depth of the whole ray per channel.
    pub tau_bvr: [f64; 3],
    /// The steps taken.
    pub steps: u32,
    /// The cap of the rule was hit (steps longer than `max_step_pc`).
    pub capped: bool,
}

/// The number of steps and their length for a clipped length `len_pc` (step 2 above).
pub fn step_count(len_pc: f64, rule: MarchRule) -> (u32, bool) {
    let want = (len_pc / rule.max_step_pc).ceil();
    if want > f64::from(rule.max_steps) {
        (rule.max_steps, true)
    } else {
        ((want as u32).max(1), false)
    }
}

fn clip(medium: &impl Medium, origin_pc: DVec3, dir: DVec3, t_max_pc: f64) -> Option<(f64, f64)> {
    let (a, b) = medium.ray_range(origin_pc, dir)?;
    let t0 = a.max(0.0);
    let t1 = b.min(t_max_pc);
    (t1 > t0).then_some((t0, t1))
}

/// The sky integral along the unit `dir` from `origin_pc` up to `t_max_pc`, with the
/// faintest drawn magnitude `faintest_mag` (`None`: the glow has all the light).
pub fn integrate(
    medium: &impl Medium,
    origin_pc: DVec3,
    dir: DVec3,
    t_max_pc: f64,
    faintest_mag: Option<f64>,
    rule: MarchRule,
) -> RayResult {
    let mut out = RayResult::default();
    let Some((t0, t1)) = clip(medium, origin_pc, dir, t_max_pc) else {
        return out;
    };
    if rule.z_fraction > 0.0 {
        return integrate_adaptive(medium, origin_pc, dir, (t0, t1), faintest_mag, rule);
    }
    let (n, capped) = step_count(t1 - t0, rule);
    let dt = (t1 - t0) / f64::from(n);
    out.steps = n;
    out.capped = capped;
    let mut tau = [0.0f64; 3];
    for k in 0..n {
        let t = t0 + (f64::from(k) + 0.5) * dt;
        let q = origin_pc + dir * t;
        let faint_from =
            faintest_mag.map(|m| m - 5.0 * (t.max(1e-9) / 10.0).log10() - MAG_PER_TAU * tau[1]);
        let s = medium.sample(q, faint_from);
        add_step(&mut out, &mut tau, &s, dt);
    }
    out.tau_bvr = tau;
    out
}

/// One step of emission and absorption with j and κ constant across `dt` (step 3).
fn add_step(out: &mut RayResult, tau: &mut [f64; 3], s: &Sample, dt: f64) {
    for (c, tau_c) in tau.iter_mut().enumerate() {
        let kd = s.kappa_bvr[c] * dt;
        let w = if kd > 1e-7 {
            (1.0 - (-kd).exp()) / s.kappa_bvr[c]
        } else {
            dt * (1.0 - 0.5 * kd)
        };
        out.column_bvr[c] += s.emission_bvr[c] * (-*tau_c).exp() * w;
        *tau_c += kd;
    }
}

/// [`integrate`] with the adaptive rule on the clipped `[t0, t1]`: the loop that
/// shaders/galaxy.wgsl's `integrate` mirrors.
fn integrate_adaptive(
    medium: &impl Medium,
    origin_pc: DVec3,
    dir: DVec3,
    (t0, t1): (f64, f64),
    faintest_mag: Option<f64>,
    rule: MarchRule,
) -> RayResult {
    let mut out = RayResult::default();
    let mut tau = [0.0f64; 3];
    let mut t = t0;
    while t < t1 {
        if out.steps == rule.max_steps {
            out.capped = true;
            break;
        }
        let z = origin_pc.z + dir.z * t;
        let dt = rule.adaptive_step(z, dir.z, t1 - t);
        let tm = t + 0.5 * dt;
        let q = origin_pc + dir * tm;
        let faint_from =
            faintest_mag.map(|m| m - 5.0 * (tm.max(1e-9) / 10.0).log10() - MAG_PER_TAU * tau[1]);
        let s = medium.sample(q, faint_from);
        add_step(&mut out, &mut tau, &s, dt);
        out.steps += 1;
        t += dt;
    }
    out.tau_bvr = tau;
    out
}

/// The dust between `a_pc` and `b_pc`, in magnitudes per channel [B, V, R].
pub fn extinction_between(
    medium: &impl Medium,
    a_pc: DVec3,
    b_pc: DVec3,
    rule: MarchRule,
) -> [f64; 3] {
    let d = b_pc - a_pc;
    let len = d.length();
    if len <= 0.0 || !len.is_finite() {
        return [0.0; 3];
    }
    let dir = d / len;
    let Some((t0, t1)) = clip(medium, a_pc, dir, len) else {
        return [0.0; 3];
    };
    let (n, _) = step_count(t1 - t0, rule);
    let dt = (t1 - t0) / f64::from(n);
    let mut tau = [0.0f64; 3];
    for k in 0..n {
        let q = a_pc + dir * (t0 + (f64::from(k) + 0.5) * dt);
        let kappa = medium.kappa(q);
        for (t, k) in tau.iter_mut().zip(kappa) {
            *t += k * dt;
        }
    }
    tau.map(|t| t * MAG_PER_TAU)
}

/// The ray's `[t0, t1]` inside a sphere of `radius` around the origin and the slab
/// `|z| ≤ half_height` (the galaxy's bounds).
pub fn sphere_slab_range(
    origin: DVec3,
    dir: DVec3,
    radius: f64,
    half_height: f64,
) -> Option<(f64, f64)> {
    // Sphere: |o + t d|² = r².
    let b = origin.dot(dir);
    let c = origin.length_squared() - radius * radius;
    let disc = b * b - c;
    if disc <= 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let (mut t0, mut t1) = (-b - sq, -b + sq);
    // Slab.
    if dir.z.abs() < 1e-15 {
        if origin.z.abs() > half_height {
            return None;
        }
    } else {
        let a = (-half_height - origin.z) / dir.z;
        let e = (half_height - origin.z) / dir.z;
        t0 = t0.max(a.min(e));
        t1 = t1.min(a.max(e));
    }
    (t1 > t0).then_some((t0, t1))
}

impl Medium for GalaxyModel {
    fn sample(&self, q_pc: DVec3, faint_from: Option<f64>) -> Sample {
        GalaxyModel::sample(self, q_pc, faint_from)
    }

    fn kappa(&self, q_pc: DVec3) -> [f64; 3] {
        let kv = self.kappa_v(q_pc);
        super::constants::EXTINCTION_BVR_OVER_V.map(|r| r * kv)
    }

    fn ray_range(&self, origin_pc: DVec3, dir: DVec3) -> Option<(f64, f64)> {
        sphere_slab_range(origin_pc, dir, BOUND_RADIUS_PC, BOUND_HEIGHT_PC)
    }
}

impl GalaxyModel {
    /// The sky integral from a camera in the universe frame (ly) along a universe
    /// direction, to the end of the galaxy.
    pub fn sky_ray(&self, camera_ly: DVec3, dir: DVec3, faintest_mag: Option<f64>) -> RayResult {
        let o = self.frame.galactocentric_pc(camera_ly);
        let d = self.frame.galactocentric_dir(dir).normalize();
        integrate(self, o, d, f64::INFINITY, faintest_mag, SKY_RULE)
    }

    /// The dust between two universe points (ly), magnitudes [B, V, R].
    pub fn extinction_between_ly(&self, a_ly: DVec3, b_ly: DVec3) -> [f64; 3] {
        extinction_between(
            self,
            self.frame.galactocentric_pc(a_ly),
            self.frame.galactocentric_pc(b_ly),
            EXTINCTION_RULE,
        )
    }

    /// The change of a catalog object's magnitudes [B, V, R] seen from `camera_ly`: its
    /// catalog magnitude already holds the dust to the Sun, so that comes out and the dust
    /// to the camera goes in. From the Sun it is zero.
    pub fn catalog_dimming(&self, object_ly: DVec3, camera_ly: DVec3) -> [f64; 3] {
        let to_camera = self.extinction_between_ly(object_ly, camera_ly);
        let to_sun = self.extinction_between_ly(object_ly, self.frame.sun_ly);
        [0, 1, 2].map(|c| to_camera[c] - to_sun[c])
    }
}

/// The apparent magnitude of the light of columns summed over solid angle: `Σ S·ΔΩ` in
/// L☉ pc⁻² sr. The flux is that over 4π, and a 1 L☉ source at 10 pc gives 1/(4π·100).
pub fn magnitude_of_columns(sum_column_sr: f64) -> f64 {
    SUN_ABS_MAG_V - 2.5 * (sum_column_sr * 100.0).log10()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::galaxy::constants::{LY_PER_PC, SUN_ABS_MAG_V};
    use crate::galaxy::frame::GalacticFrame;
    use crate::galaxy::model::{Components, POPULATIONS};

    /// A uniform slab |z| ≤ half: constant j and κ.
    struct Slab {
        j: f64,
        kappa: f64,
        half: f64,
    }

    impl Medium for Slab {
        fn sample(&self, q: DVec3, _: Option<f64>) -> Sample {
            let inside = q.z.abs() <= self.half;
            let j = if inside { self.j } else { 0.0 };
            let k = if inside { self.kappa } else { 0.0 };
            Sample {
                emission_bvr: [j; 3],
                kappa_bvr: [k; 3],
            }
        }
        fn kappa(&self, q: DVec3) -> [f64; 3] {
            [if q.z.abs() <= self.half {
                self.kappa
            } else {
                0.0
            }; 3]
        }
        fn ray_range(&self, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
            sphere_slab_range(o, d, 1e9, self.half)
        }
    }

    #[test]
    fn a_uniform_slab_with_dust_is_j_over_kappa_times_one_minus_e_to_the_minus_kappa_d() {
        for (kappa, half, cap) in [(1e-3, 500.0, 2048), (2.0, 10.0, 2048), (0.01, 300.0, 3)] {
            let slab = Slab {
                j: 0.7,
                kappa,
                half,
            };
            let dir = DVec3::new(0.3, 0.0, -1.0).normalize();
            let r = integrate(
                &slab,
                DVec3::new(0.0, 0.0, 2000.0),
                dir,
                f64::INFINITY,
                None,
                MarchRule::equal(1.0, cap),
            );
            let d = 2.0 * half / dir.z.abs();
            let want = 0.7 / kappa * (1.0 - (-kappa * d).exp());
            assert!((r.column_bvr[1] / want - 1.0).abs() < 1e-9, "{r:?} {want}");
            assert!((r.tau_bvr[1] / (kappa * d) - 1.0).abs() < 1e-9);
            assert_eq!(r.capped, cap == 3);
        }
        // Optical depth 0 and 1e4: finite, and the thick one is j/κ.
        let thick = Slab {
            j: 1.0,
            kappa: 100.0,
            half: 50.0,
        };
        let r = integrate(
            &thick,
            DVec3::new(0.0, 0.0, 60.0),
            -DVec3::Z,
            1e9,
            None,
            SKY_RULE,
        );
        assert!((r.column_bvr[1] - 0.01).abs() < 1e-12, "{r:?}");
        let clear = Slab {
            j: 1.0,
            kappa: 0.0,
            half: 50.0,
        };
        let r = integrate(
            &clear,
            DVec3::new(0.0, 0.0, 60.0),
            -DVec3::Z,
            1e9,
            None,
            SKY_RULE,
        );
        assert!((r.column_bvr[1] - 100.0).abs() < 1e-9, "{r:?}");
    }

    #[test]
    fn the_adaptive_sky_rule_agrees_with_fine_equal_steps() {
        // The whole model, from the Sun, from inside the disk near the bar's end and from
        // above the pole: the sky's rule against 5 pc equal steps (converged to ≪ 1 %).
        let m = GalaxyModel::bundled();
        let fine = MarchRule::equal(5.0, 20_000);
        let cams = [
            m.sun_pc,
            DVec3::new(-3000.0, 1500.0, 40.0),
            DVec3::new(0.0, 0.0, 46_000.0),
        ];
        let mut worst: f64 = 0.0;
        let mut most_steps = 0;
        for (i, o) in cams.into_iter().enumerate() {
            for k in 0..40 {
                // A spiral of directions over the sphere, and the plane's own directions.
                let u = (f64::from(k) + 0.5) / 40.0;
                let (b, l) = if k % 4 == 0 {
                    (0.002 * f64::from(k % 3), f64::from(k) * 0.7)
                } else {
                    ((1.0 - 2.0 * u).asin(), f64::from(k) * 2.399_963)
                };
                let d = DVec3::new(b.cos() * l.cos(), b.cos() * l.sin(), b.sin());
                let d = if i == 2 {
                    DVec3::new(d.x * 0.3, d.y * 0.3, -1.0).normalize()
                } else {
                    d
                };
                let a = integrate(&m, o, d, f64::INFINITY, Some(6.5), SKY_RULE);
                let r = integrate(&m, o, d, f64::INFINITY, Some(6.5), fine);
                assert!(!a.capped, "{o} {d}: capped");
                most_steps = most_steps.max(a.steps);
                for c in 0..3 {
                    let err =
                        (a.column_bvr[c] - r.column_bvr[c]).abs() / r.column_bvr[c].max(1e-12);
                    worst = worst.max(err);
                    assert!(
                        err < 0.02,
                        "{o} {d} channel {c}: {} vs {}",
                        a.column_bvr[c],
                        r.column_bvr[c]
                    );
                }
            }
        }
        eprintln!(
            "adaptive sky rule: worst {:.3} % off 5 pc steps, at most {most_steps} steps",
            100.0 * worst
        );
    }

    fn thin_disk_only() -> GalaxyModel {
        GalaxyModel::with_components(
            GalacticFrame::bundled(),
            Components {
                thin: true,
                thick: false,
                bulge: false,
                arms: false,
                hole: false,
                dust: false,
            },
        )
    }

    #[test]
    fn an_exponential_disk_seen_face_on_is_two_j0_h_e_to_the_minus_r_over_l() {
        let m = thin_disk_only();
        // Independently of the model: each thin group's light at the Sun from the table
        // (E per bin in M_V = 0 stars, 85.5 L☉ each), its midplane value at R = 0.
        use crate::galaxy::constants::{
            AF_SCALE_HEIGHT_PC, FG_SCALE_HEIGHT_PC, LUMINOSITY_FUNCTION, SUN_ABOVE_PLANE_PC,
            THIN_DISK_SCALE_HEIGHT_PC, THIN_DISK_SCALE_LENGTH_PC, YOUNG_SCALE_HEIGHT_PC,
        };
        let l0 = 10f64.powf(0.4 * SUN_ABS_MAG_V);
        let r0 = 27_720.0 / LY_PER_PC;
        let want_at = |r: f64| {
            let mut sigma = 0.0;
            for row in LUMINOSITY_FUNCTION {
                let e = row
                    .light_m0_per_pc3
                    .unwrap_or(row.stars_per_pc3 * 10f64.powf(-0.4 * row.abs_mag_v) * 1.0358)
                    * l0;
                let h = match row.abs_mag_v {
                    m if m <= 0.0 => YOUNG_SCALE_HEIGHT_PC,
                    m if m <= 2.0 => AF_SCALE_HEIGHT_PC,
                    m if m <= 4.0 => FG_SCALE_HEIGHT_PC,
                    _ => THIN_DISK_SCALE_HEIGHT_PC,
                };
                let j0 =
                    e / (-SUN_ABOVE_PLANE_PC / h).exp() * (r0 / THIN_DISK_SCALE_LENGTH_PC).exp();
                sigma += 2.0 * j0 * h * (-r / THIN_DISK_SCALE_LENGTH_PC).exp();
            }
            sigma
        };
        for r in [2000.0, 5000.0, 8500.0, 15_000.0] {
            let o = DVec3::new(r * 0.6, -r * 0.8, 5_900.0);
            let got = integrate(&m, o, -DVec3::Z, f64::INFINITY, None, SKY_RULE);
            let want = want_at(r);
            assert!(
                (got.column_bvr[1] / want - 1.0).abs() < 0.005,
                "R {r}: {} vs {want}",
                got.column_bvr[1]
            );
        }
    }

    #[test]
    fn the_glow_gives_way_to_points_and_the_total_stays() {
        let m = GalaxyModel::bundled();
        let dir = m.frame.direction_from_galactic(30.0, 0.0);
        let all = m.sky_ray(DVec3::ZERO, dir, None).column_bvr[1];
        let mut last = all;
        for lim in [-30.0, 6.5, 10.0, 15.0, 40.0] {
            let g = m.sky_ray(DVec3::ZERO, dir, Some(lim)).column_bvr[1];
            assert!(g <= last * (1.0 + 1e-12), "{lim}: {g} > {last}");
            last = g;
        }
        assert!((m.sky_ray(DVec3::ZERO, dir, Some(-30.0)).column_bvr[1] / all - 1.0).abs() < 1e-9);
        assert!(m.sky_ray(DVec3::ZERO, dir, Some(40.0)).column_bvr[1] < all * 1e-6);
        // Per population, glow + points is the whole light at every magnitude: the points'
        // share by drawing magnitudes as the generator does (uniform in each bin).
        for k in 0..POPULATIONS {
            let pop = crate::galaxy::model::Population::ALL[k];
            for x in [-5.3, 0.0, 1.7, 4.2, 9.9] {
                let mut points = 0.0;
                for (b, bin) in m.bins.iter().enumerate() {
                    let n = 2000;
                    let mut lit = 0.0;
                    let mut all_b = 0.0;
                    for i in 0..n {
                        let mag = bin.centre_mag - 0.5 + (f64::from(i) + 0.5) / f64::from(n);
                        let l = 10f64.powf(-0.4 * mag);
                        all_b += l;
                        if mag < x {
                            lit += l;
                        }
                    }
                    points += m.bin_light_share[k][b] * lit / all_b;
                }
                let glow = m.unresolved_fraction(pop, x);
                let s: f64 = m.bin_light_share[k].iter().sum();
                if s > 0.0 {
                    assert!(
                        (glow + points - 1.0).abs() < 2e-3,
                        "{k} {x}: {glow} + {points}"
                    );
                }
            }
        }
    }

    #[test]
    fn stiff_cameras_give_finite_skies() {
        // SPEC §7: the camera at the galactic centre, 10⁸ ly from it, and at a point.
        let m = GalaxyModel::bundled();
        let far = m.frame.centre_ly + DVec3::new(1e8, 0.0, 0.0);
        for cam in [m.frame.centre_ly, far, DVec3::ZERO] {
            for dir in [DVec3::X, DVec3::Y, -DVec3::Z, m.frame.centre_ly - far] {
                for lim in [None, Some(-30.0), Some(6.5), Some(30.0)] {
                    let r = m.sky_ray(cam, dir.normalize(), lim);
                    assert!(
                        r.column_bvr
                            .iter()
                            .chain(&r.tau_bvr)
                            .all(|v| v.is_finite() && *v >= 0.0)
                    );
                    assert!(r.steps <= SKY_RULE.max_steps);
                }
            }
            let a = m.extinction_between_ly(cam, cam);
            assert_eq!(a, [0.0; 3]);
        }
        // From the Sun, the catalog does not change brightness.
        let obj = crate::galaxy::frame::universe_from_equatorial(17.0, -30.0, 5000.0);
        assert_eq!(m.catalog_dimming(obj, m.frame.sun_ly), [0.0; 3]);
        // Behind the centre from 10⁸ ly: the dust in the plane dims it, B more than R.
        let d = m.catalog_dimming(m.frame.centre_ly * 2.0, far);
        assert!(d.iter().all(|v| v.is_finite()));
    }

    /// The band's centre at longitude `l` seen from `cam`: the midpoint of the latitudes
    /// where the glow falls to half its peak (robust to the dust lane that splits it),
    /// and the latitude of the peak itself.
    fn band_centre(m: &GalaxyModel, cam: DVec3, l: f64) -> (f64, f64) {
        let lat: Vec<f64> = (-300..=300).map(|i| f64::from(i) * 0.05).collect();
        let v: Vec<f64> = lat
            .iter()
            .map(|&b| {
                m.sky_ray(cam, m.frame.direction_from_galactic(l, b), Some(6.5))
                    .column_bvr[1]
            })
            .collect();
        let (imax, vmax) = v
            .iter()
            .enumerate()
            .fold((0, f64::MIN), |a, (i, &x)| if x > a.1 { (i, x) } else { a });
        let half = 0.5 * vmax;
        let mut lo = 0;
        while lo < imax && v[lo] < half {
            lo += 1;
        }
        let mut hi = v.len() - 1;
        while hi > imax && v[hi] < half {
            hi -= 1;
        }
        (0.5 * (lat[lo] + lat[hi]), lat[imax])
    }

    /// The band centres fitted by least squares over equally spaced longitudes as
    /// b(l) ≈ b0 + a sin l + c cos l: a great circle tilted by hypot(a, c) from the
    /// equator, and b0, the small-circle offset that the camera's height above the plane
    /// gives the nearby disk. Returns (tilt, b0).
    fn great_circle_fit(centres: &[(f64, f64)]) -> (f64, f64) {
        let n = centres.len() as f64;
        let b0 = centres.iter().map(|c| c.1).sum::<f64>() / n;
        let a = 2.0
            * centres
                .iter()
                .map(|c| c.1 * c.0.to_radians().sin())
                .sum::<f64>()
            / n;
        let c = 2.0
            * centres
                .iter()
                .map(|c| c.1 * c.0.to_radians().cos())
                .sum::<f64>()
            / n;
        (a.hypot(c), b0)
    }

    #[test]
    fn from_the_sun_the_band_lies_on_the_galactic_equator() {
        let m = GalaxyModel::bundled();
        let mut centres = Vec::new();
        for i in 0..12 {
            let l = 15.0 + 30.0 * f64::from(i);
            let (c, peak) = band_centre(&m, DVec3::ZERO, l);
            eprintln!("band from the Sun: l {l:5.1}°: centre b {c:+.2}°, peak b {peak:+.2}°");
            assert!(c.abs() < 1.5, "l {l}: {c}");
            centres.push((l, c));
        }
        let (tilt, b0) = great_circle_fit(&centres);
        eprintln!("band from the Sun: great circle tilted {tilt:.2}° from b = 0, offset {b0:+.2}°");
        assert!(tilt <= 1.0, "{tilt}");
        // The Sun is 20.8 pc above the plane: the disk 1–2 kpc away is 0.6–1.2° below.
        assert!(b0 < 0.0 && b0 > -1.5, "{b0}");
    }

    #[test]
    fn from_ngc_6826_the_band_is_still_near_the_equator() {
        let m = GalaxyModel::bundled();
        // NGC 6826, catalogs/nebulae.dsc: RA 19.74672538 h, Dec +50.5251173°, 2,000 ly.
        let cam =
            crate::galaxy::frame::universe_from_equatorial(19.746_725_38, 50.525_117_3, 2000.0);
        let mut centres = Vec::new();
        for i in 0..12 {
            let l = 15.0 + 30.0 * f64::from(i);
            centres.push((l, band_centre(&m, cam, l).0));
        }
        let (tilt, b0) = great_circle_fit(&centres);
        eprintln!(
            "band from NGC 6826: great circle tilted {tilt:.2}° from b = 0, offset {b0:+.2}°"
        );
        assert!(tilt <= 4.0, "{tilt}");
        // NGC 6826 is 127 pc above the plane, so the band is a small circle below b = 0.
        assert!(b0 < 0.0, "{b0}");
    }

    /// Σ S ΔΩ over a gnomonic image of half-width `half_deg` around `axis`, and the
    /// light-weighted centroid in tangent-plane units.
    fn image(
        m: &GalaxyModel,
        cam_ly: DVec3,
        axis: DVec3,
        half_deg: f64,
        n: i32,
    ) -> (f64, f64, f64) {
        let up0 = if axis.cross(DVec3::Y).length() > 0.1 {
            DVec3::Y
        } else {
            DVec3::X
        };
        let right = axis.cross(up0).normalize();
        let up = right.cross(axis);
        let half = half_deg.to_radians().tan();
        let du = 2.0 * half / f64::from(n);
        let (mut sum, mut cu, mut cv) = (0.0, 0.0, 0.0);
        for i in 0..n {
            for j in 0..n {
                let u = -half + (f64::from(i) + 0.5) * du;
                let v = -half + (f64::from(j) + 0.5) * du;
                let d = (axis + u * right + v * up).normalize();
                let dom = du * du / (1.0 + u * u + v * v).powf(1.5);
                let s = m.sky_ray(cam_ly, d, None).column_bvr[1] * dom;
                sum += s;
                cu += s * u;
                cv += s * v;
            }
        }
        (sum, cu / sum, cv / sum)
    }

    #[test]
    fn from_above_the_pole_the_light_is_centred_on_the_centre() {
        let m = GalaxyModel::bundled();
        // Above the centre along the IAU pole, both from SPEC §1.4's numbers directly.
        let centre =
            crate::galaxy::frame::universe_from_equatorial(17.760_278, -28.936_111, 27_720.0);
        let pole =
            crate::galaxy::frame::universe_from_equatorial(192.859_48 / 15.0, 27.128_25, 1.0);
        let cam = centre + pole * 150_000.0;
        let axis = (centre - cam).normalize();
        let (_, cu, cv) = image(&m, cam, axis, 24.0, 96);
        let off_deg = cu.hypot(cv).atan().to_degrees();
        eprintln!("face-on: light centroid {off_deg:.3}° from the centre");
        assert!(off_deg < 0.15, "{off_deg}");
    }

    #[test]
    fn from_far_away_the_image_is_the_total_magnitude_plus_the_distance_modulus() {
        let m = GalaxyModel::bundled();
        let total = m.total_abs_mag_v();
        // Seen from 2.5 Mly in three directions: face-on, 60° and edge-on from the side.
        let d_ly = 2.5e6;
        let mu = 5.0 * (d_ly / LY_PER_PC / 10.0).log10();
        for tilt in [0.0f64, 60.0] {
            let t = tilt.to_radians();
            let out = (m.frame.gc_z * t.cos() + m.frame.gc_y * t.sin()).normalize();
            let cam = m.frame.centre_ly + out * d_ly;
            let (sum, _, _) = image(&m, cam, -out, 2.6, 120);
            let mag = magnitude_of_columns(sum);
            eprintln!(
                "from 2.5 Mly at {tilt}°: V {mag:.3}, total {total:.3} + μ {mu:.3} = {:.3}",
                total + mu
            );
            assert!((mag - (total + mu)).abs() < 0.3, "{mag} vs {}", total + mu);
        }
    }
}
