//! Six real dusty nebulae (issue 28) as `.vol` version-2 fields: four reflection nebulae,
//! built around the catalog stars that light them, and two dark clouds. Each is a function
//! from a position in box units (centre 0, the longest half-edge 1, SPEC §2) to an emission
//! (linear RGB, 1.0 = byte 255) and a dust density of unit-free shape; the density is then
//! scaled so that the optical depth along the preset's reference line of sight (parallel
//! to the box's z axis, through [`Shape::reference_xy`]) is the cited one:
//! `κ = τ_ref · density / N` with `N = ∫ density ds` in SPEC §3's path-length unit (the
//! box's longest edge = 1; box units are twice that), averaged over a square beam of
//! [`BEAM`] box units' half-width (5 × 5 rays), as an extinction map's beam averages, so
//! that noise finer than a voxel does not decide it; and `τ = A_V / 1.086`
//! (A_V = 2.5 log10(e) τ). So κ is optical depth per path-length unit, as [`crate::dust`]
//! reads it.
//!
//! **The boxes' frame.** Every box is placed by `catalogs/reflection-and-dark-nebulae.dsc` as the
//! photograph add-ons are (`crate::catalog::addon`): box +z points from the nebula to the
//! Sun, +y to celestial north on the sky, +x to the west (to the right, seen from the Sun
//! with north up); IC 2118's +x instead points along its tail, away from Rigel. The stars'
//! places in the boxes below are the shipped catalog's stars (Hipparcos 2, `stars.dat`;
//! HD 38563 A and B from `stars-nebulae.stc`) carried into each box by that placement; the
//! tests carry them again from the catalogs and check the geometry that matters.
//!
//! Reflection nebulae have no emission of their own (their light is the stars' light,
//! scattered by the renderer); only IC 434 behind the Horsehead glows.
//!
//! **The window.** Whatever a field does near the box's faces, its dust and emission are
//! multiplied by a smooth window ([`window`]), a smoothstep over the outer [`TAPER`] of
//! an ellipsoid inscribed in the box (moved in by noise), that is 1 inside and
//! exactly 0 from the outer shell of voxels' centres outwards (trilinear sampling with clamp-to-edge then reads 0 on and beyond the faces),
//! so no box face can show as a cut through the dust or the glow at any exposure. The
//! window is applied before κ is scaled, so the reference lines keep their cited A_V.
//! Noise is evaluated only where the window is non-zero.

use std::sync::{Mutex, OnceLock};

use glam::Vec3;

use super::Preset;
use super::nebulae::{ball, bump, quantize, rot_z, smoothstep};
use super::noise::Noise;

/// A_V / τ_V: one optical depth is 2.5·log10(e) = 1.0857 magnitudes of extinction.
pub const AV_PER_TAU: f64 = 1.085_736_204_758_129_6;

/// What one preset is: its box and its reference ray's optical depth.
#[derive(Copy, Clone, Debug)]
pub struct Shape {
    /// Half-extents of the box, longest exactly 1.
    pub proportions: [f64; 3],
    /// The reference ray runs along z through `(x, y)` (box units).
    pub reference_xy: [f32; 2],
    /// Extinction in V along the reference ray, magnitudes (the source is at the preset).
    pub reference_av: f64,
}

/// The presets' shapes; `None` for a preset without dust.
pub fn shape(preset: Preset) -> Option<Shape> {
    let s = |proportions, reference_xy, reference_av| {
        Some(Shape {
            proportions,
            reference_xy,
            reference_av,
        })
    };
    match preset {
        // The Pleiades' mean colour excess E(B−V) ≈ 0.04 (Breger 1986, ApJ 309, 311; An,
        // Terndrup & Pinsonneault 2007, ApJ 655, 233) with R_V = 3.1 (Cardelli, Clayton &
        // Mathis 1989, ApJ 345, 245): A_V ≈ 0.12 through the sheet at the box centre.
        Preset::Ngc1435 => s([1.0, 1.0, 0.5], [0.0, 0.0], 0.12),
        // NGC 7023: 13CO and C18O give the cavity walls and the cloud L1174 around HD 200775
        // columns of a few 10²¹ cm⁻² (Fuente et al. 1998, A&A 339, 575); with
        // N_H / E(B−V) = 5.8·10²¹ cm⁻² mag⁻¹ (Bohlin, Savage & Drake 1978, ApJ 224, 132) and
        // R_V = 3.1 that is A_V of a few magnitudes: 5 through the star's line of sight.
        Preset::Ngc7023 => s([1.0, 0.85, 0.85], [0.0, 0.0], 5.0),
        // M 78 sits on the face of L1630 (Orion B), whose near-infrared extinction map shows
        // A_K ≈ 1, A_V ≈ 9, around NGC 2068 (Lombardi, Alves & Lada 2011, A&A 535, A16);
        // 9 through the box centre, behind the stars.
        Preset::M78 => s([1.0, 0.85, 0.85], [0.0, 0.0], 9.0),
        // IC 2118 is optically thin but in its head, where its molecular clumps are (Kun et
        // al. 2001, PASJ 53, 1063): A_V ≈ 1 through the head.
        Preset::Ic2118 => s([1.0, 0.45, 0.45], [IC2118_HEAD_X, 0.0], 1.0),
        // Barnard 68: A_V ≈ 30 through the centre of the Bonnor–Ebert sphere fitted to the
        // extinction of ~3700 background stars (Alves, Lada & Lada 2001, Nature 409, 159).
        Preset::Barnard68 => s([1.0, 1.0, 1.0], [0.0, 0.0], 30.0),
        // The Horsehead's head hides IC 434 completely in V; its dense PDR models reach
        // A_V ≈ 10 inside the head (Habart et al. 2005, A&A 437, 177): 10 through it.
        Preset::Horsehead => s([1.0, 1.0, 0.6], [HORSE_HEAD.x, HORSE_HEAD.y], 10.0),
        _ => None,
    }
}

