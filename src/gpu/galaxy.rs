//! The Milky Way's glow on the GPU (issue 27, `shaders/galaxy.wgsl`): the sky integral of
//! [`crate::galaxy::sky::integrate`] rendered into a cube map around the camera, and a
//! background pass that draws it as the frame's first draw, before the stars, sprites and
//! nebulae.
//!
//! **The march.** The cube pass is a line-by-line port of the CPU reference with the sky's
//! adaptive step rule ([`SKY_RULE`]: steps of 15 % of the height across the disk, 80 pc
//! along it), which takes a few dozen steps out of the disk and ≈ 500 along it where
//! equal 25 pc steps took up to 2048, and it samples the analytic model with what the
//! populations share (the hole, the arm profile) computed once per sample.
//!
//! **Light to pixels.** Each cube texel holds the column `S = ∫ j e^(−τ) ds` (L☉ pc⁻², per
//! [B, V, R]) of the stars fainter than the faintest drawn magnitude m_lim, as
//! `rgb = [R, V, B]`. A column is a surface brightness μ = 4.83 − 2.5 log10(100 S Ω″) in
//! V mag arcsec⁻² (Ω″ = 2.3504·10⁻¹¹ sr, [`crate::galaxy::sky::magnitude_of_columns`]'s
//! rule). The background pass turns the columns into linear display colour with
//! [`display_from_columns`] (the star pass's colour of each B − V, so that a population
//! glows in its stars' colour), scales it to `brightness · 10^(−0.4 (μ − μ_full))` with
//! `μ_full = m_lim + 12` (18.5 mag arcsec⁻² at Celestia's default 6.5; tied to the faintest
//! magnitude as the star pass's scale is, [`crate::view::starlight`], so that `[` / `]`
//! brighten and dim stars and glow together), and shows that light to the power
//! [`TONE_EXPONENT`] = 2/3 (between the linear scale, which leaves a face-on disk and the
//! anticentre a few 8-bit steps, and the sRGB curve, which lifts the high-latitude sky to
//! a grey floor), dithering the 8-bit rounding so the faint glow has no bands. The band
//! from the Sun is then ≈ 0.25 of full in Sagittarius and ≈ 0.06 at the anticentre.
//!
//! **Caching.** [`GalaxyRenderer::prepare`] re-renders the cube only when the camera has
//! moved 1 % of its scale ([`refresh_scale_ly`]: the distance to the galactic plane or
//! 100 pc, whichever is larger, and not more than the distance to the centre's bulge), or
//! the faintest magnitude changed. In the window ([`Refresh::Spread`]) a refresh renders
//! a band of [`SPREAD_TEXELS_PER_FRAME`] texels a frame into the back cube and then
//! cross-fades from the old cube to the new over [`FADE_FRAMES`] frames; a cold start
//! draws a [`COARSE_FACE_SIZE`]² cube whole first, so the sky shows on the first frame.
//! Headless ([`Refresh::Now`]) all six faces are drawn at once.
//!
//! **The frame's sky** is cached too: the light sampled from the cube at up to
//! 1/[`MAX_REDUCTION`] of the frame's resolution (the cube's texels span several pixels),
//! then toned and dithered into bytes at full size, redrawn only when the view, the scale
//! or the cube changed. [`GalaxyRenderer::copy_into`] copies those bytes into a frame that
//! can take them (the offscreen frame; the pass then loads instead of clearing), else
//! [`GalaxyRenderer::draw`] blits them. At rest nothing is rendered and every frame gets
//! the same bytes: frames are identical, and the glow costs a copy.

use std::sync::Mutex;

use glam::{DMat3, DVec3};

use super::GpuContext;
use super::binding::{bind_group, one_group_layout, uniform_buffer, uniform_entry};
use crate::galaxy::constants::{
    ARM_CONTRAST_AF, ARM_CONTRAST_DUST, ARM_CONTRAST_YOUNG, ARM_COUNT, ARM_CROSSING_RADIUS_PC,
    ARM_PITCH_DEG, ARM_PROFILE_EXPONENT, BAR_ANGLE_DEG, BAR_SCALE_X_PC, BAR_SCALE_Y_PC,
    BAR_SCALE_Z_PC, BAR_SHARE_OF_BULGE_LIGHT, BULGE_X0_PC, BULGE_Y0_PC, BULGE_Z0_PC,
    DISK_HOLE_EXPONENT, DISK_HOLE_RADIUS_PC, DUST_SCALE_HEIGHT_PC, DUST_SCALE_LENGTH_PC,
    EXTINCTION_BVR_OVER_V, LY_PER_PC, MAG_PER_TAU, SUN_ABS_MAG_V,
};
use crate::galaxy::model::{
    BOUND_HEIGHT_PC, BOUND_RADIUS_PC, GalaxyModel, POPULATIONS, TABLE_MAG_MIN, TABLE_MAG_STEP,
};
use crate::galaxy::sky::{MarchRule, SKY_RULE};
use crate::view::Camera;

pub const SHADER_SOURCE: &str = include_str!("../../shaders/galaxy.wgsl");

/// The cube's texel format: linear light in half floats (columns span 10⁻² to 10⁴).
pub const CUBE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// The window's default face size.
pub const DEFAULT_FACE_SIZE: u32 = 256;
/// Frames of the cross-fade from an old cube to its refresh.
pub const FADE_FRAMES: u32 = 8;
/// The camera moves this fraction of [`refresh_scale_ly`] before the cube is redrawn.
pub const REFRESH_FRACTION: f64 = 0.01;
/// The tone curve's exponent: a pixel shows (scaled light)^this (shaders/galaxy.wgsl's
/// `TONE_EXPONENT`; the module doc).
pub const TONE_EXPONENT: f64 = 2.0 / 3.0;
/// μ_full − m_lim: the surface brightness (V mag arcsec⁻²) that draws at full value.
pub const FULL_SURFACE_BRIGHTNESS_OVER_FAINTEST: f64 = 12.0;
/// One square arcsecond, sr.
const ARCSEC2_SR: f64 = 2.350_443_6e-11;

