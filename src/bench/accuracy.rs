//! `nebulon bench accuracy`: numerical error against run time. For each volume and view,
//! every method at steps spread over [1e-4, 1e-2] is timed on the adapter (median of
//! several frames) and on the CPU reference, and its error is measured against `exact`.
//!
//! Errors are computed on the CPU reference's unquantised output, clamped to [0, 1] and
//! expressed in 1/255 units (the GPU agrees with it within 1/255, so byte images would only
//! add quantisation). Each case runs at an intensity that puts the 99th percentile of its
//! exact image at 0.8, so dim and bright volumes weigh alike.

use std::time::Instant;

use glam::{DQuat, DVec3, Vec3};
use serde::Serialize;

use super::{median, preset_volume, upload_file};
use crate::gpu::target::OffscreenTarget;
use crate::gpu::{Draw, FrameRenderer, GpuContext, GpuVolume};
use crate::raymarch::NebulaView;
use crate::raymarch::cpu::{CpuVolume, render_linear};
use crate::view::scene::{View, nebula_camera};
use crate::view::{Camera, Method, NebulaPlacement, RenderSettings};
use crate::volume::Preset;

/// The steps of the fixed-step methods: log-spaced over the thesis's range, two per decade.
pub const STEPS: [f32; 5] = [1e-4, 3.162e-4, 1e-3, 3.162e-3, 1e-2];

#[derive(Clone, Debug, Serialize)]
pub struct AccuracyRow {
    pub volume: String,
    pub view: String,
    pub method: &'static str,
    /// `None` for `exact`, which has no step.
    pub step: Option<f32>,
    pub gpu_ms: f64,
    pub cpu_ms: f64,
    pub rmse_255: f64,
    pub max_255: f64,
    pub intensity: f32,
}

#[derive(Clone, Debug, Serialize)]
pub struct AccuracyReport {
    pub adapter: String,
    pub size: [u32; 2],
    pub rows: Vec<AccuracyRow>,
}

/// One volume seen from one camera.
pub struct AccuracyCase<'a> {
    pub volume_name: String,
    pub view_name: String,
    pub gpu: &'a GpuVolume,
    pub cpu: &'a CpuVolume,
    pub placement: NebulaPlacement,
    pub camera: Camera,
}

fn to_255(img: &[Vec3]) -> Vec<f64> {
    img.iter()
        .flat_map(|p| p.to_array())
        .map(|c| c.clamp(0.0, 1.0) as f64 * 255.0)
        .collect()
}

fn time_ms(frames: usize, mut f: impl FnMut()) -> f64 {
    let mut t = Vec::with_capacity(frames);
    for _ in 0..frames.max(1) {
        let s = Instant::now();
        f();
        t.push(s.elapsed().as_secs_f64() * 1e3);
    }
    median(&mut t)
}