type Field = fn(Vec3) -> (Vec3, f32);

fn field(preset: Preset) -> Field {
    match preset {
        Preset::Ngc1435 => ngc1435,
        Preset::Ngc7023 => ngc7023,
        Preset::M78 => m78,
        Preset::Ic2118 => ic2118,
        Preset::Barnard68 => barnard68,
        Preset::Horsehead => horsehead,
        other => unreachable!("{other} has no dust"),
    }
}

/// The box's half extents for `dims` in box units, as `fill_row` sees them.
fn extents(dims: [u32; 3]) -> Vec3 {
    let longest = dims.into_iter().max().unwrap_or(1).max(1) as f32;
    Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32) / longest
}

/// The fraction of each half-extent over which [`window`] falls from 1 to 0.
pub const TAPER: f32 = 0.3;
/// How much further in, as a fraction of the half-extents, [`window`]'s taper may start
/// where its noise says so: the window's contours are wavy, not the box's straight edges.
const WOBBLE: f32 = 0.25;
/// The exponent of the superellipse whose level sets are [`window`]'s contours: 2, an
/// ellipsoid inscribed in the box, so that a cloud seen in silhouette (against the
/// Milky Way's glow) never shows the box's outline, only the noisy rim of a rounded cloud.
const ROUNDING: i32 = 2;

/// The box window at `p` (half extents `e`, box units): 1 inside, falling by a smoothstep
/// to exactly 0 at `e − guard` along each axis and beyond, `guard` being the distance from
/// a face to the outer voxels' centres (half a voxel). The distance used is the
/// ellipsoidal norm of `p / (e − guard)`, which is at least the largest axis' share (so
/// 0 wherever any axis reaches the outer voxels), plus a non-negative noise that moves the
/// taper in by up to [`WOBBLE`]: even an exposure that saturates all the windowed glow
/// shows a rounded, irregular edge, never a rectangle.
fn window(p: Vec3, e: Vec3, guard: f32) -> f32 {
    const NOISE: Noise = Noise::new(0x0000_3D0C);
    let outer = (e - Vec3::splat(guard)).max(Vec3::splat(1e-6));
    let u = p.abs() / outer;
    if u.max_element() >= 1.0 {
        return 0.0;
    }
    let r =
        (u.x.powi(ROUNDING) + u.y.powi(ROUNDING) + u.z.powi(ROUNDING)).powf(1.0 / ROUNDING as f32);
    let inner = 1.0 - TAPER - WOBBLE;
    if r <= inner {
        return 1.0;
    }
    let wobble = WOBBLE * (0.5 + 0.5 * NOISE.fbm(p * 3.0, 4)).clamp(0.0, 1.0);
    smoothstep(1.0, 1.0 - TAPER, r + wobble)
}

/// The field at `p` inside a box of half extents `e` whose outer voxel centres lie `guard`
/// inside its faces, windowed (see the module docs).
fn faded(f: Field, p: Vec3, e: Vec3, guard: f32) -> (Vec3, f32) {
    let w = window(p, e, guard);
    if w == 0.0 {
        return (Vec3::ZERO, 0.0);
    }
    let (c, rho) = f(p);
    (c * w, rho.max(0.0) * w)
}

/// Half a voxel in box units for `dims`: the distance from a face to its voxels' centres.
fn guard(dims: [u32; 3]) -> f32 {
    1.0 / dims.into_iter().max().unwrap_or(1).max(1) as f32
}

/// Samples of each reference ray's column integral: enough that the midpoint rule's error
/// is far below the voxel grid's.
const COLUMN_SAMPLES: u32 = 4096;
/// Half-width of the reference beam in box units (rays at −B, −B/2, 0, B/2, B per axis).
pub const BEAM: f32 = 0.06;

