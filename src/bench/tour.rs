//! `nebulon bench render --tour FILE`: the GPU time of every frame along a tour, through
//! the same headless residency and renderer as `nebulon tour`, as percentiles.

use serde::Serialize;

use super::percentile;
use crate::gpu::GpuContext;
use crate::tour::Timeline;
use crate::universe::{Headless, Universe};

/// Per-frame GPU times along a tour.
#[derive(Debug, Serialize)]
pub struct TourBenchReport {
    pub tour: String,
    pub adapter: String,
    pub size: [u32; 2],
    pub frames: usize,
    pub p50_ms: f64,
    pub p90_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
    pub loads: u64,
    pub unloads: u64,
}

impl TourBenchReport {
    pub fn print_table(&self) {
        eprintln!(
            "tour {} at {}x{} on {}: {} frames, p50 {:.2} ms, p90 {:.2} ms, p99 {:.2} ms, max {:.2} ms; {} loads, {} unloads",
            self.tour,
            self.size[0],
            self.size[1],
            self.adapter,
            self.frames,
            self.p50_ms,
            self.p90_ms,
            self.p99_ms,
            self.max_ms,
            self.loads,
            self.unloads
        );
    }
}

/// Times every frame of `timeline` at `fps` frames per second of tour time.
pub fn run(
    ctx: &GpuContext,
    universe: &Universe,
    name: &str,
    timeline: &Timeline,
    size: [u32; 2],
    fps: f64,
) -> anyhow::Result<TourBenchReport> {
    let mut headless = Headless::new(universe, ctx, size);
    let mut times = Vec::new();
    for i in 0..timeline.frame_count(fps) {
        let f = timeline.at(i as f64 / fps);
        times.push(headless.time_frame(&f.camera, |id| {
            f.settings.render_settings(universe.catalog_intensity(id))
        })?);
    }
    times.sort_by(f64::total_cmp);
    let c = headless.residency().status().counters;
    Ok(TourBenchReport {
        tour: name.to_owned(),
        adapter: ctx.adapter_info.name.clone(),
        size,
        frames: times.len(),
        p50_ms: percentile(&times, 0.5),
        p90_ms: percentile(&times, 0.9),
        p99_ms: percentile(&times, 0.99),
        max_ms: percentile(&times, 1.0),
        loads: c.loads_completed,
        unloads: c.unloads,
    })
}