/// The cube pass's uniforms. Keep in sync with `struct Galaxy` in shaders/galaxy.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GalaxyUniforms {
    pub origin_pc: [f32; 4],
    pub gc_row_x: [f32; 4],
    pub gc_row_y: [f32; 4],
    pub gc_row_z: [f32; 4],
    pub pop: [[f32; 4]; POPULATIONS],
    pub colour: [[f32; 4]; POPULATIONS],
    pub bulge: [f32; 4],
    pub bar: [f32; 4],
    pub bar_misc: [f32; 4],
    pub hole_arms: [f32; 4],
    pub arms: [f32; 4],
    pub arm_dust: [f32; 4],
    pub dust: [f32; 4],
    pub extinction: [f32; 4],
    pub switches: [f32; 4],
    pub march: [f32; 4],
    pub table: [f32; 4],
    pub face: [f32; 4],
    pub bounds: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<GalaxyUniforms>() == 29 * 16);

/// The background pass's uniforms. Keep in sync with `struct Background` in
/// shaders/galaxy.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct BackgroundUniforms {
    pub view_x: [f32; 4],
    pub view_y: [f32; 4],
    pub view_z: [f32; 4],
    pub viewport: [f32; 4],
    pub scale: [f32; 4],
    /// [`display_from_columns`]'s rows.
    pub colour_r: [f32; 4],
    pub colour_g: [f32; 4],
    pub colour_b: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<BackgroundUniforms>() == 128);

fn on(b: bool) -> f32 {
    if b { 1.0 } else { 0.0 }
}

/// The mean over azimuth of the arm profile ((1 + cos ψ)/2)^n: C(2n, n)/4^n (model.rs).
fn arm_profile_mean() -> f64 {
    let n = ARM_PROFILE_EXPONENT as u32;
    let mut c = 1.0;
    for k in 0..n {
        c *= f64::from(2 * n - k) / f64::from(k + 1);
    }
    c / 4f64.powi(ARM_PROFILE_EXPONENT)
}

impl GalaxyUniforms {
    /// The uniforms of face `face` (0..6, +X −X +Y −Y +Z −Z) of a `size`² cube seen from
    /// `camera_ly`, with only stars fainter than `faintest_mag` glowing (`None`: all).
    /// The camera's galactocentric position is computed in f64 and handed over in f32.
    pub fn new(
        model: &GalaxyModel,
        camera_ly: DVec3,
        faintest_mag: Option<f64>,
        face: u32,
        size: u32,
        rule: MarchRule,
    ) -> Self {
        let o = model.frame.galactocentric_pc(camera_ly).as_vec3();
        let m = model.frame.galactocentric_from_universe();
        let row = |i: usize| {
            let r = m.row(i).as_vec3();
            [r.x, r.y, r.z, 0.0]
        };
        let c = &model.components;
        let (bs, bc) = BAR_ANGLE_DEG.to_radians().sin_cos();
        let x = EXTINCTION_BVR_OVER_V;
        Self {
            origin_pc: [o.x, o.y, o.z, faintest_mag.unwrap_or(0.0) as f32],
            gc_row_x: row(0),
            gc_row_y: row(1),
            gc_row_z: row(2),
            pop: std::array::from_fn(|k| {
                [
                    model.light_per_shape[k] as f32,
                    model.scale_height_pc[k] as f32,
                    model.scale_length_pc[k] as f32,
                    model.sun_norm[k] as f32,
                ]
            }),
            colour: model
                .colour_bvr
                .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32, 0.0]),
            bulge: [
                BULGE_X0_PC as f32,
                BULGE_Y0_PC as f32,
                BULGE_Z0_PC as f32,
                model.g2_volume_pc3 as f32,
            ],
            bar: [
                BAR_SCALE_X_PC as f32,
                BAR_SCALE_Y_PC as f32,
                BAR_SCALE_Z_PC as f32,
                model.bar_volume_pc3 as f32,
            ],
            bar_misc: [bc as f32, bs as f32, BAR_SHARE_OF_BULGE_LIGHT as f32, 0.0],
            hole_arms: [
                DISK_HOLE_RADIUS_PC as f32,
                DISK_HOLE_EXPONENT as f32,
                ARM_COUNT as f32,
                ARM_CROSSING_RADIUS_PC as f32,
            ],
            arms: [
                (1.0 / ARM_PITCH_DEG.to_radians().tan()) as f32,
                ARM_PROFILE_EXPONENT as f32,
                ARM_CONTRAST_YOUNG as f32,
                ARM_CONTRAST_DUST as f32,
            ],
            arm_dust: [
                arm_profile_mean() as f32,
                model.kappa_v_at_sun as f32,
                model.dust_norm as f32,
                ARM_CONTRAST_AF as f32,
            ],
            dust: [
                DUST_SCALE_LENGTH_PC as f32,
                DUST_SCALE_HEIGHT_PC as f32,
                0.0,
                0.0,
            ],
            extinction: [x[0] as f32, x[1] as f32, x[2] as f32, MAG_PER_TAU as f32],
            switches: [on(c.bulge), on(c.arms), on(c.hole), on(c.dust)],
            march: [
                rule.max_step_pc as f32,
                rule.max_steps as f32,
                BOUND_RADIUS_PC as f32,
                on(faintest_mag.is_some()),
            ],
            table: [
                TABLE_MAG_MIN as f32,
                (1.0 / TABLE_MAG_STEP) as f32,
                model.unresolved_table.len() as f32,
                0.0,
            ],
            face: [face as f32, size as f32, 0.0, 0.0],
            bounds: [
                BOUND_HEIGHT_PC as f32,
                rule.z_fraction as f32,
                rule.z_floor_pc as f32,
                rule.min_step_pc as f32,
            ],
        }
    }
}

