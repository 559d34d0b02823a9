//! The frame budget, with no device: [`FrameBudget`] picks each frame's volume-layer plan
//! so that the frame holds a time budget (default [`DEFAULT_BUDGET_MS`]). The window and
//! `nebulon bench render --tour --adaptive` drive the same controller.
//!
//! It is predictive: each frame's draws give a [`Footprint`] each (their box's rectangle
//! on screen and the samples a ray through it takes), so a frame's cost is known *before*
//! it is drawn, up to the [`CostModel`]'s three constants (`fixed + k · (samples + r ·
//! composite pixels)`, the samples each weighted by what one costs in its draw's shader,
//! [`Footprint::cost_per_sample`]), which are learned online from measured frame times. A
//! pose far from the last one (a tour sampled every 2 s) therefore gets a scale fitted to
//! its own content on its first frame.
//!
//! While the scene changes, volumes render into a layer at a scale of the window's pixels
//! per axis ([`LayerPlan::Scaled`], between [`MIN_SCALE`] and 1). When a frame's scene
//! equals the last one (same bytes of every draw's uniforms and the same volumes, same
//! size), the image refines: full-resolution tiles in row-major order, as many per frame as
//! the budget allows ([`LayerPlan::Refine`]), until every tile is exact ([`LayerPlan::Full`]).
//! The tile's edge is chosen once at the start of a rest: the largest of [`TILE_SIZES_PX`]
//! whose costliest tile fits the budget (a tile is the least a refining frame draws).
//!
//! A scene too costly even at [`MIN_SCALE`] turns a second knob: the ray's step, coarsened
//! by a power of two up to [`MAX_STEP_FACTOR`] (`step_factor` of [`LayerPlan::Scaled`]),
//! chosen from the same model (a fixed-step ray's samples scale as 1 / step, see
//! [`Footprint::coarsened`]). Only moving frames use it: refinement always marches the
//! true step, so the image at rest is still exact.

/// The default frame budget (30 frames a second).
pub const DEFAULT_BUDGET_MS: f64 = 33.0;
/// The budgets a user may set.
pub const BUDGET_RANGE_MS: (f64, f64) = (5.0, 1000.0);
/// The coarsest layer scale, per axis.
pub const MIN_SCALE: f64 = 1.0 / 16.0;
/// The coarsest step a moving frame marches, as a multiple of the true step. At
/// [`MIN_SCALE`] a layer pixel covers 16 × 16 window pixels, so the volume is already seen
/// through a 16-pixel blur; 16 steps per true step keep a ray through a 256-voxel box (its
/// default step one voxel) at 16 samples, one per layer pixel's width across the box, and
/// with the scale's 256 a frame's samples drop by up to 4096. ×8 was the limit until the
/// Merope Nebula was lit by 12 of the Pleiades (issue 28): inside its box at ×8 and
/// 1/16 a frame took 60–71 ms on lavapipe, over twice the budget, since a dusty sample
/// there reads 12 stars' optical depths; at ×16 the same frames take 50–56 ms.
pub const MAX_STEP_FACTOR: u32 = 16;
/// The edge of the largest refinement tile, in window pixels.
pub const TILE_PX: u32 = 64;
/// The refinement tile edges a rest may use, largest first: it takes the first whose
/// costliest tile the model predicts to fit the budget, else the last. Below 8 px the
/// per-tile work is a few hundred rays, and a frame's fixed part dominates anyway.
pub const TILE_SIZES_PX: [u32; 4] = [TILE_PX, 32, 16, 8];

/// A budget in milliseconds, clamped into [`BUDGET_RANGE_MS`]; a non-finite one gives the
/// default.
pub fn clamp_budget_ms(ms: f64) -> f64 {
    if ms.is_finite() {
        ms.clamp(BUDGET_RANGE_MS.0, BUDGET_RANGE_MS.1)
    } else {
        DEFAULT_BUDGET_MS
    }
}

/// Where one nebula's box falls on a viewport, and the work per pixel there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// `[x0, y0, x1, y1]` in pixels of the viewport it was computed for (it may reach
    /// beyond the viewport).
    pub rect_px: [f64; 4],
    /// Estimated ray samples (steps or cells) per pixel, on average over the rectangle.
    pub samples_per_px: f64,
    /// The work peaks in the middle and falls to 0 at the edges (`(1 - u²)(1 - v²)` with
    /// `u, v ∈ [-1, 1]` across the rectangle: chords through a box seen from outside are
    /// longest through its middle); else it is uniform (the camera is inside the box).
    pub centred: bool,
    /// The ray marches a fixed step, so its samples scale as 1 / step (false for `exact`,
    /// which walks the cells whatever the step).
    pub fixed_step: bool,
    /// What one sample costs in the draw's shader, in samples of the emission march (eight
    /// texel loads and a trilinear blend): 1 there, more for the dusty march
    /// ([`crate::raymarch::gpu_data::dusty_sample_cost`]). [`Self::samples_in`] counts
    /// weighted samples, so one coefficient prices every draw.
    pub cost_per_sample: f64,
}

/// The samples a ray takes whatever its length (entry, exit, the first sample): the part
/// of [`Footprint::samples_per_px`] a coarser step does not divide.
pub const RAY_BASE_SAMPLES: f64 = 1.0;

impl Footprint {
    /// The same footprint marched with the step times `factor` (≥ 1): a fixed-step ray's
    /// samples beyond [`RAY_BASE_SAMPLES`] divide by `factor`.
    pub fn coarsened(&self, factor: u32) -> Self {
        let factor = f64::from(factor.max(1));
        let mut out = *self;
        if self.fixed_step && factor > 1.0 {
            let base = self.samples_per_px.min(RAY_BASE_SAMPLES);
            out.samples_per_px = base + (self.samples_per_px - base) / factor;
        }
        out
    }

