//! `nebulon bench load`: a volume from page cache to a resident texture, in GB/s, beside a
//! plain memcpy of the same bytes in the same run, and the peak anonymous memory while the
//! load streams.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::rss_anon_kib;
use crate::gpu::volume_texture::Upload;
use crate::gpu::{FrameRenderer, GpuContext, GpuVolume};
use crate::volume::{Preset, VolumeFile};

#[derive(Clone, Debug, Serialize)]
pub struct LoadBenchReport {
    pub adapter: String,
    pub dims: [u32; 3],
    /// The `.vol` file's size.
    pub volume_mib: f64,
    pub load_secs: f64,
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
            "load {}x{}x{} ({:.0} MiB) on {}\n  load   {:8.3} GB/s ({:.2} s)\n  memcpy {:8.3} GB/s\n  ratio  {:8.3}\n  RssAnon baseline {:.0} MiB, peak {:.0} MiB, extra {:.0} MiB (texture {:.0} MiB{})",
            self.dims[0],
            self.dims[1],
            self.dims[2],
            self.volume_mib,
            self.adapter,
            self.gb_per_s,
            self.load_secs,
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
    let t = Instant::now();
    let volume = GpuVolume::upload(ctx, &renderer.volumes, Upload::from_file("bench", &file))?
        .ok_or_else(|| anyhow::anyhow!("load was cancelled"))?;
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let load_secs = t.elapsed().as_secs_f64();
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
