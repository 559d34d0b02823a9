//! The CPU reference of the dusty march (issue 28): emission, absorption and single
//! scattering of starlight along one camera ray through a nebula's box,
//!
//! `L = intensity · ∫ [c(s) + a·κ(s)·Σ_stars E_star(s)·e^{−τ_star(s)}·p_HG(cos θ)] e^{−τ_cam(s)} ds`
//!
//! with `c` the emission (SPEC §3), κ the dust's extinction, `a` the albedo (σ_s = a·κ),
//! `E = power / (4π r²)` a star's irradiance, τ_star from its [`TauVolume`], θ the angle
//! between the starlight's direction and the direction to the camera, and τ_cam the
//! optical depth between the camera and `s`. A dust-free volume (no channel, or κ = 0
//! everywhere) is drawn by the emission-only raymarcher ([`crate::raymarch::cpu`]), so its
//! pixels are exactly what they were, every method included.
//!
//! **The march** ([`march_dusty`], by the draw's `--method`): the ray's span L inside the
//! box has `n = ⌈L/Δ⌉` steps (at most [`MAX_DUST_SAMPLES`]; a longer span takes longer
//! steps). A step of length h whose κ is taken as uniform weighs its source `(c + S)` by
//! `(1 − e^{−κh})/κ` (h where κh is tiny) and multiplies the transmittance by `e^{−κh}`, so
//! optical depth 1e4 in one step stays finite and a step never emits more than its source
//! could; with κ = 0 a step weighs exactly h. The methods place the samples:
//! - `riemann` (the thesis's rule, as for emission): samples at `s0 + kΔ` while `kΔ < L`,
//!   each step Δ long, the last one too (it overshoots the span: first order in Δ);
//! - `riemann-last`: the same samples, the last step by its true, partial length;
//! - `midpoint`: n equal steps of `L/n`, each sampled at its middle (second order; the
//!   march this file had before the methods);
//! - `exact`: there is no closed form with scattering, so `exact` is the most accurate
//!   cheap rule: the same n steps, each sampled at its two Gauss–Legendre nodes; the step
//!   passes `e^{−κ̄h}` with κ̄ the nodes' mean (exact for a cubic κ), and its light is the
//!   source, linear through the nodes, integrated exactly against `e^{−κ̄t}`, plus the
//!   first-order term of κ's own slope within the step. Exact for a piecewise-constant κ
//!   with a piecewise-linear source; the h² terms of midpoint's error (the source's slope
//!   and curvature, κ's slope and curvature) are gone, so on a smooth ray it meets f32's
//!   rounding floor where midpoint is still 1e-4 off (tests/dust_methods.rs), for twice
//!   midpoint's loads. Both corrections are limited (the source stays ≥ 0 over the step,
//!   the κ term within half the step's weight), so a stiff step stays bounded.
//!
//! With `SKIP_EMPTY` only the steps near the ray's span through the emission's and the
//! dust's occupied boxes are taken (the sum is unchanged: elsewhere both fields are 0);
//! with `EARLY_EXIT` the march stops once the transmittance is below [`DUST_OPAQUE`] or
//! every channel of the pixel is saturated. [`DustCounts`] says what a ray's march did.
//!
//! A dust-free volume is drawn by the emission-only raymarcher, whose `exact` stays the
//! exact integral of the trilinear field.
//!
//! **Photometric scale.** [`Star::power`] is a luminosity in the emission's units: the
//! radiance a pixel sums, integrated over solid angle, is a flux on the same scale as the
//! star's own flux `power / (4π d²)` seen from distance d. [`Star::from_absolute_magnitude`]
//! takes the magnitude law's zero point and the colour as plain inputs. The scattered light
//! is then bounded by what the dust intercepts: its total over all directions is at most
//! albedo × the star's power absorbed or scattered by the dust (the tests measure it).
//!
//! **Near a star** its irradiance is softened inside half a voxel of it (`r² ≥ r_min²`):
//! a star inside a voxel of dense dust gives finite light, and softening only lowers it.

use glam::{Mat4, UVec3, Vec3};

use super::DustField;
use super::optical_depth::{TauVolume, tau_segment};
use super::phase::{Optics, henyey_greenstein};
use crate::raymarch::NebulaUniforms;
use crate::raymarch::cpu::{CpuVolume, intersect_box, intersect_range, shade_pixel};
use crate::raymarch::gpu_data::{
    BIG, FLAG_EARLY_EXIT, FLAG_SKIP_EMPTY, MAX_DUST_STARS, METHOD_EXACT, METHOD_MIDPOINT,
    METHOD_RIEMANN, METHOD_RIEMANN_LAST, NebulaView,
};
use crate::view::Pass;