    /// The estimated samples of the pixels of `rect_px` (same viewport), each weighted by
    /// [`Self::cost_per_sample`].
    pub fn samples_in(&self, rect_px: [f64; 4]) -> f64 {
        let [x0, y0, x1, y1] = self.rect_px;
        let total = (x1 - x0).max(0.0)
            * (y1 - y0).max(0.0)
            * self.samples_per_px
            * self.cost_per_sample.max(0.0);
        if total <= 0.0 {
            return 0.0;
        }
        // The fraction of the work in [a, b] of the span [lo, hi], per axis.
        let fraction = |lo: f64, hi: f64, a: f64, b: f64| {
            let (a, b) = (a.max(lo), b.min(hi));
            if b <= a {
                return 0.0;
            }
            if !self.centred {
                return (b - a) / (hi - lo);
            }
            let u = |x: f64| 2.0 * (x - lo) / (hi - lo) - 1.0;
            let f = |u: f64| u - u * u * u / 3.0;
            (f(u(b)) - f(u(a))) * 0.75
        };
        total * fraction(x0, x1, rect_px[0], rect_px[2]) * fraction(y0, y1, rect_px[1], rect_px[3])
    }
}

/// What compositing one pixel of the layer costs, in emission samples, before the model
/// has measured it ([`CostModel`] learns its own ratio): four texel loads, half of an
/// emission sample's eight.
pub const COMPOSITE_SAMPLES_PER_PX: f64 = 0.5;

/// The pixels (`[x, y, w, h]`) of a `size` frame the layer can add to: the footprints'
/// bounding rectangle, widened by two texels of a layer at `scale` for the bilinear
/// upsampling (outside it the layer is zero, so compositing only there is exact). `None`
/// when no footprint is on screen.
pub fn composite_rect(footprints: &[Footprint], size: [u32; 2], scale: f64) -> Option<[u32; 4]> {
    let margin = 2.0 / scale.max(MIN_SCALE) + 1.0;
    let [w, h] = size.map(f64::from);
    let r = footprints.iter().fold([w, h, 0.0, 0.0], |r, f| {
        let q = f.rect_px;
        [
            r[0].min(q[0]),
            r[1].min(q[1]),
            r[2].max(q[2]),
            r[3].max(q[3]),
        ]
    });
    let x0 = (r[0] - margin).floor().clamp(0.0, w);
    let y0 = (r[1] - margin).floor().clamp(0.0, h);
    let x1 = (r[2] + margin).ceil().clamp(0.0, w);
    let y1 = (r[3] + margin).ceil().clamp(0.0, h);
    (x1 > x0 && y1 > y0).then(|| [x0, y0, x1 - x0, y1 - y0].map(|v| v as u32))
}

/// The composite's pixels of a rectangle.
fn composite_px(rect: Option<[u32; 4]>) -> f64 {
    rect.map_or(0.0, |[_, _, w, h]| f64::from(w) * f64::from(h))
}

/// The estimated samples of every footprint inside `rect_px`.
pub fn samples_in(footprints: &[Footprint], rect_px: [f64; 4]) -> f64 {
    footprints.iter().map(|f| f.samples_in(rect_px)).sum()
}

/// The estimated samples of every footprint on a `size` viewport, its rays marched with
/// the step times `step_factor`.
fn samples_on(footprints: &[Footprint], size: [u32; 2], step_factor: u32) -> f64 {
    let screen = [0.0, 0.0, f64::from(size[0]), f64::from(size[1])];
    footprints
        .iter()
        .map(|f| f.coarsened(step_factor).samples_in(screen))
        .sum()
}

/// A frame's work in the two units [`CostModel`] prices apart.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Work {
    /// Ray samples, weighted ([`Footprint::samples_in`]).
    pub samples: f64,
    /// Pixels the composite covers.
    pub composite_px: f64,
}

impl Work {
    pub fn rays(samples: f64) -> Self {
        Self {
            samples,
            composite_px: 0.0,
        }
    }
}

/// Frame time ≈ `fixed_ms + ms_per_sample · (samples + composite_ratio · pixels)`: a
/// composite pixel costs `composite_ratio` weighted samples. `fixed_ms` comes from frames
/// without work (and is bounded by every frame's time). `ms_per_sample` follows the frames
/// with work as an exponential average in the log domain with each step clamped (one odd
/// frame moves it by at most the square root of [`CostModel::MAX_STEP`]). The ratio is
/// learned from how the relative error varies with the composite's share of a frame's
/// work (a common error moves `ms_per_sample`, one that grows with the share moves the
/// ratio), within [`CostModel::RATIO_RANGE`]: frames whose share does not vary leave it
/// alone, so neither coefficient drifts where the frames cannot tell them apart, and a
/// costly ray is never priced at nothing. Non-finite or negative measurements are ignored,
/// so the model never holds NaN.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CostModel {
    pub fixed_ms: f64,
    /// `None` until a frame with work was measured.
    pub ms_per_sample: Option<f64>,
    /// Weighted samples a composite pixel costs.
    pub composite_ratio: f64,
    /// The running mean and variance of the composite's share of a frame's work.
    share_mean: f64,
    share_var: f64,
}

impl Default for CostModel {
    fn default() -> Self {
        Self {
            fixed_ms: 0.0,
            ms_per_sample: None,
            composite_ratio: COMPOSITE_SAMPLES_PER_PX,
            share_mean: 0.0,
            share_var: 0.0,
        }
    }
}

impl CostModel {
    /// The largest factor one measurement counts for against the prediction (its square
    /// root: the largest factor one step moves `ms_per_sample` by).
    pub const MAX_STEP: f64 = 4.0;
    /// The composite ratios the model allows: a composite pixel (four texel loads, no
    /// march) from 1/256 of an emission sample to 4.
    pub const RATIO_RANGE: (f64, f64) = (1.0 / 256.0, 4.0);
    /// The largest factor one step moves the ratio by.
    const RATIO_STEP: f64 = 2.0;
    /// Below this much work a frame counts as empty (it measures `fixed_ms`).
    const EMPTY: f64 = 1.0;

    /// What a composite pixel costs, in ms.
    pub fn ms_per_composite_px(&self) -> f64 {
        self.ms_per_sample.unwrap_or(0.0) * self.composite_ratio
    }

    pub fn predict_ms(&self, work: Work) -> Option<f64> {
        Some(self.fixed_ms + self.ms_per_sample? * self.weighted(work))
    }

    fn weighted(&self, work: Work) -> f64 {
        work.samples + self.composite_ratio * work.composite_px
    }

