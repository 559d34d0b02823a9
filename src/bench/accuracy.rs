//! `nebulon bench accuracy`: numerical error against run time. For each volume and view,
//! every method at steps spread over [1e-4, 1e-2] is timed on the adapter (median of
//! several frames) and on the CPU reference, and its error is measured against `exact`.
//! One more row per case, `exact-lod`, is `exact` at the mip level the moving window picks
//! (`Lod::PixelMatched`): the error level of detail adds, against full-resolution `exact`.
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
use crate::raymarch::lod::pixel_matched_level;
use crate::view::scene::{View, nebula_camera};
use crate::view::{Camera, Method, NebulaPlacement, RenderSettings};
use crate::volume::Preset;
use crate::volume::mip::mip_reference;

/// The steps of the fixed-step methods: log-spaced over the thesis's range, two per decade.
pub const STEPS: [f32; 5] = [1e-4, 3.162e-4, 1e-3, 3.162e-3, 1e-2];

#[derive(Clone, Debug, Serialize)]
pub struct AccuracyRow {
    pub volume: String,
    pub view: String,
    /// A method's name; `exact-lod` is `exact` at the level of detail a moving window
    /// would pick (`Lod::PixelMatched`), measured against `exact` at full resolution;
    /// `dusty-` and a method's name, the dusty volume's rows ([`super::dusty::row_name`]).
    pub method: &'static str,
    /// `None` for `exact`, which has no step.
    pub step: Option<f32>,
    /// The mip level sampled (0: full resolution).
    pub level: u32,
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
    /// Every mip level on the CPU, finest first.
    pub cpu: &'a [CpuVolume],
    pub placement: NebulaPlacement,
    pub camera: Camera,
}

fn to_255(img: &[Vec3]) -> Vec<f64> {
    img.iter()
        .flat_map(|p| p.to_array())
        .map(|c| c.clamp(0.0, 1.0) as f64 * 255.0)
        .collect()
}

/// The median time of `frames` runs of `frame`, in ms. A run that fails ends the timing
/// with its error: a frame that did not draw is never counted as a fast one.
fn time_ms<E>(frames: usize, mut frame: impl FnMut() -> Result<(), E>) -> Result<f64, E> {
    let mut t = Vec::with_capacity(frames);
    for _ in 0..frames.max(1) {
        let s = Instant::now();
        frame()?;
        t.push(s.elapsed().as_secs_f64() * 1e3);
    }
    Ok(median(&mut t))
}

/// The error of one image against the reference: (RMSE, max), both in 1/255.
fn error_255(got: &[f64], reference: &[f64]) -> (f64, f64) {
    let (mut sq, mut max) = (0.0f64, 0.0f64);
    for (a, b) in got.iter().zip(reference) {
        let d = (a - b).abs();
        sq += d * d;
        max = max.max(d);
    }
    ((sq / got.len().max(1) as f64).sqrt(), max)
}

/// One row: a method, its step and the level it samples.
struct Variant {
    name: &'static str,
    method: Method,
    step: Option<f32>,
    level: u32,
}

/// The variants of one case: `exact`, every fixed-step method at every step, and `exact`
/// at the pixel-matched level of detail.
fn variants(case: &AccuracyCase<'_>, size: [u32; 2]) -> Vec<Variant> {
    let plain = |method: Method, step| Variant {
        name: method.name(),
        method,
        step,
        level: 0,
    };
    let mut v = vec![plain(Method::Exact, None)];
    for m in [Method::Riemann, Method::RiemannLast, Method::Midpoint] {
        v.extend(STEPS.iter().map(|&s| plain(m, Some(s))));
    }
    let level = pixel_matched_level(
        &case.camera,
        size,
        &case.placement,
        case.cpu[0].dims,
        case.cpu.len() as u32,
    );
    v.push(Variant {
        name: "exact-lod",
        level,
        ..plain(Method::Exact, None)
    });
    v
}