/// κ per unit density for `preset` generated at `dims`: τ_ref / ∫ density ds along the
/// reference ray, through the windowed field (its guard is the grid's own). Cached per
/// preset and dims; 0 where the window leaves nothing (a grid of one or two voxels).
fn kappa_scale(preset: Preset, dims: [u32; 3]) -> f32 {
    static SCALES: Mutex<Vec<(Preset, [u32; 3], f32)>> = Mutex::new(Vec::new());
    let cached = |scales: &[(Preset, [u32; 3], f32)]| {
        scales
            .iter()
            .find(|(p, d, _)| *p == preset && *d == dims)
            .map(|(_, _, s)| *s)
    };
    if let Some(s) = cached(&SCALES.lock().unwrap_or_else(|e| e.into_inner())) {
        return s;
    }
    let shape = shape(preset).expect("a dusty preset has a shape");
    let e = extents(dims);
    let g = guard(dims);
    let [x, y] = shape.reference_xy;
    let f = field(preset);
    let dz = 2.0 * e.z as f64 / COLUMN_SAMPLES as f64;
    let ray = |x: f32, y: f32| -> f64 {
        (0..COLUMN_SAMPLES)
            .map(|k| {
                let z = -e.z as f64 + (k as f64 + 0.5) * dz;
                faded(f, Vec3::new(x, y, z as f32), e, g).1 as f64
            })
            .sum::<f64>()
            // Box units are twice SPEC §3's path-length unit.
            * dz
            * 0.5
    };
    let offsets = [-1.0, -0.5, 0.0, 0.5, 1.0].map(|o: f32| o * BEAM);
    let column = offsets
        .iter()
        .flat_map(|&dy| offsets.iter().map(move |&dx| (dx, dy)))
        .map(|(dx, dy)| ray(x + dx, y + dy))
        .sum::<f64>()
        / 25.0;
    let tau = shape.reference_av / AV_PER_TAU;
    let scale = if column > 0.0 {
        (tau / column) as f32
    } else {
        0.0
    };
    let mut scales = SCALES.lock().unwrap_or_else(|e| e.into_inner());
    if cached(&scales).is_none() {
        scales.push((preset, dims, scale));
    }
    scale
}

/// Voxel centre in box units: `(2·idx + 1 − n) / longest`, as in [`super::nebulae`].
fn coord(idx: u32, n: u32, longest: f32) -> f32 {
    (2.0 * idx as f32 + 1.0 - n as f32) / longest
}

/// One x-row `(·, j, k)` of emission bytes.
pub(super) fn fill_row(preset: Preset, dims: [u32; 3], j: u32, k: u32, row: &mut [u8]) {
    let [w, h, d] = dims;
    let longest = w.max(h).max(d) as f32;
    let (e, g) = (extents(dims), guard(dims));
    let f = field(preset);
    let (y, z) = (coord(j, h, longest), coord(k, d, longest));
    for (i, v) in row.chunks_exact_mut(super::BYTES_PER_VOXEL).enumerate() {
        let (c, _) = faded(f, Vec3::new(coord(i as u32, w, longest), y, z), e, g);
        v.copy_from_slice(&[quantize(c.x), quantize(c.y), quantize(c.z)]);
    }
}

/// One x-row `(·, j, k)` of κ (optical depth per path-length unit).
pub(super) fn fill_dust_row(preset: Preset, dims: [u32; 3], j: u32, k: u32, row: &mut [f32]) {
    let [w, h, d] = dims;
    let longest = w.max(h).max(d) as f32;
    let (e, g) = (extents(dims), guard(dims));
    let f = field(preset);
    let scale = kappa_scale(preset, dims);
    let (y, z) = (coord(j, h, longest), coord(k, d, longest));
    for (i, kappa) in row.iter_mut().enumerate() {
        let (_, rho) = faded(f, Vec3::new(coord(i as u32, w, longest), y, z), e, g);
        *kappa = rho * scale;
    }
}

// ---------------------------------------------------------------------------------------
// The nebulae.

/// Merope in the NGC 1435 box (catalog placement: RA 56.55°, Dec +24.13°, 444.2 ly, Radius
/// 5.26 ly), at the cluster's distance as the box centre is (`catalogs/stars-nebulae.stc`).
const MEROPE: Vec3 = Vec3::new(-0.043, -0.268, 0.0);

