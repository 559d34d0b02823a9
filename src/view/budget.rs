//! The frame budget, with no device: [`FrameBudget`] picks each frame's volume-layer plan
//! so that the frame holds a time budget (default [`DEFAULT_BUDGET_MS`]). The window and
//! `nebulon bench render --tour --adaptive` drive the same controller.
//!
//! It is predictive: each frame's draws give a [`Footprint`] each (their box's rectangle
//! on screen and the samples a ray through it takes), so a frame's cost is known *before*
//! it is drawn, up to the [`CostModel`]'s two constants (`fixed + k · samples`), which are
//! calibrated online from measured frame times. A pose far from the last one (a tour
//! sampled every 2 s) therefore gets a scale fitted to its own content on its first frame.
//!
//! While the scene changes, volumes render into a layer at a scale of the window's pixels
//! per axis ([`LayerPlan::Scaled`], between [`MIN_SCALE`] and 1). When a frame's scene
//! equals the last one (same bytes of every draw's uniforms and the same volumes, same
//! size), the image refines: full-resolution tiles of [`TILE_PX`] in row-major order, as
//! many per frame as the budget allows ([`LayerPlan::Refine`]), until every tile is exact
//! ([`LayerPlan::Full`]).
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
/// through a 16-pixel blur; 8 steps per true step keep a ray through a 256-voxel box (its
/// default step one voxel) at 32 samples, about the layer's own resolution across the box,
/// and with the scale's 256 it cuts a frame's samples by up to 2048. A coarser step would
/// show the lattice as bands (a sample per 16 voxels) for little more speed, since the
/// fixed part of the frame then dominates.
pub const MAX_STEP_FACTOR: u32 = 8;
/// The edge of a refinement tile, in window pixels.
pub const TILE_PX: u32 = 64;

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

    /// The estimated samples of the pixels of `rect_px` (same viewport).
    pub fn samples_in(&self, rect_px: [f64; 4]) -> f64 {
        let [x0, y0, x1, y1] = self.rect_px;
        let total = (x1 - x0).max(0.0) * (y1 - y0).max(0.0) * self.samples_per_px;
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

/// What compositing one pixel of the layer costs, in ray samples (four texel reads).
pub const COMPOSITE_SAMPLES_PER_PX: f64 = 2.0;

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

/// The composite's cost of a rectangle, in samples.
fn composite_samples(rect: Option<[u32; 4]>) -> f64 {
    rect.map_or(0.0, |[_, _, w, h]| f64::from(w) * f64::from(h)) * COMPOSITE_SAMPLES_PER_PX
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

/// Frame time ≈ `fixed_ms + ms_per_sample · samples`, the samples counting the
/// composite's pixels too ([`COMPOSITE_SAMPLES_PER_PX`]). `fixed_ms` comes from frames
/// without volumes, `ms_per_sample` from the others, as an exponential average in the log domain with each step clamped (one odd
/// frame moves it by at most a factor of [`CostModel::MAX_STEP`]). Non-finite or negative
/// measurements are ignored, so the model never holds NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostModel {
    pub fixed_ms: f64,
    /// `None` until a frame that marched rays was measured.
    pub ms_per_sample: Option<f64>,
}

impl Default for CostModel {
    fn default() -> Self {
        Self {
            fixed_ms: 0.0,
            ms_per_sample: None,
        }
    }
}

impl CostModel {
    /// The largest factor one measurement moves `ms_per_sample` by.
    pub const MAX_STEP: f64 = 4.0;
    /// Below this many samples a frame counts as ray-free (it measures `fixed_ms`).
    const RAY_FREE_SAMPLES: f64 = 1.0;

    pub fn predict_ms(&self, samples: f64) -> Option<f64> {
        Some(self.fixed_ms + self.ms_per_sample? * samples)
    }

    /// Learns from one frame that marched `samples` and took `ms`.
    pub fn observe(&mut self, samples: f64, ms: f64) {
        if !(ms.is_finite() && ms >= 0.0 && samples.is_finite() && samples >= 0.0) {
            return;
        }
        if samples < Self::RAY_FREE_SAMPLES {
            self.fixed_ms = 0.7 * self.fixed_ms + 0.3 * ms;
            return;
        }
        // Any frame bounds the fixed part: one odd ray-free frame cannot hold it high.
        self.fixed_ms = self.fixed_ms.min(ms);
        // At least a tenth of the frame is attributed to its rays: an overestimated
        // fixed part must not make rays look free.
        let k = (ms - self.fixed_ms).max(0.1 * ms).max(1e-9) / samples;
        self.ms_per_sample = Some(match self.ms_per_sample {
            None => k,
            Some(old) => {
                let step = (k / old).clamp(1.0 / Self::MAX_STEP, Self::MAX_STEP);
                old * step.sqrt()
            }
        });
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
    /// Render full-resolution tiles `from..to` (row-major, [`TILE_PX`]) of `total` into the
    /// full-resolution layer (tile 0 clears it); tiles `< to` show it, the rest the scaled
    /// layer.
    Refine { from: u32, to: u32, total: u32 },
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

/// The tiles of a `size` frame: (columns, rows).
pub fn tile_grid(size: [u32; 2]) -> [u32; 2] {
    size.map(|s| s.max(1).div_ceil(TILE_PX))
}

/// The pixel rectangles (`[x, y, w, h]`) covering tiles `from..to` of a `size` frame, in
/// row-major order: at most three (a partial first row, whole rows, a partial last row).
pub fn tile_rects(size: [u32; 2], from: u32, to: u32) -> Vec<[u32; 4]> {
    let [cols, _] = tile_grid(size);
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
        let x0 = col * TILE_PX;
        let x1 = ((end_col + 1) * TILE_PX).min(size[0]);
        let y0 = row * TILE_PX;
        let y1 = ((end_row + 1) * TILE_PX).min(size[1]);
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
    /// Samples the last planned frame marches (what `observe` attributes its time to).
    planned_samples: f64,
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
            planned_samples: 0.0,
        }
    }

    pub fn budget_ms(&self) -> f64 {
        self.budget_ms
    }

    /// The samples the last planned frame marches, by the estimate.
    pub fn planned_samples(&self) -> f64 {
        self.planned_samples
    }

    pub fn status(&self) -> BudgetStatus {
        let total = self.scene.as_ref().map_or(1, |(_, s)| {
            let [c, r] = tile_grid(*s);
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
        let [cols, rows] = tile_grid(size);
        let total = cols * rows;
        let from = *self.refined.get_or_insert(0);
        let composite = composite_samples(composite_rect(footprints, size, self.scale));
        if from >= total {
            self.planned_samples = composite;
            return LayerPlan::Full;
        }
        // As many tiles as the budget holds, at least one.
        let allowance = self.ray_allowance() - composite;
        let tile_samples = |t: u32| {
            let (x, y) = (f64::from(t % cols * TILE_PX), f64::from(t / cols * TILE_PX));
            let s = f64::from(TILE_PX);
            samples_in(footprints, [x, y, x + s, y + s])
        };
        let mut to = from;
        let mut samples = 0.0;
        while to < total {
            let next = tile_samples(to);
            if to > from && samples + next > allowance {
                break;
            }
            samples += next;
            to += 1;
        }
        self.refined = Some(to);
        self.planned_samples = samples + composite;
        LayerPlan::Refine { from, to, total }
    }

    /// The samples a frame may march within the budget (`None` before calibration: a
    /// quarter of a frame's worth is a guess the first measurement corrects).
    fn ray_allowance(&self) -> f64 {
        let Some(k) = self.model.ms_per_sample else {
            return 0.0;
        };
        // Never less than a quarter of the budget: a fixed part near the budget must not
        // stall refinement.
        (self.budget_ms - self.model.fixed_ms).max(0.25 * self.budget_ms) / k
    }

    fn plan_scaled(&mut self, size: [u32; 2], footprints: &[Footprint]) -> LayerPlan {
        let full = samples_on(footprints, size, 1);
        // The composite's share, at the margin of a scale of 1/2 (it varies little).
        let composite = composite_samples(composite_rect(footprints, size, 0.5));
        let allowance = (self.ray_allowance() - composite).max(0.0);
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
        self.planned_samples =
            samples_on(footprints, size, step_factor) * scale * scale + composite;
        if scaled == size {
            // A full-resolution frame is already exact: nothing to refine.
            let [c, r] = tile_grid(size);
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
        self.model.observe(self.planned_samples, ms);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic renderer: 4 ms fixed plus 2e-6 ms per sample marched.
    fn true_ms(plan: &LayerPlan, footprints: &[Footprint], size: [u32; 2]) -> f64 {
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
            LayerPlan::Refine { from, to, .. } => tile_rects(size, from, to)
                .iter()
                .map(|r| {
                    let r = r.map(f64::from);
                    samples_in(footprints, [r[0], r[1], r[0] + r[2], r[1] + r[3]])
                })
                .sum(),
            LayerPlan::Full => 0.0,
        };
        4.0 + 2e-6 * samples
    }

    fn scene(samples_per_px: f64) -> Vec<Footprint> {
        vec![Footprint {
            rect_px: [100.0, 50.0, 1000.0, 650.0],
            samples_per_px,
            centred: true,
            fixed_step: true,
        }]
    }

    const SIZE: [u32; 2] = [1280, 720];

    /// One moving frame (a new scene key each time); its plan and true time.
    fn moving(b: &mut FrameBudget, i: u32, fp: &[Footprint]) -> (LayerPlan, f64) {
        let plan = b.plan(&i.to_le_bytes(), SIZE, fp);
        let ms = true_ms(&plan, fp, SIZE);
        b.observe(ms);
        (plan, ms)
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
        let mut b = FrameBudget::new(33.0);
        let fp = scene(300.0);
        for i in 0..10 {
            moving(&mut b, i, &fp);
        }
        let mut frames = 0;
        let mut covered = 0;
        loop {
            let plan = b.plan(b"rest", SIZE, &fp);
            let ms = true_ms(&plan, &fp, SIZE);
            b.observe(ms);
            match plan {
                LayerPlan::Refine { from, to, total } => {
                    assert_eq!(from, covered, "tiles follow on");
                    covered = to;
                    assert_eq!(total, 20 * 12);
                    assert!(ms < 33.0 * 1.2, "refining frame {frames}: {ms} ms");
                }
                LayerPlan::Full => break,
                LayerPlan::Scaled { .. } => assert_eq!(frames, 0, "only the first is scaled"),
            }
            frames += 1;
            assert!(frames < 60, "not refined after {frames} frames");
        }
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
        let mut b = FrameBudget::new(33.0);
        let costly = inside(20_000.0);
        for i in 0..10 {
            moving(&mut b, i, &costly);
        }
        assert_eq!(b.plan(b"rest", SIZE, &costly).step_factor(), 8);
        for frame in 0..5 {
            let plan = b.plan(b"rest", SIZE, &costly);
            // One whole tile a frame (the least refinement does), at the true step: 64 × 64
            // px of 20 000 samples, and the composite's 2 a pixel over the whole window.
            assert_eq!(
                plan,
                LayerPlan::Refine {
                    from: frame,
                    to: frame + 1,
                    total: 240
                }
            );
            assert_eq!(plan.step_factor(), 1);
            let tile = 64.0 * 64.0 * 20_000.0;
            let composite = 1280.0 * 720.0 * 2.0;
            assert!(
                (b.planned_samples() - (tile + composite)).abs() < 1e-3 * tile,
                "{}",
                b.planned_samples()
            );
            b.observe(true_ms(&plan, &costly, SIZE));
        }
        assert!(!b.status().line().contains("step"), "{}", b.status().line());
        assert_eq!(LayerPlan::Full.step_factor(), 1);
    }

    #[test]
    fn bad_measurements_never_poison_the_model() {
        let mut m = CostModel::default();
        m.observe(1e6, 10.0);
        for bad in [f64::NAN, f64::INFINITY, -1.0] {
            m.observe(1e6, bad);
            m.observe(bad, 10.0);
        }
        assert_eq!(m.predict_ms(1e6), Some(10.0));
        // One absurd frame moves k by at most MAX_STEP (here its square root).
        m.observe(1e6, 1e9);
        let k = m.ms_per_sample.expect("calibrated");
        assert!(k <= 1e-5 * CostModel::MAX_STEP.sqrt() * 1.0001, "{k}");
        // A slow frame without rays (the window's first) is forgotten by the next one.
        let mut m = CostModel::default();
        m.observe(0.0, 2000.0);
        m.observe(1e6, 10.0);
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
    }

    #[test]
    fn tile_rects_cover_exactly_the_tiles() {
        let size = [200, 130]; // 4 × 3 tiles, the last column and row partial
        for from in 0..12 {
            for to in from..=12 {
                let mut hit = vec![0u8; 200 * 130];
                for [x, y, w, h] in tile_rects(size, from, to) {
                    for j in y..y + h {
                        for i in x..x + w {
                            hit[(j * 200 + i) as usize] += 1;
                        }
                    }
                }
                for (p, &n) in hit.iter().enumerate() {
                    let (i, j) = (p as u32 % 200, p as u32 / 200);
                    let t = j / TILE_PX * 4 + i / TILE_PX;
                    assert_eq!(
                        n,
                        u8::from((from..to).contains(&t)),
                        "{from}..{to} at {i},{j}"
                    );
                }
                assert!(tile_rects(size, from, to).len() <= 3);
            }
        }
    }
}
