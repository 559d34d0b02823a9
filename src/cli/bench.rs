//! `nebulon bench …`: one subcommand per measurement, each with its own flags. The
//! measurements themselves live in [`nebulon::bench`]; this file only reads arguments and
//! prints the reports (a table on stderr, JSON on stdout with `--json`).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::anyhow;
use clap::{Args, Subcommand};
use serde::Serialize;

use nebulon::bench;
use nebulon::gpu::FrameRenderer;
use nebulon::raymarch::cpu::CpuVolume;
use nebulon::tour::{Timeline, Tour};
use nebulon::universe::{DEMO_START, Universe};
use nebulon::view::{Intensity, Method, RenderSettings, Step};
use nebulon::volume::format::Access;

use super::render::{PoseArgs, load_tour};
use super::values::{Count, FovDeg, Fps, VoxelSize};
use super::{gpu, parse_size};

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Frame times of the demo scenes (or of --vol, or of every frame of --tour) with and
    /// without each saving.
    Render(RenderArgs),
    /// Streaming a large volume into a texture, against memcpy: from its memory map and
    /// with positioned reads, interleaved.
    Load {
        /// Voxels on the longest axis of the Cat's Eye preset that is loaded.
        #[arg(long, default_value = "512", allow_negative_numbers = true)]
        size: VoxelSize,
        /// Only positioned reads, no memory map.
        #[arg(long)]
        no_mmap: bool,
        #[arg(long)]
        json: bool,
    },
    /// The octree's distance and frustum queries against a scan of 1,000,000 objects.
    Octree {
        #[arg(long)]
        json: bool,
    },
    /// The star octree against a linear scan: the bundled catalog's stars and 1,000,000
    /// synthetic ones.
    Stars {
        #[arg(long)]
        json: bool,
    },
    /// The stars' share of whole frames of the bundled universe, with and without stars
    /// interleaved.
    Sky {
        #[arg(long, default_value = "1280x720", value_parser = parse_size)]
        size: [u32; 2],
        /// Frames per pose and variant (the median is reported).
        #[arg(long, default_value = "5", allow_negative_numbers = true)]
        frames: Count,
        #[arg(long, allow_negative_numbers = true)]
        demo_size: Option<VoxelSize>,
        #[arg(long)]
        json: bool,
    },
    /// Error against run time of every method and step.
    Accuracy(AccuracyArgs),
    /// A 512×512 photograph into a 256³ volume (`vol reconstruct`), timed.
    Reconstruct {
        /// Runs (the median is reported).
        #[arg(long, default_value = "5", allow_negative_numbers = true)]
        frames: Count,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[arg(long)]
    json: bool,
    #[arg(long, default_value = "640x360", value_parser = parse_size)]
    size: [u32; 2],
    /// Frames per measurement (the median is reported).
    #[arg(long, default_value = "5", allow_negative_numbers = true)]
    frames: Count,
    /// Time this volume instead of the demo scenes (camera flags as for `shot`).
    #[arg(long, conflicts_with = "tour")]
    vol: Option<PathBuf>,
    /// With --vol: times only, without the CPU reference's ray counts.
    #[arg(long)]
    no_counts: bool,
    #[command(flatten)]
    pose: PoseArgs,
    #[arg(long, default_value = "riemann")]
    method: Method,
    #[arg(long, allow_negative_numbers = true)]
    step: Option<Step>,
    #[arg(long, default_value = "1", allow_negative_numbers = true)]
    intensity: Intensity,
    /// Voxels on the longest axis of the demo volumes (default: 256 for the demo scenes,
    /// the demo universe's own size for --tour).
    #[arg(long, allow_negative_numbers = true)]
    volume_size: Option<VoxelSize>,
    /// Time every frame of this tour (per-frame percentiles) on the bundled demo volumes.
    #[arg(long)]
    tour: Option<PathBuf>,
    /// With --tour: frames per second of tour time.
    #[arg(long, default_value = "10", allow_negative_numbers = true)]
    fps: Fps,
    /// With --tour: every frame through the window's frame budget (waits play on a clock
    /// of the measured frame times; reports how the rests refine).
    #[arg(long, requires = "tour")]
    adaptive: bool,
    /// With --adaptive: the frame budget in ms.
    #[arg(
        long,
        requires = "adaptive",
        default_value_t = nebulon::view::budget::DEFAULT_BUDGET_MS,
        value_parser = super::render::parse_budget_ms,
        allow_negative_numbers = true
    )]
    budget_ms: f64,
}

