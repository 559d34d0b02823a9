//! The star pass (`shaders/stars.wgsl`): point stars as screen-aligned quads, drawn first
//! in every frame so that deep-sky sprites and nebulae add on top. What each star looks
//! like, and the `f64` → view-space `f32` step, is decided with no device in
//! [`crate::view::starlight`] ([`StarView`](crate::view::starlight::StarView)); this file
//! owns the pipeline and uploads a frame's instances in one buffer write.

use super::quads::QuadPass;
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

/// The star pass: its pipeline (built on first use), uniforms and instance buffer.
#[derive(Debug)]
pub struct StarRenderer {
    pass: QuadPass,
}

impl StarRenderer {
    pub fn new(device: &wgpu::Device) -> Self {
        Self {
            pass: QuadPass::new::<StarsUniforms>(
                device,
                ["StarRenderer", "StarRenderer::pipeline"],
                SHADER_SOURCE,
                &INSTANCE_LAYOUT,
            ),
        }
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
        self.pass
            .prepare(device, queue, &StarsUniforms::new(projection), stars)
    }

    /// Draws the `count` stars [`Self::prepare`] uploaded.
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