/// The per-ray sample cap of the dusty march: a longer span takes longer steps.
pub const MAX_DUST_SAMPLES: u32 = 8192;
/// Below this optical depth per step the step's weight is its length (`1 − κΔ/2` exact to
/// f32 precision there).
pub const THIN_STEP: f32 = 1.0e-4;

/// A star that lights a nebula, as plain values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Star {
    /// Box space (path-length units, the box `[-h, h]`); may lie outside the box.
    pub pos_box: Vec3,
    /// Luminosity per channel: the irradiance at distance r (path-length units) is
    /// `power / (4π r²)`.
    pub power: Vec3,
}

impl Star {
    /// A star of absolute magnitude `abs_mag`: its flux seen from 10 pc is
    /// `zero_point · 10^(−0.4 M)` per unit of `colour` (the flux of magnitude 0 on the
    /// emission's scale, and the star's colour, both from the caller), so its power is
    /// `4π (10 pc)² · zero_point · 10^(−0.4 M) · colour`, with 10 pc given in path-length
    /// units (`ten_parsecs_box` = 32.6156 ly / (2·Radius_ly), SPEC §1.3 and §3).
    pub fn from_absolute_magnitude(
        pos_box: Vec3,
        abs_mag: f32,
        colour: Vec3,
        zero_point: f32,
        ten_parsecs_box: f32,
    ) -> Self {
        let flux_10pc = zero_point * 10f32.powf(-0.4 * abs_mag);
        let power = 4.0 * std::f32::consts::PI * ten_parsecs_box * ten_parsecs_box * flux_10pc;
        Self {
            pos_box,
            power: colour * power,
        }
    }
}

/// A star with its optical-depth volume through the nebula's dust.
#[derive(Clone, Copy, Debug)]
pub struct LitStar<'a> {
    pub star: Star,
    pub tau: &'a TauVolume,
}

/// A dusty nebula as the shaders see it: emission bytes, dust, the dust's optics.
#[derive(Clone, Copy, Debug)]
pub struct DustyVolume<'a> {
    pub emission: &'a CpuVolume,
    /// `None`: the file has no dust channel.
    pub dust: Option<&'a DustField>,
    pub optics: Optics,
    /// Whether any κ is above 0 (the GPU pass's uniform flag): when not, the volume is
    /// drawn by the emission-only raymarcher.
    pub dusty: bool,
    /// κ's occupied box ([`kappa_occupied`]), as the GPU's uniform block holds it.
    pub kappa_box: ([f32; 3], [f32; 3]),
}

impl<'a> DustyVolume<'a> {
    pub fn new(emission: &'a CpuVolume, dust: Option<&'a DustField>, optics: Optics) -> Self {
        Self {
            emission,
            dust,
            optics,
            dusty: dust.is_some_and(|f| f.max_kappa() > 0.0),
            kappa_box: dust
                .and_then(kappa_occupied)
                .unwrap_or(([BIG; 3], [-BIG; 3])),
        }
    }
}

// fn emission_at: the emission's trilinear fetch (RGB bytes / 255, clamp-to-edge)
fn emission_at(vol: &CpuVolume, g: Vec3) -> Vec3 {
    let [w, h, _] = vol.dims;
    let channel = |c: usize| {
        super::trilinear(vol.dims, g, |i| {
            let idx = 3 * (i.x as usize + w as usize * (i.y as usize + h as usize * i.z as usize));
            vol.voxels[idx + c] as f32 / 255.0
        })
    };
    Vec3::new(channel(0), channel(1), channel(2))
}

// fn starlight
/// The light the dust at box point `p` scatters towards the camera
/// per unit κ and albedo: `Σ E e^{−τ} p_HG(cos θ)`, `to_camera` a unit vector.
pub fn starlight(
    field: &DustField,
    stars: &[LitStar],
    g_anisotropy: f32,
    p: Vec3,
    to_camera: Vec3,
) -> Vec3 {
    let r_min = 0.5 / field.voxels_per_unit;
    let mut sum = Vec3::ZERO;
    for s in stars {
        let from_star = p - s.star.pos_box;
        let r2 = from_star.length_squared().max(r_min * r_min);
        let cos_theta = from_star.normalize_or_zero().dot(to_camera);
        let irradiance = s.star.power / (4.0 * std::f32::consts::PI * r2);
        let tau = s.tau.at_box(p);
        sum += irradiance * ((-tau).exp() * henyey_greenstein(cos_theta, g_anisotropy));
    }
    sum
}

