//! The frame budget's GPU half: volumes render into an offscreen layer, not straight into
//! the frame, and the layer is composited onto the frame additively after the sprites
//! (`shaders/composite.wgsl`). [`BudgetedVolumes`] runs the pure controller
//! ([`crate::view::budget::FrameBudget`]) for the window and the adaptive tour bench alike:
//! while the scene changes, volumes render at a scale of the frame into [`VolumeLayer`]'s
//! scaled texture (drawn with a viewport of the scaled size, upsampled bilinearly); while
//! it rests, full-resolution tiles (scissor rectangles) fill its full texture until the
//! image is exact. A scaled frame's rays march the plan's step factor (1 but at the
//! smallest scale); refined tiles march the true step.
//!
//! Exactness: emission adds into `Rgba8Unorm`, whose blend rounds each sum to the 1/255
//! grid and clamps to 1. Adding a grid value to a sum commutes with that rounding, and
//! clamping a sum of non-negative terms in steps equals clamping it once, so volumes drawn
//! into a cleared layer and the layer added onto the sprites give the same bytes as the
//! volumes drawn onto the sprites (the `nebulon shot` path), as long as the composite
//! reads texels exactly — which it does for refined tiles and for a scale of 1.

use std::hash::{DefaultHasher, Hash, Hasher};

use super::binding::{bind_group, frame_texture, texture_entry, uniform_buffer, uniform_entry};
use super::{Draw, FRAME_FORMAT, FrameRenderer, GpuContext, PipelineSpec, Pipelines};
use crate::view::budget::{
    BudgetStatus, Footprint, FrameBudget, LayerPlan, composite_rect, tile_grid, tile_rects,
};

pub const SHADER_SOURCE: &str = include_str!("../../shaders/composite.wgsl");

/// Keep in sync with `struct Composite` in composite.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CompositeUniforms {
    pub frame_size: [u32; 2],
    /// The used corner of the scaled texture.
    pub src_size: [u32; 2],
    pub tile: u32,
    pub tiles_x: u32,
    /// Tiles (row-major) that read the full-resolution texture.
    pub refined: u32,
    pub _pad: u32,
}

const _: () = assert!(std::mem::size_of::<CompositeUniforms>() == 32);

/// The composite's shader, layout and pipelines (one per frame format, made on first use).
#[derive(Debug)]
pub struct Compositor {
    pipelines: Pipelines<wgpu::TextureFormat>,
}