/// The universe direction of texel centre (i, j) (from the top left) of cube face `face`
/// of a `size`² cube: the shader's `cube_dir`, for tests and readbacks.
pub fn cube_texel_dir(face: u32, i: u32, j: u32, size: u32) -> DVec3 {
    let sc = 2.0 * (f64::from(i) + 0.5) / f64::from(size) - 1.0;
    let tc = 2.0 * (f64::from(j) + 0.5) / f64::from(size) - 1.0;
    let d = match face {
        0 => DVec3::new(1.0, -tc, -sc),
        1 => DVec3::new(-1.0, -tc, sc),
        2 => DVec3::new(sc, 1.0, tc),
        3 => DVec3::new(sc, -1.0, -tc),
        4 => DVec3::new(sc, -tc, 1.0),
        _ => DVec3::new(-sc, -tc, -1.0),
    };
    d.normalize()
}

/// The face size of a headless frame of `size` pixels: a power of two near a third of its
/// larger side, from 64 to [`DEFAULT_FACE_SIZE`] (the glow is smooth; a 64 × 48 test shot
/// draws a 64² cube, a 1280 × 720 frame the window's 256²).
pub fn face_size_for(size: [u32; 2]) -> u32 {
    (size[0].max(size[1]) / 3)
        .next_power_of_two()
        .clamp(64, DEFAULT_FACE_SIZE)
}

/// Pixel value per unit column (L☉ pc⁻²) for a faintest magnitude `faintest_mag`, times
/// `brightness` (the module's doc).
pub fn pixel_per_column(faintest_mag: f64, brightness: f64) -> f64 {
    let mu_full = faintest_mag + FULL_SURFACE_BRIGHTNESS_OVER_FAINTEST;
    brightness * 10f64.powf(-0.4 * (SUN_ABS_MAG_V - mu_full)) * 100.0 * ARCSEC2_SR
}

/// The distance the camera may move, over [`REFRESH_FRACTION`], before the cube is redrawn:
/// its height above the plane (at least 100 pc), and no more than its distance to the
/// centre (ly).
pub fn refresh_scale_ly(model: &GalaxyModel, camera_ly: DVec3) -> f64 {
    let q = model.frame.galactocentric_pc(camera_ly);
    let from_plane = q.z.abs().max(100.0);
    from_plane.min(q.length().max(100.0)) * LY_PER_PC
}

/// What the sky is seen with this frame.
#[derive(Clone, Copy, Debug)]
pub struct SkyView<'a> {
    pub model: &'a GalaxyModel,
    pub camera: &'a Camera,
    /// The star pass's faintest magnitude.
    pub faintest_mag: f64,
    /// The glow's brightness factor (1: the module doc's scale).
    pub brightness: f64,
}

/// The glow of one frame, as [`super::Sprites`] carries it (the camera is the frame's).
#[derive(Clone, Copy, Debug)]
pub struct Glow<'a> {
    pub model: &'a GalaxyModel,
    /// The star pass's faintest magnitude.
    pub faintest_mag: f64,
    /// The glow's brightness factor (1: the module doc's scale).
    pub brightness: f64,
    pub refresh: Refresh,
}

/// How a needed refresh is spread.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refresh {
    /// All six faces now, no fade (headless `shot`, tests).
    Now,
    /// A band of [`SPREAD_TEXELS_PER_FRAME`] texels a frame into the back cube, then a
    /// cross-fade (the window, the tour's adaptive frames). A cold start first draws the
    /// [`COARSE_FACE_SIZE`]² cube whole, so the sky shows at once and refines.
    Spread,
}

/// Texels of a spread refresh drawn per frame (whole rows of a face, at least one): on
/// lavapipe ≈ 10 ms, so that the adaptive tour flying across the galaxy keeps its p99
/// under 66 ms at 1280 × 720 (70.6 ms with 2,048).
pub const SPREAD_TEXELS_PER_FRAME: u32 = 1024;
/// The face size of the cube a cold start draws whole before the first full cube is done.
pub const COARSE_FACE_SIZE: u32 = 32;
/// The coarse cube's index among the renderer's cubes (0 and 1 are the full ones).
const COARSE: usize = 2;

/// What the cube holds.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Key {
    camera_ly: DVec3,
    faintest_mag: f64,
}

/// A refresh under way: what it draws, into which cube, and the bands done.
#[derive(Clone, Copy, Debug)]
struct Pending {
    key: Key,
    cube: usize,
    done: u32,
}

#[derive(Debug, Default)]
struct State {
    /// Which cube is current (0, 1 or [`COARSE`]) and what it holds.
    current: usize,
    current_key: Option<Key>,
    /// The cube faded from.
    previous: usize,
    pending: Option<Pending>,
    /// Frames of the fade left (0: the current cube alone).
    fade_left: u32,
}

