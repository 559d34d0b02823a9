//! `nebulon bench render`: frame times of scenes with and without each saving (empty-space
//! skipping, early ray termination), measured side by side in one run, as ratios.

use std::time::Instant;

use serde::Serialize;

use super::{median, preset_volume, upload_file};
use crate::gpu::target::OffscreenTarget;
use crate::gpu::{Draw, FrameRenderer, GpuContext, GpuVolume};
use crate::raymarch::NebulaView;
use crate::universe::Universe;
use crate::view::scene::{View, nebula_camera};
use crate::view::{Camera, NebulaPlacement, RenderSettings};
use crate::volume::Preset;

/// A saving switched on or off.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// Everything on (the default).
    All,
    NoSkip,
    NoEarlyExit,
    /// Brute force: every step of every ray.
    None,
}

impl Variant {
    pub const ALL: [Variant; 4] = [
        Variant::All,
        Variant::NoSkip,
        Variant::NoEarlyExit,
        Variant::None,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Variant::All => "all-savings",
            Variant::NoSkip => "no-skip",
            Variant::NoEarlyExit => "no-early-exit",
            Variant::None => "brute-force",
        }
    }

    pub fn apply(self, s: RenderSettings) -> RenderSettings {
        let (skip, early) = match self {
            Variant::All => (true, true),
            Variant::NoSkip => (false, true),
            Variant::NoEarlyExit => (true, false),
            Variant::None => (false, false),
        };
        RenderSettings {
            skip_empty: skip,
            early_exit: early,
            ..s
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct RenderRow {
    pub scene: String,
    pub variant: &'static str,
    pub median_ms: f64,
    pub frames: usize,
    /// Brute-force time over this variant's time (> 1: this variant is faster).
    pub speedup: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct RenderBenchReport {
    pub adapter: String,
    pub size: [u32; 2],
    pub rows: Vec<RenderRow>,
}

/// One scene to time: a resident volume, where it sits, and the camera.
pub struct BenchScene<'a> {
    pub name: String,
    pub volume: &'a GpuVolume,
    pub placement: NebulaPlacement,
    pub camera: Camera,
}

/// Times every scene under every variant, interleaving variants frame by frame so that
/// drifting machine load hits them alike.
pub fn run(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    scenes: &[BenchScene<'_>],
    size: [u32; 2],
    settings: &RenderSettings,
    frames: usize,
) -> anyhow::Result<RenderBenchReport> {
    let target = OffscreenTarget::new(ctx, size);
    let mut rows = Vec::new();
    for scene in scenes {
        let mut times: Vec<Vec<f64>> = vec![Vec::new(); Variant::ALL.len()];
        // One warm-up frame per variant builds pipelines and faults the texture in.
        for round in 0..=frames {
            for (v, variant) in Variant::ALL.iter().enumerate() {
                let s = variant.apply(*settings);
                let view =
                    NebulaView::new(&scene.camera, size, &scene.placement, scene.volume.dims, &s);
                let t = Instant::now();
                target.render_no_readback(
                    ctx,
                    renderer,
                    &[Draw {
                        volume: scene.volume,
                        view,
                    }],
                )?;
                if round > 0 {
                    times[v].push(t.elapsed().as_secs_f64() * 1e3);
                }
            }
        }
        let medians: Vec<f64> = times.iter_mut().map(|t| median(t)).collect();
        let brute = medians[Variant::ALL.len() - 1];
        for (variant, ms) in Variant::ALL.iter().zip(&medians) {
            rows.push(RenderRow {
                scene: scene.name.clone(),
                variant: variant.name(),
                median_ms: *ms,
                frames,
                speedup: brute / ms.max(1e-9),
            });
        }
    }
    Ok(RenderBenchReport {
        adapter: ctx.adapter_info.name.clone(),
        size,
        rows,
    })
}

impl RenderBenchReport {
    pub fn print_table(&self) {
        eprintln!(
            "render {}x{} on {}",
            self.size[0], self.size[1], self.adapter
        );
        eprintln!(
            "{:<28} {:<14} {:>10} {:>8}",
            "scene", "variant", "median ms", "speedup"
        );
        for r in &self.rows {
            eprintln!(
                "{:<28} {:<14} {:>10.2} {:>7.2}x",
                r.scene, r.variant, r.median_ms, r.speedup
            );
        }
        let all: Vec<f64> = self
            .rows
            .iter()
            .filter(|r| r.variant == Variant::All.name())
            .map(|r| r.median_ms)
            .collect();
        if !all.is_empty() {
            let mut sorted = all.clone();
            eprintln!(
                "all savings: median frame {:.2} ms over {} scenes, worst {:.2} ms",
                median(&mut sorted),
                all.len(),
                all.iter().copied().fold(0.0, f64::max)
            );
        }
    }
}

/// The demo scenes: the eight demo nebulae of `universe` from far, near and inside, each
/// with its preset volume at `voxels` uploaded whole. The volumes come back beside the
/// scenes' names and placements; [`BenchScene`]s borrow them.
pub fn demo_volumes(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    universe: &Universe,
    voxels: u32,
) -> anyhow::Result<Vec<(String, NebulaPlacement, GpuVolume)>> {
    let mut ids: Vec<usize> = universe.volumes.keys().copied().collect();
    ids.sort_unstable();
    let mut loaded = Vec::new();
    for id in ids {
        let o = universe
            .catalog
            .get(id)
            .expect("volume ids are catalog ids");
        let preset = universe.volumes[&id]
            .path()
            .file_stem()
            .and_then(|s| s.to_str())
            .and_then(Preset::from_name)
            .ok_or_else(|| anyhow::anyhow!("{} has no preset volume", o.name()))?;
        let (_, volume) = upload_file(ctx, renderer, &preset_volume(preset, voxels)?)?;
        let placement = universe.placement(id).expect("valid id");
        loaded.push((o.name().to_owned(), placement, volume));
    }
    Ok(loaded)
}

/// The far, near and inside scene of each of `volumes` (see [`demo_volumes`]).
pub fn demo_scenes(
    volumes: &[(String, NebulaPlacement, GpuVolume)],
    fov_y_rad: f64,
) -> Vec<BenchScene<'_>> {
    let mut scenes = Vec::new();
    for (name, placement, volume) in volumes {
        for view in View::ALL {
            scenes.push(BenchScene {
                name: format!("{name} {}", view.name()),
                volume,
                placement: *placement,
                camera: nebula_camera(placement, volume.dims, view, None, fov_y_rad),
            });
        }
    }
    scenes
}