/// NGC 1435, the Pleiades' dust around Merope: a thin, clumpy sheet of unrelated
/// interstellar dust that the cluster is drifting through, lying in front of the stars as
/// seen from the Sun. Gibson & Nordsieck 2003 (ApJ 589, 362, "The Pleiades Reflection
/// Nebula. II. Simple Model Constraints on Dust Properties and Scattering Geometry") find
/// the nebulosity's brightness and colour need the dust mostly in front of the stars, in
/// layers a fraction of a parsec to about a parsec from them; White & Bally 1993 (ApJ 409,
/// 234) show the gas meeting the cluster from the south-west at ≈ 11 km/s, which combs it
/// into the parallel striations the photographs show. Here: a sheet 0.9 to 2.4 ly in front
/// of the stars (z = 0.18 to 0.46 of the Radius, 5.26 ly), warped and streaked, densest in
/// the Merope nebula south of the star, thinning to the box's edges.
fn ngc1435(p: Vec3) -> (Vec3, f32) {
    const NOISE: Noise = Noise::new(0x0E1E_1435);
    let warp = 0.06 * NOISE.fbm(Vec3::new(p.x, p.y, 0.0) * 1.7, 3);
    let sheet = bump(p.z - 0.32 - warp, 0.14);
    if sheet == 0.0 {
        return (Vec3::ZERO, 0.0);
    }
    // Striations along position angle ≈ 35° (north through east), i.e. stretched along a
    // direction 35° from +y towards −x (east), after White & Bally 1993's photographs.
    let q = rot_z(p, -35f32.to_radians());
    let streaks = NOISE.ridged(Vec3::new(q.x * 9.0, q.y * 1.5, p.z * 3.0), 4);
    let clumps = (0.6 + 0.6 * NOISE.fbm(p * 4.0 + Vec3::splat(3.0), 4)).max(0.0);
    // The Merope nebula proper: the densest dust just south of Merope, in front of it.
    let merope = ball(
        Vec3::new(p.x, p.y, 0.0),
        Vec3::new(MEROPE.x + 0.05, MEROPE.y - 0.25, 0.0),
        0.45,
    );
    let rho = sheet * (0.35 + 0.9 * streaks * clumps + 1.8 * merope * clumps);
    (Vec3::ZERO, rho)
}

/// NGC 7023's cavity apex: the star is not at the apex of the biconical cavity but about
/// 50″ towards its eastern lobe (Fuente et al. 1998), i.e. the apex lies 50″ west of it:
/// 0.42 ly at 1726 ly, 0.093 box units at Radius 4.5 ly.
const IRIS_APEX: Vec3 = Vec3::new(0.093, 0.0, 0.0);