/// The dusty march's early exit (`EARLY_EXIT`): past this transmittance nothing further
/// along the ray can change a byte of the pixel.
pub const DUST_OPAQUE: f32 = 1.0e-6;

/// Half the distance between the two Gauss–Legendre nodes of a unit step: `1 / (2√3)`.
pub const GAUSS_HALF_GAP: f32 = 0.288_675_13;
/// `√3`, `2/√3` and `√3/2` (the source's and κ's slopes per node difference).
pub const SQRT_3: f32 = 1.732_050_8;
pub const TWO_BY_SQRT_3: f32 = 1.154_700_5;
pub const HALF_SQRT_3: f32 = 0.866_025_4;
/// Below this optical depth per step `exact`'s moments are their series (their closed
/// forms cancel there).
pub const THIN_MOMENT: f32 = 0.1;
/// The moments' series coefficients, `1/6`, `1/12`, `1/40`, `1/180`, `1/480`, named once so
/// that the shader multiplies by the same `f32`s.
pub const ONE_6TH: f32 = 0.166_666_67;
pub const ONE_12TH: f32 = 0.083_333_336;
pub const ONE_40TH: f32 = 0.025;
pub const ONE_180TH: f32 = 0.005_555_555_5;
pub const ONE_480TH: f32 = 0.002_083_333_4;

/// κ's occupied box in its lattice: two voxels beyond the first and last voxel with κ > 0 on
/// each axis (the trilinear field's support is one; the second keeps a sample that rounding
/// puts on the box's face in a region where κ is exactly 0), open (±[`BIG`]) on a side
/// that reaches the edge, where clamp-to-edge carries κ on to the face. `None`: κ is 0
/// everywhere.
pub fn kappa_occupied(field: &DustField) -> Option<([f32; 3], [f32; 3])> {
    let [w, h, _] = field.dims.map(|d| d as usize);
    let mut lo = [u32::MAX; 3];
    let mut hi = [0u32; 3];
    for (k, &kappa) in field.kappa.iter().enumerate() {
        if kappa > 0.0 {
            let i = [(k % w) as u32, (k / w % h) as u32, (k / (w * h)) as u32];
            for a in 0..3 {
                lo[a] = lo[a].min(i[a]);
                hi[a] = hi[a].max(i[a]);
            }
        }
    }
    if lo[0] == u32::MAX {
        return None;
    }
    let lo = std::array::from_fn(|a| if lo[a] <= 1 { -BIG } else { lo[a] as f32 - 2.0 });
    let hi = std::array::from_fn(|a| {
        if hi[a] + 2 >= field.dims[a] {
            BIG
        } else {
            hi[a] as f32 + 2.0
        }
    });
    Some((lo, hi))
}

/// What one dusty ray's march did, as the shader's `fs_dusty_stats` counts it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DustCounts {
    /// Steps taken (skipped ones not counted).
    pub steps: u32,
    /// Of those, the steps where κ > 0 at a sample.
    pub dusty: u32,
    /// Texel loads: 8 per trilinear κ, emission or τ fetch.
    pub loads: u32,
}

/// A dusty ray: its radiance (unscaled by intensity), the transmittance of its whole span
/// (what is behind the box is dimmed by it), and what its march did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DustRay {
    pub radiance: Vec3,
    pub transmittance: f32,
    pub counts: DustCounts,
}

/// The march's ray in the two lattices (the shader's locals of `march_dusty`).
struct DustMarch {
    origin: Vec3,
    dir: Vec3,
    s0: f32,
    g0_e: Vec3,
    dg_e: Vec3,
    g0_d: Vec3,
    dg_d: Vec3,
    /// The ray's spans inside the emission's and the dust's occupied boxes.
    e: [f32; 2],
    d: [f32; 2],
}

/// One sample of the march: κ and the source `c + a·κ·starlight`.
struct DustSample {
    kappa: f32,
    source: Vec3,
    loads: u32,
}

