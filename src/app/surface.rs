//! The window and its wgpu surface: creation (one device for the surface, the renderer and
//! egui), a linear 8-bit format so the window shows the bytes a screenshot writes,
//! resizing, and acquiring a frame, where a lost or outdated surface is reconfigured and
//! the frame skipped.

use std::sync::Arc;

use anyhow::anyhow;
use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

use crate::gpu::{AdapterPreference, GpuContext};

/// The window, its surface and how the surface is configured.
pub struct WindowSurface {
    pub window: Arc<Window>,
    pub surface: wgpu::Surface<'static>,
    pub config: wgpu::SurfaceConfiguration,
    /// The surface can be copied from (script captures read the presented pixels).
    pub capture_supported: bool,
}

impl WindowSurface {
    /// Opens a `size` window and the GPU context that presents to it.
    pub fn open(
        event_loop: &ActiveEventLoop,
        size: [u32; 2],
    ) -> anyhow::Result<(Self, GpuContext)> {
        let window = Arc::new(
            event_loop.create_window(
                Window::default_attributes()
                    .with_title("Nebulon")
                    .with_inner_size(PhysicalSize::new(size[0], size[1])),
            )?,
        );
        let mut desc = wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(
            event_loop.owned_display_handle(),
        ));
        if desc.backends.is_empty() {
            desc.backends = wgpu::Backends::PRIMARY;
        }
        let instance = wgpu::Instance::new(desc);
        let surface = instance.create_surface(window.clone())?;
        let ctx = GpuContext::with_instance(
            instance,
            AdapterPreference::HighPerformance,
            Some(&surface),
        )?;
        let caps = surface.get_capabilities(&ctx.adapter);
        // A linear 8-bit format, so the window shows the bytes a screenshot writes.
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| {
                matches!(
                    f,
                    wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Rgba8Unorm
                )
            })
            .or_else(|| caps.formats.iter().copied().find(|f| !f.is_srgb()))
            .ok_or_else(|| {
                anyhow!(
                    "the window surface offers no linear format: {:?}",
                    caps.formats
                )
            })?;
        let inner = window.inner_size();
        let mut config = surface
            .get_default_config(&ctx.adapter, inner.width.max(1), inner.height.max(1))
            .ok_or_else(|| anyhow!("the adapter cannot present to this window"))?;
        config.format = format;
        config.present_mode = wgpu::PresentMode::AutoVsync;
        let capture_supported = caps.usages.contains(wgpu::TextureUsages::COPY_SRC);
        if capture_supported {
            config.usage |= wgpu::TextureUsages::COPY_SRC;
        }
        surface.configure(&ctx.device, &config);
        log::info!(
            "window {}x{} on {} ({format:?})",
            config.width,
            config.height,
            ctx.adapter_info.name
        );
        let this = Self {
            window,
            surface,
            config,
            capture_supported,
        };
        Ok((this, ctx))
    }

    pub fn format(&self) -> wgpu::TextureFormat {
        self.config.format
    }

    /// The surface size in physical pixels.
    pub fn size(&self) -> [u32; 2] {
        [self.config.width, self.config.height]
    }

    /// Nothing can be drawn: zero-sized or minimised.
    pub fn hidden(&self) -> bool {
        let [w, h] = self.size();
        w == 0 || h == 0 || self.window.is_minimized().unwrap_or(false)
    }

    pub fn resize(&mut self, ctx: &GpuContext, size: PhysicalSize<u32>) {
        if size.width > 0 && size.height > 0 {
            self.config.width = size.width;
            self.config.height = size.height;
            self.surface.configure(&ctx.device, &self.config);
        }
    }

    /// This frame's texture; `None` when the frame is to be skipped (a lost or outdated
    /// surface is reconfigured for the next one).
    pub fn acquire(&self, ctx: &GpuContext) -> anyhow::Result<Option<wgpu::SurfaceTexture>> {
        match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Ok(Some(t)),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&ctx.device, &self.config);
                Ok(None)
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                Ok(None)
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                Err(anyhow!("the window surface failed validation"))
            }
        }
    }
}