pub fn run(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    cases: &[AccuracyCase<'_>],
    size: [u32; 2],
    gpu_frames: usize,
    cpu_frames: usize,
) -> anyhow::Result<AccuracyReport> {
    let target = OffscreenTarget::new(ctx, size);
    let mut rows = Vec::new();
    for case in cases {
        let settings_for = |method, step, intensity| RenderSettings {
            method,
            step,
            intensity,
            ..RenderSettings::default()
        };
        let view_of = |s: &RenderSettings| {
            NebulaView::new(&case.camera, size, &case.placement, case.cpu.dims, s)
        };
        // Exposure from the exact image at intensity 1 (early exit off: nothing saturates).
        let probe = RenderSettings {
            early_exit: false,
            ..settings_for(Method::Exact, None, 1.0)
        };
        let exact1 = render_linear(size, &[(view_of(&probe), case.cpu)]);
        let mut values: Vec<f32> = exact1.iter().flat_map(|p| p.to_array()).collect();
        values.sort_by(f32::total_cmp);
        let p99 = values[(values.len() as f64 * 0.99) as usize].max(1e-6);
        let intensity = (0.8 / p99).clamp(1e-3, 1e3);

        let exact_settings = settings_for(Method::Exact, None, intensity);
        let reference = to_255(&render_linear(
            size,
            &[(view_of(&exact_settings), case.cpu)],
        ));
        let mut variants: Vec<(Method, Option<f32>)> = vec![(Method::Exact, None)];
        for m in [Method::Riemann, Method::RiemannLast, Method::Midpoint] {
            variants.extend(STEPS.iter().map(|&s| (m, Some(s))));
        }
        for (method, step) in variants {
            let s = settings_for(method, step, intensity);
            let view = view_of(&s);
            let draws = [Draw {
                volume: case.gpu,
                view,
            }];
            target.render_no_readback(ctx, renderer, &draws)?;
            let gpu_ms = time_ms(gpu_frames, || {
                let _ = target.render_no_readback(ctx, renderer, &draws);
            });
            let mut img = Vec::new();
            let cpu_ms = time_ms(cpu_frames, || {
                img = render_linear(size, &[(view, case.cpu)]);
            });
            let got = to_255(&img);
            let (mut sq, mut max) = (0.0f64, 0.0f64);
            for (a, b) in got.iter().zip(&reference) {
                let d = (a - b).abs();
                sq += d * d;
                max = max.max(d);
            }
            rows.push(AccuracyRow {
                volume: case.volume_name.clone(),
                view: case.view_name.clone(),
                method: method.name(),
                step,
                gpu_ms,
                cpu_ms,
                rmse_255: (sq / got.len().max(1) as f64).sqrt(),
                max_255: max,
                intensity,
            });
        }
    }
    Ok(AccuracyReport {
        adapter: ctx.adapter_info.name.clone(),
        size,
        rows,
    })
}

/// Per method and step: the mean over all cases of time and error.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub method: &'static str,
    pub step: Option<f32>,
    pub gpu_ms: f64,
    pub cpu_ms: f64,
    pub rmse_255: f64,
    pub max_255: f64,
}

