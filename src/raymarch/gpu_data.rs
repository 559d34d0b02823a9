//! The data the raymarch shader reads, built on the CPU with no device: the uniform block
//! of `shaders/raymarch.wgsl` as named fields, the constants the shader shares with Rust,
//! and [`NebulaView`], the per-nebula view setup in `f64` (floating origin) that fills it.
//! The GPU renderer uploads these bytes; the CPU reference ([`super::cpu`]) reads the same
//! struct, so the two compare like with like. `tests/shader_reflection.rs` reads the WGSL
//! with naga and checks every member offset and constant against this file.

use glam::{DMat4, DVec3, Mat4, Vec4};

use crate::view::budget::{Footprint, RAY_BASE_SAMPLES};
use crate::view::{Camera, NebulaPlacement, Pass, PassMode, RenderSettings};
use crate::volume::mip::level_dims;
use crate::volume::occupancy::{BRICK, Occupancy};

/// The uniform block of `shaders/raymarch.wgsl`. Keep in sync with `struct Nebula` there.
/// Scalars align to 4 bytes, so each `vec3` is followed by the scalar that fills its slot
/// and no member needs padding.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct NebulaUniforms {
    pub clip_from_box: [[f32; 4]; 4],
    /// Rotation only: view-space directions to box-space directions.
    pub box_from_view: [[f32; 4]; 4],
    /// The camera in box space.
    pub camera_box: [f32; 3],
    /// Voxels per path unit (= the largest dimension).
    pub voxels_per_unit: f32,
    /// Half extent of the box (path units).
    pub half_extent: [f32; 3],
    /// Step Δ (path units).
    pub step: f32,
    pub viewport_px: [f32; 2],
    pub tan_half_fov: f32,
    /// Width / height.
    pub aspect: f32,
    pub dims: [u32; 3],
    /// Per-ray cap on loop iterations (steps or cells).
    pub max_samples: u32,
    pub intensity: f32,
    /// One of the `METHOD_*` constants.
    pub method: u32,
    /// `FLAG_*` bits.
    pub flags: u32,
    /// Edge of an occupancy brick, in voxels.
    pub brick: u32,
}

const _: () = assert!(std::mem::size_of::<NebulaUniforms>() == 208);

// Constants shared with the shader (same names there).
pub const METHOD_RIEMANN: u32 = 0;
pub const METHOD_RIEMANN_LAST: u32 = 1;
pub const METHOD_MIDPOINT: u32 = 2;
pub const METHOD_EXACT: u32 = 3;
pub const FLAG_SKIP_EMPTY: u32 = 1;
pub const FLAG_EARLY_EXIT: u32 = 2;
/// The most stars the dusty march's uniform block holds (`struct Dust` in the shader).
pub const MAX_DUST_STARS: usize = 16;
/// "Infinity" for slab tests and exits.
pub const BIG: f32 = 3.0e38;
/// A direction component below this is parallel to the slab.
pub const PARALLEL_EPS: f32 = 1.0e-12;
/// The rasterized box is this much larger than the volume's box: every pixel whose centre
/// ray touches the closed box is covered, whatever the rasterizer's tie-breaking, and the
/// fragment's own intersection decides the integral.
pub const RASTER_INFLATE: f32 = 1.01;
/// Vertices of the rasterized box: 12 triangles.
pub const BOX_VERTICES: u32 = 36;

/// The second uniform block of `shaders/raymarch.wgsl` (`struct Occupied`), one per
/// volume and written once at upload: the lattice-space box that holds every occupied
/// brick. Outside it the trilinear field is zero (every brick there is empty), so a ray
/// with skipping on marches only the part of its span inside this box. A side whose
/// bricks reach the volume's edge is open (±[`BIG`]): the clamped field goes on beyond the
/// outer voxel centres. A volume without emission has `lo > hi`, and no ray marches at all.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OccupiedUniforms {
    pub lo: [f32; 3],
    pub _pad0: f32,
    pub hi: [f32; 3],
    pub _pad1: f32,
}

