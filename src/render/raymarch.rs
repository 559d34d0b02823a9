//! The raycaster: per-nebula view setup in `f64` (floating origin), the uniform block that
//! `shaders/raymarch.wgsl` reads, and [`VolumeRenderer`], which owns the shader, the bind
//! group layout and the two pipelines (front faces from outside, back faces from inside).
//!
//! The CPU port of the shader is [`super::raymarch_cpu`]; both consume the same
//! [`NebulaUniforms`], so the tests compare like with like.

use std::collections::HashMap;
use std::sync::Mutex;

use glam::{DMat4, DQuat, DVec3};

use super::camera::Camera;
pub use super::method::{INTENSITY_MAX, INTENSITY_MIN, Method, STEP_MAX, STEP_MIN};

/// Which faces of the box to rasterize (SPEC §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum PassMode {
    /// Front faces from outside, back faces from inside or when the camera touches the box.
    #[default]
    Auto,
    Front,
    Back,
}

impl std::str::FromStr for PassMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(PassMode::Auto),
            "front" => Ok(PassMode::Front),
            "back" => Ok(PassMode::Back),
            _ => Err(format!("unknown pass {s:?}; expected auto, front or back")),
        }
    }
}

/// The pass a draw actually uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Pass {
    Front,
    Back,
}

/// The default per-ray cap on loop iterations: steps for the fixed-step methods (skipped
/// ones included), cells for `exact`. At the smallest step a ray along the unit cube's
/// diagonal takes √3·10⁴ ≈ 17,321 steps, and the largest 3D texture (2048³) has at most
/// 6,147 cells along a ray, so the default cap is only reached when a test lowers it. A
/// capped ray returns the integral of the part it walked.
pub const DEFAULT_MAX_SAMPLES: u32 = 1 << 15;
/// Edge of an occupancy brick in voxels.
pub const BRICK: u32 = 8;

/// The default step for a volume: one sample per voxel along the longest axis.
pub fn default_step(dims: [u32; 3]) -> f32 {
    let max = dims.into_iter().max().unwrap_or(1).max(1) as f32;
    (1.0 / max).clamp(STEP_MIN, STEP_MAX)
}

/// User-tunable raymarch settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Step Δ in path units; `None` is [`default_step`] of each volume.
    pub step: Option<f32>,
    pub intensity: f32,
    pub method: Method,
    pub pass: PassMode,
    pub max_samples: u32,
    /// Empty-space skipping with the occupancy grid (exact: the sample lattice is unchanged).
    pub skip_empty: bool,
    /// Stop a ray once every channel of intensity·sum reaches 1 (exact under the clamp).
    pub early_exit: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            step: None,
            intensity: 1.0,
            method: Method::Riemann,
            pass: PassMode::Auto,
            max_samples: DEFAULT_MAX_SAMPLES,
            skip_empty: true,
            early_exit: true,
        }
    }
}

impl RenderSettings {
    pub fn step_for(&self, dims: [u32; 3]) -> f32 {
        self.step
            .unwrap_or_else(|| default_step(dims))
            .clamp(STEP_MIN, STEP_MAX)
    }
}

/// Where a nebula's box sits in the universe: world_from_local = T(center) · R(q) · S(radius).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NebulaPlacement {
    pub center_ly: DVec3,
    pub orientation: DQuat,
    pub radius_ly: f64,
}

/// The uniform block of `shaders/raymarch.wgsl`. Keep in sync with `struct Nebula` there.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct NebulaUniforms {
    pub clip_from_box: [[f32; 4]; 4],
    pub box_from_view: [[f32; 4]; 4],
    pub camera_box: [f32; 4],
    pub half_extent: [f32; 4],
    pub viewport: [f32; 4],
    pub params: [f32; 4],
    pub dims: [u32; 4],
    pub config: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<NebulaUniforms>() == 224);

pub const FLAG_SKIP_EMPTY: u32 = 1;
pub const FLAG_EARLY_EXIT: u32 = 2;

/// One nebula as seen from one camera: its uniforms and the pass to draw it with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NebulaView {
    pub uniforms: NebulaUniforms,
    pub pass: Pass,
    /// The camera is inside the rasterized (slightly inflated) box.
    pub camera_in_raster_box: bool,
}

/// Below this distance to the box (path units) the camera counts as touching it, and the
/// back pass is used: the front faces would be cut by any usable near plane.
const TOUCH_EPS: f64 = 1e-5;
/// The smallest near plane, in path units. A ray that leaves the box closer than this to
/// the camera loses at most this much path (< 1e-6 of a full crossing).
const NEAR_MIN: f64 = 1e-6;
/// The rasterized box is this much larger than the volume's box (`RASTER_INFLATE` in the
/// shader): every pixel whose centre ray touches the closed box is covered, whatever the
/// rasterizer's tie-breaking, and the fragment's own intersection decides the integral.
pub const RASTER_INFLATE: f64 = 1.01;

impl NebulaView {
    /// Everything the GPU needs for `placement` seen by `camera` on a `size` viewport. All
    /// universe-frame arithmetic is `f64`; only camera-relative values become `f32`.
    pub fn new(
        camera: &Camera,
        size: [u32; 2],
        placement: &NebulaPlacement,
        dims: [u32; 3],
        settings: &RenderSettings,
    ) -> Self {
        let max_dim = dims.into_iter().max().unwrap_or(1).max(1) as f64;
        let half_extent =
            DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64) / max_dim * 0.5;
        let box_scale = 2.0 * placement.radius_ly;
        let rel_ly = placement.center_ly - camera.position_ly;
        let box_from_world_rot = placement.orientation.inverse();
        let camera_box = box_from_world_rot * (-rel_ly) / box_scale;

