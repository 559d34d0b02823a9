//! Issue 28's benchmark lines: a dusty volume (a clumpy dust cloud with a glowing core, lit
//! by two stars, one inside the box and one outside it) for `bench accuracy`, where each
//! method's dusty march ([`crate::dust::scatter::march_dusty`]) at each step is measured
//! against one reference, the most accurate of them (`exact`) at a very fine step
//! ([`REFERENCE_STEP`]); and for `bench render`, the
//! lighting's cost per frame against the same volume drawn emission-only, interleaved
//! frame by frame.

use std::time::Instant;

use glam::{UVec3, Vec3};
use rayon::prelude::*;
use serde::Serialize;

use super::accuracy::AccuracyRow;
#[cfg(doc)]
use super::accuracy::STEPS;
use super::median;
use crate::dust::DustField;
use crate::dust::optical_depth::TauVolume;
use crate::dust::phase::Optics;
use crate::dust::scatter::{DustyVolume, LitStar, Star, shade_pixel_dusty};
use crate::gpu::dust_march::upload_lit;
use crate::gpu::target::OffscreenTarget;
use crate::gpu::volume_texture::Upload;
use crate::gpu::{Draw, FrameRenderer, GpuContext, GpuVolume};
use crate::raymarch::NebulaView;
use crate::raymarch::cpu::CpuVolume;
use crate::view::{Camera, Method, NebulaPlacement, RenderSettings};

/// The reference's step: far below the finest studied, so the march is at its per-ray cap
/// ([`crate::dust::scatter::MAX_DUST_SAMPLES`]) on every chord longer than 0.2.
pub const REFERENCE_STEP: f32 = 2.5e-5;

/// The reference's method: `exact`, the dusty march's most accurate quadrature.
pub const REFERENCE_METHOD: Method = Method::Exact;

/// A dusty row's method name (`dusty-` and the method's), apart from the emission rows'
/// so that the summary's means over the emission cases stay theirs.
pub fn row_name(method: Method) -> &'static str {
    match method {
        Method::Riemann => "dusty-riemann",
        Method::RiemannLast => "dusty-riemann-last",
        Method::Midpoint => "dusty-midpoint",
        Method::Exact => "dusty-exact",
    }
}

/// The bench's dusty volume, resident lit and, sharing its textures, emission-only.
pub struct DustyBench {
    pub name: String,
    pub field: DustField,
    pub emission: CpuVolume,
    pub stars: Vec<Star>,
    pub taus: Vec<TauVolume>,
    pub optics: Optics,
    pub lit: GpuVolume,
    pub emission_only: GpuVolume,
}

/// The dusty volume at `n`³ voxels, its optical depths computed on the CPU.
pub fn dusty_volume(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    n: u32,
) -> anyhow::Result<DustyBench> {
    let dims = [n; 3];
    let probe = DustField::new(dims, vec![0.0; (n * n * n) as usize]);
    let mut kappa = Vec::with_capacity(probe.kappa.len());
    let mut voxels = Vec::with_capacity(3 * probe.kappa.len());
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = probe.centre_of(UVec3::new(x, y, z));
                let blob = 5.0 * (-(p - Vec3::new(0.1, -0.05, 0.0)).length_squared() / 0.04).exp();
                let ripple = 1.5 * (0.5 + 0.5 * (9.0 * p.x).sin() * (7.0 * p.y + 2.0 * p.z).cos());
                kappa.push(blob + ripple);
                let v = (220.0 * (-p.length_squared() / 0.03).exp()) as u8;
                voxels.extend([v, v / 2, v / 3]);
            }
        }
    }
    let field = DustField::new(dims, kappa);
    let stars = vec![
        Star {
            pos_box: Vec3::new(0.18, 0.1, -0.08),
            power: Vec3::new(1.2, 1.0, 0.8),
        },
        Star {
            pos_box: Vec3::new(-0.9, 0.35, 0.7),
            power: Vec3::new(6.0, 7.0, 9.0),
        },
    ];
    let taus: Vec<TauVolume> = stars
        .iter()
        .map(|s| TauVolume::compute(&field, s.pos_box))
        .collect();
    let optics = Optics::default();
    let emission_only =
        GpuVolume::upload(ctx, &renderer.volumes, Upload::new("dusty", dims, &voxels))?
            .ok_or_else(|| anyhow::anyhow!("the dusty volume's upload was cancelled"))?;
    let (dust, lighting) = upload_lit(ctx, &field, &taus, &stars, optics)?;
    let mut lit = emission_only.clone();
    lit.set_dust(dust);
    lit.set_lighting(lighting);
    Ok(DustyBench {
        name: format!("dusty-{n}"),
        field,
        emission: CpuVolume::new(dims, voxels),
        stars,
        taus,
        optics,
        lit,
        emission_only,
    })
}

impl DustyBench {
    /// The camera of the study: outside the box, at an angle to both stars.
    pub fn camera(&self, fov_rad: f64) -> Camera {
        Camera::look_at(
            glam::DVec3::new(1.3, 0.8, 1.6),
            glam::DVec3::ZERO,
            glam::DVec3::Z,
            fov_rad,
        )
    }

    pub fn placement(&self) -> NebulaPlacement {
        NebulaPlacement {
            center_ly: glam::DVec3::ZERO,
            orientation: glam::DQuat::IDENTITY,
            radius_ly: 1.0,
        }
    }