const _: () = assert!(std::mem::size_of::<OccupiedUniforms>() == 32);

impl OccupiedUniforms {
    /// The box around the occupied bricks of `occupancy`, in lattice coordinates (voxel
    /// centres at integers; brick b spans `[BRICK·b, BRICK·(b + 1)]` on each axis).
    pub fn new(occupancy: &Occupancy) -> Self {
        match occupancy.occupied_range() {
            None => Self {
                lo: [BIG; 3],
                _pad0: 0.0,
                hi: [-BIG; 3],
                _pad1: 0.0,
            },
            Some((first, last)) => {
                let brick = BRICK as f32;
                let lo = std::array::from_fn(|a| {
                    if first[a] == 0 {
                        -BIG
                    } else {
                        first[a] as f32 * brick
                    }
                });
                let hi = std::array::from_fn(|a| {
                    if last[a] + 1 >= occupancy.bricks[a] {
                        BIG
                    } else {
                        (last[a] + 1) as f32 * brick
                    }
                });
                Self {
                    lo,
                    _pad0: 0.0,
                    hi,
                    _pad1: 0.0,
                }
            }
        }
    }
}

/// The shader's id of a method.
pub fn method_id(method: crate::view::Method) -> u32 {
    use crate::view::Method;
    match method {
        Method::Riemann => METHOD_RIEMANN,
        Method::RiemannLast => METHOD_RIEMANN_LAST,
        Method::Midpoint => METHOD_MIDPOINT,
        Method::Exact => METHOD_EXACT,
    }
}

/// One nebula as seen from one camera: its uniforms and the pass to draw it with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NebulaView {
    pub uniforms: NebulaUniforms,
    pub pass: Pass,
    /// The camera is inside the rasterized (slightly inflated) box.
    pub camera_in_raster_box: bool,
    /// The mip level the uniforms describe (0: full resolution).
    pub level: u32,
}

/// What one sample of the dusty march (`march_dusty` in shaders/raymarch.wgsl) lit by
/// `stars` stars costs, in samples of the emission march (`take_points`: the eight texel
/// loads of one trilinear emission lookup, the march's cost being its loads): a dusty
/// sample in the dust loads the emission's 8 corners, κ's 8 and, per star, 8 of its τ
/// atlas (with an `exp` and a Henyey–Greenstein phase), so (16 + 8 · stars) / 8 =
/// 2 + stars. The count is clamped at [`MAX_DUST_STARS`]. The frame
/// budget's model measures its own cost per weighted sample; this only makes a dusty and an
/// emission draw commensurable.
pub fn dusty_sample_cost(stars: u32) -> f64 {
    2.0 + f64::from(stars.min(MAX_DUST_STARS as u32))
}

/// Below this distance to the box (path units) the camera counts as touching it, and the
/// back pass is used: the front faces would be cut by any usable near plane.
const TOUCH_EPS: f64 = 1e-5;
/// The smallest near plane, in path units. A ray that leaves the box closer than this to
/// the camera loses at most this much path (< 1e-6 of a full crossing).
const NEAR_MIN: f64 = 1e-6;

