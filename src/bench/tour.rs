//! `nebulon bench render --tour FILE`: the GPU time of every frame along a tour, through
//! the same headless residency and renderer as `nebulon tour`, as percentiles.
//!
//! With `--adaptive` ([`run_adaptive`]) every frame goes through the frame budget, the
//! window's controller and layer ([`BudgetedVolumes`]). Clock: the moving parts of the
//! tour are sampled at `--fps` as without it (frame `i` at `i / fps`); each `wait` step
//! (a hold longer than 0) is played as the window would show it, frame after frame on a
//! simulated clock that advances by each frame's measured time, so the image refines
//! there. `rest_frames` counts the frames at least 1 s into a wait, `rest_max_diff_255` is
//! their largest channel difference from the full-resolution direct render (`nebulon
//! shot`) of the same pose. Every frame counts in the percentiles.

use serde::Serialize;

use super::percentile;
use crate::gpu::GpuContext;
use crate::gpu::layer::BudgetedVolumes;
use crate::tour::{Command, Timeline, Tour};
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
    let mut headless = Headless::new(universe, ctx, size)?;
    let mut times = Vec::new();
    for i in 0..timeline.frame_count(fps) {
        let f = timeline.at(i as f64 / fps);
        times.push(headless.time_frame(&f.camera, |id| {
            f.settings.render_settings(universe.catalog_intensity(id))
        })?);
    }
    Ok(TourBenchReport::of(name, ctx, size, times, &headless))
}

impl TourBenchReport {
    /// The percentiles of `times` (ms, any order) and `headless`'s load counters.
    fn of(
        name: &str,
        ctx: &GpuContext,
        size: [u32; 2],
        mut times: Vec<f64>,
        headless: &Headless<'_>,
    ) -> Self {
        times.sort_by(f64::total_cmp);
        let c = headless.residency().status().counters;
        Self {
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
        }
    }
}

/// [`TourBenchReport`] of frames through the frame budget, with how the rests came out.
#[derive(Debug, Serialize)]
pub struct AdaptiveTourReport {
    #[serde(flatten)]
    pub frames: TourBenchReport,
    pub budget_ms: f64,
    /// Frames at least 1 s into a `wait`.
    pub rest_frames: usize,
    /// Their largest channel difference from the direct full-resolution frame.
    pub rest_max_diff_255: u8,
    /// The smallest scale any frame used.
    pub min_scale: f64,
    /// The frames that marched a coarser step than the true one, and the coarsest factor.
    pub coarse_step_frames: usize,
    pub max_step_factor: u32,
    /// How well the cost model predicted the frames it planned: the median and the 90th
    /// percentile over frames of |measured / predicted − 1| (the first, uncalibrated
    /// frame left out), and the model at the end.
    pub prediction_error_p50: f64,
    pub prediction_error_p90: f64,
    pub model: crate::view::budget::CostModel,
    /// The refinement tile edges the rests used.
    pub tiles_px: Vec<u32>,
    /// The rest frames whose refinement had completed, and their largest channel
    /// difference from the direct frame (the others still show scaled tiles).
    pub rest_complete_frames: usize,
    pub rest_complete_max_diff_255: u8,
}

impl AdaptiveTourReport {
    pub fn print_table(&self) {
        self.frames.print_table();
        eprintln!(
            "adaptive, budget {:.0} ms: {} rest frames (max diff {} / 255 from the direct frame; {} complete, max diff {} / 255), smallest scale {:.3}, {} frames at a coarser step (up to ×{}), tiles {:?} px",
            self.budget_ms,
            self.rest_frames,
            self.rest_max_diff_255,
            self.rest_complete_frames,
            self.rest_complete_max_diff_255,
            self.min_scale,
            self.coarse_step_frames,
            self.max_step_factor,
            self.tiles_px
        );
        eprintln!(
            "cost model: |measured / predicted - 1| p50 {:.2}, p90 {:.2}; fixed {:.2} ms, {:.3e} ms per weighted sample, a composite pixel {:.4} samples",
            self.prediction_error_p50,
            self.prediction_error_p90,
            self.model.fixed_ms,
            self.model.ms_per_sample.unwrap_or(f64::NAN),
            self.model.composite_ratio
        );
    }
}

