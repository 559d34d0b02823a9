//! `nebulon bench load`: a volume from page cache to a resident texture, in GB/s, beside a
//! plain memcpy of the same bytes in the same run, the peak anonymous memory while the
//! load streams, and when its coarse levels are first visible (coarse first). It runs the
//! residency's own loader twice: first with no cached coarse levels (they are computed by
//! a pass over the file, then cached), then as every later load runs, with them cached.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::rss_anon_kib;
use crate::gpu::{FrameRenderer, GpuContext, GpuVolume};
use crate::residency::loader::load_to_gpu;
use crate::residency::{LoadControl, LoadJob, LoadOutcome, ResidencySettings, VolumeSource};
use crate::volume::{Preset, VolumeFile, VolumeLocation, coarse_cache};

#[derive(Clone, Debug, Serialize)]
pub struct LoadBenchReport {
    pub adapter: String,
    pub dims: [u32; 3],
    /// The `.vol` file's size.
    pub volume_mib: f64,
    /// From the start of the load to the finished volume (coarse levels cached, as on every
    /// load after the first).
    pub load_secs: f64,
    /// From the start of the same load to its coarse levels being resident and published
    /// (drawn from the next frame on); `None` for a volume that loads in one go.
    pub first_visible_secs: Option<f64>,
    /// The first load of the file, before its coarse levels were cached: the same two
    /// times.
    pub cold_load_secs: f64,
    pub cold_first_visible_secs: Option<f64>,
    pub gb_per_s: f64,
    pub memcpy_gb_per_s: f64,
    /// Load throughput relative to memcpy.
    pub ratio: f64,
    /// Peak RssAnon during the load.
    pub peak_rss_anon_mib: f64,
    /// RssAnon just before the load.
    pub baseline_rss_anon_mib: f64,
    /// Host memory the load needed beyond the baseline and (on a CPU adapter, whose
    /// "GPU" memory is host memory) the texture itself: the staging the upload adds.
    pub extra_rss_anon_mib: f64,
    /// The texture's own bytes; on a CPU adapter (lavapipe) they live in host memory and
    /// show up in RssAnon.
    pub texture_mib: f64,
    pub cpu_adapter: bool,
}

impl LoadBenchReport {
    pub fn print_table(&self) {
        eprintln!(
            "load {}x{}x{} ({:.0} MiB) on {}\n  load   {:8.3} GB/s ({:.2} s; first visible at {}; first load of the file {:.2} s, first visible at {})\n  memcpy {:8.3} GB/s\n  ratio  {:8.3}\n  RssAnon baseline {:.0} MiB, peak {:.0} MiB, extra {:.0} MiB (texture {:.0} MiB{})",
            self.dims[0],
            self.dims[1],
            self.dims[2],
            self.volume_mib,
            self.adapter,
            self.gb_per_s,
            self.load_secs,
            secs(self.first_visible_secs),
            self.cold_load_secs,
            secs(self.cold_first_visible_secs),
            self.memcpy_gb_per_s,
            self.ratio,
            self.baseline_rss_anon_mib,
            self.peak_rss_anon_mib,
            self.extra_rss_anon_mib,
            self.texture_mib,
            if self.cpu_adapter {
                ", in host memory on this CPU adapter"
            } else {
                ""
            }
        );
    }
}