/// The glow's pipelines, cube maps and uniforms, created once.
#[derive(Debug)]
pub struct GalaxyRenderer {
    face_size: u32,
    cube_pipeline: wgpu::RenderPipeline,
    shader: wgpu::ShaderModule,
    /// Per frame format: the blit of the cached sky.
    background_pipelines:
        Mutex<std::collections::HashMap<wgpu::TextureFormat, wgpu::RenderPipeline>>,
    cube_bgl: wgpu::BindGroupLayout,
    face_uniforms: Vec<wgpu::Buffer>,
    face_bind_groups: Mutex<Option<Vec<wgpu::BindGroup>>>,
    table: Mutex<Option<(usize, wgpu::Buffer)>>,
    /// The two full cubes and the coarse one.
    cubes: [wgpu::Texture; 3],
    face_views: [Vec<wgpu::TextureView>; 3],
    background_uniforms: wgpu::Buffer,
    /// Bind groups sampling (previous, current) = (i, j): index 3 i + j.
    background_groups: Vec<wgpu::BindGroup>,
    /// [`display_from_columns`], computed once.
    colour: DMat3,
    state: Mutex<State>,
    tone_bgl: wgpu::BindGroupLayout,
    blit_bgl: wgpu::BindGroupLayout,
    blit_layout: wgpu::PipelineLayout,
    /// The reduced light's pipelines (cross-fading, at rest) and the tone pass's.
    light_pipelines: [wgpu::RenderPipeline; 2],
    tone_pipeline: wgpu::RenderPipeline,
    light_sampler: wgpu::Sampler,
    /// The frame's sky, cached: redrawn only when what it shows changed.
    screen: Mutex<Option<Screen>>,
}

/// The light's reduced resolution is the frame's over this at most (the cube's texels
/// span several pixels of a 1280 × 720 frame).
pub const MAX_REDUCTION: u32 = 4;

/// Format of the cached frame bytes.
const BYTES_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The frame's sky cached at its size: the light at a reduced resolution, the frame's
/// bytes at full resolution, and what they show.
#[derive(Debug)]
struct Screen {
    size: [u32; 2],
    reduced: [u32; 2],
    light_view: wgpu::TextureView,
    bytes: wgpu::Texture,
    bytes_view: wgpu::TextureView,
    tone_group: wgpu::BindGroup,
    blit_group: wgpu::BindGroup,
    /// The uniforms' bytes and the (previous, current) cubes last drawn.
    shown: Option<(Vec<u8>, usize, usize)>,
}

