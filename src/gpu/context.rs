//! The one wgpu instance, adapter, device and queue that the window and the headless path
//! share. Adapter choice: `WGPU_ADAPTER_NAME` (a case-insensitive substring of the adapter
//! name) or [`AdapterPreference`]; tests prefer the CPU adapter (Mesa llvmpipe) with
//! validation on. The chosen adapter is logged.

use std::sync::Arc;

use super::RenderError;

/// Which adapter to prefer when `WGPU_ADAPTER_NAME` does not name one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AdapterPreference {
    /// A discrete or integrated GPU if there is one, else the CPU adapter.
    #[default]
    HighPerformance,
    /// The CPU adapter (llvmpipe/lavapipe): deterministic, what the tests use.
    Cpu,
}

/// A device and queue, cheap to clone.
#[derive(Clone, Debug)]
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter_info: Arc<wgpu::AdapterInfo>,
    /// Set when the device is lost: why, as the driver said.
    lost: Arc<std::sync::Mutex<Option<String>>>,
}

impl GpuContext {
    /// Submits `commands` and blocks until the GPU has finished all work so far (headless
    /// frames, benchmarks, and the upload between slabs, whose staging it frees).
    pub fn submit_and_wait(
        &self,
        commands: impl IntoIterator<Item = wgpu::CommandBuffer>,
    ) -> Result<(), RenderError> {
        self.queue.submit(commands);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| RenderError::Device(e.to_string()))
    }

    /// A headless context.
    pub fn new_headless(preference: AdapterPreference) -> Result<Self, RenderError> {
        Self::new_headless_with(preference, wgpu::InstanceFlags::default().with_env())
    }

    /// A headless context with explicit instance flags (tests turn validation on).
    pub fn new_headless_with(
        preference: AdapterPreference,
        flags: wgpu::InstanceFlags,
    ) -> Result<Self, RenderError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        desc.backends = default_backends();
        desc.flags = flags;
        let instance = wgpu::Instance::new(desc);
        Self::with_instance(instance, preference, None)
    }

    /// A context whose adapter can present to `surface`.
    pub fn with_instance(
        instance: wgpu::Instance,
        preference: AdapterPreference,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Self, RenderError> {
        let adapter = pollster::block_on(pick_adapter(&instance, preference, surface))?;
        let info = adapter.get_info();
        log::info!(
            "GPU adapter: {} ({:?}, {:?}, driver {} {})",
            info.name,
            info.device_type,
            info.backend,
            info.driver,
            info.driver_info
        );
        let limits = wgpu::Limits {
            // Volumes want the biggest 3D textures the adapter has; the residency manager
            // halves any volume that is still larger.
            max_texture_dimension_3d: adapter.limits().max_texture_dimension_3d,
            max_buffer_size: adapter.limits().max_buffer_size,
            ..wgpu::Limits::downlevel_defaults()
        }
        .using_resolution(adapter.limits());
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("GpuContext::device"),
            required_features: wgpu::Features::empty(),
            required_limits: limits,
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        let lost = Arc::new(std::sync::Mutex::new(None));
        let lost_in_callback = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            log::error!("GPU device lost ({reason:?}): {message}");
            if let Ok(mut l) = lost_in_callback.lock() {
                *l = Some(format!("{reason:?}: {message}"));
            }
        });
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
            adapter_info: Arc::new(info),
            lost,
        })
    }

    /// Why the device was lost, once it has been (nothing drawn with it will appear).
    pub fn lost_reason(&self) -> Option<String> {
        self.lost.lock().ok().and_then(|l| l.clone())
    }

    /// The largest 3D texture edge this device accepts.
    pub fn max_texture_dimension_3d(&self) -> u32 {
        self.device.limits().max_texture_dimension_3d
    }
}

fn default_backends() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY)
}

async fn pick_adapter(
    instance: &wgpu::Instance,
    preference: AdapterPreference,
    surface: Option<&wgpu::Surface<'_>>,
) -> Result<wgpu::Adapter, RenderError> {
    let adapters = instance.enumerate_adapters(default_backends()).await;
    let usable: Vec<wgpu::Adapter> = adapters
        .into_iter()
        .filter(|a| surface.is_none_or(|s| a.is_surface_supported(s)))
        .collect();
    let names: Vec<String> = usable.iter().map(|a| a.get_info().name).collect();
    log::debug!("GPU adapters available: {names:?}");

    if let Ok(wanted) = std::env::var("WGPU_ADAPTER_NAME") {
        let wanted_lc = wanted.to_lowercase();
        return usable
            .into_iter()
            .find(|a| a.get_info().name.to_lowercase().contains(&wanted_lc))
            .ok_or(RenderError::AdapterNotFound {
                wanted,
                available: names,
            });
    }
    let rank = |a: &wgpu::Adapter| {
        let cpu = a.get_info().device_type == wgpu::DeviceType::Cpu;
        match (preference, cpu) {
            (AdapterPreference::Cpu, true) | (AdapterPreference::HighPerformance, false) => 0,
            _ => 1,
        }
    };
    usable
        .into_iter()
        .min_by_key(rank)
        .ok_or(RenderError::NoAdapter)
}