// fn dust_sample: κ and the source at ray offset `s` from the span's start.
fn dust_sample(
    vol: &DustyVolume,
    field: &DustField,
    stars: &[LitStar],
    m: &DustMarch,
    s: f32,
) -> DustSample {
    let s = m.s0 + s;
    let p = m.origin + m.dir * s;
    let in_d = s >= m.d[0] && s <= m.d[1];
    let in_e = s >= m.e[0] && s <= m.e[1];
    let mut kappa = 0.0;
    if in_d {
        kappa = super::trilinear(field.dims, m.g0_d + s * m.dg_d, |i| {
            let [w, h, _] = field.dims;
            field.kappa[i.x as usize + w as usize * (i.y as usize + h as usize * i.z as usize)]
        });
    }
    let mut c = Vec3::ZERO;
    if in_e {
        c = emission_at(vol.emission, m.g0_e + s * m.dg_e);
    }
    let mut light = Vec3::ZERO;
    if kappa > 0.0 {
        light = starlight(field, stars, vol.optics.anisotropy(), p, -m.dir)
            * (vol.optics.albedo() * kappa);
    }
    let lit = if kappa > 0.0 {
        stars.len().min(MAX_DUST_STARS) as u32
    } else {
        0
    };
    DustSample {
        kappa,
        source: c + light,
        loads: 8 * (u32::from(in_d) + u32::from(in_e) + lit),
    }
}

// fn uniform_step: a step of length h and uniform extinction κ: its weight
// `(1 − e^{−κh})/κ` (h where κh is tiny) and its transmittance `e^{−κh}`.
fn uniform_step(kappa: f32, h: f32) -> [f32; 2] {
    let tau_step = kappa * h;
    if tau_step < THIN_STEP {
        [h * (1.0 - 0.5 * tau_step), 1.0 - tau_step]
    } else {
        let through = (-tau_step).exp();
        [(1.0 - through) / kappa.max(1.0e-30), through]
    }
}

// fn slope_moment: `√3/h · ∫₀ʰ (t − h/2) e^{−κt} dt`, the weight of the source's node
// difference S₊ − S₋ in `exact`'s step (≤ 0: the near half counts more).
fn slope_moment(kappa: f32, h: f32) -> f32 {
    let x = kappa * h;
    if x < THIN_MOMENT {
        -SQRT_3 * h * (-0.5 * x).exp() * x * (ONE_12TH + x * x * ONE_480TH)
    } else {
        let through = (-x).exp();
        SQRT_3 * ((1.0 - through) - 0.5 * x * (1.0 + through)) / (kappa * x)
    }
}

// fn bend_moment: `(√3/2)/h · ∫₀ʰ t(h − t) e^{−κt} dt`, the weight of κ's node difference
// κ₊ − κ₋ in `exact`'s step: within the step the optical depth of a linear κ falls short
// of κ̄t by (κ'/2)·t(h − t), which lets more light through when κ grows along the ray.
fn bend_moment(kappa: f32, h: f32) -> f32 {
    let x = kappa * h;
    if x < THIN_MOMENT {
        HALF_SQRT_3 * h * h * (ONE_6TH - x * (ONE_12TH - x * (ONE_40TH - x * ONE_180TH)))
    } else {
        let through = (-x).exp();
        HALF_SQRT_3 * ((x - 2.0) + (x + 2.0) * through) / (kappa * kappa * x)
    }
}

// fn exact_step: `exact`'s step [a, a + h] (offsets from the span's start): κ and the
// source at its two Gauss–Legendre nodes. The step passes `e^{−κ̄h}` with κ̄ the nodes'
// mean (Gauss–Legendre: the step's optical depth is exact for a cubic κ); its light is
// the source, linear through the nodes (its slope limited so that it stays ≥ 0 over the
// step), integrated exactly against `e^{−κ̄t}`, plus the first-order term of κ's own slope
// within the step ([`bend_moment`], limited to half the step's weight). Its light
// (transmittance 1 at the step's start), its transmittance, whether κ > 0 at a node, and
// its loads.
fn exact_step(
    vol: &DustyVolume,
    field: &DustField,
    stars: &[LitStar],
    m: &DustMarch,
    a: f32,
    h: f32,
) -> (Vec3, f32, bool, u32) {
    let near = dust_sample(vol, field, stars, m, a + (0.5 - GAUSS_HALF_GAP) * h);
    let far = dust_sample(vol, field, stars, m, a + (0.5 + GAUSS_HALF_GAP) * h);
    let kappa = 0.5 * (near.kappa + far.kappa);
    let [weight, through] = uniform_step(kappa, h);
    let mean = 0.5 * (near.source + far.source);
    let limit = mean * TWO_BY_SQRT_3;
    let diff = (far.source - near.source).clamp(-limit, limit);
    let bend =
        ((far.kappa - near.kappa) * bend_moment(kappa, h)).clamp(-0.5 * weight, 0.5 * weight);
    let light = mean * (weight + bend) + diff * slope_moment(kappa, h);
    let dusty = near.kappa > 0.0 || far.kappa > 0.0;
    (light, through, dusty, near.loads + far.loads)
}

