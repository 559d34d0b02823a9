//! Deep-sky objects as sprites (`shaders/points.wgsl`): every catalog object in the view
//! frustum without a resident volume, sized by its angular radius, coloured by type. The
//! CPU subtracts the camera position in `f64` and hands the GPU view-space `f32`.

use glam::DVec3;

use super::quads::QuadPass;
use crate::view::Camera;

/// Sprites never shrink below this radius in pixels, so distant objects stay visible.
pub const MIN_RADIUS_PX: f32 = 1.5;
/// Nor grow beyond this: a galaxy filling the view is not drawn as a giant disc.
pub const MAX_RADIUS_PX: f32 = 64.0;

/// One sprite. Keep in sync with `Instance` in points.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PointInstance {
    pub position_radius: [f32; 4],
    pub colour: [f32; 4],
}

/// Keep in sync with `Points` in points.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PointsUniforms {
    pub clip_from_view: [[f32; 4]; 4],
    pub viewport: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<PointsUniforms>() == 80);
const _: () = assert!(std::mem::size_of::<PointInstance>() == 32);

/// What a sprite stands for; decides its colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointKind {
    Galaxy,
    Globular,
    OpenCluster,
    Nebula,
}

impl PointKind {
    fn colour(self) -> [f32; 4] {
        match self {
            PointKind::Galaxy => [0.75, 0.8, 1.0, 0.55],
            PointKind::Globular => [1.0, 0.9, 0.6, 0.6],
            PointKind::OpenCluster => [0.6, 0.8, 1.0, 0.45],
            PointKind::Nebula => [1.0, 0.55, 0.75, 0.8],
        }
    }
}

/// The sprite of an object at `pos_ly` with `radius_ly` seen by `camera` on a viewport of
/// `height_px` pixels, or `None` when it is behind the camera.
pub fn sprite(
    camera: &Camera,
    height_px: u32,
    pos_ly: DVec3,
    radius_ly: f64,
    kind: PointKind,
) -> Option<PointInstance> {
    let rel = camera.view_from_world(pos_ly);
    let depth = -rel.z;
    if depth <= 0.0 {
        return None;
    }
    let focal_px = camera.projection([1, height_px]).focal_px();
    let radius_px = (radius_ly / depth * focal_px) as f32;
    // Scale far positions down along the view ray: the projection is unchanged and f32 keeps
    // its precision (a galaxy 2e9 ly away is drawn at depth 1).
    let rel_unit = rel / depth;
    Some(PointInstance {
        position_radius: [
            rel_unit.x as f32,
            rel_unit.y as f32,
            rel_unit.z as f32,
            radius_px.clamp(MIN_RADIUS_PX, MAX_RADIUS_PX),
        ],
        colour: kind.colour(),
    })
}

/// The sprite pass: its pipeline (built on first use), uniforms and instance buffer.
#[derive(Debug)]
pub struct PointRenderer {
    pass: QuadPass,
}

pub const SHADER_SOURCE: &str = include_str!("../../shaders/points.wgsl");

const INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4];

/// One [`PointInstance`] per instance.
const INSTANCE_LAYOUT: [Option<wgpu::VertexBufferLayout<'static>>; 1] =
    [Some(wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<PointInstance>() as u64,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &INSTANCE_ATTRIBUTES,
    })];

impl PointRenderer {
    pub fn new(device: &wgpu::Device) -> Self {
        Self {
            pass: QuadPass::new::<PointsUniforms>(
                device,
                ["PointRenderer", "PointRenderer::pipeline"],
                SHADER_SOURCE,
                &INSTANCE_LAYOUT,
            ),
        }
    }

    /// Uploads this frame's sprites; returns how many to draw.
    pub fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        camera: &Camera,
        size: [u32; 2],
        sprites: &[PointInstance],
    ) -> u32 {
        if sprites.is_empty() {
            return 0;
        }
        // Every sprite sits at depth 1 (see `sprite`), far beyond this near plane.
        let clip_from_view = camera.projection(size).clip_from_view(1e-9);
        let u = PointsUniforms {
            clip_from_view: clip_from_view.as_mat4().to_cols_array_2d(),
            viewport: [size[0] as f32, size[1] as f32, 0.0, 0.0],
        };
        self.pass.prepare(device, queue, &u, sprites)
    }

    pub fn draw(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        format: wgpu::TextureFormat,
        count: u32,
    ) {
        self.pass.draw(device, pass, format, count);
    }

    pub fn pipelines_built(&self) -> usize {
        self.pass.pipelines_built()
    }
}