impl GalaxyRenderer {
    /// A renderer with `face_size`² cube faces.
    pub fn new(device: &wgpu::Device, face_size: u32) -> Self {
        let label = "GalaxyRenderer";
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("GalaxyRenderer::shader"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        });
        let cube_bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("GalaxyRenderer::cube_bind_group_layout"),
            entries: &[
                uniform_entry::<GalaxyUniforms>(0, wgpu::ShaderStages::FRAGMENT),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let cube_layout =
            one_group_layout(device, "GalaxyRenderer::cube_pipeline_layout", &cube_bgl);
        let cube_pipeline = pipeline(
            device,
            "GalaxyRenderer::cube_pipeline",
            &cube_layout,
            &shader,
            "fs_main",
            CUBE_FORMAT,
        );
        let background_bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("GalaxyRenderer::background_bind_group_layout"),
            entries: &[
                uniform_entry::<BackgroundUniforms>(2, wgpu::ShaderStages::FRAGMENT),
                cube_entry(3),
                cube_entry(4),
                wgpu::BindGroupLayoutEntry {
                    binding: 5,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let background_layout = one_group_layout(
            device,
            "GalaxyRenderer::background_pipeline_layout",
            &background_bgl,
        );
        let (cubes, face_views, cube_views) = cube_textures(device, face_size);
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("GalaxyRenderer::sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let background_uniforms =
            uniform_buffer::<BackgroundUniforms>(device, "GalaxyRenderer::background_uniforms");
        let background_groups = (0..9)
            .map(|ij| {
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("GalaxyRenderer::background_bind_group"),
                    layout: &background_bgl,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: background_uniforms.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 3,
                            resource: wgpu::BindingResource::TextureView(&cube_views[ij / 3]),
                        },
                        wgpu::BindGroupEntry {
                            binding: 4,
                            resource: wgpu::BindingResource::TextureView(&cube_views[ij % 3]),
                        },
                        wgpu::BindGroupEntry {
                            binding: 5,
                            resource: wgpu::BindingResource::Sampler(&sampler),
                        },
                    ],
                })
            })
            .collect();
        let face_uniforms = (0..6)
            .map(|f| {
                uniform_buffer::<GalaxyUniforms>(device, &format!("{label}::face_uniforms{f}"))
            })
            .collect();
        let ScreenPipelines {
            light_pipelines,
            tone_bgl,
            tone_pipeline,
            blit_bgl,
            blit_layout,
            light_sampler,
        } = ScreenPipelines::new(device, &shader, &background_layout);
        Self {
            face_size,
            cube_pipeline,
            shader,
            background_pipelines: Default::default(),
            cube_bgl,
            face_uniforms,
            face_bind_groups: Default::default(),
            table: Default::default(),
            cubes,
            face_views,
            background_uniforms,
            background_groups,
            colour: display_from_columns(),
            state: Default::default(),
            tone_bgl,
            blit_bgl,
            blit_layout,
            light_pipelines,
            tone_pipeline,
            light_sampler,
            screen: Default::default(),
        }
    }

    /// The screen cache for frames of `size` whose cube texels span `px_per_texel` pixels.
    fn screen_for(&self, device: &wgpu::Device, size: [u32; 2], px_per_texel: f64) -> Screen {
        let d = (px_per_texel.floor() as u32).clamp(1, MAX_REDUCTION);
        let size = size.map(|v| v.max(1));
        let reduced = size.map(|v| v.div_ceil(d));
        let texture = |label: &str, [w, h]: [u32; 2], format| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        };
        let light_view = texture("GalaxyRenderer::reduced_light", reduced, CUBE_FORMAT)
            .create_view(&wgpu::TextureViewDescriptor::default());
        let bytes = texture("GalaxyRenderer::sky_bytes", size, BYTES_FORMAT);
        let bytes_view = bytes.create_view(&wgpu::TextureViewDescriptor::default());
        let tone_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("GalaxyRenderer::tone_bind_group"),
            layout: &self.tone_bgl,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.background_uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: wgpu::BindingResource::TextureView(&light_view),
                },
                wgpu::BindGroupEntry {
                    binding: 7,
                    resource: wgpu::BindingResource::Sampler(&self.light_sampler),
                },
            ],
        });
        let blit_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("GalaxyRenderer::blit_bind_group"),
            layout: &self.blit_bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 9,
                resource: wgpu::BindingResource::TextureView(&bytes_view),
            }],
        });
        Screen {
            size,
            reduced,
            light_view,
            bytes,
            bytes_view,
            tone_group,
            blit_group,
            shown: None,
        }
    }

    /// Draws the screen cache again if what it shows changed: the reduced light from the
    /// cube(s), then the frame's bytes.
    fn refresh_screen(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        mut u: BackgroundUniforms,
        (previous, current, fading): (usize, usize, bool),
        px_per_texel: f64,
    ) {
        let size = [u.viewport[0] as u32, u.viewport[1] as u32];
        let mut screen = self.screen.lock().expect("galaxy screen lock");
        if screen.as_ref().is_none_or(|s| s.size != size) {
            *screen = Some(self.screen_for(&ctx.device, size, px_per_texel));
        }
        let Some(screen) = screen.as_mut() else {
            return;
        };
        u.viewport[0] = screen.reduced[0] as f32;
        u.viewport[1] = screen.reduced[1] as f32;
        u.scale[2] = size[0] as f32;
        u.scale[3] = size[1] as f32;
        let shown = (bytemuck::bytes_of(&u).to_vec(), previous, current);
        if screen.shown.as_ref() == Some(&shown) {
            return;
        }
        ctx.queue
            .write_buffer(&self.background_uniforms, 0, bytemuck::bytes_of(&u));
        let passes: [(
            &str,
            &wgpu::TextureView,
            &wgpu::RenderPipeline,
            &wgpu::BindGroup,
        ); 2] = [
            (
                "GalaxyRenderer::light_pass",
                &screen.light_view,
                &self.light_pipelines[usize::from(!fading)],
                &self.background_groups[3 * previous + current],
            ),
            (
                "GalaxyRenderer::tone_pass",
                &screen.bytes_view,
                &self.tone_pipeline,
                &screen.tone_group,
            ),
        ];
        for (label, view, pipeline, group) in passes {
            let mut p = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(label),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            p.set_pipeline(pipeline);
            p.set_bind_group(0, group, &[]);
            p.draw(0..3, 0..1);
        }
        screen.shown = Some(shown);
    }

    /// The face size in texels.
    pub fn face_size(&self) -> u32 {
        self.face_size
    }

    /// Bytes of GPU memory the glow holds: two full cubes and the coarse one of half
    /// floats, the screen cache (reduced light in half floats, the frame's bytes), six face
    /// uniforms, the background's uniforms and the unresolved table.
    pub fn memory_bytes(&self) -> u64 {
        let screen = self.screen.lock().ok().and_then(|s| {
            s.as_ref().map(|s| {
                u64::from(s.reduced[0]) * u64::from(s.reduced[1]) * 8
                    + u64::from(s.size[0]) * u64::from(s.size[1]) * 4
            })
        });
        let cube = |n: u32| u64::from(n).pow(2) * 6 * 8;
        let table = self
            .table
            .lock()
            .ok()
            .and_then(|t| t.as_ref().map(|(_, b)| b.size()))
            .unwrap_or(0);
        2 * cube(self.face_size)
            + cube(COARSE_FACE_SIZE)
            + screen.unwrap_or(0)
            + 6 * std::mem::size_of::<GalaxyUniforms>() as u64
            + std::mem::size_of::<BackgroundUniforms>() as u64
            + table
    }

    /// The current cube texture (tests read it back).
    pub fn current_cube(&self) -> &wgpu::Texture {
        let current = self.state.lock().map_or(0, |s| s.current);
        &self.cubes[current]
    }

    /// Whether a refresh or a cross-fade is under way (at rest: `false`).
    pub fn is_refreshing(&self) -> bool {
        self.state
            .lock()
            .is_ok_and(|s| s.pending.is_some() || s.fade_left > 0)
    }

    /// Uploads `model`'s unresolved table once (again only if its length changes) and
    /// builds the faces' bind groups on it.
    fn ensure_table(&self, device: &wgpu::Device, queue: &wgpu::Queue, model: &GalaxyModel) {
        let data: Vec<f32> = model
            .unresolved_table
            .iter()
            .flat_map(|row| row.map(|v| v as f32))
            .collect();
        let mut table = self.table.lock().expect("galaxy table lock");
        let fresh = table.as_ref().is_none_or(|(n, _)| *n != data.len());
        if fresh {
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("GalaxyRenderer::unresolved_table"),
                size: (data.len().max(1) * 4) as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let groups = self
                .face_uniforms
                .iter()
                .map(|u| {
                    bind_group(
                        device,
                        "GalaxyRenderer::cube_bind_group",
                        &self.cube_bgl,
                        &[u.as_entire_binding(), buffer.as_entire_binding()],
                    )
                })
                .collect();
            *self
                .face_bind_groups
                .lock()
                .expect("galaxy bind groups lock") = Some(groups);
            *table = Some((data.len(), buffer));
        }
        if let Some((_, buffer)) = table.as_ref() {
            // The same bytes every time the model is the same; written when a refresh
            // starts, which is rare.
            queue.write_buffer(buffer, 0, bytemuck::cast_slice(&data));
        }
    }

    fn cube_size(&self, cube: usize) -> u32 {
        if cube == COARSE {
            COARSE_FACE_SIZE
        } else {
            self.face_size
        }
    }

    /// Rows per band of a spread refresh.
    fn band_rows(&self) -> u32 {
        (SPREAD_TEXELS_PER_FRAME / self.face_size).clamp(1, self.face_size)
    }

    /// Bands of a whole spread refresh (six faces).
    fn bands(&self) -> u32 {
        6 * self.face_size.div_ceil(self.band_rows())
    }

    /// Records rows `rows` of face `face` of cube `cube` seen from `key` (the other rows
    /// keep what they hold).
    fn record_rows(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        model: &GalaxyModel,
        key: Key,
        cube: usize,
        (face, rows): (u32, std::ops::Range<u32>),
    ) {
        let n = self.cube_size(cube);
        let u = GalaxyUniforms::new(
            model,
            key.camera_ly,
            Some(key.faintest_mag),
            face,
            n,
            SKY_RULE,
        );
        ctx.queue.write_buffer(
            &self.face_uniforms[face as usize],
            0,
            bytemuck::bytes_of(&u),
        );
        let groups = self
            .face_bind_groups
            .lock()
            .expect("galaxy bind groups lock");
        let Some(groups) = groups.as_ref() else {
            return;
        };
        let whole = rows.start == 0 && rows.end >= n;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("GalaxyRenderer::cube_pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &self.face_views[cube][face as usize],
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: if whole {
                        wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
                    } else {
                        wgpu::LoadOp::Load
                    },
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.cube_pipeline);
        pass.set_bind_group(0, &groups[face as usize], &[]);
        let end = rows.end.min(n);
        pass.set_scissor_rect(0, rows.start, n, end.saturating_sub(rows.start).max(1));
        pass.draw(0..3, 0..1);
    }

    /// Records the whole cube `cube` seen from `key`.
    fn record_cube(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        model: &GalaxyModel,
        key: Key,
        cube: usize,
    ) {
        self.ensure_table(&ctx.device, &ctx.queue, model);
        for face in 0..6 {
            self.record_rows(
                ctx,
                encoder,
                model,
                key,
                cube,
                (face, 0..self.cube_size(cube)),
            );
        }
    }

    /// Records band `band` of a spread refresh; returns whether it was the last.
    fn record_band(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        model: &GalaxyModel,
        p: Pending,
    ) -> bool {
        if p.done == 0 {
            self.ensure_table(&ctx.device, &ctx.queue, model);
        }
        let rows = self.band_rows();
        let per_face = self.face_size.div_ceil(rows);
        let face = p.done / per_face;
        let r0 = (p.done % per_face) * rows;
        self.record_rows(ctx, encoder, model, p.key, p.cube, (face, r0..r0 + rows));
        p.done + 1 == self.bands()
    }

    /// Brings the cube up to date for `sky` (the module doc's rule) and writes the
    /// background's uniforms for `size`; returns how many faces' worth of texels it
    /// recorded (a band counts its share of a face).
    pub fn prepare(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        sky: &SkyView<'_>,
        size: [u32; 2],
        refresh: Refresh,
    ) -> u32 {
        let key = Key {
            camera_ly: sky.camera.position_ly,
            faintest_mag: sky.faintest_mag,
        };
        let mut state = self.state.lock().expect("galaxy state lock");
        let stale = |k: &Key| {
            k.faintest_mag != key.faintest_mag
                || k.camera_ly.distance(key.camera_ly)
                    > REFRESH_FRACTION * refresh_scale_ly(sky.model, k.camera_ly)
        };
        let mut recorded = 0;
        // The current cube's texels changed (not only which cube is shown).
        let mut current_changed = false;
        let needs = state.current_key.as_ref().is_none_or(stale);
        let full_other = |current: usize| if current == 0 { 1 } else { 0 };
        if needs && refresh == Refresh::Now {
            // Everything at once into a full cube.
            let cube = if state.current == COARSE {
                0
            } else {
                state.current
            };
            self.record_cube(ctx, encoder, sky.model, key, cube);
            recorded = 6;
            current_changed = true;
            *state = State {
                current: cube,
                current_key: Some(key),
                previous: cube,
                pending: None,
                fade_left: 0,
            };
        } else if state.current_key.is_none() {
            // A cold start: the coarse cube now, the full one spread over the next frames.
            self.record_cube(ctx, encoder, sky.model, key, COARSE);
            recorded = 6;
            current_changed = true;
            *state = State {
                current: COARSE,
                current_key: Some(key),
                previous: COARSE,
                pending: Some(Pending {
                    key,
                    cube: 0,
                    done: 0,
                }),
                fade_left: 0,
            };
        } else if state.fade_left > 0 {
            state.fade_left -= 1;
        } else if let Some(p) = state.pending.or_else(|| {
            needs.then(|| Pending {
                key,
                cube: full_other(state.current),
                done: 0,
            })
        }) {
            let last = self.record_band(ctx, encoder, sky.model, p);
            recorded = 1;
            if last {
                state.previous = state.current;
                state.current = p.cube;
                state.current_key = Some(p.key);
                state.pending = None;
                state.fade_left = FADE_FRAMES;
            } else {
                state.pending = Some(Pending {
                    done: p.done + 1,
                    ..p
                });
            }
        }
        let fade = 1.0 - state.fade_left as f32 / FADE_FRAMES as f32;
        let m = DMat3::from_quat(sky.camera.orientation);
        let col = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32, 0.0];
        let p = sky.camera.projection(size);
        let c = self.colour.transpose();
        let u = BackgroundUniforms {
            view_x: col(m.x_axis),
            view_y: col(m.y_axis),
            view_z: col(m.z_axis),
            viewport: [
                size[0].max(1) as f32,
                size[1].max(1) as f32,
                (p.tan_half_fov * p.aspect) as f32,
                p.tan_half_fov as f32,
            ],
            scale: [
                pixel_per_column(sky.faintest_mag, sky.brightness) as f32,
                fade,
                0.0,
                0.0,
            ],
            colour_r: col(c.x_axis),
            colour_g: col(c.y_axis),
            colour_b: col(c.z_axis),
        };
        let px_per_texel =
            f64::from(size[1].max(1)) / (2.0 * p.tan_half_fov) / (0.5 * f64::from(self.face_size));
        let cubes = (state.previous, state.current, state.fade_left > 0);
        if current_changed {
            if let Ok(mut screen) = self.screen.lock() {
                if let Some(s) = screen.as_mut() {
                    s.shown = None;
                }
            }
        }
        drop(state);
        self.refresh_screen(ctx, encoder, u, cubes, px_per_texel);
        recorded
    }

    /// Copies the cached sky into `target` instead of drawing it (after
    /// [`Self::prepare`]), when `target` can take it: of the cache's size and format
    /// (`Rgba8Unorm`, the offscreen frame's) with `COPY_DST`. Then the frame pass loads
    /// instead of clearing, and a frame at rest costs a copy, not a full-screen pass (on
    /// lavapipe the difference between ≈ 1 and ≈ 14 ms at 1280 × 720). Returns whether
    /// it copied; otherwise [`Self::draw`] draws it.
    pub fn copy_into(&self, encoder: &mut wgpu::CommandEncoder, target: &wgpu::Texture) -> bool {
        let screen = self.screen.lock().expect("galaxy screen lock");
        let Some(screen) = screen.as_ref() else {
            return false;
        };
        let fits = target.format() == BYTES_FORMAT
            && target.usage().contains(wgpu::TextureUsages::COPY_DST)
            && [target.width(), target.height()] == screen.size
            && target.depth_or_array_layers() == 1;
        if fits {
            encoder.copy_texture_to_texture(
                screen.bytes.as_image_copy(),
                target.as_image_copy(),
                target.size(),
            );
        }
        fits
    }

    /// Draws the sky into `pass` (after [`Self::prepare`]), as the pass's first draw: the
    /// cached bytes, written over the clear colour without blending.
    pub fn draw(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        format: wgpu::TextureFormat,
    ) {
        let pipeline = {
            let mut built = self.background_pipelines.lock().expect("galaxy pipelines");
            built
                .entry(format)
                .or_insert_with(|| {
                    pipeline(
                        device,
                        "GalaxyRenderer::blit_pipeline",
                        &self.blit_layout,
                        &self.shader,
                        "fs_blit",
                        format,
                    )
                })
                .clone()
        };
        let screen = self.screen.lock().expect("galaxy screen lock");
        let Some(screen) = screen.as_ref() else {
            return;
        };
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &screen.blit_group, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// The two full cubes and the coarse one, their faces' views and their cube views.
fn cube_textures(
    device: &wgpu::Device,
    face_size: u32,
) -> (
    [wgpu::Texture; 3],
    [Vec<wgpu::TextureView>; 3],
    [wgpu::TextureView; 3],
) {
    let label = "GalaxyRenderer";
    let sizes = [face_size, face_size, COARSE_FACE_SIZE];
    let cubes = [0, 1, 2].map(|i| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some(&format!("{label}::cube{i}")),
            size: wgpu::Extent3d {
                width: sizes[i],
                height: sizes[i],
                depth_or_array_layers: 6,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: CUBE_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        })
    });
    let face_views = [0, 1, 2].map(|c| {
        (0..6)
            .map(|f| {
                cubes[c].create_view(&wgpu::TextureViewDescriptor {
                    label: Some("GalaxyRenderer::face_view"),
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: f,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect::<Vec<_>>()
    });
    let cube_views = [0, 1, 2].map(|c| {
        cubes[c].create_view(&wgpu::TextureViewDescriptor {
            label: Some("GalaxyRenderer::cube_view"),
            dimension: Some(wgpu::TextureViewDimension::Cube),
            ..Default::default()
        })
    });
    (cubes, face_views, cube_views)
}

/// The screen cache's layouts, pipelines and sampler.
struct ScreenPipelines {
    light_pipelines: [wgpu::RenderPipeline; 2],
    tone_bgl: wgpu::BindGroupLayout,
    tone_pipeline: wgpu::RenderPipeline,
    blit_bgl: wgpu::BindGroupLayout,
    blit_layout: wgpu::PipelineLayout,
    light_sampler: wgpu::Sampler,
}

impl ScreenPipelines {
    fn new(
        device: &wgpu::Device,
        shader: &wgpu::ShaderModule,
        background_layout: &wgpu::PipelineLayout,
    ) -> Self {
        let light_pipelines = ["fs_background", "fs_background_rest"].map(|entry| {
            pipeline(
                device,
                "GalaxyRenderer::light_pipeline",
                background_layout,
                shader,
                entry,
                CUBE_FORMAT,
            )
        });
        let texture_entry = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let tone_bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("GalaxyRenderer::tone_bind_group_layout"),
            entries: &[
                uniform_entry::<BackgroundUniforms>(2, wgpu::ShaderStages::FRAGMENT),
                texture_entry(6),
                wgpu::BindGroupLayoutEntry {
                    binding: 7,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let tone_layout =
            one_group_layout(device, "GalaxyRenderer::tone_pipeline_layout", &tone_bgl);
        let tone_pipeline = pipeline(
            device,
            "GalaxyRenderer::tone_pipeline",
            &tone_layout,
            shader,
            "fs_tone",
            BYTES_FORMAT,
        );
        let blit_bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("GalaxyRenderer::blit_bind_group_layout"),
            entries: &[texture_entry(9)],
        });
        let blit_layout =
            one_group_layout(device, "GalaxyRenderer::blit_pipeline_layout", &blit_bgl);
        let light_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("GalaxyRenderer::light_sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Self {
            light_pipelines,
            tone_bgl,
            tone_pipeline,
            blit_bgl,
            blit_layout,
            light_sampler,
        }
    }
}

/// B − V to effective temperature (Ballesteros 2012, EPL 97, 34008, eq. 14):
/// T = 4600 K (1/(0.92 (B−V) + 1.7) + 1/(0.92 (B−V) + 0.62)).
pub fn temperature_of_b_minus_v(b_minus_v: f64) -> f64 {
    4600.0 * (1.0 / (0.92 * b_minus_v + 1.7) + 1.0 / (0.92 * b_minus_v + 0.62))
}

/// The columns [R, V, B] of light of colour `b_minus_v` (V = 1), as the model colours
/// its populations ([`GalaxyModel`]'s `colour_bvr`).
fn columns_of(b_minus_v: f64) -> DVec3 {
    use crate::galaxy::constants::V_MINUS_R_PER_B_MINUS_V;
    DVec3::new(
        10f64.powf(0.4 * V_MINUS_R_PER_B_MINUS_V * b_minus_v),
        1.0,
        10f64.powf(-0.4 * b_minus_v),
    )
}

/// The sRGB transfer function's inverse.
fn srgb_decode(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The linear display colour of a star of `b_minus_v` as the star pass draws it
/// ([`crate::view::starlight::star_color`] of its temperature), scaled to luminance 1.
fn display_colour(b_minus_v: f64) -> DVec3 {
    let c = crate::view::starlight::star_color(temperature_of_b_minus_v(b_minus_v) as f32);
    let lin = DVec3::new(
        srgb_decode(f64::from(c[0])),
        srgb_decode(f64::from(c[1])),
        srgb_decode(f64::from(c[2])),
    );
    lin / (0.2126 * lin.x + 0.7152 * lin.y + 0.0722 * lin.z)
}

/// The 3 × 3 matrix from a texel's columns [R, V, B] to linear display [r, g, b]: the
/// least-squares fit, over B − V from −0.3 to 1.8, of the star pass's colour of each B − V
/// (scaled to luminance = V light). So the glow of a population has the colour its stars
/// have as points (a B − V 0.65 Sun-like light is the D65 white's near neighbour, not
/// orange), and dust-reddened light turns the way the stars behind it do; then taken
/// halfway to grey (the code says why).
pub fn display_from_columns() -> DMat3 {
    let mut bb = DMat3::ZERO;
    let mut tb = DMat3::ZERO;
    for i in 0..=42 {
        let bv = -0.3 + 0.05 * f64::from(i);
        let b = columns_of(bv);
        let t = display_colour(bv);
        // Σ b bᵀ and Σ t bᵀ (columns of the outer products).
        bb += DMat3::from_cols(b * b.x, b * b.y, b * b.z);
        tb += DMat3::from_cols(t * b.x, t * b.y, t * b.z);
    }
    let fit = tb * bb.inverse();
    // Halfway to grey: the band is seen with rods, which see no colour (a dark-adapted
    // eye's Milky Way is grey-white); the stars' tints stay, at half strength.
    let y = DVec3::new(0.2126, 0.7152, 0.0722);
    let grey = DMat3::from_cols(
        DVec3::ONE * fit.x_axis.dot(y),
        DVec3::ONE * fit.y_axis.dot(y),
        DVec3::ONE * fit.z_axis.dot(y),
    );
    (fit + grey) * 0.5
}

fn cube_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: wgpu::TextureViewDimension::Cube,
            multisampled: false,
        },
        count: None,
    }
}

fn pipeline(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::PipelineLayout,
    shader: &wgpu::ShaderModule,
    fragment: &str,
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: shader,
            entry_point: Some(fragment),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// An IEEE half float's value.
fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = i32::from((h >> 10) & 0x1f);
    let frac = f32::from(h & 0x3ff);
    match exp {
        0 => sign * frac * 2f32.powi(-24),
        31 => {
            if frac == 0.0 {
                sign * f32::INFINITY
            } else {
                f32::NAN
            }
        }
        _ => sign * (1.0 + frac / 1024.0) * 2f32.powi(exp - 15),
    }
}

impl GalaxyRenderer {
    /// The current cube read back: per face (+X −X +Y −Y +Z −Z), row-major texels
    /// `[R, V, B]` columns (L☉ pc⁻²), rows from the top.
    pub fn read_cube(&self, ctx: &GpuContext) -> Result<Vec<Vec<[f32; 3]>>, super::RenderError> {
        let n = self.face_size;
        let row = (n * 8).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("GalaxyRenderer::readback"),
            size: u64::from(row) * u64::from(n) * 6,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("GalaxyRenderer::read_cube"),
            });
        encoder.copy_texture_to_buffer(
            self.current_cube().as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(n),
                },
            },
            wgpu::Extent3d {
                width: n,
                height: n,
                depth_or_array_layers: 6,
            },
        );
        ctx.submit_and_wait([encoder.finish()])?;
        let err = |e: String| super::RenderError::Readback(e);
        let slice = buffer.slice(..);
        super::target::map_for_reading(ctx, &slice)?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| err(format!("{e:?}")))?;
        let faces = data
            .chunks_exact((row * n) as usize)
            .map(|face| {
                face.chunks_exact(row as usize)
                    .flat_map(|r| {
                        r[..(n * 8) as usize].chunks_exact(8).map(|t| {
                            let h = |i: usize| f16_to_f32(u16::from_le_bytes([t[i], t[i + 1]]));
                            [h(0), h(2), h(4)]
                        })
                    })
                    .collect()
            })
            .collect();
        Ok(faces)
    }
}
