//! Everything that touches the device: one GPU context ([`context`]), the raycaster's
//! pipelines and resident volumes ([`volume_renderer`], drawing what
//! [`crate::raymarch`] builds), volume upload ([`volume_texture`]), deep-sky sprites
//! ([`points`]) and headless frames ([`target`]). The window and `nebulon shot` both draw
//! through [`FrameRenderer`], so a screenshot is the same bytes as the window.

pub mod context;
pub mod points;
pub mod target;
pub mod volume_renderer;
pub mod volume_texture;

pub use context::{AdapterPreference, GpuContext};
pub use volume_renderer::{Draw, GpuLevel, GpuVolume, VolumeRenderer};

use crate::view::Camera;

/// Everything that can go wrong on the GPU side.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no GPU adapter found. Install a Vulkan driver; for the CPU one (Mesa lavapipe): \
         apt-get install mesa-vulkan-drivers libvulkan1"
    )]
    NoAdapter,
    #[error("no GPU adapter matches WGPU_ADAPTER_NAME={wanted:?}; available: {available:?}")]
    AdapterNotFound {
        wanted: String,
        available: Vec<String>,
    },
    #[error("GPU device error: {0}")]
    Device(String),
    #[error("GPU readback failed: {0}")]
    Readback(String),
    /// A volume file could not be read while it streamed in (e.g. it shrank).
    #[error(transparent)]
    Volume(#[from] crate::volume::VolumeError),
}

/// What differs between Nebulon's render pipelines; everything else is shared: `vs_main` /
/// `fs_main` of one module, no depth, and additive blending (emission adds up, SPEC §3).
pub(crate) struct AdditivePipeline<'a> {
    pub label: &'a str,
    pub layout: &'a wgpu::PipelineLayout,
    pub shader: &'a wgpu::ShaderModule,
    pub format: wgpu::TextureFormat,
    pub primitive: wgpu::PrimitiveState,
    pub buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
}

impl AdditivePipeline<'_> {
    pub fn create(&self, device: &wgpu::Device) -> wgpu::RenderPipeline {
        let additive = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(self.label),
            layout: Some(self.layout),
            vertex: wgpu::VertexState {
                module: self.shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: self.buffers,
            },
            primitive: self.primitive,
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: self.shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: self.format,
                    blend: Some(wgpu::BlendState {
                        color: additive,
                        alpha: wgpu::BlendComponent::REPLACE,
                    }),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    }
}

/// The pixel format of every frame: linear 8-bit, no sRGB transfer (SPEC §3).
pub const FRAME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The sprites of a frame: deep-sky objects drawn as points.
#[derive(Clone, Copy, Debug)]
pub struct Sprites<'a> {
    pub camera: &'a Camera,
    pub size: [u32; 2],
    pub instances: &'a [points::PointInstance],
}

/// Draws a frame: clear to black, then deep-sky sprites and every nebula, additively.
/// Shared by the window and the headless path.
#[derive(Debug)]
pub struct FrameRenderer {
    pub volumes: VolumeRenderer,
    pub points: points::PointRenderer,
}

impl FrameRenderer {
    pub fn new(ctx: &GpuContext) -> Self {
        Self {
            volumes: VolumeRenderer::new(&ctx.device),
            points: points::PointRenderer::new(&ctx.device),
        }
    }

    /// Records the frame into `encoder`, targeting `view` of `format`.
    pub fn render(
        &self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        format: wgpu::TextureFormat,
        draws: &[Draw<'_>],
        sprites: Option<Sprites<'_>>,
    ) {
        self.volumes.prepare(&ctx.queue, draws);
        let sprite_count = sprites.map_or(0, |s| {
            self.points
                .prepare(&ctx.device, &ctx.queue, s.camera, s.size, s.instances)
        });
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("FrameRenderer::pass"),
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
        self.points
            .draw(&ctx.device, &mut pass, format, sprite_count);
        self.volumes.draw(&ctx.device, &mut pass, format, draws);
    }
}
