//! The one wgpu instance, adapter, device and queue that the window and the headless path
//! share. Adapter choice: `WGPU_ADAPTER_NAME` (a case-insensitive substring of the adapter
//! name) or [`AdapterPreference`]; tests prefer the CPU adapter (Mesa llvmpipe) with
//! validation on. The chosen adapter is logged.
//!
//! Every GPU failure is a message, never a panic: [`GpuContext::scoped`] runs a piece of
//! work (a frame, a volume upload) inside wgpu error scopes and returns what they caught
//! as a [`RenderError`]; an error outside every scope, which wgpu's default handler would
//! panic on, is recorded and returned by the next [`GpuContext::check`] (or scope); a lost
//! device is recorded by its callback and fails everything after it. Sizes beyond the
//! device's limits are refused before anything is created ([`GpuContext::check_frame_size`]).

use std::sync::{Arc, Mutex, PoisonError};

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
    lost: Arc<Mutex<Option<String>>>,
    /// Errors that no error scope caught, oldest first, until [`Self::check`] takes them.
    uncaptured: Arc<Mutex<Uncaptured>>,
}

/// The errors no scope caught since the last check: the first few in full, then a count.
#[derive(Debug, Default)]
struct Uncaptured {
    messages: Vec<String>,
    dropped: usize,
}

/// How many uncaptured errors are kept word for word (a broken frame repeats its error
/// every frame; the first ones say what went wrong).
const UNCAPTURED_KEPT: usize = 4;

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
            .map_err(|e| RenderError::Device(e.to_string()))?;
        self.check_lost()
    }

    /// Runs `work` inside error scopes (validation, out of memory, internal) on this
    /// thread and returns the first error they caught, naming what was `during`; a lost
    /// device, or an error no scope caught since the last check, fails it too. Scopes
    /// belong to the calling thread (wgpu's `std` feature), so the volume loader's thread
    /// and the render thread each see only their own errors.
    pub fn scoped<T, E: From<RenderError>>(
        &self,
        during: &str,
        work: impl FnOnce() -> Result<T, E>,
    ) -> Result<T, E> {
        // Popped in the reverse order; a panic in `work` drops (pops) them in that order.
        let out_of_memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let internal = self.device.push_error_scope(wgpu::ErrorFilter::Internal);
        let result = work();
        let caught = [internal.pop(), validation.pop(), out_of_memory.pop()];
        // On a lost device every call fails; the loss is the one thing worth saying.
        self.check_lost()?;
        if let Some(e) = caught.into_iter().find_map(pollster::block_on) {
            return Err(RenderError::Gpu {
                during: during.to_owned(),
                message: e.to_string(),
            }
            .into());
        }
        self.check()?;
        result
    }

    /// Fails when the device is lost, or when an error outside every scope happened since
    /// the last check (returned once).
    pub fn check(&self) -> Result<(), RenderError> {
        self.check_lost()?;
        let mut uncaptured = self
            .uncaptured
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        if uncaptured.messages.is_empty() {
            return Ok(());
        }
        let Uncaptured { messages, dropped } = std::mem::take(&mut *uncaptured);
        let mut message = messages.join("\n");
        if dropped > 0 {
            message.push_str(&format!("\n(and {dropped} more errors)"));
        }
        Err(RenderError::Gpu {
            during: "work outside a checked operation".to_owned(),
            message,
        })
    }

    fn check_lost(&self) -> Result<(), RenderError> {
        match self.lost_reason() {
            Some(why) => Err(RenderError::DeviceLost(why)),
            None => Ok(()),
        }
    }

    /// Refuses a frame of `size` pixels beyond this device's limits, naming the limit:
    /// both sides within `max_texture_dimension_2d`, and its readback buffer (rows padded
    /// to 256 bytes) within `max_buffer_size`.
    pub fn check_frame_size(&self, size: [u32; 2]) -> Result<(), RenderError> {
        let limits = self.device.limits();
        let [w, h] = size;
        let what = || format!("a frame of {w}x{h} pixels");
        let max_2d = limits.max_texture_dimension_2d;
        if w > max_2d || h > max_2d {
            return Err(RenderError::BeyondLimit {
                what: what(),
                limit: "max_texture_dimension_2d",
                value: max_2d.into(),
            });
        }
        let padded_row =
            (u64::from(w) * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT.into());
        if padded_row * u64::from(h) > limits.max_buffer_size {
            return Err(RenderError::BeyondLimit {
                what: format!(
                    "{} ({} bytes to read back)",
                    what(),
                    padded_row * u64::from(h)
                ),
                limit: "max_buffer_size",
                value: limits.max_buffer_size,
            });
        }
        Ok(())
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
        let lost = Arc::new(Mutex::new(None));
        let lost_in_callback = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            log::error!("GPU device lost ({reason:?}): {message}");
            *lost_in_callback
                .lock()
                .unwrap_or_else(PoisonError::into_inner) = Some(format!("{reason:?}: {message}"));
        });
        // wgpu's default handler panics on an error no scope caught; this one records it
        // for the next check instead.
        let uncaptured = Arc::new(Mutex::new(Uncaptured::default()));
        let uncaptured_in_handler = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            log::error!("GPU error outside a checked operation: {e}");
            let mut u = uncaptured_in_handler
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            if u.messages.len() < UNCAPTURED_KEPT {
                u.messages.push(e.to_string());
            } else {
                u.dropped += 1;
            }
        }));
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
            adapter_info: Arc::new(info),
            lost,
            uncaptured,
        })
    }

    /// Why the device was lost, once it has been (nothing drawn with it will appear).
    pub fn lost_reason(&self) -> Option<String> {
        self.lost
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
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