        // Passes and near planes follow the rasterized box.
        let raster_extent = half_extent * RASTER_INFLATE;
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
        let aspect = size[0].max(1) as f64 / size[1].max(1) as f64;
        let tan_half = (camera.fov_y_rad * 0.5).tan();
        let cos_corner = 1.0 / (1.0 + tan_half * tan_half * (1.0 + aspect * aspect)).sqrt();
        let clearance = if camera_in_raster_box {
            (raster_extent - camera_box.abs()).min_element()
        } else {
            raster_distance
        };
        let near_box = (0.5 * clearance * cos_corner).max(NEAR_MIN);
        let clip_from_view =
            DMat4::perspective_infinite_rh(camera.fov_y_rad, aspect, near_box * box_scale);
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
            camera_box: camera_box.as_vec3().extend(0.0).to_array(),
            half_extent: half_extent.as_vec3().extend(max_dim as f32).to_array(),
            viewport: [
                size[0] as f32,
                size[1] as f32,
                tan_half as f32,
                aspect as f32,
            ],
            params: [
                settings.step_for(dims),
                settings.intensity.clamp(INTENSITY_MIN, INTENSITY_MAX),
                0.0,
                0.0,
            ],
            dims: [dims[0], dims[1], dims[2], settings.max_samples.max(1)],
            config: [settings.method.shader_id(), flags, BRICK, 0],
        };
        Self {
            uniforms,
            pass,
            camera_in_raster_box,
        }
    }
}

/// The WGSL source, embedded.
pub const SHADER_SOURCE: &str = include_str!("../../shaders/raymarch.wgsl");

/// Owns the raymarch shader, its bind group layout and its pipelines, one per pass and
/// target format, each created on first use: a scene that never goes inside a nebula never
/// builds the back-face pipeline, and the window's surface format and the screenshot
/// format share everything else.
#[derive(Debug)]
pub struct VolumeRenderer {
    shader: wgpu::ShaderModule,
    pub(crate) bind_group_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    pipelines: Mutex<HashMap<(Pass, wgpu::TextureFormat), wgpu::RenderPipeline>>,
}

impl VolumeRenderer {
    pub fn new(device: &wgpu::Device) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("VolumeRenderer::shader"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        });
        let texture_entry = |binding, sample_type| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type,
                view_dimension: wgpu::TextureViewDimension::D3,
                multisampled: false,
            },
            count: None,
        };
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("VolumeRenderer::bind_group_layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(
                            std::mem::size_of::<NebulaUniforms>() as u64,
                        ),
                    },
                    count: None,
                },
                texture_entry(1, wgpu::TextureSampleType::Float { filterable: false }),
                texture_entry(2, wgpu::TextureSampleType::Uint),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("VolumeRenderer::pipeline_layout"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        Self {
            shader,
            bind_group_layout,
            pipeline_layout,
            pipelines: Mutex::new(HashMap::new()),
        }
    }

    /// How many pipelines exist so far (the "no pipeline the scene does not use" tests).
    pub fn pipelines_built(&self) -> usize {
        self.pipelines.lock().map_or(0, |p| p.len())
    }

    fn pipeline(
        &self,
        device: &wgpu::Device,
        pass: Pass,
        format: wgpu::TextureFormat,
    ) -> wgpu::RenderPipeline {
        let (label, cull) = match pass {
            Pass::Front => ("VolumeRenderer::front_pass", wgpu::Face::Back),
            Pass::Back => ("VolumeRenderer::back_pass", wgpu::Face::Front),
        };
        let mut pipelines = self.pipelines.lock().expect("pipeline cache lock");
        pipelines
            .entry((pass, format))
            .or_insert_with(|| {
                super::AdditivePipeline {
                    label,
                    layout: &self.pipeline_layout,
                    shader: &self.shader,
                    format,
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        front_face: wgpu::FrontFace::Ccw,
                        cull_mode: Some(cull),
                        ..Default::default()
                    },
                    buffers: &[],
                }
                .create(device)
            })
            .clone()
    }

    /// Writes each draw's uniforms; call before the render pass that [`Self::draw`]s them.
    pub fn prepare(&self, queue: &wgpu::Queue, draws: &[Draw<'_>]) {
        for d in draws {
            queue.write_buffer(&d.volume.uniforms, 0, bytemuck::bytes_of(&d.view.uniforms));
        }
    }

    /// Records the draws into `pass`, whose target has `format`. Emission is order
    /// independent: no sorting.
    pub fn draw(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        format: wgpu::TextureFormat,
        draws: &[Draw<'_>],
    ) {
        for d in draws {
            pass.set_pipeline(&self.pipeline(device, d.view.pass, format));
            pass.set_bind_group(0, &d.volume.bind_group, &[]);
            pass.draw(0..36, 0..1);
        }
    }
}

/// A resident volume on the GPU: its textures, its uniform buffer and its bind group. Each
/// volume owns one uniform buffer because a nebula is drawn at most once per frame.
#[derive(Debug)]
pub struct GpuVolume {
    pub dims: [u32; 3],
    /// The dimensions of the source file (larger when the volume was halved to fit).
    pub source_dims: [u32; 3],
    /// The box-filter factor applied per axis to fit (1: none; a power of two).
    pub reduction: u32,
    pub texture: wgpu::Texture,
    pub occupancy: wgpu::Texture,
    pub uniforms: wgpu::Buffer,
    pub bind_group: wgpu::BindGroup,
    /// GPU bytes held (volume + occupancy).
    pub bytes: u64,
}

/// One nebula to draw this frame.
#[derive(Clone, Copy, Debug)]
pub struct Draw<'a> {
    pub volume: &'a GpuVolume,
    pub view: NebulaView,
}
