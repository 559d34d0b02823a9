//! The real loader behind [`Residency`]: it makes a derived volume on first use
//! ([`crate::volume::VolumeLocation::materialize`]), opens the `.vol` file and streams it, slab by slab, into a GPU texture with
//! [`GpuVolume::upload`], reporting progress and honouring cancellation between slabs.

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Instant;

use super::{LoadJob, LoadOutcome, Residency, ResidencySettings, Resident};
use crate::gpu::volume_texture::Upload;
use crate::gpu::{FrameRenderer, GpuContext, GpuVolume, RenderError};
use crate::volume::VolumeFile;

/// Residency of GPU volumes.
pub type GpuResidency = Residency<GpuVolume>;

impl Resident for GpuVolume {
    fn bytes(&self) -> u64 {
        self.bytes
    }
    fn dims(&self) -> [u32; 3] {
        self.dims
    }
}

/// A residency manager that uploads into `renderer`'s volumes on `ctx`.
pub fn gpu_residency(
    ctx: &GpuContext,
    renderer: Arc<FrameRenderer>,
    settings: ResidencySettings,
) -> GpuResidency {
    let ctx = ctx.clone();
    Residency::new(settings, move |job| load_to_gpu(&ctx, &renderer, job))
}

fn load_to_gpu(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    job: &LoadJob,
) -> LoadOutcome<GpuVolume> {
    let started = Instant::now();
    if let Err(e) = job.source.location.materialize() {
        return LoadOutcome::Failed(e);
    }
    let file = match VolumeFile::open(job.source.location.path()) {
        Ok(f) => f,
        Err(e) => return LoadOutcome::Failed(e.to_string()),
    };
    let control = job.control.clone();
    // The HUD reads the fraction; headless runs see a log line per quarter of a large load.
    let large = file.file_bytes() > 64 << 20;
    let name = job.source.name.clone();
    let quarter = AtomicU32::new(0);
    let progress = move |p: f32| {
        control.set_progress(p);
        let q = (p * 4.0) as u32;
        if large && q > quarter.fetch_max(q, Ordering::Relaxed) && q < 4 {
            log::info!("loading the volume of {name}: {} %", q * 25);
        }
    };
    let upload = Upload {
        budget_bytes: job.budget_bytes,
        progress: &progress,
        cancel: job.control.cancel_flag(),
        ..Upload::from_file(&job.source.name, &file)
    };
    match GpuVolume::upload(ctx, &renderer.volumes, upload) {
        Ok(Some(volume)) => {
            log::info!(
                "loaded {} ({:.1} MiB) in {:.2} s",
                file.path().display(),
                file.file_bytes() as f64 / (1 << 20) as f64,
                started.elapsed().as_secs_f64()
            );
            LoadOutcome::Loaded(volume)
        }
        Ok(None) => LoadOutcome::Cancelled,
        // A file error already ends with the path.
        Err(RenderError::Volume(e)) => LoadOutcome::Failed(e.to_string()),
        Err(e) => LoadOutcome::Failed(format!("{e}: {}", file.path().display())),
    }
}