/// NGC 7023, the Iris Nebula: HD 200775 (at the box centre) sits in a biconical cavity
/// that an earlier bipolar outflow excavated in the molecular cloud L1174 (Fuente et al.
/// 1998, A&A 339, 575), the cavity's axis east–west in the sky; the star lights its
/// walls, where the swept-up gas lies in dense filaments (the photodissociation fronts
/// north-west, south and east of the star). The cloud thickens behind the star, which is
/// why the nebula is seen as a reflection nebula in front of a dark cloud. The cavity's
/// half-opening angle (35°) is this model's choice.
///
/// L1174 extends well beyond the 18′ field that Fuente et al. 1998 mapped and this box
/// holds (in photographs the whole field is darkened, patchily, with no outer edge), so
/// the cloud here is no solid body that the window cuts off: its density falls
/// exponentially away from the star (by e every [`IRIS_CLOUD_SCALE`]), that length moved
/// by low-frequency noise so that its outline (τ ≈ 1, seen from any side) is wavy and
/// lobed and lies well inside the box, and it is clumped by the exponential of a noise: a
/// log-normal density, as the column densities of quiescent molecular clouds are
/// distributed (Kainulainen et al. 2009, A&A 508, L35), which leaves thin, patchy
/// extinction beyond the rim. The walls, too, fade out near the star
/// ([`IRIS_WALL_REACH`]) instead of running into the window, whose ellipsoid showed their
/// ends as the straight, sharp sides of a box against the Milky Way's glow (issue 28).
fn ngc7023(p: Vec3) -> (Vec3, f32) {
    const NOISE: Noise = Noise::new(0x0001_7023);
    const LOBES: Noise = Noise::new(0x0002_7023);
    let q = p * Vec3::new(1.0, 1.15, 1.15);
    // The cloud's extent in each direction from the star, moved in and out by a noise on
    // the directions (lobes that keep their shape along a line of sight grazing the
    // cloud's rim) and a little by one of about the box's wavelength.
    let dir = q.normalize_or_zero();
    let lobes = (1.0
        + 1.2 * LOBES.fbm(dir * 1.6 + Vec3::splat(5.0), 2)
        + 0.5 * LOBES.fbm(p * 1.3 - Vec3::splat(7.0), 2))
    .max(0.35);
    let reach = IRIS_CLOUD_SCALE * lobes;
    // An exponential fall: its columns fall by e every `reach` outwards, gradually, from
    // the dense shell round the cavity to thin dust towards the box.
    let falloff = (-q.length() / reach).exp();
    if falloff < 1e-4 {
        return (Vec3::ZERO, 0.0);
    }
    let a = p - IRIS_APEX;
    let along = a.x.abs();
    let across = (a.y * a.y + a.z * a.z).sqrt();
    let half_angle = 35f32.to_radians().tan();
    let warp = 0.05 * NOISE.fbm(p * 3.0, 3);
    // Where a point lies relative to the cone wall: < 1 inside, 1 on the wall.
    let s = (across + warp) / (along * half_angle + 0.03);
    let inside = 1.0 - smoothstep(0.75, 0.95, s);
    let wall = bump(s - 1.0, 0.22);
    let behind = 0.35 + 0.65 * smoothstep(0.5, -0.4, p.z);
    // Log-normal clumps, e^{σ·n} with n an fBm in about [−1, 1]: finer in the core, and
    // coarser and more contrasted in the envelope, whose thin dust shows them as patches.
    let clumps = (2.2 * NOISE.fbm(p * 3.5 + Vec3::splat(11.0), 4)).exp();
    let patches = (3.0 * LOBES.fbm(p * 2.2 + Vec3::splat(1.0), 3)).exp();
    let texture = clumps + (patches - clumps) * smoothstep(0.25, 0.65, q.length());
    let filaments = NOISE.ridged(p * 6.0 + Vec3::splat(2.0), 3);
    let cloud = behind * (1.0 - 0.95 * inside) * falloff * texture;
    // The walls are swept-up gas near the star (Fuente et al. 1998's filaments lie 0.1–0.2
    // pc from it, 0.07–0.15 box units): they thin out within [`IRIS_WALL_REACH`] of the
    // apex (its noise the cloud's), rather than run into the window, whose ellipsoid
    // would show their ends as straight, sharp edges.
    let wall_reach = IRIS_WALL_REACH * lobes;
    let walls = wall
        * (0.8 + 1.6 * filaments)
        * smoothstep(0.0, 0.25, along)
        * (-(a.length_squared() / (wall_reach * wall_reach))).exp();
    // The star's own bubble: HD 200775's wind and radiation have cleared the gas within
    // ≈ 0.1 pc of it (Fuente et al. 1998 find the densest filaments 0.1–0.2 pc from the
    // star); dust right at the star would outshine the walls (its light falls as 1/r²).
    // The cloud's bulk keeps further off (≈ 1.5 ly here), so that the lit cavity walls,
    // not the dust nearest the star, are what the star's light shows.
    let r = p.length();
    let bubble = smoothstep(0.06, 0.22, r);
    let clear = smoothstep(0.12, 0.4, r);
    (Vec3::ZERO, bubble * (clear * cloud + 1.5 * walls))
}

/// The length (box units, along x; 1/1.15 of it along y and z) over which NGC 7023's
/// cloud density falls by e, before its noise: this model's choice, so that the cloud's
/// τ ≈ 1 outline lies well inside the box from every side and its edge is gradual.
const IRIS_CLOUD_SCALE: f32 = 0.11;
/// The radius (box units) over which NGC 7023's cavity walls fade from the apex (a
/// Gaussian), before the cloud's noise: this model's choice, 0.9 ly or 0.28 pc at Radius
/// 4.5 ly, a little beyond the 0.1–0.2 pc of Fuente et al. 1998's filaments, so that the
/// lit walls keep their length but end inside the cloud's opaque core.
const IRIS_WALL_REACH: f32 = 0.2;

/// HD 38563 A and B in the M 78 box (catalog placement: RA 86.69°, Dec +0.05°, 1350 ly,
/// Radius 2.4 ly; the stars at 1350 ly, `stars-nebulae.stc`).
const HD38563_A: Vec3 = Vec3::new(0.027, 0.287, 0.0);
const HD38563_B: Vec3 = Vec3::new(0.047, 0.420, 0.0);