    /// The CPU reference's linear image (intensity-scaled radiance), in parallel by row.
    pub fn reference(&self, view: &NebulaView) -> Vec<Vec3> {
        let lit: Vec<LitStar> = self
            .stars
            .iter()
            .zip(&self.taus)
            .map(|(&star, tau)| LitStar { star, tau })
            .collect();
        let vol = DustyVolume::new(&self.emission, Some(&self.field), self.optics);
        let [w, h] = view.uniforms.viewport_px.map(|v| v as u32);
        (0..h)
            .into_par_iter()
            .flat_map_iter(|j| {
                let lit = &lit;
                (0..w).map(move |i| {
                    shade_pixel_dusty(view, &vol, lit, [i as f32 + 0.5, j as f32 + 0.5]).0
                })
            })
            .collect()
    }
}

fn to_255(img: &[Vec3]) -> Vec<f64> {
    img.iter()
        .flat_map(|p| p.to_array())
        .map(|c| c.clamp(0.0, 1.0) as f64 * 255.0)
        .collect()
}

fn error_255(got: &[f64], reference: &[f64]) -> (f64, f64) {
    let (mut sq, mut max) = (0.0f64, 0.0f64);
    for (a, b) in got.iter().zip(reference) {
        sq += (a - b) * (a - b);
        max = max.max((a - b).abs());
    }
    ((sq / got.len().max(1) as f64).sqrt(), max)
}

/// `bench accuracy`'s rows for the dusty volume: for each of `methods` at each of `steps`
/// ([`STEPS`] in the bench; at 1e-4 the march meets the reference's cap on most chords),
/// the dusty march's error against [`REFERENCE_METHOD`] at [`REFERENCE_STEP`] (CPU,
/// unquantised, in 1/255), and the GPU frame's median time and the CPU reference's time.
#[expect(
    clippy::too_many_arguments,
    reason = "the study's knobs, each a plain value"
)]
pub fn accuracy_rows(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    bench: &DustyBench,
    size: [u32; 2],
    fov_rad: f64,
    methods: &[Method],
    steps: &[f32],
    frames: usize,
) -> anyhow::Result<Vec<AccuracyRow>> {
    let camera = bench.camera(fov_rad);
    let placement = bench.placement();
    let view_at = |method: Method, step: f32| {
        let settings = RenderSettings {
            step: Some(step),
            method,
            ..RenderSettings::default()
        };
        NebulaView::new(&camera, size, &placement, bench.lit.dims, &settings)
    };
    let reference = to_255(&bench.reference(&view_at(REFERENCE_METHOD, REFERENCE_STEP)));
    let target = OffscreenTarget::new(ctx, size)?;
    let coarsest = steps.iter().copied().fold(0.0, f32::max);
    let mut rows = Vec::new();
    for &method in methods {
        // One warm-up frame at the coarsest step builds the method's pipeline.
        target.render_no_readback(
            ctx,
            renderer,
            &[Draw {
                volume: &bench.lit,
                view: view_at(method, coarsest),
            }],
        )?;
        for &step in steps {
            let view = view_at(method, step);
            let t = Instant::now();
            let got = to_255(&bench.reference(&view));
            let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
            let (rmse_255, max_255) = error_255(&got, &reference);
            let draw = [Draw {
                volume: &bench.lit,
                view,
            }];
            let mut times = Vec::with_capacity(frames);
            for _ in 0..frames.max(1) {
                let t = Instant::now();
                target.render_no_readback(ctx, renderer, &draw)?;
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            rows.push(AccuracyRow {
                volume: bench.name.clone(),
                view: "outside".into(),
                method: row_name(method),
                step: Some(step),
                level: 0,
                gpu_ms: median(&mut times),
                cpu_ms,
                rmse_255,
                max_255,
                intensity: 1.0,
            });
        }
    }
    Ok(rows)
}

/// The lighting's cost: the same volume drawn lit and emission-only, frame after frame in
/// turn, medians and their ratio.
#[derive(Clone, Debug, Serialize)]
pub struct DustCostRow {
    pub scene: String,
    pub size: [u32; 2],
    pub stars: usize,
    pub frames: usize,
    pub lit_ms: f64,
    pub emission_only_ms: f64,
    /// `lit_ms / emission_only_ms`.
    pub ratio: f64,
}

pub fn lighting_cost(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    bench: &DustyBench,
    size: [u32; 2],
    fov_rad: f64,
    settings: &RenderSettings,
    frames: usize,
) -> anyhow::Result<DustCostRow> {
    let camera = bench.camera(fov_rad);
    let view = NebulaView::new(&camera, size, &bench.placement(), bench.lit.dims, settings);
    let target = OffscreenTarget::new(ctx, size)?;
    let (mut lit, mut plain) = (Vec::new(), Vec::new());
    for round in 0..=frames.max(1) {
        for (volume, times) in [(&bench.lit, &mut lit), (&bench.emission_only, &mut plain)] {
            let t = Instant::now();
            target.render_no_readback(ctx, renderer, &[Draw { volume, view }])?;
            // Round 0 builds the pipelines.
            if round > 0 {
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
    }
    let (lit_ms, emission_only_ms) = (median(&mut lit), median(&mut plain));
    Ok(DustCostRow {
        scene: bench.name.clone(),
        size,
        stars: bench.stars.len(),
        frames: frames.max(1),
        lit_ms,
        emission_only_ms,
        ratio: lit_ms / emission_only_ms.max(1e-9),
    })
}