    /// Learns from one frame that did `work` and took `ms`.
    pub fn observe(&mut self, work: Work, ms: f64) {
        let finite = |v: f64| v.is_finite() && v >= 0.0;
        if !(finite(ms) && finite(work.samples) && finite(work.composite_px)) {
            return;
        }
        if work.samples + work.composite_px < Self::EMPTY {
            self.fixed_ms = 0.7 * self.fixed_ms + 0.3 * ms;
            return;
        }
        // Any frame bounds the fixed part: one odd empty frame cannot hold it high.
        self.fixed_ms = self.fixed_ms.min(ms);
        // At least a tenth of the frame is attributed to its work: an overestimated fixed
        // part must not make the work look free.
        let y = (ms - self.fixed_ms).max(0.1 * ms).max(1e-9);
        let weighted = self.weighted(work).max(1e-9);
        let share = self.composite_ratio * work.composite_px / weighted;
        let Some(old) = self.ms_per_sample else {
            self.ms_per_sample = Some(y / weighted);
            self.share_mean = share;
            return;
        };
        // The ratio: the log error's regression on the share's deviation from its mean.
        let error = (y / (old * weighted))
            .ln()
            .clamp(-Self::MAX_STEP.ln(), Self::MAX_STEP.ln());
        let d = share - self.share_mean;
        self.share_mean = 0.8 * self.share_mean + 0.2 * share;
        self.share_var = 0.8 * self.share_var + 0.2 * d * d;
        let step = (error * d / (self.share_var + 0.05)).clamp(-1.0, 1.0) * Self::RATIO_STEP.ln();
        if step.is_finite() {
            let (lo, hi) = Self::RATIO_RANGE;
            self.composite_ratio = (self.composite_ratio * step.exp()).clamp(lo, hi);
        }
        let k = y / self.weighted(work).max(1e-9);
        let step = (k / old).clamp(1.0 / Self::MAX_STEP, Self::MAX_STEP);
        self.ms_per_sample = Some(old * step.sqrt());
    }
}

/// What the volume layer does this frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LayerPlan {
    /// Render the volumes at `size` (`scale` of the window per axis), their rays marched
    /// with the step times `step_factor` (1, or a power of two up to [`MAX_STEP_FACTOR`]
    /// at [`MIN_SCALE`]), into the scaled layer and composite it, upsampled.
    Scaled {
        scale: f64,
        size: [u32; 2],
        step_factor: u32,
    },
    /// Render full-resolution tiles `from..to` (row-major, `tile` px, one of
    /// [`TILE_SIZES_PX`], the same for the whole rest) of `total` into the full-resolution
    /// layer (tile 0 clears it); tiles `< to` show it, the rest the scaled layer.
    Refine {
        from: u32,
        to: u32,
        total: u32,
        tile: u32,
    },
    /// Every tile is exact: composite the full-resolution layer only.
    Full,
}

impl LayerPlan {
    /// The step factor the plan's rays march with (1: the true step; refinement always).
    pub fn step_factor(&self) -> u32 {
        match *self {
            Self::Scaled { step_factor, .. } => step_factor,
            Self::Refine { .. } | Self::Full => 1,
        }
    }
}

/// The `tile`-px tiles of a `size` frame: (columns, rows).
pub fn tile_grid(size: [u32; 2], tile: u32) -> [u32; 2] {
    size.map(|s| s.max(1).div_ceil(tile.max(1)))
}

/// The pixel rectangles (`[x, y, w, h]`) covering `tile`-px tiles `from..to` of a `size`
/// frame, in row-major order: at most three (a partial first row, whole rows, a partial
/// last row).
pub fn tile_rects(size: [u32; 2], tile: u32, from: u32, to: u32) -> Vec<[u32; 4]> {
    let tile = tile.max(1);
    let [cols, _] = tile_grid(size, tile);
    let mut out = Vec::new();
    let mut t = from;
    while t < to {
        let (row, col) = (t / cols, t % cols);
        // Whole rows at once when starting a row; else the rest of this row.
        let end = if col == 0 && to - t >= cols {
            t + (to - t) / cols * cols
        } else {
            to.min((row + 1) * cols)
        };
        let (end_row, end_col) = ((end - 1) / cols, (end - 1) % cols);
        let x0 = col * tile;
        let x1 = ((end_col + 1) * tile).min(size[0]);
        let y0 = row * tile;
        let y1 = ((end_row + 1) * tile).min(size[1]);
        let x1 = if end_row > row { size[0] } else { x1 };
        out.push([x0, y0, x1 - x0, y1 - y0]);
        t = end;
    }
    out
}

/// Where the controller stands, for the HUD and the bench.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct BudgetStatus {
    pub budget_ms: f64,
    /// The scale of the last scaled frame (1 at rest once refined).
    pub scale: f64,
    /// The step factor of the last scaled frame (1 at rest once refined).
    pub step_factor: u32,
    /// (tiles refined, tiles) while the scene rests; `None` while it moves.
    pub refined: Option<(u32, u32)>,
}

impl BudgetStatus {
    /// The HUD's line.
    pub fn line(&self) -> String {
        let state = match self.refined {
            Some((done, total)) if done >= total => "full".to_owned(),
            Some((done, total)) => format!("refining {} %", done * 100 / total.max(1)),
            None if self.step_factor > 1 => {
                format!("scale {:.2} step ×{}", self.scale, self.step_factor)
            }
            None => format!("scale {:.2}", self.scale),
        };
        format!("budget {:.0} ms · {state}", self.budget_ms)
    }

    /// The image is exact (every tile at full resolution).
    pub fn complete(&self) -> bool {
        self.refined.is_some_and(|(d, t)| d >= t)
    }
}

/// The controller. Call [`Self::plan`] before each frame and [`Self::observe`] with its
/// measured time after it.
#[derive(Clone, Debug)]
pub struct FrameBudget {
    budget_ms: f64,
    pub model: CostModel,
    /// The scene of the last planned frame, and its size.
    scene: Option<(Vec<u8>, [u32; 2])>,
    /// Tiles refined of the resting scene (`None`: the scene moved).
    refined: Option<u32>,
    scale: f64,
    step_factor: u32,
    /// The resting scene's tile edge (chosen on its first refining frame).
    tile_px: u32,
    /// The work of the last planned frame (what `observe` attributes its time to), and
    /// the model's prediction of its time when it was planned.
    planned: Work,
    predicted_ms: Option<f64>,
}

impl FrameBudget {
    /// The scale of a frame before anything was measured.
    const FIRST_SCALE: f64 = 0.25;

    pub fn new(budget_ms: f64) -> Self {
        Self {
            budget_ms: clamp_budget_ms(budget_ms),
            model: CostModel::default(),
            scene: None,
            refined: None,
            scale: Self::FIRST_SCALE,
            step_factor: 1,
            tile_px: TILE_PX,
            planned: Work::default(),
            predicted_ms: None,
        }
    }