/// M 78 (NGC 2068): the brightest reflection nebula of Orion B, lit by HD 38563 A and B
/// at the north of its fan. The stars lie on the near face of the molecular cloud L1630;
/// the nebula is their light off a bowl-shaped hollow of the cloud's face that opens
/// towards the Sun and fans out south and east of them, with a thin veil in front (the
/// stars are reddened) and a dark lane across its north-west (ESO's and Spitzer's images).
fn m78(p: Vec3) -> (Vec3, f32) {
    const NOISE: Noise = Noise::new(0x0000_0078);
    let stars = 0.5 * (HD38563_A + HD38563_B);
    // The cloud's face: a bowl whose rim curls towards the Sun, deepest just south-east of
    // the stars (−y is south, −x east), so the lit hollow fans out that way.
    let d = Vec3::new(p.x - stars.x + 0.15, (p.y - stars.y) * 0.8 + 0.25, 0.0);
    let face_z = -0.25 + 0.45 * d.length_squared() + 0.05 * NOISE.fbm(p * 3.0, 3);
    let depth = face_z - p.z;
    // L1630 goes on beyond the box; here it fades out sideways, so that it ends as a soft
    // dark patch rather than the box's square silhouette.
    let lateral = ball(Vec3::new(p.x, p.y, 0.0), Vec3::new(-0.05, -0.1, 0.0), 0.95);
    let cloud = smoothstep(-0.05, 0.25, depth) * smoothstep(0.85, 0.45, -p.z) * lateral;
    let veil = 0.12 * bump(p.z - (face_z + 0.2), 0.12);
    // The dark lane: a ridge of dust in front, crossing the north-west.
    let lane_axis = rot_z(p - Vec3::new(0.35, 0.55, 0.3), 20f32.to_radians());
    let lane =
        bump(lane_axis.y, 0.12) * bump(lane_axis.z, 0.2) * smoothstep(1.0, 0.4, lane_axis.x.abs());
    let rho = cloud + veil + 1.2 * lane;
    if rho == 0.0 {
        return (Vec3::ZERO, 0.0);
    }
    let clumps = (0.6 + 0.7 * NOISE.fbm(p * 6.0 + Vec3::splat(7.0), 4)).max(0.0);
    // The stars sit in small cleared hollows of the veil: dust at a star would outshine
    // the fan (its light falls as 1/r²) and draw the stars as blobs.
    let cleared = smoothstep(0.03, 0.12, (p - HD38563_A).length())
        * smoothstep(0.03, 0.12, (p - HD38563_B).length());
    (Vec3::ZERO, rho * clumps * cleared)
}

/// IC 2118's head along the box's x axis (the axis points from Rigel along the tail).
const IC2118_HEAD_X: f32 = -0.62;

/// IC 2118, the Witch Head Nebula: a cometary cloud 160′ × 60′ on the sky, 2.6° west of
/// Rigel, which lights it from about 40 ly (placed at Rigel's Hipparcos 2 distance, 863 ly;
/// Kun et al. 2001 find 210 pc for its molecular clouds, a little in front). Its dense
/// head faces Rigel and its tail streams away from it, shaped by the star and the
/// Orion–Eridanus superbubble (Kun et al. 2001, PASJ 53, 1063). Rigel lies at x = −1.85
/// box units (Radius 22 ly): the head at −x, the tail to +x, filaments along the flow.
fn ic2118(p: Vec3) -> (Vec3, f32) {
    const NOISE: Noise = Noise::new(0x0002_2118);
    let t = (p.x - IC2118_HEAD_X) / (0.9 - IC2118_HEAD_X);
    let rho_axis = (p.y * p.y + p.z * p.z).sqrt();
    let width = 0.2 + 0.22 * t.clamp(0.0, 1.0).powf(0.7);
    let warp = 0.05 * NOISE.fbm(p * 3.0, 3);
    // The tail starts inside the head, smoothly (over t from −0.15 to 0.1, this model's
    // choice): begun at full density on the head's centre plane (t = 0) it drew that plane
    // as a bright straight edge across the head.
    let tail = if (-0.15..1.0).contains(&t) {
        let tc = t.max(0.0);
        bump(rho_axis + warp, width)
            * smoothstep(-0.15, 0.1, t)
            * (1.0 - tc).powf(0.8)
            * (0.4 + 0.6 * (-2.0 * tc).exp())
    } else {
        0.0
    };
    // The head: a clump elongated along the flow, little denser than the tail's start, so
    // the nebula reads as the long cometary cloud of the photographs rather than a ball.
    let head = 0.8
        * ball(
            (p - Vec3::new(IC2118_HEAD_X, 0.0, 0.0)) * Vec3::new(0.6, 1.0, 1.0),
            Vec3::ZERO,
            0.26 + warp,
        );
    if tail == 0.0 && head == 0.0 {
        return (Vec3::ZERO, 0.0);
    }
    let filaments = NOISE.ridged(Vec3::new(p.x * 1.5, p.y * 4.0, p.z * 4.0), 3);
    let clumps = (0.6 + 0.6 * NOISE.fbm(p * 4.0 + Vec3::splat(9.0), 3)).max(0.0);
    (Vec3::ZERO, (2.0 * head + tail * (0.4 + filaments)) * clumps)
}

/// Barnard 68's radius in box units: its outer edge a little inside the box.
const B68_RADIUS: f32 = 0.9;
/// The dimensionless radius of the Bonnor–Ebert sphere that fits Barnard 68's extinction
/// profile, ξ_max = 6.9 ± 0.2 (Alves, Lada & Lada 2001, Nature 409, 159), just past the
/// critical 6.45: the globule is marginally unstable.
pub const B68_XI_MAX: f64 = 6.9;

/// Step of the tabulated isothermal sphere in ξ.
const LANE_EMDEN_STEP: f64 = 1.0e-3;

