//! The raycaster's GPU half: [`VolumeRenderer`] owns the raymarch shader, its bind group
//! layout and the two pipelines (front faces from outside, back faces from inside);
//! [`GpuVolume`] is a resident volume with its textures and uniform buffers (the per-draw
//! view and the per-volume occupied box); a [`Draw`] is
//! one nebula to draw this frame. The uniforms themselves are built without a device in
//! [`crate::raymarch::gpu_data`].

use std::collections::HashMap;
use std::sync::Mutex;

use crate::raymarch::gpu_data::{BOX_VERTICES, OccupiedUniforms};
use crate::raymarch::{NebulaUniforms, NebulaView, SHADER_SOURCE};
use crate::view::Pass;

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
        let descriptor = wgpu::ShaderModuleDescriptor {
            label: Some("VolumeRenderer::shader"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        };
        // SAFETY: see "Runtime checks" in shaders/raymarch.wgsl.
        let shader = unsafe {
            device.create_shader_module_trusted(descriptor, wgpu::ShaderRuntimeChecks::unchecked())
        };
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
        let uniform_entry = |binding, visibility, size: usize| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: wgpu::BufferSize::new(size as u64),
            },
            count: None,
        };
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("VolumeRenderer::bind_group_layout"),
            entries: &[
                uniform_entry(
                    0,
                    wgpu::ShaderStages::VERTEX_FRAGMENT,
                    std::mem::size_of::<NebulaUniforms>(),
                ),
                texture_entry(1, wgpu::TextureSampleType::Float { filterable: false }),
                texture_entry(2, wgpu::TextureSampleType::Uint),
                uniform_entry(
                    3,
                    wgpu::ShaderStages::FRAGMENT,
                    std::mem::size_of::<OccupiedUniforms>(),
                ),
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
            pass.draw(0..BOX_VERTICES, 0..1);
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
    /// The occupied bricks' box (`OccupiedUniforms`), written once at upload.
    pub occupied: wgpu::Buffer,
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