/// Generates (once, into the cache) a `size`³ volume, warms the page cache, then measures.
pub fn run(ctx: &GpuContext, size: u32) -> anyhow::Result<LoadBenchReport> {
    // A cubic preset, so `--size 512` is the thesis's 512³ (≈400 MB).
    let path = super::preset_volume(Preset::CatsEye, size)?;
    let file = VolumeFile::open(&path)?;
    // Warm the page cache: the benchmark measures cache → texture, not the disk.
    std::hint::black_box(file.stats()?);

    let renderer = FrameRenderer::new(ctx);
    let baseline = rss_anon_kib().unwrap_or(0);
    let peak = Arc::new(AtomicU64::new(baseline));
    let done = Arc::new(AtomicBool::new(false));
    let sampler = {
        let (peak, done) = (peak.clone(), done.clone());
        std::thread::Builder::new()
            .name("nebulon-rss-sampler".into())
            .spawn(move || {
                while !done.load(Ordering::Relaxed) {
                    if let Some(kib) = rss_anon_kib() {
                        peak.fetch_max(kib, Ordering::Relaxed);
                    }
                    std::thread::sleep(std::time::Duration::from_millis(2));
                }
            })?
    };
    // First as the file's first load ever, then as every later one.
    coarse_cache::forget(&path);
    let (cold_load_secs, cold_first_visible_secs, cold) = timed_load(ctx, &renderer, &path)?;
    drop(cold);
    let (load_secs, first_visible_secs, volume) = timed_load(ctx, &renderer, &path)?;
    done.store(true, Ordering::Relaxed);
    let _ = sampler.join();
    let peak_kib = peak
        .load(Ordering::Relaxed)
        .max(rss_anon_kib().unwrap_or(0));
    let texture_mib = volume.bytes as f64 / (1 << 20) as f64;
    drop(volume);

    // The same bytes through a plain memcpy into a buffer allocated (and faulted in) first.
    let voxels = file.read_voxels()?;
    let bytes = &voxels[..];
    let mut copy = vec![0u8; bytes.len()];
    copy.copy_from_slice(bytes);
    let mut memcpy = Vec::new();
    for _ in 0..3 {
        let t = Instant::now();
        copy.copy_from_slice(std::hint::black_box(bytes));
        memcpy.push(t.elapsed().as_secs_f64());
        std::hint::black_box(&copy);
    }
    let memcpy_secs = super::median(&mut memcpy);
    let gb = file.file_bytes() as f64 / 1e9;
    let cpu_adapter = ctx.adapter_info.device_type == wgpu::DeviceType::Cpu;
    Ok(LoadBenchReport {
        adapter: ctx.adapter_info.name.clone(),
        dims: file.dims(),
        volume_mib: file.file_bytes() as f64 / (1 << 20) as f64,
        load_secs,
        first_visible_secs,
        cold_load_secs,
        cold_first_visible_secs,
        gb_per_s: gb / load_secs,
        memcpy_gb_per_s: gb / memcpy_secs,
        ratio: (gb / load_secs) / (gb / memcpy_secs),
        peak_rss_anon_mib: peak_kib as f64 / 1024.0,
        baseline_rss_anon_mib: baseline as f64 / 1024.0,
        extra_rss_anon_mib: (peak_kib as f64 - baseline as f64) / 1024.0
            - if cpu_adapter { texture_mib } else { 0.0 },
        texture_mib,
        cpu_adapter,
    })
}

fn secs(s: Option<f64>) -> String {
    s.map_or_else(|| "once loaded".into(), |s| format!("{s:.3} s"))
}

/// One load of `path` through the residency's loader, as the window runs it: the seconds to
/// the finished volume, the seconds to its first published preview, and the volume.
fn timed_load(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    path: &std::path::Path,
) -> anyhow::Result<(f64, Option<f64>, GpuVolume)> {
    let job = LoadJob {
        source: VolumeSource {
            id: 0,
            name: "bench".into(),
            center_ly: glam::DVec3::ZERO,
            location: VolumeLocation::File(path.to_owned()),
        },
        control: Arc::new(LoadControl::default()),
        budget_bytes: ResidencySettings::default().budget_bytes,
    };
    let t = Instant::now();
    let first_visible = std::sync::Mutex::new(None);
    let publish = |preview: GpuVolume| {
        // Visible once the GPU has the levels: wait for the uploads as a frame would.
        let _ = ctx.submit_and_wait([]);
        let mut f = first_visible
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        f.get_or_insert(t.elapsed().as_secs_f64());
        drop(preview);
    };
    let volume = match load_to_gpu(ctx, renderer, &job, &publish) {
        LoadOutcome::Loaded(v) => v,
        LoadOutcome::Failed(e) => anyhow::bail!("{e}"),
        LoadOutcome::Cancelled => anyhow::bail!("the load was cancelled"),
    };
    ctx.submit_and_wait([])?;
    let load_secs = t.elapsed().as_secs_f64();
    let first_visible = first_visible
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    Ok((load_secs, first_visible, volume))
}