/// The isothermal Lane–Emden solution (Chandrasekhar 1939; Bonnor 1956, Ebert 1955):
/// `ψ'' + 2ψ'/ξ = e^{−ψ}`, `ψ(0) = ψ'(0) = 0`, density `ρ/ρ_c = e^{−ψ}`, tabulated every
/// [`LANE_EMDEN_STEP`] from 0 to ξ_max + 0.1 by RK4 from the series `ψ ≈ ξ²/6` near 0.
pub fn isothermal_density(xi: f64) -> f64 {
    static TABLE: OnceLock<Vec<f64>> = OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let n = ((B68_XI_MAX + 0.1) / LANE_EMDEN_STEP).ceil() as usize + 1;
        let deriv = |x: f64, psi: f64, dpsi: f64| (dpsi, (-psi).exp() - 2.0 * dpsi / x);
        let mut out = Vec::with_capacity(n);
        out.push(1.0);
        let h = LANE_EMDEN_STEP;
        let mut x = h;
        let (mut psi, mut dpsi) = (h * h / 6.0, h / 3.0);
        out.push((-psi).exp());
        while out.len() < n {
            let (k1a, k1b) = deriv(x, psi, dpsi);
            let (k2a, k2b) = deriv(x + 0.5 * h, psi + 0.5 * h * k1a, dpsi + 0.5 * h * k1b);
            let (k3a, k3b) = deriv(x + 0.5 * h, psi + 0.5 * h * k2a, dpsi + 0.5 * h * k2b);
            let (k4a, k4b) = deriv(x + h, psi + h * k3a, dpsi + h * k3b);
            psi += h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a);
            dpsi += h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b);
            x += h;
            out.push((-psi).exp());
        }
        out
    });
    let at = (xi.max(0.0) / LANE_EMDEN_STEP).min((table.len() - 2) as f64);
    let i = at.floor() as usize;
    let w = at - i as f64;
    table[i] * (1.0 - w) + table[i + 1] * w
}

/// Barnard 68: a Bok globule that is a pressure-confined Bonnor–Ebert sphere (Alves, Lada
/// & Lada 2001, Nature 409, 159), radius 12,500 AU at 125 pc: dust only.
fn barnard68(p: Vec3) -> (Vec3, f32) {
    let r = p.length() / B68_RADIUS;
    if r >= 1.0 {
        return (Vec3::ZERO, 0.0);
    }
    (Vec3::ZERO, isothermal_density(r as f64 * B68_XI_MAX) as f32)
}

/// The Horsehead's head in its box (Radius 3 ly at 1305 ly: 16′ across the box).
const HORSE_HEAD: Vec3 = Vec3::new(0.22, 0.16, 0.1);
/// The length (box units) over which L1630's density falls by e towards the Horsehead
/// box's faces: this model's choice (the cloud goes on beyond the box).
const L1630_FADE: f32 = 0.1;
/// The ionisation front at the edge of L1630, running north–south (x in box units).
const FRONT_X: f32 = -0.3;