impl Compositor {
    pub fn new(device: &wgpu::Device) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("Compositor::shader"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        });
        let texture = |binding| {
            texture_entry(
                binding,
                wgpu::TextureSampleType::Float { filterable: false },
                wgpu::TextureViewDimension::D2,
            )
        };
        let entries = [
            uniform_entry::<CompositeUniforms>(0, wgpu::ShaderStages::FRAGMENT),
            texture(1),
            texture(2),
        ];
        Self {
            pipelines: Pipelines::new(device, "Compositor", shader, &entries),
        }
    }

    fn pipeline(&self, device: &wgpu::Device, format: wgpu::TextureFormat) -> wgpu::RenderPipeline {
        self.pipelines.get(device, format, || PipelineSpec {
            label: "Compositor::pipeline",
            format,
            primitive: wgpu::PrimitiveState::default(),
            buffers: &[],
            constants: Vec::new(),
            // The layer's alpha is the opacity of its dark nebulae (0 where there are
            // none, which adds exactly as before).
            over: true,
        })
    }

    /// Adds `layer` onto the target of `pass` (of `format`), inside `rect` (`[x, y, w,
    /// h]`: where the layer is not zero).
    pub fn draw(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        format: wgpu::TextureFormat,
        (layer, rect): (&VolumeLayer, [u32; 4]),
    ) {
        let [x, y, w, h] = rect;
        pass.set_scissor_rect(x, y, w, h);
        pass.set_pipeline(&self.pipeline(device, format));
        pass.set_bind_group(0, &layer.bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// The offscreen volume layer of one frame size: a scaled texture (its used corner is
/// `src_size`) and a full-resolution one, both `Rgba8Unorm`, with the composite's uniforms.
#[derive(Debug)]
pub struct VolumeLayer {
    pub size: [u32; 2],
    scaled: wgpu::TextureView,
    full: wgpu::TextureView,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl VolumeLayer {
    pub fn new(ctx: &GpuContext, compositor: &Compositor, size: [u32; 2]) -> Self {
        let [w, h] = size.map(|s| s.max(1));
        let texture = |label| {
            frame_texture(ctx, label, [w, h], wgpu::TextureUsages::TEXTURE_BINDING)
                .create_view(&Default::default())
        };
        let scaled = texture("VolumeLayer::scaled");
        let full = texture("VolumeLayer::full");
        let uniforms = uniform_buffer::<CompositeUniforms>(&ctx.device, "VolumeLayer::uniforms");
        let bind_group = bind_group(
            &ctx.device,
            "VolumeLayer::bind_group",
            &compositor.pipelines.bind_group_layout,
            &[
                uniforms.as_entire_binding(),
                wgpu::BindingResource::TextureView(&scaled),
                wgpu::BindingResource::TextureView(&full),
            ],
        );
        Self {
            size: [w, h],
            scaled,
            full,
            uniforms,
            bind_group,
        }
    }

    /// A pass into one of the layer's textures with the volumes of `draws`.
    fn volume_pass(
        ctx: &GpuContext,
        renderer: &FrameRenderer,
        encoder: &mut wgpu::CommandEncoder,
        (target, clear): (&wgpu::TextureView, bool),
        draws: &[Draw<'_>],
        mut clip: impl FnMut(&mut wgpu::RenderPass<'_>) -> bool,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("VolumeLayer::pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: if clear {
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
        while clip(&mut pass) {
            renderer
                .volumes
                .draw(&ctx.device, &mut pass, FRAME_FORMAT, draws);
        }
    }
}

/// The scene identity the controller compares between frames: the size, and per draw its
/// uniform bytes, pass and the texture of the level it samples, in an order-independent form.
pub fn scene_key(size: [u32; 2], draws: &[Draw<'_>]) -> Vec<u8> {
    let mut per_draw: Vec<Vec<u8>> = draws
        .iter()
        .map(|d| {
            let mut bytes = bytemuck::bytes_of(&d.view.uniforms).to_vec();
            let mut h = DefaultHasher::new();
            d.level().texture.hash(&mut h);
            d.view.pass.hash(&mut h);
            bytes.extend_from_slice(&h.finish().to_le_bytes());
            bytes
        })
        .collect();
    per_draw.sort();
    let mut key: Vec<u8> = size.iter().flat_map(|s| s.to_le_bytes()).collect();
    key.extend(per_draw.concat());
    key
}

/// What [`BudgetedVolumes::record`] did this frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerFrame {
    pub plan: LayerPlan,
    /// Where the layer must be composited (`[x, y, w, h]`); `None`: nothing to add.
    pub composite: Option<[u32; 4]>,
}

/// The frame budget applied to a frame's volumes: the controller and its layer. The window
/// and `bench render --tour --adaptive` each own one.
#[derive(Debug)]
pub struct BudgetedVolumes {
    pub budget: FrameBudget,
    layer: Option<VolumeLayer>,
    /// The used corner of the scaled texture (the last scaled frame's size).
    scaled_size: [u32; 2],
    /// The full texture holds the resting scene's refined tiles (else the scaled texture
    /// holds the whole image, possibly at scale 1).
    full_valid: bool,
}

impl BudgetedVolumes {
    pub fn new(budget_ms: f64) -> Self {
        Self {
            budget: FrameBudget::new(budget_ms),
            layer: None,
            scaled_size: [1, 1],
            full_valid: false,
        }
    }

    pub fn status(&self) -> BudgetStatus {
        self.budget.status()
    }

    /// The layer to composite this frame and where (after [`Self::record`]).
    pub fn composite(&self, frame: &LayerFrame) -> Option<(&VolumeLayer, [u32; 4])> {
        Some((self.layer.as_ref()?, frame.composite?))
    }

    /// Plans this `size` frame from its full-resolution `draws` and records its layer
    /// passes into `encoder`; `draws_at` gives the draws for a scaled viewport. Call
    /// [`FrameBudget::observe`] with the frame's time afterwards.
    pub fn record<'a>(
        &mut self,
        ctx: &GpuContext,
        renderer: &FrameRenderer,
        encoder: &mut wgpu::CommandEncoder,
        size: [u32; 2],
        draws: &[Draw<'a>],
        draws_at: impl FnOnce([u32; 2]) -> Vec<Draw<'a>>,
    ) -> LayerFrame {
        // A dusty draw's samples weigh what they cost (its stars' τ loads).
        let footprints: Vec<Footprint> = draws
            .iter()
            .map(|d| match d.dusty() {
                Some((_, lighting)) => d.view.dusty_footprint(lighting.uniforms.star_count),
                None => d.view.footprint(),
            })
            .collect();
        let plan = self.budget.plan(&scene_key(size, draws), size, &footprints);
        if draws.is_empty() {
            return LayerFrame {
                plan,
                composite: None,
            };
        }
        if self.layer.as_ref().is_none_or(|l| l.size != size) {
            self.layer = Some(VolumeLayer::new(ctx, &renderer.compositor, size));
        }
        let layer = self.layer.as_ref().expect("made above");
        // The resting scene's tile edge (what `refined` counts in); any covers the frame
        // when every tile is refined.
        let tile = self.budget.tile_px();
        let [tiles_x, rows] = tile_grid(size, tile);
        let mut uniforms = CompositeUniforms {
            frame_size: size,
            src_size: size,
            tile,
            tiles_x,
            refined: tiles_x * rows,
            _pad: 0,
        };
        match plan {
            LayerPlan::Scaled {
                size: scaled,
                step_factor,
                ..
            } => {
                let mut scaled_draws = if scaled == size {
                    draws.to_vec()
                } else {
                    draws_at(scaled)
                };
                for d in &mut scaled_draws {
                    d.view = d.view.with_step_factor(step_factor);
                }
                renderer.volumes.prepare(&ctx.queue, &scaled_draws);
                let mut once = true;
                let target = (&layer.scaled, true);
                VolumeLayer::volume_pass(ctx, renderer, encoder, target, &scaled_draws, |p| {
                    p.set_viewport(0.0, 0.0, scaled[0] as f32, scaled[1] as f32, 0.0, 1.0);
                    std::mem::take(&mut once)
                });
                uniforms.src_size = scaled;
                uniforms.refined = 0;
                self.scaled_size = scaled;
                self.full_valid = false;
            }
            LayerPlan::Refine { from, to, tile, .. } => {
                renderer.volumes.prepare(&ctx.queue, draws);
                let mut rects = tile_rects(size, tile, from, to).into_iter();
                let target = (&layer.full, from == 0);
                VolumeLayer::volume_pass(ctx, renderer, encoder, target, draws, |p| {
                    rects.next().is_some_and(|[x, y, w, h]| {
                        p.set_scissor_rect(x, y, w, h);
                        true
                    })
                });
                uniforms.src_size = self.scaled_size;
                uniforms.refined = to;
                self.full_valid = true;
            }
            LayerPlan::Full => {
                uniforms.src_size = self.scaled_size;
                if !self.full_valid {
                    uniforms.refined = 0;
                }
            }
        }
        ctx.queue
            .write_buffer(&layer.uniforms, 0, bytemuck::bytes_of(&uniforms));
        let scale = f64::from(uniforms.src_size[0]) / f64::from(size[0].max(1));
        LayerFrame {
            plan,
            composite: composite_rect(&footprints, size, scale),
        }
    }
}