    pub fn budget_ms(&self) -> f64 {
        self.budget_ms
    }

    /// The work of the last planned frame, by the estimate.
    pub fn planned(&self) -> Work {
        self.planned
    }

    /// The model's prediction of the last planned frame's time, made when it was planned
    /// (`None` before calibration).
    pub fn predicted_ms(&self) -> Option<f64> {
        self.predicted_ms
    }

    /// The edge of the refinement tiles of the resting scene (the last rest's while the
    /// scene moves).
    pub fn tile_px(&self) -> u32 {
        self.tile_px
    }

    fn set_planned(&mut self, work: Work) {
        self.planned = work;
        self.predicted_ms = self.model.predict_ms(work);
    }

    pub fn status(&self) -> BudgetStatus {
        let total = self.scene.as_ref().map_or(1, |(_, s)| {
            let [c, r] = tile_grid(*s, self.tile_px);
            c * r
        });
        let complete = self.status_complete(total);
        BudgetStatus {
            budget_ms: self.budget_ms,
            scale: if complete { 1.0 } else { self.scale },
            step_factor: if complete { 1 } else { self.step_factor },
            refined: self.refined.map(|d| (d.min(total), total)),
        }
    }

    fn status_complete(&self, total: u32) -> bool {
        self.refined.is_some_and(|d| d >= total)
    }

    /// This frame's plan for a `size` window whose scene is `scene` (any bytes that change
    /// whenever the image would) and whose draws cover `footprints` (at `size`).
    pub fn plan(&mut self, scene: &[u8], size: [u32; 2], footprints: &[Footprint]) -> LayerPlan {
        let resting = self
            .scene
            .as_ref()
            .is_some_and(|(s, sz)| s == scene && *sz == size);
        if !resting {
            self.scene = Some((scene.to_vec(), size));
            self.refined = None;
            return self.plan_scaled(size, footprints);
        }
        let composite = composite_px(composite_rect(footprints, size, self.scale));
        if self.refined.is_none() {
            // The rest starts: its tile edge, kept until the scene moves.
            self.tile_px = self.tile_for(footprints, size, composite);
        }
        let tile = self.tile_px;
        let [cols, rows] = tile_grid(size, tile);
        let total = cols * rows;
        let from = *self.refined.get_or_insert(0);
        if from >= total {
            self.set_planned(Work {
                samples: 0.0,
                composite_px: composite,
            });
            return LayerPlan::Full;
        }
        // As many tiles as the budget holds, at least one.
        let allowance = self.ray_allowance(composite);
        let mut to = from;
        let mut samples = 0.0;
        while to < total {
            let next = tile_samples(footprints, cols, tile, to);
            if to > from && samples + next > allowance {
                break;
            }
            samples += next;
            to += 1;
        }
        self.refined = Some(to);
        self.set_planned(Work {
            samples,
            composite_px: composite,
        });
        LayerPlan::Refine {
            from,
            to,
            total,
            tile,
        }
    }

    /// The largest of [`TILE_SIZES_PX`] whose costliest tile fits the budget beside a
    /// composite of `composite` pixels; the smallest when none does, [`TILE_PX`] before
    /// calibration.
    fn tile_for(&self, footprints: &[Footprint], size: [u32; 2], composite: f64) -> u32 {
        if self.model.ms_per_sample.is_none() {
            return TILE_PX;
        }
        let allowance = self.ray_allowance(composite);
        let fits = |tile: u32| {
            let [cols, rows] = tile_grid(size, tile);
            (0..cols * rows).all(|t| tile_samples(footprints, cols, tile, t) <= allowance)
        };
        let smallest = TILE_SIZES_PX[TILE_SIZES_PX.len() - 1];
        TILE_SIZES_PX
            .into_iter()
            .find(|&t| fits(t))
            .unwrap_or(smallest)
    }

    /// The weighted samples a frame may march within the budget beside a composite of
    /// `composite` pixels (0 before calibration: a quarter of a frame's worth is a guess
    /// the first measurement corrects).
    fn ray_allowance(&self, composite: f64) -> f64 {
        let Some(k) = self.model.ms_per_sample else {
            return 0.0;
        };
        // Never less than a quarter of the budget: a fixed part near the budget must not
        // stall refinement.
        let ms = (self.budget_ms - self.model.fixed_ms).max(0.25 * self.budget_ms);
        ((ms - self.model.ms_per_composite_px() * composite) / k).max(0.0)
    }

    fn plan_scaled(&mut self, size: [u32; 2], footprints: &[Footprint]) -> LayerPlan {
        let full = samples_on(footprints, size, 1);
        // The composite's pixels, at the margin of a scale of 1/2 (they vary little).
        let composite = composite_px(composite_rect(footprints, size, 0.5));
        let allowance = self.ray_allowance(composite);
        let (scale, step_factor) = if full <= 0.0 {
            (1.0, 1)
        } else if self.model.ms_per_sample.is_none() {
            (Self::FIRST_SCALE, 1)
        } else {
            let scale = (allowance / full).sqrt();
            if scale >= MIN_SCALE {
                (scale.min(1.0), 1)
            } else {
                (
                    MIN_SCALE,
                    Self::step_factor_for(footprints, size, allowance),
                )
            }
        };
        let scaled = size.map(|s| ((f64::from(s) * scale).round() as u32).clamp(1, s.max(1)));
        self.scale = scale;
        self.step_factor = step_factor;
        self.set_planned(Work {
            samples: samples_on(footprints, size, step_factor) * scale * scale,
            composite_px: composite_px(composite_rect(footprints, size, scale)),
        });
        if scaled == size {
            // A full-resolution frame is already exact: nothing to refine.
            self.tile_px = TILE_PX;
            let [c, r] = tile_grid(size, TILE_PX);
            self.refined = Some(c * r);
        }
        LayerPlan::Scaled {
            scale,
            size: scaled,
            step_factor,
        }
    }

    /// The smallest power-of-two step factor whose samples at [`MIN_SCALE`] fit
    /// `allowance`; [`MAX_STEP_FACTOR`] when none does, unless a coarser step saves nothing
    /// (every ray walks cells), which leaves the true step.
    fn step_factor_for(footprints: &[Footprint], size: [u32; 2], allowance: f64) -> u32 {
        let at = |f| samples_on(footprints, size, f) * MIN_SCALE * MIN_SCALE;
        let mut f = 1;
        while f < MAX_STEP_FACTOR && at(f) > allowance {
            f *= 2;
        }
        if at(f) < at(1) { f } else { 1 }
    }