impl AccuracyReport {
    pub fn summary(&self) -> Vec<Summary> {
        let mut keys: Vec<(&'static str, Option<f32>)> = Vec::new();
        for r in &self.rows {
            if !keys.contains(&(r.method, r.step)) {
                keys.push((r.method, r.step));
            }
        }
        keys.into_iter()
            .map(|(method, step)| {
                let rs: Vec<&AccuracyRow> = self
                    .rows
                    .iter()
                    .filter(|r| r.method == method && r.step == step)
                    .collect();
                let n = rs.len().max(1) as f64;
                Summary {
                    method,
                    step,
                    gpu_ms: rs.iter().map(|r| r.gpu_ms).sum::<f64>() / n,
                    cpu_ms: rs.iter().map(|r| r.cpu_ms).sum::<f64>() / n,
                    rmse_255: rs.iter().map(|r| r.rmse_255).sum::<f64>() / n,
                    max_255: rs.iter().map(|r| r.max_255).fold(0.0, f64::max),
                }
            })
            .collect()
    }

    pub fn print_table(&self) {
        eprintln!(
            "accuracy {}x{} on {}",
            self.size[0], self.size[1], self.adapter
        );
        eprintln!(
            "{:<14} {:<7} {:<13} {:>9} {:>9} {:>10} {:>9} {:>9}",
            "volume", "view", "method", "step", "gpu ms", "cpu ms", "rmse/255", "max/255"
        );
        for r in &self.rows {
            eprintln!(
                "{:<14} {:<7} {:<13} {:>9} {:>9.2} {:>10.1} {:>9.3} {:>9.2}",
                r.volume,
                r.view,
                r.method,
                r.step.map_or("-".to_owned(), |s| format!("{s:.2e}")),
                r.gpu_ms,
                r.cpu_ms,
                r.rmse_255,
                r.max_255
            );
        }
        eprintln!("\nmean over all volumes and views:");
        eprintln!(
            "{:<13} {:>9} {:>9} {:>10} {:>9} {:>9}",
            "method", "step", "gpu ms", "cpu ms", "rmse/255", "max/255"
        );
        for s in self.summary() {
            eprintln!(
                "{:<13} {:>9} {:>9.2} {:>10.1} {:>9.3} {:>9.2}",
                s.method,
                s.step.map_or("-".to_owned(), |s| format!("{s:.2e}")),
                s.gpu_ms,
                s.cpu_ms,
                s.rmse_255,
                s.max_255
            );
        }
    }

    /// The error-vs-time plot: log–log, one line per method (mean over cases), `exact` as a
    /// marker on the floor (its error is zero by definition).
    pub fn plot(&self, path: &std::path::Path) -> anyhow::Result<()> {
        use plotters::prelude::*;
        static FONT: std::sync::Once = std::sync::Once::new();
        FONT.call_once(|| {
            let _ = plotters::style::register_font(
                "sans-serif",
                FontStyle::Normal,
                epaint_default_fonts::UBUNTU_LIGHT,
            );
        });
        let summary = self.summary();
        let floor = 1e-3;
        let (mut t_min, mut t_max) = (f64::MAX, 0.0f64);
        let mut e_max = 0.0f64;
        for s in &summary {
            t_min = t_min.min(s.gpu_ms);
            t_max = t_max.max(s.gpu_ms);
            e_max = e_max.max(s.rmse_255);
        }
        let (w, h) = (900u32, 600u32);
        let mut pixels = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(
                    format!(
                        "Error against run time ({}x{}, {})",
                        self.size[0], self.size[1], self.adapter
                    ),
                    ("sans-serif", 22),
                )
                .margin(16)
                .x_label_area_size(48)
                .y_label_area_size(64)
                .build_cartesian_2d(
                    (t_min * 0.7..t_max * 1.4).log_scale(),
                    (floor * 0.7..(e_max * 2.0).max(floor * 10.0)).log_scale(),
                )?;
            chart
                .configure_mesh()
                .x_desc("GPU frame time, ms (median)")
                .y_desc("RMSE against exact, 1/255")
                .label_style(("sans-serif", 15))
                .draw()?;
            let colours = [RED, BLUE, RGBColor(0, 140, 0)];
            for (i, method) in ["riemann", "riemann-last", "midpoint"].iter().enumerate() {
                let pts: Vec<(f64, f64)> = summary
                    .iter()
                    .filter(|s| s.method == *method)
                    .map(|s| (s.gpu_ms, s.rmse_255.max(floor)))
                    .collect();
                let c = colours[i];
                chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
                    .label(*method)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
            }
            let exact: Vec<(f64, f64)> = summary
                .iter()
                .filter(|s| s.method == "exact")
                .map(|s| (s.gpu_ms, floor))
                .collect();
            chart
                .draw_series(
                    exact
                        .iter()
                        .map(|&p| TriangleMarker::new(p, 8, BLACK.filled())),
                )?
                .label("exact (error 0, drawn at the floor)")
                .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, BLACK.filled()));
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 15))
                .draw()?;
            root.present()?;
        }
        let img = image::RgbImage::from_raw(w, h, pixels).expect("buffer is w·h·3 bytes");
        img.save(path)?;
        Ok(())
    }
}

/// The volumes of the study: five analytic presets and three nebulae at `voxels`, each on
/// the GPU and on the CPU.
pub fn study_volumes(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    voxels: u32,
) -> anyhow::Result<Vec<(Preset, GpuVolume, CpuVolume)>> {
    let presets = [
        Preset::Const,
        Preset::Ramp,
        Preset::Gauss,
        Preset::Shell,
        Preset::Spike,
        Preset::M2_9,
        Preset::CatsEye,
        Preset::Ngc7009,
    ];
    let mut volumes = Vec::new();
    for p in presets {
        let (file, gpu_volume) = upload_file(ctx, renderer, &preset_volume(p, voxels)?)?;
        let cpu = CpuVolume::new(file.dims(), file.read_voxels()?);
        volumes.push((p, gpu_volume, cpu));
    }
    Ok(volumes)
}

/// Every volume of the study from far, near and inside, unit radius at the origin.
pub fn study_cases(
    volumes: &[(Preset, GpuVolume, CpuVolume)],
    fov_y_rad: f64,
) -> Vec<AccuracyCase<'_>> {
    let placement = NebulaPlacement {
        center_ly: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
        radius_ly: 1.0,
    };
    let mut cases = Vec::new();
    for (p, g, c) in volumes {
        for view in View::ALL {
            cases.push(AccuracyCase {
                volume_name: p.name().to_owned(),
                view_name: view.name().to_owned(),
                gpu: g,
                cpu: c,
                placement,
                camera: nebula_camera(&placement, c.dims, view, None, fov_y_rad),
            });
        }
    }
    cases
}