impl NebulaView {
    /// Where this nebula's rasterized box falls on its viewport and about how many
    /// samples a ray through it takes: the cost estimate of the frame budget
    /// ([`crate::view::budget`]). The rectangle bounds the projected corners, the work
    /// peaking in its middle (the whole viewport, uniformly, when the camera is inside the
    /// box or a corner is behind it); a ray's
    /// samples are the box's mean chord (4·volume / surface) in steps, or in cells crossed
    /// for `exact`, capped at `max_samples`.
    pub fn footprint(&self) -> Footprint {
        let u = &self.uniforms;
        let [w, h] = u.viewport_px.map(f64::from);
        let clip_from_box = Mat4::from_cols_array_2d(&u.clip_from_box);
        let [hx, hy, hz] = u.half_extent.map(|e| e * RASTER_INFLATE);
        let mut rect = [w, h, 0.0, 0.0];
        let mut whole = self.camera_in_raster_box;
        for i in 0..8 {
            let sign = |bit: u32| if i & bit == 0 { -1.0 } else { 1.0 };
            let c = clip_from_box * Vec4::new(sign(1) * hx, sign(2) * hy, sign(4) * hz, 1.0);
            if c.w <= 1e-6 {
                whole = true;
                break;
            }
            let x = (f64::from(c.x / c.w) * 0.5 + 0.5) * w;
            let y = (0.5 - f64::from(c.y / c.w) * 0.5) * h;
            rect = [
                rect[0].min(x),
                rect[1].min(y),
                rect[2].max(x),
                rect[3].max(y),
            ];
        }
        let rect_px = if whole { [0.0, 0.0, w, h] } else { rect };
        let [ex, ey, ez] = u.half_extent.map(f64::from);
        let chord = 4.0 * ex * ey * ez / (ex * ey + ey * ez + ez * ex).max(1e-12);
        let per_unit = if u.method == METHOD_EXACT {
            // A ray crosses about |dx| + |dy| + |dz| ≈ 1.5 cells per voxel of length.
            1.5 * f64::from(u.voxels_per_unit)
        } else {
            1.0 / f64::from(u.step).max(1e-9)
        };
        Footprint {
            rect_px,
            samples_per_px: (chord * per_unit).min(f64::from(u.max_samples)) + RAY_BASE_SAMPLES,
            centred: !whole,
            fixed_step: u.method != METHOD_EXACT,
            cost_per_sample: 1.0,
        }
    }

    /// [`Self::footprint`] of the same view drawn by the dusty march (`fs_dusty`) lit by
    /// `stars` stars: its samples cost [`dusty_sample_cost`] each.
    pub fn dusty_footprint(&self, stars: u32) -> Footprint {
        Footprint {
            cost_per_sample: dusty_sample_cost(stars),
            ..self.footprint()
        }
    }

    /// The same view marched with the step times `factor` (the frame budget's second knob,
    /// [`crate::view::budget::MAX_STEP_FACTOR`]): the per-ray cap divides by it too
    /// (rounded up), so a capped ray still stops after the same path length. `exact` walks
    /// the cells whatever the step, and is left as it is.
    pub fn with_step_factor(mut self, factor: u32) -> Self {
        let u = &mut self.uniforms;
        if factor > 1 && u.method != METHOD_EXACT {
            u.step *= factor as f32;
            u.max_samples = u.max_samples.div_ceil(factor).max(1);
        }
        self
    }

    /// Everything the GPU needs for `placement` seen by `camera` on a `size` viewport,
    /// sampling the full-resolution volume of `dims`. All universe-frame arithmetic is
    /// `f64`; only camera-relative values become `f32`.
    pub fn new(
        camera: &Camera,
        size: [u32; 2],
        placement: &NebulaPlacement,
        dims: [u32; 3],
        settings: &RenderSettings,
    ) -> Self {
        Self::at_level(camera, size, placement, dims, 0, settings)
    }

