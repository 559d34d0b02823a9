//! The star pass (`shaders/stars.wgsl`): point stars as screen-aligned quads, drawn first
//! in every frame so that deep-sky sprites and nebulae add on top. What each star looks
//! like, and the `f64` → view-space `f32` step, is decided with no device in
//! [`crate::view::starlight`] ([`StarView`](crate::view::starlight::StarView)); this file
//! owns the pipeline and uploads a frame's instances in one buffer write.

use super::binding::{bind_group, uniform_buffer, uniform_entry};
use super::{PipelineSpec, Pipelines};
use crate::view::Projection;
use crate::view::starlight::{StarInstance, StarsUniforms};

pub const SHADER_SOURCE: &str = include_str!("../../shaders/stars.wgsl");

const INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4, 2 => Float32x4];

/// One [`StarInstance`] per instance.
const INSTANCE_LAYOUT: [Option<wgpu::VertexBufferLayout<'static>>; 1] =
    [Some(wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<StarInstance>() as u64,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &INSTANCE_ATTRIBUTES,
    })];

/// Owns the star pipeline (built on first use), its uniforms and a growable instance
/// buffer.
#[derive(Debug)]
pub struct StarRenderer {
    pipelines: Pipelines<wgpu::TextureFormat>,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    instances: std::sync::Mutex<Option<(wgpu::Buffer, u64)>>,
}

impl StarRenderer {
    pub fn new(device: &wgpu::Device) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("StarRenderer::shader"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        });
        let pipelines = Pipelines::new(
            device,
            "StarRenderer",
            shader,
            &[uniform_entry::<StarsUniforms>(
                0,
                wgpu::ShaderStages::VERTEX,
            )],
        );
        let uniforms = uniform_buffer::<StarsUniforms>(device, "StarRenderer::uniforms");
        let bind_group = bind_group(
            device,
            "StarRenderer::bind_group",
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
            label: "StarRenderer::pipeline",
            format,
            primitive: wgpu::PrimitiveState::default(),
            buffers: &INSTANCE_LAYOUT,
            constants: Vec::new(),
        })
    }

    /// Uploads this frame's stars seen through `projection` (the instances' directions are
    /// in that camera's view space); returns how many to draw. The instance buffer grows
    /// to the next power of two when it is too small and is written once.
    pub fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        projection: &Projection,
        stars: &[StarInstance],
    ) -> u32 {
        if stars.is_empty() {
            return 0;
        }
        let u = StarsUniforms::new(projection);
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        let bytes: &[u8] = bytemuck::cast_slice(stars);
        let mut slot = self.instances.lock().expect("instance buffer lock");
        let needed = bytes.len() as u64;
        if slot.as_ref().is_none_or(|(_, cap)| *cap < needed) {
            let cap = needed.next_power_of_two();
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("StarRenderer::instances"),
                size: cap,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            *slot = Some((buffer, cap));
        }
        let (buffer, _) = slot.as_ref().expect("just created");
        queue.write_buffer(buffer, 0, bytes);
        stars.len() as u32
    }

    /// Draws the `count` stars [`Self::prepare`] uploaded.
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
