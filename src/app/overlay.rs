//! egui on top of the 3D view, in the same encoder and on the same device: the HUD, the
//! help overlay and the search box ([`super::hud`] draws them; this module runs egui's
//! pass, uploads its textures and buffers, and paints into the frame).

use winit::window::Window;

use super::hud::{self, HudModel, Search};
use crate::gpu::GpuContext;

pub struct Overlay {
    ctx: egui::Context,
    state: egui_winit::State,
    renderer: egui_wgpu::Renderer,
}

/// One frame of egui, tessellated and ready to paint.
pub struct OverlayFrame {
    jobs: Vec<egui::ClippedPrimitive>,
    textures: egui::TexturesDelta,
    screen: egui_wgpu::ScreenDescriptor,
}

impl Overlay {
    pub fn new(window: &Window, ctx: &GpuContext, format: wgpu::TextureFormat) -> Self {
        let egui_ctx = egui::Context::default();
        egui_ctx.set_fonts(hud::fonts());
        let state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            window,
            Some(window.scale_factor() as f32),
            None,
            Some(ctx.device.limits().max_texture_dimension_2d as usize),
        );
        let renderer =
            egui_wgpu::Renderer::new(&ctx.device, format, egui_wgpu::RendererOptions::default());
        Self {
            ctx: egui_ctx,
            state,
            renderer,
        }
    }

    /// Lets egui see a window event; true when egui used it (a click on the HUD).
    pub fn on_window_event(&mut self, window: &Window, event: &winit::event::WindowEvent) -> bool {
        self.state.on_window_event(window, event).consumed
    }

    /// Runs egui's pass for this frame's HUD.
    pub fn run(
        &mut self,
        window: &Window,
        size: [u32; 2],
        model: &HudModel,
        (show_hud, show_help): (bool, bool),
        search: &mut Search,
    ) -> OverlayFrame {
        let raw = self.state.take_egui_input(window);
        let full = self.ctx.run_pass(raw, |ctx| {
            hud::draw(ctx, model, show_hud, show_help, search);
        });
        self.state
            .handle_platform_output(window, full.platform_output);
        OverlayFrame {
            jobs: self.ctx.tessellate(full.shapes, full.pixels_per_point),
            textures: full.textures_delta,
            screen: egui_wgpu::ScreenDescriptor {
                size_in_pixels: size,
                pixels_per_point: full.pixels_per_point,
            },
        }
    }

    /// Records the overlay over `view` (loading what is there); returns egui's own command
    /// buffers, to be submitted before `encoder`.
    pub fn paint(
        &mut self,
        gpu: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        frame: OverlayFrame,
    ) -> Vec<wgpu::CommandBuffer> {
        for (id, deltas) in &frame.textures.set {
            for delta in deltas {
                self.renderer
                    .update_texture(&gpu.device, &gpu.queue, *id, delta);
            }
        }
        let extra = self.renderer.update_buffers(
            &gpu.device,
            &gpu.queue,
            encoder,
            &frame.jobs,
            &frame.screen,
        );
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("Window::egui_pass"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Load,
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            self.renderer.render(&mut pass, &frame.jobs, &frame.screen);
        }
        for id in &frame.textures.free {
            self.renderer.free_texture(id);
        }
        extra
    }
}