    /// The measured time of the frame last planned.
    pub fn observe(&mut self, ms: f64) {
        self.model.observe(self.planned, ms);
    }
}

/// The weighted samples of tile `t` (row-major, `tile` px, `cols` a row).
fn tile_samples(footprints: &[Footprint], cols: u32, tile: u32, t: u32) -> f64 {
    let (x, y) = (f64::from(t % cols * tile), f64::from(t / cols * tile));
    let s = f64::from(tile);
    samples_in(footprints, [x, y, x + s, y + s])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic renderer: `fixed` ms, `per_sample` ms per sample marched (each weighted
    /// by its draw's `cost_per_sample`, the renderer's truth), `per_px` ms per pixel of the
    /// footprints' bounding rectangle on screen (its composite; the model's rectangle has
    /// a margin, so the two differ a little).
    #[derive(Clone, Copy)]
    struct Renderer {
        fixed: f64,
        per_sample: f64,
        per_px: f64,
    }

    /// 4 ms fixed plus 2e-6 ms per sample marched; a free composite.
    const RENDERER: Renderer = Renderer {
        fixed: 4.0,
        per_sample: 2e-6,
        per_px: 0.0,
    };

    fn true_ms(plan: &LayerPlan, footprints: &[Footprint], size: [u32; 2]) -> f64 {
        true_ms_of(RENDERER, plan, footprints, size)
    }

    fn true_ms_of(r: Renderer, plan: &LayerPlan, footprints: &[Footprint], size: [u32; 2]) -> f64 {
        let screen = [0.0, 0.0, f64::from(size[0]), f64::from(size[1])];
        let samples = match *plan {
            LayerPlan::Scaled {
                size: s,
                step_factor,
                ..
            } => {
                // A ray of n samples at the true step takes 1 + (n - 1) / f at f times it
                // (exact rays walk cells: unchanged).
                let marched: f64 = footprints
                    .iter()
                    .map(|fp| {
                        let n = fp.samples_per_px;
                        let spp = if fp.fixed_step {
                            1.0 + (n - 1.0) / f64::from(step_factor)
                        } else {
                            n
                        };
                        Footprint {
                            samples_per_px: spp,
                            ..*fp
                        }
                        .samples_in(screen)
                    })
                    .sum();
                marched * f64::from(s[0] * s[1]) / f64::from(size[0] * size[1])
            }
            LayerPlan::Refine { from, to, tile, .. } => tile_rects(size, tile, from, to)
                .iter()
                .map(|r| {
                    let r = r.map(f64::from);
                    samples_in(footprints, [r[0], r[1], r[0] + r[2], r[1] + r[3]])
                })
                .sum(),
            LayerPlan::Full => 0.0,
        };
        let bounds = footprints
            .iter()
            .fold([f64::MAX, f64::MAX, 0.0, 0.0], |b, f| {
                let q = f.rect_px;
                [
                    b[0].min(q[0]),
                    b[1].min(q[1]),
                    b[2].max(q[2]),
                    b[3].max(q[3]),
                ]
            });
        let clip = |v: f64, hi: u32| v.clamp(0.0, f64::from(hi));
        let px = (clip(bounds[2], size[0]) - clip(bounds[0], size[0])).max(0.0)
            * (clip(bounds[3], size[1]) - clip(bounds[1], size[1])).max(0.0);
        r.fixed + r.per_sample * samples + r.per_px * px
    }

    fn scene(samples_per_px: f64) -> Vec<Footprint> {
        vec![Footprint {
            rect_px: [100.0, 50.0, 1000.0, 650.0],
            samples_per_px,
            centred: true,
            fixed_step: true,
            cost_per_sample: 1.0,
        }]
    }

    const SIZE: [u32; 2] = [1280, 720];

    /// One moving frame (a new scene key each time); its plan and true time.
    fn moving(b: &mut FrameBudget, i: u32, fp: &[Footprint]) -> (LayerPlan, f64) {
        moving_on(RENDERER, b, i, fp)
    }

    fn moving_on(r: Renderer, b: &mut FrameBudget, i: u32, fp: &[Footprint]) -> (LayerPlan, f64) {
        let plan = b.plan(&i.to_le_bytes(), SIZE, fp);
        let ms = true_ms_of(r, &plan, fp, SIZE);
        b.observe(ms);
        (plan, ms)
    }

    /// A 33 ms budget calibrated by ten moving frames of `fp` at their true times.
    fn calibrated(fp: &[Footprint]) -> FrameBudget {
        let mut b = FrameBudget::new(33.0);
        for i in 0..10 {
            moving(&mut b, i, fp);
        }
        b
    }

    /// Plays the resting scene `fp` until its plan is `Full`, each frame observed at its
    /// true time; `each` sees every frame before that (its index from 0, the plan, its ms,
    /// the budget after it). Returns the frames played, the `Full` one included.
    fn rest_until_full(
        b: &mut FrameBudget,
        fp: &[Footprint],
        max_frames: u32,
        mut each: impl FnMut(u32, &LayerPlan, f64, &FrameBudget),
    ) -> u32 {
        for frame in 0..max_frames {
            let plan = b.plan(b"rest", SIZE, fp);
            let ms = true_ms(&plan, fp, SIZE);
            b.observe(ms);
            if plan == LayerPlan::Full {
                return frame + 1;
            }
            each(frame, &plan, ms, b);
        }
        panic!("not refined after {max_frames} frames");
    }

    #[test]
    fn converges_to_the_budget_while_moving() {
        let mut b = FrameBudget::new(33.0);
        // 540k px × 300 samples × 2e-6 ms ≈ 324 ms at full resolution.
        let fp = scene(300.0);
        let mut last = 0.0;
        for i in 0..20 {
            last = moving(&mut b, i, &fp).1;
        }
        assert!((last - 33.0).abs() < 2.0, "settled at {last} ms");
        let LayerPlan::Scaled { scale, .. } = b.plan(b"x", SIZE, &fp) else {
            panic!("moving frames are scaled");
        };
        assert!(scale > MIN_SCALE && scale < 1.0, "{scale}");
    }

    #[test]
    fn a_ten_times_costlier_scene_keeps_the_budget_on_its_first_frame() {
        let mut b = FrameBudget::new(33.0);
        let cheap = scene(30.0);
        for i in 0..20 {
            moving(&mut b, i, &cheap);
        }
        let (_, first) = moving(&mut b, 100, &scene(300.0));
        assert!(first < 33.0 * 1.2, "first costly frame took {first} ms");
        // And back: the cheap scene gets its larger scale at once.
        let (plan, ms) = moving(&mut b, 101, &cheap);
        assert!(ms < 33.0 * 1.2 && ms > 33.0 * 0.6, "{ms} ms, {plan:?}");
    }

    #[test]
    fn at_rest_refines_to_full_resolution_within_the_budget() {
        let fp = scene(300.0);
        let mut b = calibrated(&fp);
        let mut covered = 0;
        rest_until_full(&mut b, &fp, 60, |frame, plan, ms, _| match *plan {
            LayerPlan::Refine {
                from,
                to,
                total,
                tile,
            } => {
                assert_eq!(from, covered, "tiles follow on");
                covered = to;
                // A 64-px tile of this scene fits the budget several times over.
                assert_eq!((total, tile), (20 * 12, TILE_PX));
                assert!(ms < 33.0 * 1.2, "refining frame {frame}: {ms} ms");
            }
            LayerPlan::Full => unreachable!("rest_until_full stops there"),
            LayerPlan::Scaled { .. } => assert_eq!(frame, 0, "only the first is scaled"),
        });
        assert_eq!(covered, 240);
        assert!(b.status().complete());
        assert_eq!(b.status().line(), "budget 33 ms · full");
        assert_eq!(b.status().scale, 1.0);
        // A change of the scene starts over, scaled.
        assert!(matches!(
            b.plan(b"moved", SIZE, &fp),
            LayerPlan::Scaled { .. }
        ));
        assert_eq!(b.status().refined, None);
    }

    #[test]
    fn a_cheap_scene_is_exact_at_once() {
        let mut b = FrameBudget::new(33.0);
        let fp = scene(1.0);
        for i in 0..5 {
            moving(&mut b, i, &fp);
        }
        assert_eq!(
            b.plan(b"a", SIZE, &fp),
            LayerPlan::Scaled {
                scale: 1.0,
                size: SIZE,
                step_factor: 1
            }
        );
        assert!(b.status().complete(), "a full-resolution frame is exact");
        assert_eq!(b.plan(b"a", SIZE, &fp), LayerPlan::Full);
    }

    /// The camera inside a dense volume: every pixel marches `samples_per_px` at the true
    /// step (a fixed-step method).
    fn inside(samples_per_px: f64) -> Vec<Footprint> {
        vec![Footprint {
            rect_px: [0.0, 0.0, 1280.0, 720.0],
            samples_per_px,
            centred: false,
            fixed_step: true,
            cost_per_sample: 1.0,
        }]
    }

    /// At MIN_SCALE (80 × 45 = 3600 px) a ray of n true-step samples takes
    /// 1 + (n - 1) / f at f times the step: the true time of such a frame, by hand.
    fn at_min_scale_ms(samples_per_px: f64, f: u32) -> f64 {
        4.0 + 2e-6 * 3600.0 * (1.0 + (samples_per_px - 1.0) / f64::from(f))
    }

    #[test]
    fn issue_28_a_scene_too_costly_at_min_scale_coarsens_the_step_on_its_first_frame() {
        let mut b = FrameBudget::new(33.0);
        for i in 0..20 {
            moving(&mut b, i, &scene(30.0));
        }
        // 148 ms at MIN_SCALE with the true step, 4.5 budgets.
        let costly = inside(20_000.0);
        assert!(at_min_scale_ms(20_000.0, 1) > 4.0 * 33.0);
        let (plan, ms) = moving(&mut b, 100, &costly);
        let LayerPlan::Scaled {
            scale, step_factor, ..
        } = plan
        else {
            panic!("moving frames are scaled: {plan:?}");
        };
        assert_eq!(scale, MIN_SCALE);
        assert!(ms < 33.0 * 1.2, "first costly frame took {ms} ms, {plan:?}");
        // The smallest such factor: half of it would not hold the budget.
        assert_eq!(step_factor, 8, "{plan:?}");
        assert!((ms - at_min_scale_ms(20_000.0, 8)).abs() < 1e-9);
        assert!(at_min_scale_ms(20_000.0, 4) > 33.0);
        assert_eq!(b.status().step_factor, 8);
        assert_eq!(b.status().line(), "budget 33 ms · scale 0.06 step ×8");

        // 50 budgets at MIN_SCALE: the coarsest step, an eighth of the true step's time.
        let hopeless = inside(230_000.0);
        assert!(at_min_scale_ms(230_000.0, 1) > 50.0 * 33.0);
        let (plan, ms) = moving(&mut b, 101, &hopeless);
        assert_eq!(plan.step_factor(), MAX_STEP_FACTOR, "{plan:?}");
        assert!((ms - at_min_scale_ms(230_000.0, MAX_STEP_FACTOR)).abs() < 1e-9);
        assert!(ms < at_min_scale_ms(230_000.0, 1) / 7.0, "{ms} ms");
    }

    #[test]
    fn issue_28_the_step_is_the_true_one_whenever_the_scale_suffices() {
        let mut b = FrameBudget::new(33.0);
        // Scenes that scale alone fits into the budget never coarsen the step.
        for (i, spp) in [1.0, 30.0, 300.0, 2000.0]
            .into_iter()
            .cycle()
            .take(24)
            .enumerate()
        {
            let (plan, _) = moving(&mut b, i as u32, &scene(spp));
            assert_eq!(plan.step_factor(), 1, "{spp} samples a pixel: {plan:?}");
            assert!(!b.status().line().contains("step"), "{}", b.status().line());
        }
        // A costly scene coarsens it; the next frame that scale alone fits is back to 1.
        for i in 100..105 {
            let (plan, _) = moving(&mut b, i, &inside(20_000.0));
            assert!(plan.step_factor() > 1, "{plan:?}");
        }
        let (plan, ms) = moving(&mut b, 200, &scene(300.0));
        let LayerPlan::Scaled {
            scale, step_factor, ..
        } = plan
        else {
            panic!("moving frames are scaled: {plan:?}");
        };
        assert_eq!(step_factor, 1, "{plan:?}");
        assert!(scale > MIN_SCALE && ms < 33.0 * 1.2, "{plan:?}, {ms} ms");
        assert_eq!(b.status().step_factor, 1);
    }

    #[test]
    fn issue_28_at_rest_the_step_is_the_true_one() {
        let costly = inside(20_000.0);
        let mut b = calibrated(&costly);
        assert_eq!(b.plan(b"rest", SIZE, &costly).step_factor(), 8);
        for frame in 0..5 {
            let plan = b.plan(b"rest", SIZE, &costly);
            // At the true step a 64-px tile is 82M samples (164 ms), a 32-px one 20.5M (41
            // ms): the rest refines in 16-px tiles of 5.1M samples (10 ms), two a frame
            // within the 14.5M samples of the 29 ms left by the fixed 4 ms (three are
            // 15.4M). The composite is free here.
            assert_eq!(
                plan,
                LayerPlan::Refine {
                    from: 2 * frame,
                    to: 2 * frame + 2,
                    total: 80 * 45,
                    tile: 16,
                }
            );
            assert_eq!(plan.step_factor(), 1);
            let tiles = 2.0 * 16.0 * 16.0 * 20_000.0;
            let work = b.planned();
            assert!((work.samples - tiles).abs() < 1e-6 * tiles, "{work:?}");
            assert_eq!(work.composite_px, 1280.0 * 720.0);
            let ms = true_ms(&plan, &costly, SIZE);
            assert!(ms < 33.0, "{ms} ms");
            b.observe(ms);
        }
        assert_eq!(b.tile_px(), 16);
        assert!(!b.status().line().contains("step"), "{}", b.status().line());
        assert_eq!(LayerPlan::Full.step_factor(), 1);
    }

    /// Dusty samples that cost 1e-4 ms each (50 emission samples' worth of this
    /// renderer), a composite of 1e-6 ms a pixel (under a millisecond for the window).
    const DUSTY: Renderer = Renderer {
        fixed: 4.0,
        per_sample: 1e-4,
        per_px: 1e-6,
    };

    /// At MIN_SCALE (3600 px) inside `inside(400.0)` under [`DUSTY`], by hand: a ray of 1
    /// + 399 / f samples, the composite the whole window.
    fn dusty_inside_ms(f: u32) -> f64 {
        4.0 + 1e-4 * 3600.0 * (1.0 + 399.0 / f64::from(f)) + 1e-6 * 1280.0 * 720.0
    }

    #[test]
    fn issue_28_costly_rays_and_a_cheap_composite_keep_a_steady_step() {
        // ×8 fits (23.2 ms), ×4 does not (41.2 ms).
        assert!(dusty_inside_ms(8) < 33.0 && dusty_inside_ms(4) > 1.2 * 33.0);
        let mut b = FrameBudget::new(33.0);
        // Outside the box, at varying distances (the box fills more or less of the
        // window): the model tells the rays from the composite.
        for i in 0..30 {
            let w = 300.0 + 30.0 * f64::from(i % 10);
            let fp = vec![Footprint {
                rect_px: [640.0 - w, 360.0 - 0.5 * w, 640.0 + w, 360.0 + 0.5 * w],
                samples_per_px: 40.0,
                ..scene(1.0)[0]
            }];
            moving_on(DUSTY, &mut b, i, &fp);
        }
        // Inside: every frame at ×8, within the budget. The single-constant model, which
        // counted the composite as 2 samples a pixel, read ×4 as fitting (the composite's
        // 1.84M "samples" beside the rays' 0.18M at ×8) and flipped between ×8 and ×4.
        let costly = inside(400.0);
        for i in 100..130 {
            let (plan, ms) = moving_on(DUSTY, &mut b, i, &costly);
            assert_eq!(plan.step_factor(), 8, "frame {i}: {plan:?}, {ms} ms");
            assert!((ms - dusty_inside_ms(8)).abs() < 1e-9, "frame {i}: {ms} ms");
        }
        // The fit predicts what ×4 would cost (the rays' share), within 10 %.
        let at4 = Work {
            samples: 3600.0 * (1.0 + 399.0 / 4.0),
            composite_px: 1280.0 * 720.0,
        };
        let predicted = b.model.predict_ms(at4).expect("calibrated");
        assert!(
            (predicted / dusty_inside_ms(4) - 1.0).abs() < 0.1,
            "{predicted} ms, {:?}",
            b.model
        );
    }

    #[test]
    fn issue_28_a_mixed_frame_of_an_emission_and_a_dusty_draw_is_predicted() {
        // The renderer's dusty samples cost 11 emission samples (a dusty draw lit by 9
        // stars, `dusty_sample_cost`); the footprint says so.
        let r = Renderer {
            per_px: 2e-7,
            ..RENDERER
        };
        let emission = Footprint {
            rect_px: [100.0, 50.0, 700.0, 450.0],
            samples_per_px: 300.0,
            centred: true,
            fixed_step: true,
            cost_per_sample: 1.0,
        };
        let dusty = Footprint {
            rect_px: [600.0, 300.0, 1200.0, 700.0],
            samples_per_px: 200.0,
            cost_per_sample: 11.0,
            ..emission
        };
        let mut b = FrameBudget::new(33.0);
        // Calibrated on the emission draw alone.
        for i in 0..20 {
            moving_on(r, &mut b, i, &[emission]);
        }
        // The mixed frame's first: predicted within 10 %, and within the budget. Without
        // the weight the dusty draw would count for an eleventh of its cost: the frame
        // would take 3.3 budgets.
        let both = [emission, dusty];
        let (plan, ms) = moving_on(r, &mut b, 100, &both);
        let predicted = b.predicted_ms().expect("calibrated");
        assert!(
            (predicted / ms - 1.0).abs() < 0.1,
            "{predicted} vs {ms} ms, {plan:?}"
        );
        assert!(ms < 1.2 * 33.0, "{ms} ms, {plan:?}");
    }

    #[test]
    fn issue_28_the_rest_refines_in_tiles_that_fit() {
        // A costly flat scene (20 000 samples a pixel, 2e-6 ms each): tiles of 64 px take
        // 164 ms, of 32 px 41 ms, of 16 px 10 ms; the budget leaves 29 ms beside the fixed
        // 4 ms.
        let costly = inside(20_000.0);
        let mut b = calibrated(&costly);
        b.plan(b"rest", SIZE, &costly);
        let mut covered = 0;
        let frames = rest_until_full(&mut b, &costly, 4000, |frame, plan, ms, b| {
            match *plan {
                LayerPlan::Refine {
                    from,
                    to,
                    total,
                    tile,
                } => {
                    assert_eq!((from, tile, total), (covered, 16, 80 * 45));
                    covered = to;
                    let n = frame + 1;
                    assert!(ms < 33.0, "refining frame {n}: {ms} ms, {plan:?}");
                }
                LayerPlan::Full => unreachable!("rest_until_full stops there"),
                LayerPlan::Scaled { .. } => panic!("the scene rests"),
            }
            assert_eq!(b.status().refined, Some((covered, 80 * 45)));
        });
        assert_eq!(covered, 80 * 45);
        assert!(b.status().complete());
        // Each frame drew two tiles (three would not fit): 1800 frames and the last.
        assert_eq!(frames, 1801);
        // A scene whose costliest tile fits nowhere gets the smallest tile; a cheap one
        // the largest.
        let hopeless = inside(2e6);
        b.plan(b"moved", SIZE, &hopeless);
        assert!(matches!(
            b.plan(b"moved", SIZE, &hopeless),
            LayerPlan::Refine { tile: 8, total, .. } if total == 160 * 90
        ));
        let cheap = scene(30.0);
        b.plan(b"cheap", SIZE, &cheap);
        assert!(matches!(
            b.plan(b"cheap", SIZE, &cheap),
            LayerPlan::Refine { tile: TILE_PX, .. }
        ));
    }

    #[test]
    fn bad_measurements_never_poison_the_model() {
        let mut m = CostModel::default();
        let rays = Work::rays(1e6);
        m.observe(rays, 10.0);
        for bad in [f64::NAN, f64::INFINITY, -1.0] {
            m.observe(rays, bad);
            m.observe(Work::rays(bad), 10.0);
            m.observe(
                Work {
                    samples: 1e6,
                    composite_px: bad,
                },
                10.0,
            );
        }
        assert_eq!(m.predict_ms(rays), Some(10.0));
        // One absurd frame moves k by at most MAX_STEP (here its square root), and the
        // composite's coefficient stays finite and non-negative.
        let mixed = Work {
            samples: 1e6,
            composite_px: 1e6,
        };
        m.observe(rays, 1e9);
        m.observe(mixed, 1e-9);
        m.observe(mixed, 1e9);
        let k = m.ms_per_sample.expect("calibrated");
        assert!(k <= 1e-5 * CostModel::MAX_STEP.powf(1.5) * 1.0001, "{k}");
        let (lo, hi) = CostModel::RATIO_RANGE;
        assert!(
            k > 0.0 && m.composite_ratio >= lo && m.composite_ratio <= hi,
            "{m:?}"
        );
        let mut m = CostModel::default();
        m.observe(rays, 10.0);
        m.observe(rays, 1e9);
        let k = m.ms_per_sample.expect("calibrated");
        assert!(k <= 1e-5 * CostModel::MAX_STEP.sqrt() * 1.0001, "{k}");
        // A slow frame without rays (the window's first) is forgotten by the next one.
        let mut m = CostModel::default();
        m.observe(Work::default(), 2000.0);
        m.observe(rays, 10.0);
        assert_eq!(m.fixed_ms, 10.0);
        assert_eq!(clamp_budget_ms(f64::NAN), DEFAULT_BUDGET_MS);
        assert_eq!(clamp_budget_ms(1.0), 5.0);
    }

    #[test]
    fn a_centred_footprint_splits_its_work_between_rectangles() {
        let f = Footprint {
            rect_px: [-50.0, 0.0, 150.0, 100.0],
            samples_per_px: 3.0,
            centred: true,
            fixed_step: true,
            cost_per_sample: 1.0,
        };
        let whole = f.samples_in([-1e9, -1e9, 1e9, 1e9]);
        assert!((whole - 200.0 * 100.0 * 3.0).abs() < 1e-6, "{whole}");
        let halves =
            f.samples_in([-50.0, 0.0, 50.0, 100.0]) + f.samples_in([50.0, 0.0, 150.0, 100.0]);
        assert!((halves - whole).abs() < 1e-6);
        assert!((f.samples_in([-50.0, 0.0, 50.0, 100.0]) - whole / 2.0).abs() < 1e-6);
        // The middle tenth holds more than a tenth of the work, an edge tenth less.
        let middle = f.samples_in([40.0, 0.0, 60.0, 100.0]);
        let edge = f.samples_in([130.0, 0.0, 150.0, 100.0]);
        assert!(
            middle > 0.14 * whole && edge < 0.03 * whole,
            "{middle} {edge}"
        );
        assert_eq!(f.samples_in([150.0, 0.0, 160.0, 100.0]), 0.0);
        let flat = Footprint {
            centred: false,
            ..f
        };
        assert!((flat.samples_in([40.0, 0.0, 60.0, 100.0]) - whole / 10.0).abs() < 1e-6);
        // A dusty draw's samples weigh what they cost.
        let dusty = Footprint {
            cost_per_sample: 11.0,
            ..f
        };
        assert!((dusty.samples_in([-1e9, -1e9, 1e9, 1e9]) - 11.0 * whole).abs() < 1e-6);
    }

    #[test]
    fn tile_rects_cover_exactly_the_tiles() {
        // 4 × 3 tiles of 64 px and 7 × 5 of 32, the last column and row partial.
        let size = [200, 130];
        for (tile, cols, rows) in [(TILE_PX, 4, 3), (32, 7, 5)] {
            assert_eq!(tile_grid(size, tile), [cols, rows]);
            let total = cols * rows;
            for from in 0..total {
                for to in from..=total {
                    let mut hit = vec![0u8; 200 * 130];
                    for [x, y, w, h] in tile_rects(size, tile, from, to) {
                        for j in y..y + h {
                            for i in x..x + w {
                                hit[(j * 200 + i) as usize] += 1;
                            }
                        }
                    }
                    for (p, &n) in hit.iter().enumerate() {
                        let (i, j) = (p as u32 % 200, p as u32 / 200);
                        let t = j / tile * cols + i / tile;
                        assert_eq!(
                            n,
                            u8::from((from..to).contains(&t)),
                            "{tile} px, {from}..{to} at {i},{j}"
                        );
                    }
                    assert!(tile_rects(size, tile, from, to).len() <= 3);
                }
            }
        }
    }
}
