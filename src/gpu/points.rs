//! Deep-sky objects as sprites (`shaders/points.wgsl`): every catalog object in the view
//! frustum without a resident volume, sized by its angular radius, coloured by type. The
//! CPU subtracts the camera position in `f64` and hands the GPU view-space `f32`.

use glam::DVec3;

use super::binding::{bind_group, uniform_buffer, uniform_entry};
use super::{PipelineSpec, Pipelines};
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

/// Owns the sprite pipeline (built on first use) and a growable instance buffer.
#[derive(Debug)]
pub struct PointRenderer {
    pipelines: Pipelines<wgpu::TextureFormat>,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    instances: std::sync::Mutex<Option<(wgpu::Buffer, u64)>>,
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
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("PointRenderer::shader"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        });
        let pipelines = Pipelines::new(
            device,
            "PointRenderer",
            shader,
            &[uniform_entry::<PointsUniforms>(
                0,
                wgpu::ShaderStages::VERTEX,
            )],
        );
        let uniforms = uniform_buffer::<PointsUniforms>(device, "PointRenderer::uniforms");
        let bind_group = bind_group(
            device,
            "PointRenderer::bind_group",
            &pipelines.bind_group_layout,
            &[uniforms.as_entire_binding()],
        );
        Self {
            pipelines,
            uniforms,
            bind_group,
            instances: Default::default(),
        }
    }

    fn pipeline(&self, device: &wgpu::Device, format: wgpu::TextureFormat) -> wgpu::RenderPipeline {
        self.pipelines.get(device, format, || PipelineSpec {
            label: "PointRenderer::pipeline",
            format,
            primitive: wgpu::PrimitiveState::default(),
            buffers: &INSTANCE_LAYOUT,
            constants: Vec::new(),
        })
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
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        let bytes: &[u8] = bytemuck::cast_slice(sprites);
        let mut slot = self.instances.lock().expect("instance buffer lock");
        let needed = bytes.len() as u64;
        if slot.as_ref().is_none_or(|(_, cap)| *cap < needed) {
            let cap = needed.next_power_of_two();
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("PointRenderer::instances"),
                size: cap,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            *slot = Some((buffer, cap));
        }
        let (buffer, _) = slot.as_ref().expect("just created");
        queue.write_buffer(buffer, 0, bytes);
        sprites.len() as u32
    }

    pub fn draw(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        format: wgpu::TextureFormat,
        count: u32,
    ) {
        if count == 0 {
            return;
        }
        let slot = self.instances.lock().expect("instance buffer lock");
        let Some((buffer, _)) = slot.as_ref() else {
            return;
        };
        pass.set_pipeline(&self.pipeline(device, format));
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_vertex_buffer(0, buffer.slice(..));
        pass.draw(0..6, 0..count);
    }

    pub fn pipelines_built(&self) -> usize {
        self.pipelines.built()
    }
}