// fn march_dusty
/// The dusty march along the ray from box point `origin` along unit `dir`, by the draw's
/// method, step, cap and savings (`u.method`, `u.step`, `u.flags`, as the shader's
/// `METHOD`, `SKIP_EMPTY`, `EARLY_EXIT`); unscaled by intensity. The span `L` inside the
/// box has `n = ⌈L/Δ⌉` steps (at most [`MAX_DUST_SAMPLES`]; a longer span takes longer
/// steps); each step of length h and uniform κ weighs `(1 − e^{−κh})/κ` and passes
/// `e^{−κh}`:
/// - `riemann`: steps of Δ from the span's start, each sampled at its start, the last one
///   weighted as a whole step (the thesis's rule, like the emission's riemann);
/// - `riemann-last`: the same samples, the last step by its true (partial) length;
/// - `midpoint`: n equal steps of `L/n`, each sampled at its middle;
/// - `exact`: the same n steps, each by [`exact_step`]'s two-node rule (no closed form
///   exists with scattering; this is exact for a piecewise-constant κ and a piecewise-linear
///   source).
pub fn march_dusty(
    vol: &DustyVolume,
    field: &DustField,
    stars: &[LitStar],
    origin: Vec3,
    dir: Vec3,
    u: &NebulaUniforms,
) -> DustRay {
    let clear = DustRay {
        radiance: Vec3::ZERO,
        transmittance: 1.0,
        counts: DustCounts::default(),
    };
    let span = intersect_box(origin, dir, field.half_extent());
    if span[1].is_nan() || span[1] <= span[0] {
        return clear;
    }
    let vpu_e = u.voxels_per_unit;
    let dims_e = UVec3::from_array(u.dims).as_vec3();
    let dims_d = UVec3::from_array(field.dims).as_vec3();
    let mut m = DustMarch {
        origin,
        dir,
        s0: span[0],
        g0_e: origin * vpu_e + 0.5 * (dims_e - Vec3::ONE),
        dg_e: dir * vpu_e,
        g0_d: origin * field.voxels_per_unit + 0.5 * (dims_d - Vec3::ONE),
        dg_d: dir * field.voxels_per_unit,
        e: [-BIG, BIG],
        d: [-BIG, BIG],
    };
    let finite = |v: Vec3| v.abs().cmplt(Vec3::splat(BIG)).all();
    if !(finite(m.g0_e) && finite(m.dg_e) && finite(m.g0_d) && finite(m.dg_d)) {
        return clear;
    }
    let span_len = span[1] - span[0];
    // n = ⌈L/Δ⌉, settled by multiplication: the number of k with kΔ < L (a quotient one
    // bit off an integer would add or drop a step; the shader's division may differ from
    // this one in its last bit, its products do not).
    let mut steps = (span_len / u.step)
        .ceil()
        .clamp(1.0, 2.0 * MAX_DUST_SAMPLES as f32);
    if (steps - 1.0) * u.step >= span_len {
        steps -= 1.0;
    }
    if steps * u.step < span_len {
        steps += 1.0;
    }
    let n = steps.clamp(1.0, MAX_DUST_SAMPLES as f32) as u32;
    let ds = span_len / n as f32;
    let riemann = u.method == METHOD_RIEMANN || u.method == METHOD_RIEMANN_LAST;
    let pitch = if riemann { u.step.max(ds) } else { ds };
    let offset = if u.method == METHOD_MIDPOINT {
        0.5
    } else {
        0.0
    };
    let (mut first, mut last) = (0u32, n);
    if u.flags & FLAG_SKIP_EMPTY != 0 {
        let occ = &vol.emission.occupied;
        m.e = intersect_range(
            m.g0_e,
            m.dg_e,
            Vec3::from_array(occ.lo),
            Vec3::from_array(occ.hi),
        );
        let (lo_d, hi_d) = vol.kappa_box;
        m.d = intersect_range(
            m.g0_d,
            m.dg_d,
            Vec3::from_array(lo_d),
            Vec3::from_array(hi_d),
        );
        let e_some = m.e[1] >= m.e[0];
        let d_some = m.d[1] >= m.d[0];
        let pick = |some: bool, a: f32, b: f32| if some { a } else { b };
        let lo = pick(
            e_some,
            pick(d_some, m.e[0].min(m.d[0]), m.e[0]),
            pick(d_some, m.d[0], BIG),
        );
        let hi = pick(
            e_some,
            pick(d_some, m.e[1].max(m.d[1]), m.e[1]),
            pick(d_some, m.d[1], -BIG),
        );
        if hi < lo {
            return clear;
        }
        // Step k's samples lie in [k, k + 1]·pitch; one step of margin each side, counted
        // from the steps' centres (the occupied boxes' faces often fall on step boundaries,
        // where a last-bit difference in the division would move a floor or ceil).
        first = ((((lo - span[0]) / pitch - 0.5).floor() - 1.0).clamp(0.0, n as f32)) as u32;
        last = ((((hi - span[0]) / pitch - 0.5).ceil() + 2.0).clamp(0.0, n as f32)) as u32;
    }
    let early_exit = u.flags & FLAG_EARLY_EXIT != 0;
    let mut ray = clear;
    for k in first..last {
        let a = k as f32 * pitch;
        let (through, dusty, loads) = if u.method == METHOD_EXACT {
            let (light, through, dusty, loads) = exact_step(vol, field, stars, &m, a, pitch);
            ray.radiance += light * ray.transmittance;
            (through, dusty, loads)
        } else {
            let h = if u.method == METHOD_RIEMANN_LAST {
                (a + pitch).min(span_len) - a
            } else {
                pitch
            };
            let x = dust_sample(vol, field, stars, &m, (k as f32 + offset) * pitch);
            let [weight, through] = uniform_step(x.kappa, h);
            ray.radiance += x.source * (ray.transmittance * weight);
            (through, x.kappa > 0.0, x.loads)
        };
        ray.transmittance *= through;
        ray.counts.steps += 1;
        ray.counts.dusty += u32::from(dusty);
        ray.counts.loads += loads;
        let saturated = (ray.radiance * u.intensity).cmpge(Vec3::ONE).all();
        if early_exit && (ray.transmittance < DUST_OPAQUE || saturated) {
            break;
        }
    }
    ray
}