    /// The same, sampling mip level `level` of a volume whose level 0 has `dims`.
    ///
    /// Every level spans exactly level 0's box (`half_extent` follows `dims`); a level-k
    /// voxel is 2^k level-0 voxels wide (`voxels_per_unit` = longest axis / 2^k) and the
    /// uniforms' `dims` are the level's ([`level_dims`], rounded up), so the shader needs
    /// no change. Where an axis of level 0 is not a multiple of 2^k the level's voxels
    /// overhang the box by less than one level voxel in all, split evenly on both sides (the
    /// shader centres the lattice in the box): features sit up to half a level voxel from
    /// where level 0 has them, which at the level a draw picks is about half a pixel. The
    /// step is level 0's times 2^k, the same number of samples per voxel; it may exceed
    /// [`crate::view::Step`]'s range, which bounds what a user asks for at full resolution.
    pub fn at_level(
        camera: &Camera,
        size: [u32; 2],
        placement: &NebulaPlacement,
        dims: [u32; 3],
        level: u32,
        settings: &RenderSettings,
    ) -> Self {
        let max_dim = dims.into_iter().max().unwrap_or(1).max(1) as f64;
        let half_extent =
            DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64) / max_dim * 0.5;
        let scale = (1u64 << level.min(31)) as f32;
        let box_scale = 2.0 * placement.radius_ly;
        let rel_ly = placement.center_ly - camera.position_ly;
        let box_from_world_rot = placement.orientation.inverse();
        let camera_box = box_from_world_rot * (-rel_ly) / box_scale;

        // Passes and near planes follow the rasterized box.
        let raster_extent = half_extent * f64::from(RASTER_INFLATE);
        let raster_outside = (camera_box.abs() - raster_extent).max(DVec3::ZERO);
        let raster_distance = raster_outside.length();
        let camera_in_raster_box = raster_outside == DVec3::ZERO;
        let pass = match settings.pass {
            PassMode::Front => Pass::Front,
            PassMode::Back => Pass::Back,
            PassMode::Auto if raster_distance < TOUCH_EPS => Pass::Back,
            PassMode::Auto => Pass::Front,
        };

        // A near plane that never cuts the faces the pass draws: every box point in view is
        // at least `dist·cos(θ)` deep, θ the half-diagonal angle of the frustum.
        let projection = camera.projection(size);
        let clearance = if camera_in_raster_box {
            (raster_extent - camera_box.abs()).min_element()
        } else {
            raster_distance
        };
        let near_box = (0.5 * clearance * projection.cos_corner()).max(NEAR_MIN);
        let clip_from_view = projection.clip_from_view(near_box * box_scale);
        let view_from_box = DMat4::from_quat(camera.orientation.inverse())
            * DMat4::from_translation(rel_ly)
            * DMat4::from_quat(placement.orientation)
            * DMat4::from_scale(DVec3::splat(box_scale));
        let box_from_view = DMat4::from_quat(box_from_world_rot * camera.orientation);