/// The tour times the adaptive bench draws, in order, each with how long it has rested
/// (`Some(secs into its wait)`), given each frame's measured time by `frame`.
fn play(
    tour: &Tour,
    timeline: &Timeline,
    fps: f64,
    mut frame: impl FnMut(f64, Option<f64>) -> anyhow::Result<f64>,
) -> anyhow::Result<()> {
    let waits: Vec<(f64, f64)> = tour
        .steps()
        .iter()
        .enumerate()
        .filter(
            |(_, s)| matches!(s.command, Command::Wait { duration_secs } if duration_secs > 0.0),
        )
        .filter_map(|(i, _)| timeline.step_span(i))
        .collect();
    let n = timeline.frame_count(fps);
    let (mut i, mut w) = (0, 0);
    loop {
        let grid = (i < n).then(|| i as f64 / fps);
        match waits.get(w) {
            Some(&(start, end)) if grid.is_none_or(|t| t >= start) => {
                let mut t = start;
                while t < end {
                    // At least 1 ms a frame: the simulated clock always advances.
                    t += frame(t, Some(t - start))?.max(1.0) / 1e3;
                }
                while i < n && (i as f64 / fps) < end {
                    i += 1;
                }
                w += 1;
            }
            _ => match grid {
                Some(t) => {
                    frame(t, None)?;
                    i += 1;
                }
                None => return Ok(()),
            },
        }
    }
}

/// Plays `timeline` through the frame budget (see the module docs for the clock).
pub fn run_adaptive(
    ctx: &GpuContext,
    universe: &Universe,
    (name, tour, timeline): (&str, &Tour, &Timeline),
    size: [u32; 2],
    fps: f64,
    budget_ms: f64,
) -> anyhow::Result<AdaptiveTourReport> {
    let mut headless = Headless::new(universe, ctx, size)?;
    // The Milky Way's glow as the window draws it: its refreshes spread over frames.
    headless.set_glow(true);
    headless.set_glow_refresh(crate::gpu::galaxy::Refresh::Spread);
    let mut budgeted = BudgetedVolumes::new(budget_ms);
    let mut times = Vec::new();
    let (mut rest_frames, mut rest_max_diff_255, mut min_scale) = (0, 0u8, 1.0f64);
    let (mut coarse_step_frames, mut max_step_factor) = (0, 1);
    let (mut errors, mut tiles_px) = (Vec::new(), Vec::new());
    let (mut rest_complete_frames, mut rest_complete_max_diff_255) = (0, 0u8);
    let mut reference: Option<(String, image::RgbaImage)> = None;
    play(tour, timeline, fps, |t, rested| {
        let f = timeline.at(t);
        let settings = |id| f.settings.render_settings(universe.catalog_intensity(id));
        let rest = rested.is_some_and(|r| r >= 1.0);
        let (ms, layer, image) =
            headless.budgeted_frame(&mut budgeted, &f.camera, settings, rest)?;
        times.push(ms);
        log::debug!(
            "t {t:.3} s, rested {rested:?}: {:?}, {ms:.1} ms (predicted {:?}), {:?}, {:?}",
            layer.plan,
            budgeted.budget.predicted_ms(),
            budgeted.budget.planned(),
            budgeted.budget.model
        );
        if let Some(p) = budgeted.budget.predicted_ms().filter(|p| *p > 0.0) {
            errors.push((ms / p - 1.0).abs());
        }
        if let crate::view::budget::LayerPlan::Refine { from: 0, tile, .. } = layer.plan {
            tiles_px.push(tile);
        }
        if let crate::view::budget::LayerPlan::Scaled { scale, .. } = layer.plan {
            min_scale = min_scale.min(scale);
        }
        let step_factor = layer.plan.step_factor();
        coarse_step_frames += usize::from(step_factor > 1);
        max_step_factor = max_step_factor.max(step_factor);
        if let Some(image) = image {
            rest_frames += 1;
            let pose = format!("{:?} {:?}", f.camera, f.settings);
            if reference.as_ref().is_none_or(|(p, _)| *p != pose) {
                reference = Some((pose, headless.render(&f.camera, settings, false)?));
            }
            let (_, direct) = reference.as_ref().expect("set above");
            let d = max_diff(&image, direct);
            log::debug!(
                "rest frame at t {t:.3} s: {:?}, max diff {d} / 255",
                layer.plan
            );
            rest_max_diff_255 = rest_max_diff_255.max(d);
            if budgeted.status().complete() {
                rest_complete_frames += 1;
                rest_complete_max_diff_255 = rest_complete_max_diff_255.max(d);
            }
        }
        Ok(ms)
    })?;
    errors.sort_by(f64::total_cmp);
    Ok(AdaptiveTourReport {
        frames: TourBenchReport::of(name, ctx, size, times, &headless),
        budget_ms: budgeted.budget.budget_ms(),
        rest_frames,
        rest_max_diff_255,
        min_scale,
        coarse_step_frames,
        max_step_factor,
        prediction_error_p50: percentile(&errors, 0.5),
        prediction_error_p90: percentile(&errors, 0.9),
        model: budgeted.budget.model,
        tiles_px,
        rest_complete_frames,
        rest_complete_max_diff_255,
    })
}

/// The largest channel difference of two images of one size.
fn max_diff(a: &image::RgbaImage, b: &image::RgbaImage) -> u8 {
    a.as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap_or(0)
}