/// The `midpoint` march at `step` with every step taken and no early exit: the radiance
/// reaching `origin` (unscaled by intensity) and the transmittance of the whole span.
pub fn march(
    vol: &DustyVolume,
    field: &DustField,
    stars: &[LitStar],
    origin: Vec3,
    dir: Vec3,
    step: f32,
) -> (Vec3, f32) {
    let mut u: NebulaUniforms = bytemuck::Zeroable::zeroed();
    u.voxels_per_unit = vol.emission.dims.into_iter().max().unwrap_or(1) as f32;
    u.dims = vol.emission.dims;
    u.step = step;
    u.intensity = 1.0;
    u.method = METHOD_MIDPOINT;
    let ray = march_dusty(vol, field, stars, origin, dir, &u);
    (ray.radiance, ray.transmittance)
}

// fn transmittance (dark nebulae)
/// The fraction of light from beyond the box that passes through it along the ray from
/// box point `origin` along unit `dir`, within `[0, max_s]`: `e^{−τ}` with τ by the
/// optical-depth step rule ([`tau_segment`]). A dark nebula multiplies what lies behind it
/// by this.
pub fn transmittance(field: &DustField, origin: Vec3, dir: Vec3, max_s: f32) -> f32 {
    let span = intersect_box(origin, dir, field.half_extent());
    let s1 = span[1].min(max_s);
    if s1.is_nan() || s1 <= span[0] {
        return 1.0;
    }
    let start = origin + dir * span[0];
    (-tau_segment(field, start, dir, s1 - span[0])).exp()
}