#[derive(Args, Debug)]
pub struct AccuracyArgs {
    #[arg(long)]
    json: bool,
    #[arg(long, default_value = "128x72", value_parser = parse_size)]
    size: [u32; 2],
    /// Frames per GPU timing (the median is reported); the CPU times half as many.
    #[arg(long, default_value = "5", allow_negative_numbers = true)]
    frames: Count,
    /// Also write the error-vs-time plot to this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Vertical field of view in degrees, in (0, 180).
    #[arg(long, default_value_t = FovDeg::DEFAULT, allow_negative_numbers = true)]
    fov: FovDeg,
    /// Voxels on the longest axis of the study's presets.
    #[arg(long, default_value = "64", allow_negative_numbers = true)]
    volume_size: VoxelSize,
}

fn print_json(json: bool, report: &impl Serialize) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string(report)?);
    }
    Ok(())
}

pub fn run(command: BenchCommand) -> anyhow::Result<ExitCode> {
    match command {
        BenchCommand::Octree { json } => {
            let report = bench::octree::run();
            report.print_table();
            print_json(json, &report)?;
        }
        BenchCommand::Sky {
            size,
            frames,
            demo_size,
            json,
        } => {
            let universe = Universe::load(&[], demo_size.map(VoxelSize::get))?;
            let report = bench::sky::run(&gpu()?, &universe, size, frames.get())?;
            report.print_table();
            print_json(json, &report)?;
        }
        BenchCommand::Stars { json } => {
            let report = bench::stars::run(
                &nebulon::bundled::catalog_dir(),
                bench::stars::SYNTHETIC_STARS,
                9,
            )?;
            report.print_table();
            print_json(json, &report)?;
        }
        BenchCommand::Load {
            size,
            no_mmap,
            json,
        } => {
            let accesses: &[Access] = if no_mmap {
                &[Access::Read]
            } else {
                &[Access::Map, Access::Read]
            };
            let report = bench::load::run(&gpu()?, size.get(), accesses)?;
            report.print_table();
            print_json(json, &report)?;
        }
        BenchCommand::Render(args) if args.adaptive => {
            let report = render_tour_adaptive(&args)?;
            report.print_table();
            print_json(args.json, &report)?;
        }
        BenchCommand::Render(args) if args.tour.is_some() => {
            let report = render_tour(&args)?;
            report.print_table();
            print_json(args.json, &report)?;
        }
        BenchCommand::Render(args) => {
            let report = render(&args)?;
            report.print_table();
            print_json(args.json, &report)?;
        }
        BenchCommand::Reconstruct { frames, json } => {
            let report = super::reconstruct::bench(frames.get())?;
            print_json(json, &report)?;
        }
        BenchCommand::Accuracy(args) => {
            let report = accuracy(&args)?;
            report.print_table();
            if let Some(plot) = &args.plot {
                report.plot(plot)?;
                eprintln!("wrote {}", plot.display());
            }
            print_json(args.json, &report)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn render(args: &RenderArgs) -> anyhow::Result<bench::render::RenderBenchReport> {
    use bench::render::{BenchScene, demo_scenes, demo_volumes};
    let settings = RenderSettings {
        step: args.step.map(Step::get),
        intensity: args.intensity.get(),
        method: args.method,
        ..RenderSettings::default()
    };
    let ctx = gpu()?;
    let renderer = FrameRenderer::new(&ctx);
    let fov = args.pose.fov_rad();
    let run = |scenes: &[BenchScene<'_>]| {
        bench::render::run(
            &ctx,
            &renderer,
            scenes,
            args.size,
            &settings,
            args.frames.get(),
        )
    };
    if let Some(path) = &args.vol {
        let (file, volume) = bench::upload_file(&ctx, &renderer, path)?;
        let cpu = if args.no_counts {
            None
        } else {
            Some(CpuVolume::new(file.dims(), file.read_voxels()?))
        };
        return run(&[BenchScene {
            name: path.display().to_string(),
            volume: &volume,
            placement: args.pose.vol_placement(),
            camera: args.pose.vol_camera(),
            cpu: cpu.as_ref(),
        }]);
    }
    let voxels = args.volume_size.map_or(256, VoxelSize::get);
    let universe = Universe::load(&[], Some(voxels))?;
    let volumes = demo_volumes(&ctx, &renderer, &universe, voxels)?;
    let mut report = run(&demo_scenes(&volumes, fov))?;
    let dusty = bench::dusty::dusty_volume(&ctx, &renderer, voxels.min(64))?;
    report.dust.push(bench::dusty::lighting_cost(
        &ctx,
        &renderer,
        &dusty,
        args.size,
        fov,
        &settings,
        args.frames.get(),
    )?);
    Ok(report)
}

/// The demo universe and `--tour` compiled against it from the demo's start, with the
/// tour's name.
fn tour_bench_setup(args: &RenderArgs) -> anyhow::Result<(Universe, Tour, Timeline, String)> {
    let path = args.tour.as_ref().expect("called with --tour");
    let universe = Universe::load(&[], args.volume_size.map(VoxelSize::get))?;
    let start = universe.start_camera(DEMO_START, args.pose.fov_rad());
    let (tour, timeline) =
        load_tour(&universe, path, start).ok_or_else(|| anyhow!("the tour has errors"))?;
    Ok((universe, tour, timeline, path.display().to_string()))
}

fn render_tour(args: &RenderArgs) -> anyhow::Result<bench::tour::TourBenchReport> {
    let (universe, _, timeline, name) = tour_bench_setup(args)?;
    bench::tour::run(
        &gpu()?,
        &universe,
        &name,
        &timeline,
        args.size,
        args.fps.get(),
    )
}

fn render_tour_adaptive(args: &RenderArgs) -> anyhow::Result<bench::tour::AdaptiveTourReport> {
    let (universe, tour, timeline, name) = tour_bench_setup(args)?;
    bench::tour::run_adaptive(
        &gpu()?,
        &universe,
        (&name, &tour, &timeline),
        args.size,
        args.fps.get(),
        args.budget_ms,
    )
}

fn accuracy(args: &AccuracyArgs) -> anyhow::Result<bench::accuracy::AccuracyReport> {
    let ctx = gpu()?;
    let renderer = FrameRenderer::new(&ctx);
    let volumes = bench::accuracy::study_volumes(&ctx, &renderer, args.volume_size.get())?;
    let cases = bench::accuracy::study_cases(&volumes, args.fov.radians());
    let mut report = bench::accuracy::run(
        &ctx,
        &renderer,
        &cases,
        args.size,
        args.frames.get(),
        args.frames.get().div_ceil(2),
    )?;
    // Issue 28: each method's dusty march against the finest one at a very fine step, on a
    // small image (the reference takes 8192 steps a ray, and so does the GPU at step 1e-4:
    // seconds a frame on lavapipe) with at most 2 timed frames a step.
    let dusty = bench::dusty::dusty_volume(&ctx, &renderer, args.volume_size.get().min(32))?;
    report.rows.extend(bench::dusty::accuracy_rows(
        &ctx,
        &renderer,
        &dusty,
        [args.size[0].min(64), args.size[1].min(36)],
        args.fov.radians(),
        &Method::ALL,
        &bench::accuracy::STEPS,
        args.frames.get().min(2),
    )?);
    Ok(report)
}