/// The Horsehead (Barnard 33) in front of IC 434: IC 434 is the glowing, ionised face of
/// the molecular cloud L1630, lit by σ Orionis to the west; its emission ends at the
/// ionisation front, east of which the cloud itself is dark. The Horsehead is a pillar of
/// that cloud sticking out westwards into the glow, in front of it, its neck at the front
/// and its head about 8′ × 6′ (Abergel et al. 2003, A&A 410, 577; Pety et al. 2005, A&A
/// 435, 885). IC 434's Hα (red) glows in a layer behind the head, streaked north–south.
fn horsehead(p: Vec3) -> (Vec3, f32) {
    const NOISE: Noise = Noise::new(0x0000_B033);
    let front = FRONT_X + 0.04 * NOISE.fbm(Vec3::new(0.0, p.y * 3.0, p.z * 2.0), 3);
    // L1630: dark, east of the front, a thick slab through the box's middle. It goes on
    // beyond the box, eastwards and north and south; here, so that no view shows its end
    // as the window's ellipse or its faces as straight edges against the Milky Way's glow,
    // it thins out inside the box exponentially (by e every [`L1630_FADE`]: its optical
    // depth, tens through the slab, falls gradually to the window), beyond a wavy line that
    // a low-frequency noise moves by up to ±0.6, and its faces are warped. It fills the
    // east of the front up to |y| 0.7 and x −0.8 before it thins (this model's choice: a
    // narrower strip read as a hammer's head with the neck for its handle).
    let thin = 0.6 * NOISE.fbm(p * 1.4 + Vec3::splat(8.0), 2);
    let fade = |beyond: f32| (-beyond.max(0.0) / L1630_FADE).exp();
    let lateral = fade(p.y.abs() + thin - 0.7);
    let eastward = fade(-0.8 - (p.x - thin));
    let slab = fade((p.z + 0.12 * NOISE.fbm(p * 1.8 - Vec3::splat(3.0), 2)).abs() - 0.15);
    let cloud = smoothstep(front + 0.03, front - 0.08, p.x) * slab * lateral * eastward;
    // The neck, rising north-westwards from the front to the head, and the head (the
    // neck's base and the ears' place are this model's choice, for the silhouette).
    let neck_t = ((p.x - front) / (HORSE_HEAD.x - front)).clamp(0.0, 1.0);
    let neck_c = Vec3::new(
        front + neck_t * (HORSE_HEAD.x - front),
        -0.3 + neck_t * (HORSE_HEAD.y + 0.3) - 0.08 * neck_t * (1.0 - neck_t),
        HORSE_HEAD.z,
    );
    let neck = bump((p - neck_c).length(), 0.15 + 0.06 * (1.0 - neck_t));
    let head_q =
        rot_z(p - HORSE_HEAD, -30f32.to_radians()) * Vec3::new(1.0 / 0.17, 1.0 / 0.26, 1.0 / 0.17);
    let head = ball(head_q, Vec3::ZERO, 1.0);
    // The snout, pointing south-west, and the ears, up.
    let snout = ball(p, HORSE_HEAD + Vec3::new(0.15, -0.17, 0.0), 0.1);
    let ears = ball(p, HORSE_HEAD + Vec3::new(-0.05, 0.21, 0.0), 0.08);
    let horse = neck.max(head).max(snout).max(ears);
    // IC 434 behind, west of the front, brightest at the front and fading westwards.
    // IC 434 goes on beyond the box: it fades out north, south and west inside it, so that
    // the box's edges never show as a cut through the glow.
    // Its fade is wavy (a low-frequency noise moves it in by up to 0.4), so that even a
    // long exposure shows a ragged end of the glow, not the box's straight edges.
    let ragged = 0.4 * (0.5 + 0.5 * NOISE.fbm(Vec3::new(p.x, p.y, 0.0) * 1.3 + 4.0, 3));
    let glow_band = bump(p.z + 0.35, 0.22)
        * smoothstep(front - 0.02, front + 0.08, p.x)
        * smoothstep(0.9, 0.35, p.y.abs() + ragged)
        * smoothstep(1.0, 0.4, p.x + 0.4 * ragged);
    if cloud == 0.0 && horse == 0.0 && glow_band == 0.0 {
        return (Vec3::ZERO, 0.0);
    }
    let warp = 0.03 * NOISE.fbm(p * 6.0, 3);
    let horse = horse * smoothstep(-0.1, 0.2, horse - warp);
    let clumps = (0.7 + 0.5 * NOISE.fbm(p * 7.0 + Vec3::splat(5.0), 3)).max(0.0);
    let streaks = NOISE.ridged(Vec3::new(p.x * 10.0, p.y * 1.2, p.z * 4.0), 3);
    let glow =
        glow_band * (0.45 + 0.55 * (-(p.x - front).max(0.0) * 1.3).exp()) * (0.55 + 0.7 * streaks);
    let emission = Vec3::new(1.0, 0.22, 0.28) * (0.8 * glow);
    (emission, (1.6 * horse + 0.8 * cloud) * clumps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isothermal_sphere_has_the_critical_contrast_of_bonnor_and_ebert() {
        // Bonnor 1956 / Ebert 1955: at the critical ξ = 6.451 the centre-to-edge density
        // contrast is 14.04 (a textbook value, independent of this integration).
        let contrast = 1.0 / isothermal_density(6.451);
        assert!((contrast - 14.04).abs() < 0.05, "contrast {contrast}");
        assert_eq!(isothermal_density(0.0), 1.0);
        // Far out the singular isothermal sphere's 2/ξ² is approached.
        let far = isothermal_density(6.9) * 6.9 * 6.9 / 2.0;
        assert!((0.8..1.6).contains(&far), "{far}");
    }

    #[test]
    fn fields_are_finite_non_negative_and_end_inside_their_box() {
        for preset in Preset::DUSTY {
            let shape = shape(preset).expect("dusty");
            let e = Vec3::from_array(shape.proportions.map(|x| x as f32));
            let f = field(preset);
            for k in 0..21 {
                for j in 0..21 {
                    for i in 0..21 {
                        let t = Vec3::new(i as f32, j as f32, k as f32) / 10.0 - 1.0;
                        let (c, rho) = faded(f, t * e, e, 0.0);
                        assert!(c.is_finite() && c.min_element() >= 0.0, "{preset} {c}");
                        assert!(rho.is_finite() && rho >= 0.0, "{preset} {rho}");
                    }
                }
            }
            let scale = kappa_scale(preset, preset.dims(64));
            assert!(scale.is_finite() && scale > 0.0, "{preset} {scale}");
        }
    }
}