/// The intensity-scaled radiance of one pixel (as [`crate::raymarch::cpu::shade_pixel`]
/// computes it for emission), and the transmittance of the nebula along it. A volume
/// without dust, or whose dust is 0 everywhere, is the emission-only raymarcher's pixel,
/// bit for bit, with transmittance 1.
pub fn shade_pixel_dusty(
    view: &NebulaView,
    vol: &DustyVolume,
    stars: &[LitStar],
    pixel: [f32; 2],
) -> (Vec3, f32) {
    let field = match vol.dust {
        Some(f) if vol.dusty => f,
        _ => return (shade_pixel(view, vol.emission, pixel), 1.0),
    };
    let ray = shade_pixel_dusty_counted(view, vol, field, stars, pixel);
    (ray.radiance, ray.transmittance)
}

/// A dusty volume's pixel as the shader's `fs_dusty_stats` records it: the
/// intensity-scaled radiance, the transmittance and what the march did.
pub fn shade_pixel_dusty_counted(
    view: &NebulaView,
    vol: &DustyVolume,
    field: &DustField,
    stars: &[LitStar],
    pixel: [f32; 2],
) -> DustRay {
    let u = &view.uniforms;
    if view.pass == Pass::Front && view.camera_in_raster_box {
        return DustRay {
            radiance: Vec3::ZERO,
            transmittance: 1.0,
            counts: DustCounts::default(),
        };
    }
    let x = (2.0 * pixel[0] / u.viewport_px[0] - 1.0) * u.tan_half_fov * u.aspect;
    let y = (1.0 - 2.0 * pixel[1] / u.viewport_px[1]) * u.tan_half_fov;
    let view_dir = Vec3::new(x, y, -1.0).normalize();
    let dir = Mat4::from_cols_array_2d(&u.box_from_view)
        .mul_vec4(view_dir.extend(0.0))
        .truncate()
        .normalize();
    let mut ray = march_dusty(vol, field, stars, Vec3::from_array(u.camera_box), dir, u);
    ray.radiance *= u.intensity;
    ray
}

/// The power one star's light gives the dust in scattered light, per channel: the sum over
/// voxels of `a·κ·E·e^{−τ}·ΔV` (the march's source integrated over all directions, since
/// the phase function integrates to 1). Energy conservation bounds it by albedo × the
/// power the dust intercepts.
pub fn scattered_power(field: &DustField, star: &LitStar, albedo: f32) -> Vec3 {
    let r_min = 0.5 / field.voxels_per_unit;
    let dv = field.voxels_per_unit.powi(-3);
    let [w, h, _] = field.dims;
    let mut sum = [0.0f64; 3];
    for (k, &kappa) in field.kappa.iter().enumerate() {
        if kappa <= 0.0 {
            continue;
        }
        let i = glam::UVec3::new(k as u32 % w, k as u32 / w % h, k as u32 / (w * h));
        let tau = star.tau.at_box(field.centre_of(i));
        let r2 = (field.centre_of(i) - star.star.pos_box)
            .length_squared()
            .max(r_min * r_min);
        let e =
            (albedo * kappa * dv * (-tau).exp()) as f64 / (4.0 * std::f64::consts::PI * r2 as f64);
        for (c, s) in sum.iter_mut().enumerate() {
            *s += e * star.star.power[c] as f64;
        }
    }
    Vec3::new(sum[0] as f32, sum[1] as f32, sum[2] as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issue_28_a_stars_irradiance_at_ten_parsecs_is_its_magnitude_law() {
        // 10 pc is 4 path-length units here; zero point 2 per magnitude 0.
        let (ten_pc, zero_point) = (4.0f32, 2.0f32);
        for m in [-5.0f32, 0.0, 1.3] {
            let s = Star::from_absolute_magnitude(
                Vec3::ZERO,
                m,
                Vec3::new(1.0, 0.5, 0.2),
                zero_point,
                ten_pc,
            );
            let e = s.power / (4.0 * std::f32::consts::PI * ten_pc * ten_pc);
            let want = zero_point * 10f32.powf(-0.4 * m);
            assert!((e.x / want - 1.0).abs() < 1e-5, "M {m}: {} vs {want}", e.x);
            assert!((e.z / e.x - 0.2).abs() < 1e-6);
        }
        let a = Star::from_absolute_magnitude(Vec3::ZERO, 0.0, Vec3::ONE, 1.0, 1.0);
        let b = Star::from_absolute_magnitude(Vec3::ZERO, 5.0, Vec3::ONE, 1.0, 1.0);
        assert!((a.power.x / b.power.x - 100.0).abs() < 1e-3);
    }
}