pub fn run(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    cases: &[AccuracyCase<'_>],
    size: [u32; 2],
    gpu_frames: usize,
    cpu_frames: usize,
) -> anyhow::Result<AccuracyReport> {
    let target = OffscreenTarget::new(ctx, size)?;
    let mut rows = Vec::new();
    for case in cases {
        let settings_for = |method, step, intensity| RenderSettings {
            method,
            step,
            intensity,
            ..RenderSettings::default()
        };
        let dims = case.cpu[0].dims;
        let view_of = |s: &RenderSettings, level| {
            NebulaView::at_level(&case.camera, size, &case.placement, dims, level, s)
        };
        // Exposure from the exact image at intensity 1 (early exit off: nothing saturates).
        let probe = RenderSettings {
            early_exit: false,
            ..settings_for(Method::Exact, None, 1.0)
        };
        let exact1 = render_linear(size, &[(view_of(&probe, 0), &case.cpu[0])]);
        let mut values: Vec<f32> = exact1.iter().flat_map(|p| p.to_array()).collect();
        values.sort_by(f32::total_cmp);
        let p99 = values[(values.len() as f64 * 0.99) as usize].max(1e-6);
        let intensity = (0.8 / p99).clamp(1e-3, 1e3);

        let exact_settings = settings_for(Method::Exact, None, intensity);
        let reference = to_255(&render_linear(
            size,
            &[(view_of(&exact_settings, 0), &case.cpu[0])],
        ));
        for variant in variants(case, size) {
            let s = settings_for(variant.method, variant.step, intensity);
            let view = view_of(&s, variant.level);
            let cpu = &case.cpu[variant.level as usize];
            let draws = [Draw {
                volume: case.gpu,
                view,
            }];
            target.render_no_readback(ctx, renderer, &draws)?;
            let gpu_ms = time_ms(gpu_frames, || {
                target.render_no_readback(ctx, renderer, &draws)
            })?;
            let mut img = Vec::new();
            let cpu_ms = time_ms(cpu_frames, || {
                img = render_linear(size, &[(view, cpu)]);
                Ok::<_, std::convert::Infallible>(())
            })?;
            let (rmse_255, max_255) = error_255(&to_255(&img), &reference);
            rows.push(AccuracyRow {
                volume: case.volume_name.clone(),
                view: case.view_name.clone(),
                method: variant.name,
                step: variant.step,
                level: variant.level,
                gpu_ms,
                cpu_ms,
                rmse_255,
                max_255,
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
            "{:<14} {:<7} {:<13} {:>9} {:>5} {:>9} {:>10} {:>9} {:>9}",
            "volume", "view", "method", "step", "level", "gpu ms", "cpu ms", "rmse/255", "max/255"
        );
        for r in &self.rows {
            eprintln!(
                "{:<14} {:<7} {:<13} {:>9} {:>5} {:>9.2} {:>10.1} {:>9.3} {:>9.2}",
                r.volume,
                r.view,
                r.method,
                r.step.map_or("-".to_owned(), |s| format!("{s:.2e}")),
                r.level,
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
/// the GPU and on the CPU (every mip level).
pub fn study_volumes(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    voxels: u32,
) -> anyhow::Result<Vec<(Preset, GpuVolume, Vec<CpuVolume>)>> {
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
        let cpu = mip_reference(file.dims(), &file.read_voxels()?)
            .into_iter()
            .map(|(dims, voxels)| CpuVolume::new(dims, voxels))
            .collect();
        volumes.push((p, gpu_volume, cpu));
    }
    Ok(volumes)
}

/// Every volume of the study from far, near and inside, unit radius at the origin.
pub fn study_cases(
    volumes: &[(Preset, GpuVolume, Vec<CpuVolume>)],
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
                camera: nebula_camera(&placement, c[0].dims, view, None, fov_y_rad),
            });
        }
    }
    cases
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issue_29_a_frame_that_fails_ends_the_timing_with_its_error() {
        // The third of five frames fails: the timing is that error, not a median of the
        // four that drew plus one that did nothing.
        let mut calls = 0;
        let timed = time_ms(5, || {
            calls += 1;
            if calls == 3 {
                Err(format!("frame {calls} failed"))
            } else {
                Ok(())
            }
        });
        assert_eq!(timed, Err("frame 3 failed".to_owned()));
        assert_eq!(calls, 3, "no frame is drawn after the failure");
        let ok = time_ms(4, || Ok::<_, String>(()));
        assert!(ok.is_ok_and(|ms| ms >= 0.0));
    }
}