        let flags = u32::from(settings.skip_empty) * FLAG_SKIP_EMPTY
            + u32::from(settings.early_exit) * FLAG_EARLY_EXIT;
        let uniforms = NebulaUniforms {
            clip_from_box: (clip_from_view * view_from_box)
                .as_mat4()
                .to_cols_array_2d(),
            box_from_view: box_from_view.as_mat4().to_cols_array_2d(),
            camera_box: camera_box.as_vec3().to_array(),
            voxels_per_unit: max_dim as f32 / scale,
            half_extent: half_extent.as_vec3().to_array(),
            step: settings.step_for(dims).get() * scale,
            viewport_px: [size[0] as f32, size[1] as f32],
            tan_half_fov: projection.tan_half_fov as f32,
            aspect: projection.aspect as f32,
            dims: level_dims(dims, level),
            max_samples: settings.max_samples.max(1),
            intensity: settings.intensity().get(),
            method: method_id(settings.method),
            flags,
            brick: BRICK,
        };
        Self {
            uniforms,
            pass,
            camera_in_raster_box,
            level,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::DEFAULT_MAX_SAMPLES;
    use glam::DQuat;

    fn view_from(position: DVec3) -> NebulaView {
        let camera = Camera::look_at(position, DVec3::ZERO, DVec3::Y, 1.0);
        let placement = NebulaPlacement {
            center_ly: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
            radius_ly: 1.0,
        };
        NebulaView::new(
            &camera,
            [400, 200],
            &placement,
            [64, 64, 64],
            &RenderSettings::default(),
        )
    }

    #[test]
    fn issue_14_footprints_follow_the_projected_box() {
        // From 20 radii the 2-ly box spans about 2 / 20 of a 1-rad field: ~20 px.
        let far_view = view_from(DVec3::new(0.0, 0.0, 20.0));
        let far = far_view.footprint();
        let [x0, y0, x1, y1] = far.rect_px;
        assert!(far.centred);
        assert!(
            (x0 + x1 - 400.0).abs() < 1.0 && (y0 + y1 - 200.0).abs() < 1.0,
            "{far:?}"
        );
        assert!(x1 - x0 > 15.0 && x1 - x0 < 30.0, "{far:?}");
        // The steps through a cube's mean chord (2/3 of its side), plus one.
        let steps = 2.0 / 3.0 / f64::from(far_view.uniforms.step) + 1.0;
        assert!((far.samples_per_px - steps).abs() < 0.01, "{far:?}");
        let near = view_from(DVec3::new(0.0, 0.0, 2.0)).footprint();
        assert!(near.rect_px[2] - near.rect_px[0] > 4.0 * (x1 - x0));
        let inside = view_from(DVec3::new(0.0, 0.0, 0.2)).footprint();
        assert_eq!(inside.rect_px, [0.0, 0.0, 400.0, 200.0]);
        assert!(!inside.centred);
    }

    #[test]
    fn issue_28_a_coarser_step_divides_the_samples_and_the_cap() {
        let view = view_from(DVec3::new(0.0, 0.0, 20.0));
        let coarse = view.with_step_factor(4);
        assert_eq!(coarse.uniforms.step, 4.0 * view.uniforms.step);
        assert_eq!(coarse.uniforms.max_samples, DEFAULT_MAX_SAMPLES / 4);
        // A cube's mean chord (2/3) at 4 × its default step (SPEC §3: 1/64 clamped to
        // 1e-2), plus one.
        let steps = 2.0 / 3.0 / (4.0 * 1e-2) + 1.0;
        let fp = coarse.footprint();
        assert!((fp.samples_per_px - steps).abs() < 0.01, "{fp:?}");
        // The budget's estimate of the coarser march agrees with the coarser view's own.
        let estimate = view.footprint().coarsened(4).samples_per_px;
        assert!((estimate - steps).abs() < 0.01, "{estimate}");
        // A cap of 5 samples becomes 2 (a ray's path under the cap stays about the same).
        let mut capped = view;
        capped.uniforms.max_samples = 5;
        assert_eq!(capped.with_step_factor(4).uniforms.max_samples, 2);
        assert_eq!(view.with_step_factor(1), view);
        // `exact` walks cells whatever the step: nothing to coarsen.
        let mut exact = view;
        exact.uniforms.method = METHOD_EXACT;
        assert_eq!(exact.with_step_factor(8), exact);
        assert!(!exact.footprint().fixed_step);
        assert_eq!(exact.footprint().coarsened(8), exact.footprint());
    }

    #[test]
    fn issue_28_a_dusty_sample_weighs_its_loads() {
        // Per sample: the emission's 8 corners, κ's 8, 8 of each star's τ; over the
        // emission march's 8. The Merope Nebula's 9 stars: 88 / 8.
        assert_eq!(dusty_sample_cost(0), 2.0);
        assert_eq!(dusty_sample_cost(9), 11.0);
        assert_eq!(dusty_sample_cost(40), 18.0, "at most MAX_DUST_STARS, 16");
        let view = view_from(DVec3::new(0.0, 0.0, 20.0));
        let (plain, dusty) = (view.footprint(), view.dusty_footprint(9));
        assert_eq!(plain.cost_per_sample, 1.0);
        assert_eq!(
            Footprint {
                cost_per_sample: 1.0,
                ..dusty
            },
            plain
        );
        let all = [-1e9, -1e9, 1e9, 1e9];
        assert!(
            (dusty.samples_in(all) - 11.0 * plain.samples_in(all)).abs()
                < 1e-6 * dusty.samples_in(all)
        );
    }
}
