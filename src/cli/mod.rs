//! The `nebulon` command line (SPEC §6). `--json` output is one JSON document on stdout;
//! human text and progress go to stderr. Exit status: 0 success, 1 invalid input, 2 usage.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context as _, anyhow, bail};
use clap::{Args, Parser, Subcommand};
use glam::{DQuat, DVec3};
use serde_json::json;

use nebulon::catalog::{Catalog, ObjectKind, Severity};
use nebulon::gpu::target::OffscreenTarget;
use nebulon::gpu::volume_texture::Upload;
use nebulon::gpu::{AdapterPreference, Draw, FrameRenderer, GpuContext, GpuVolume};
use nebulon::raymarch::NebulaView;
use nebulon::raymarch::cpu::{CpuVolume, render_rgba8};
use nebulon::residency::ResidencySettings;
use nebulon::universe::Universe;
use nebulon::view::scene::{View, nebula_camera};
use nebulon::view::{
    Camera, DEFAULT_FOV_Y_DEG, Intensity, Method, NebulaPlacement, PassMode, RenderSettings, Step,
};
use nebulon::volume::{Preset, VolumeFile, generate};

#[derive(Parser, Debug)]
#[command(
    name = "nebulon",
    version,
    about = "A universe browser with raymarched planetary nebulae"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Fly through the universe (the default, on the bundled demo).
    Fly(FlyArgs),
    /// Render one frame headless to a PNG.
    Shot(Box<ShotArgs>),
    /// Inspect .dsc catalogs.
    #[command(subcommand)]
    Catalog(CatalogCommand),
    /// Inspect and generate .vol volumes.
    #[command(subcommand)]
    Vol(VolCommand),
    /// Render a tour headless into a numbered PNG sequence.
    Tour(TourArgs),
    /// Measurements, side by side in one run.
    Bench(BenchArgs),
}

#[derive(Args, Debug)]
struct TourArgs {
    /// The tour file (see `nebulon::tour` for the format; tours/ has examples).
    file: PathBuf,
    /// The folder for frame-00000.png, frame-00001.png, …
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    #[arg(long, default_value = "640x360", value_parser = parse_size)]
    size: [u32; 2],
    #[arg(long = "catalog")]
    catalogs: Vec<PathBuf>,
    #[arg(long)]
    demo_size: Option<u32>,
    /// Render only every n-th frame (a quick preview; the frame numbers stay those of the
    /// full movie).
    #[arg(long, default_value_t = 1)]
    every: usize,
}

#[derive(Args, Debug, Default)]
struct FlyArgs {
    /// A .dsc file or a folder of them (repeatable); the bundled demo when absent.
    #[arg(long = "catalog")]
    catalogs: Vec<PathBuf>,
    /// Select this object and fly to it.
    #[arg(long)]
    goto: Option<String>,
    /// Size (longest axis) of generated demo volumes.
    #[arg(long)]
    demo_size: Option<u32>,
    /// Run a tour in the window (Space pauses, Esc aborts).
    #[arg(long)]
    tour: Option<PathBuf>,
    /// Generate the demo volumes again instead of using the cached ones.
    #[arg(long)]
    regenerate: bool,
    /// Drive the window from a script (see `nebulon::app::script`).
    #[arg(long)]
    script: Option<PathBuf>,
    /// Window size in pixels, WxH (default: the saved size).
    #[arg(long, value_parser = parse_size)]
    size: Option<[u32; 2]>,
    /// The settings file (default: settings.toml in the user's config folder).
    #[arg(long)]
    settings: Option<PathBuf>,
}

/// An explicit camera, shared by `shot` and `bench render`.
#[derive(Args, Debug)]
struct PoseArgs {
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = DEFAULT_FOV_Y_DEG)]
    fov: f64,
    /// Radius of a --vol box (its longest half-edge).
    #[arg(long, default_value_t = 1.0)]
    radius: f64,
    /// Camera position (for --vol in the box's units, default 0,0,3R; else in ly).
    #[arg(long, value_parser = parse_vec3)]
    camera: Option<DVec3>,
    #[arg(long, value_parser = parse_vec3)]
    target: Option<DVec3>,
    #[arg(long, value_parser = parse_vec3)]
    up: Option<DVec3>,
}

impl PoseArgs {
    /// The vertical field of view in radians, if it is a usable one.
    fn fov_rad(&self) -> anyhow::Result<f64> {
        if !(self.fov > 0.0 && self.fov < 180.0) {
            bail!("--fov {} must be between 0 and 180 degrees", self.fov);
        }
        Ok(self.fov.to_radians())
    }

    /// The camera of a --vol scene: the volume at the origin, default eye on +z at 3 radii.
    fn vol_camera(&self) -> anyhow::Result<Camera> {
        let r = self.radius;
        if !(r.is_finite() && r > 0.0) {
            bail!("--radius {r} must be a positive number");
        }
        let fov = self.fov_rad()?;
        Ok(Camera::look_at(
            self.camera.unwrap_or(DVec3::new(0.0, 0.0, 3.0 * r)),
            self.target.unwrap_or(DVec3::ZERO),
            self.up.unwrap_or(DVec3::Y),
            fov,
        ))
    }

    fn vol_placement(&self) -> NebulaPlacement {
        NebulaPlacement {
            center_ly: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
            radius_ly: self.radius,
        }
    }
}

#[derive(Args, Debug)]
struct ShotArgs {
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value = "640x360", value_parser = parse_size)]
    size: [u32; 2],
    #[command(flatten)]
    pose: PoseArgs,
    /// Raymarch step in path units, in [1e-4, 1e-2] (default: one sample per voxel).
    #[arg(long)]
    step: Option<Step>,
    /// Emission intensity in [1e-3, 1e3] (default: each nebula's catalog `Intensity`, 1
    /// for --vol).
    #[arg(long)]
    intensity: Option<Intensity>,
    #[arg(long, default_value = "riemann")]
    method: Method,
    #[arg(long, default_value = "auto")]
    pass: PassMode,
    /// Render with the CPU reference instead of the GPU.
    #[arg(long)]
    cpu: bool,
    /// Turn off empty-space skipping (for comparisons; the image must not change).
    #[arg(long)]
    no_skip: bool,
    /// Turn off early ray termination (for comparisons; the image must not change).
    #[arg(long)]
    no_early_exit: bool,
    /// A .vol file, centred at the origin, axis-aligned.
    #[arg(long, conflicts_with_all = ["goto", "catalogs"])]
    vol: Option<PathBuf>,
    #[arg(long = "catalog")]
    catalogs: Vec<PathBuf>,
    #[arg(long, required_unless_present = "vol")]
    goto: Option<String>,
    /// Camera distance from the object's centre in ly (overrides --view's distance).
    #[arg(long)]
    distance: Option<f64>,
    #[arg(long, default_value = "near")]
    view: View,
    #[arg(long)]
    demo_size: Option<u32>,
    /// Generate the demo volumes again instead of using the cached ones.
    #[arg(long)]
    regenerate: bool,
}

#[derive(Subcommand, Debug)]
enum CatalogCommand {
    /// Counts per type and every error as path:line:col.
    Check {
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Look an object up by name or alias (case-insensitive).
    Find {
        name: String,
        #[arg(long = "catalog")]
        catalogs: Vec<PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand, Debug)]
enum VolCommand {
    /// Dimensions, bytes, non-zero fraction and per-channel min/mean/max.
    Info {
        file: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Generate a preset volume.
    Gen {
        #[arg(long)]
        preset: String,
        /// Voxels on the longest axis.
        #[arg(long)]
        size: u32,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// render, load, octree or accuracy
    what: String,
    #[arg(long)]
    json: bool,
    /// `load`: voxels on the longest axis (default 512). `render`, `accuracy`: WxH.
    #[arg(long)]
    size: Option<String>,
    /// Frames per measurement (the median is reported).
    #[arg(long, default_value_t = 5)]
    frames: usize,
    /// `accuracy`: also write the error-vs-time plot to this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// `render`: time this volume instead of the demo scenes (camera flags as for `shot`).
    #[arg(long)]
    vol: Option<PathBuf>,
    /// `render --vol`: times only, without the CPU reference's ray counts.
    #[arg(long)]
    no_counts: bool,
    #[command(flatten)]
    pose: PoseArgs,
    #[arg(long, default_value = "riemann")]
    method: Method,
    #[arg(long)]
    step: Option<Step>,
    #[arg(long, default_value = "1")]
    intensity: Intensity,
    /// `render` demo scenes / `accuracy` presets: voxels on the longest axis.
    #[arg(long)]
    volume_size: Option<u32>,
    /// `render`: time every frame of this tour (per-frame percentiles).
    #[arg(long)]
    tour: Option<PathBuf>,
    /// `render --tour`: frames per second of tour time.
    #[arg(long, default_value_t = 10.0)]
    fps: f64,
}

fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, got {s:?}"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| (1..=16384).contains(&n))
            .ok_or_else(|| format!("bad size {s:?}: each side must be 1..16384"))
    };
    Ok([p(w)?, p(h)?])
}

fn parse_vec3(s: &str) -> Result<DVec3, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|c| c.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("expected X,Y,Z, got {s:?}: {e}"))?;
    match v[..] {
        [x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => Ok(DVec3::new(x, y, z)),
        _ => Err(format!("expected three finite numbers X,Y,Z, got {s:?}")),
    }
}

pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command.unwrap_or(Command::Fly(FlyArgs::default())) {
        Command::Fly(args) => fly(args),
        Command::Shot(args) => shot(*args),
        Command::Catalog(CatalogCommand::Check { paths, json }) => catalog_check(&paths, json),
        Command::Catalog(CatalogCommand::Find {
            name,
            catalogs,
            json,
        }) => catalog_find(&name, &catalogs, json),
        Command::Vol(VolCommand::Info { file, json }) => vol_info(&file, json),
        Command::Vol(VolCommand::Gen { preset, size, out }) => vol_gen(&preset, size, &out),
        Command::Tour(args) => tour(args),
        Command::Bench(args) => bench(args),
    }
}

fn fly(args: FlyArgs) -> anyhow::Result<ExitCode> {
    if args.regenerate {
        Universe::load(&args.catalogs, args.demo_size)?.forget_generated_volumes();
    }
    nebulon::app::run(nebulon::app::FlyOptions {
        catalogs: args.catalogs,
        goto: args.goto,
        demo_size: args.demo_size,
        script: args.script,
        size: args.size,
        settings_path: args.settings,
        tour: args.tour,
    })?;
    Ok(ExitCode::SUCCESS)
}

fn settings_of(args: &ShotArgs) -> anyhow::Result<RenderSettings> {
    Ok(RenderSettings {
        step: args.step.map(Step::get),
        intensity: args.intensity.map_or(1.0, Intensity::get),
        method: args.method,
        pass: args.pass,
        skip_empty: !args.no_skip,
        early_exit: !args.no_early_exit,
        ..RenderSettings::default()
    })
}

fn gpu() -> anyhow::Result<GpuContext> {
    Ok(GpuContext::new_headless(
        AdapterPreference::HighPerformance,
    )?)
}

fn save_png(img: &image::RgbaImage, out: &std::path::Path) -> anyhow::Result<()> {
    img.save(out)
        .with_context(|| format!("writing {}", out.display()))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn shot(args: ShotArgs) -> anyhow::Result<ExitCode> {
    let settings = settings_of(&args)?;
    let fov = args.pose.fov_rad()?;
    if let Some(vol_path) = &args.vol {
        let file = VolumeFile::open(vol_path)?;
        let camera = args.pose.vol_camera()?;
        let placement = args.pose.vol_placement();
        let view = NebulaView::new(&camera, args.size, &placement, file.dims(), &settings);
        let img = if args.cpu {
            let vol = CpuVolume::new(file.dims(), file.voxels().to_vec());
            render_rgba8(args.size, &[(view, &vol)])
        } else {
            let ctx = gpu()?;
            let renderer = FrameRenderer::new(&ctx);
            let label = vol_path.display().to_string();
            let upload = Upload {
                budget_bytes: ResidencySettings::default().budget_bytes,
                ..Upload::new(&label, file.dims(), file.voxels())
            };
            let volume =
                GpuVolume::upload(&ctx, &renderer.volumes, upload)?.expect("never cancelled");
            let view = NebulaView::new(&camera, args.size, &placement, volume.dims, &settings);
            let target = OffscreenTarget::new(&ctx, args.size);
            target.render(
                &ctx,
                &renderer,
                &[Draw {
                    volume: &volume,
                    view,
                }],
            )?
        };
        save_png(&img, &args.out)?;
        return Ok(ExitCode::SUCCESS);
    }

    let name = args
        .goto
        .as_deref()
        .expect("clap requires --goto without --vol");
    let universe = Universe::load(&args.catalogs, args.demo_size)?;
    if args.regenerate {
        universe.forget_generated_volumes();
    }
    let id = universe
        .catalog
        .find(name)
        .ok_or_else(|| anyhow!("no object named {name:?} in the loaded catalogs"))?;
    let placement = universe.placement(id).expect("found index is valid");
    let dims = universe.volume_dims(id).unwrap_or([1, 1, 1]);
    // An explicit pose (universe frame, ly) wins over --view and --distance; the target
    // defaults to the object's centre.
    let camera = match args.pose.camera {
        Some(eye) => Camera::look_at(
            eye,
            args.pose.target.unwrap_or(placement.center_ly),
            args.pose.up.unwrap_or(DVec3::Y),
            fov,
        ),
        None => nebula_camera(&placement, dims, args.view, args.distance, fov),
    };
    let ctx = gpu()?;
    let intensity = args.intensity.map(Intensity::get);
    let img = universe.render_shot(
        &ctx,
        &camera,
        args.size,
        |id| RenderSettings {
            intensity: intensity.unwrap_or_else(|| universe.catalog_intensity(id)),
            ..settings
        },
        args.cpu,
    )?;
    save_png(&img, &args.out)?;
    Ok(ExitCode::SUCCESS)
}

/// Loads and compiles a tour, printing every located problem; `None` when it has errors.
fn load_tour(
    universe: &Universe,
    path: &std::path::Path,
    start: Camera,
) -> Option<(nebulon::tour::Tour, nebulon::tour::Timeline)> {
    match universe.compile_tour(path, start, nebulon::tour::TourSettings::default()) {
        Ok((tour, timeline)) => {
            for w in tour.warnings().iter().chain(timeline.warnings()) {
                eprintln!("{w}");
            }
            Some((tour, timeline))
        }
        Err(errors) => {
            for e in errors {
                eprintln!("{e}");
            }
            None
        }
    }
}

fn tour(args: TourArgs) -> anyhow::Result<ExitCode> {
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= 1000.0) {
        bail!("--fps {} must be in (0, 1000]", args.fps);
    }
    let universe = Universe::load(&args.catalogs, args.demo_size)?;
    let start = universe.start_camera(
        nebulon::universe::DEMO_START,
        DEFAULT_FOV_Y_DEG.to_radians(),
    );
    let Some((_, timeline)) = load_tour(&universe, &args.file, start) else {
        return Ok(ExitCode::from(1));
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let ctx = gpu()?;
    let mut headless = nebulon::universe::Headless::new(&universe, &ctx, args.size);
    let frames = timeline.frame_count(args.fps);
    let bar = indicatif::ProgressBar::new(frames as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames, {eta} left")
            .expect("valid template"),
    );
    for i in (0..frames).step_by(args.every.max(1)) {
        let f = timeline.at(i as f64 / args.fps);
        let img = headless.render(
            &f.camera,
            |id| f.settings.render_settings(universe.catalog_intensity(id)),
            false,
        )?;
        let path = args.out.join(format!("frame-{i:05}.png"));
        img.save(&path)
            .with_context(|| format!("writing {}", path.display()))?;
        bar.set_position(i as u64 + 1);
    }
    bar.finish_and_clear();
    let c = headless.residency().status().counters;
    eprintln!(
        "wrote {frames} frames ({:.1} s at {} fps) to {}; volumes loaded {} times, unloaded {}",
        timeline.duration_secs(),
        args.fps,
        args.out.display(),
        c.loads_completed,
        c.unloads
    );
    Ok(ExitCode::SUCCESS)
}

fn catalog_check(paths: &[PathBuf], json: bool) -> anyhow::Result<ExitCode> {
    let mut files = Vec::new();
    let mut total = 0usize;
    let mut any_error = false;
    for path in paths {
        let mut catalog = Catalog::new();
        let reports = match catalog.load_path(path) {
            Ok(r) => r,
            Err(e) => {
                any_error = true;
                eprintln!("error: {e}");
                files.push(json!({"path": path, "objects": {}, "errors": [{"line": 0, "col": 0, "message": e.to_string()}]}));
                continue;
            }
        };
        for r in reports {
            let n: usize = r.counts.values().sum();
            total += n;
            let objects: serde_json::Map<String, serde_json::Value> = r
                .counts
                .iter()
                .map(|(t, n)| (t.to_string(), json!(n)))
                .collect();
            let errors: Vec<_> = r
                .diagnostics
                .iter()
                .filter(|d| d.severity == Severity::Error)
                .map(|d| json!({"line": d.line, "col": d.col, "message": d.message}))
                .collect();
            let warnings: Vec<_> = r
                .diagnostics
                .iter()
                .filter(|d| d.severity == Severity::Warning)
                .map(|d| json!({"line": d.line, "col": d.col, "message": d.message}))
                .collect();
            any_error |= !errors.is_empty();
            for d in &r.diagnostics {
                eprintln!("{d}");
            }
            let counts: Vec<String> = r.counts.iter().map(|(t, n)| format!("{n} {t}")).collect();
            eprintln!(
                "{}: {} objects ({}), {} errors, {} warnings",
                r.path.display(),
                n,
                counts.join(", "),
                errors.len(),
                warnings.len()
            );
            files.push(
                json!({"path": r.path, "objects": objects, "errors": errors, "warnings": warnings}),
            );
        }
    }
    if json {
        println!("{}", json!({"files": files, "total": total}));
    }
    eprintln!("total: {total} objects");
    Ok(if any_error {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn catalog_find(name: &str, catalogs: &[PathBuf], json: bool) -> anyhow::Result<ExitCode> {
    let universe = Universe::load(catalogs, None)?;
    let Some(id) = universe.catalog.find(name) else {
        eprintln!("no object named {name:?}");
        if json {
            println!("null");
        }
        return Ok(ExitCode::from(1));
    };
    let o = universe.catalog.get(id).expect("found index is valid");
    let mesh = match &o.kind {
        ObjectKind::Nebula { mesh, .. } => mesh.as_ref().map(|m| m.display().to_string()),
        _ => None,
    };
    if json {
        let doc = json!({
            "name": o.name(),
            "aliases": o.names.iter().skip(1).collect::<Vec<_>>(),
            "type": o.object_type().to_string(),
            "position_ly": o.position_ly.to_array(),
            "radius_ly": o.radius_ly,
            "axis": o.axis.to_array(),
            "angle_deg": o.angle_deg,
            "mesh": mesh,
            "abs_mag": o.abs_mag,
            "info_url": o.info_url,
            "source": format!("{}:{}", o.source.path.display(), o.source.line),
        });
        println!("{doc}");
    } else {
        eprintln!("{} ({})", o.name(), o.object_type());
        if o.names.len() > 1 {
            eprintln!("  aliases:  {}", o.names[1..].join(" : "));
        }
        let p = o.position_ly;
        eprintln!(
            "  position: ({:.1}, {:.1}, {:.1}) ly, {:.1} ly away",
            p.x,
            p.y,
            p.z,
            p.length()
        );
        eprintln!("  radius:   {} ly", o.radius_ly);
        if let Some(m) = mesh {
            eprintln!("  mesh:     {m}");
        }
        eprintln!("  defined:  {}:{}", o.source.path.display(), o.source.line);
    }
    Ok(ExitCode::SUCCESS)
}

fn vol_info(file: &std::path::Path, json: bool) -> anyhow::Result<ExitCode> {
    let vol = VolumeFile::open(file)?;
    let s = vol.stats();
    if json {
        println!("{}", serde_json::to_string(&s)?);
    } else {
        eprintln!(
            "{}: {}x{}x{}, {} bytes, {:.2} % non-zero\n  min  {:?}\n  mean [{:.2}, {:.2}, {:.2}]\n  max  {:?}",
            file.display(),
            s.dims[0],
            s.dims[1],
            s.dims[2],
            s.bytes,
            100.0 * s.nonzero_fraction,
            s.min,
            s.mean[0],
            s.mean[1],
            s.mean[2],
            s.max
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn vol_gen(preset: &str, size: u32, out: &std::path::Path) -> anyhow::Result<ExitCode> {
    let preset: Preset = preset.parse().map_err(|e| anyhow!("{e}"))?;
    if !(1..=4096).contains(&size) {
        bail!("--size {size} must be 1..4096");
    }
    let t = std::time::Instant::now();
    let dims = generate::generate_to_file(preset, size, out, true)
        .with_context(|| format!("writing {}", out.display()))?;
    eprintln!(
        "wrote {} ({}x{}x{}) in {:.2} s",
        out.display(),
        dims[0],
        dims[1],
        dims[2],
        t.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

fn bench(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let json_out = |v: &dyn erased::Json| -> anyhow::Result<()> {
        if args.json {
            println!("{}", v.to_json()?);
        }
        Ok(())
    };
    match args.what.as_str() {
        "octree" => {
            let report = nebulon::bench::octree::run();
            report.print_table();
            json_out(&report)?;
        }
        "load" => {
            let size = match &args.size {
                Some(s) => s
                    .parse::<u32>()
                    .map_err(|_| anyhow!("--size {s:?}: expected a voxel count"))?,
                None => 512,
            };
            let ctx = gpu()?;
            let report = nebulon::bench::load::run(&ctx, size)?;
            report.print_table();
            json_out(&report)?;
        }
        "render" if args.tour.is_some() => {
            let report = bench_tour(&args)?;
            report.print_table();
            json_out(&report)?;
        }
        "render" => {
            let report = bench_render(&args)?;
            report.print_table();
            json_out(&report)?;
        }
        "accuracy" => {
            let report = bench_accuracy(&args)?;
            report.print_table();
            if let Some(plot) = &args.plot {
                report.plot(plot)?;
                eprintln!("wrote {}", plot.display());
            }
            json_out(&report)?;
        }
        other => {
            eprintln!(
                "error: unknown benchmark {other:?}; expected render, load, octree or accuracy"
            );
            return Ok(ExitCode::from(2));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `serde_json::to_string` behind a trait object, so one closure prints every report.
mod erased {
    pub trait Json {
        fn to_json(&self) -> serde_json::Result<String>;
    }
    impl<T: serde::Serialize> Json for T {
        fn to_json(&self) -> serde_json::Result<String> {
            serde_json::to_string(self)
        }
    }
}

fn image_size(arg: &Option<String>, default: [u32; 2]) -> anyhow::Result<[u32; 2]> {
    arg.as_deref()
        .map_or(Ok(default), parse_size)
        .map_err(|e| anyhow!("--size: {e}"))
}

/// Uploads a volume file whole (benchmarks: no residency, no budget).
fn upload_file(
    ctx: &GpuContext,
    renderer: &FrameRenderer,
    path: &std::path::Path,
) -> anyhow::Result<(VolumeFile, GpuVolume)> {
    let file = VolumeFile::open(path)?;
    let label = path.display().to_string();
    let volume = GpuVolume::upload(
        ctx,
        &renderer.volumes,
        Upload::new(&label, file.dims(), file.voxels()),
    )?
    .expect("never cancelled");
    Ok((file, volume))
}

fn bench_render(args: &BenchArgs) -> anyhow::Result<nebulon::bench::render::RenderBenchReport> {
    use nebulon::bench::render::{BenchScene, run};
    let size = image_size(&args.size, [640, 360])?;
    let settings = RenderSettings {
        step: args.step.map(Step::get),
        intensity: args.intensity.get(),
        method: args.method,
        ..RenderSettings::default()
    };
    let ctx = gpu()?;
    let renderer = FrameRenderer::new(&ctx);
    let fov = args.pose.fov_rad()?;
    if let Some(path) = &args.vol {
        let (file, volume) = upload_file(&ctx, &renderer, path)?;
        let cpu = (!args.no_counts).then(|| CpuVolume::new(file.dims(), file.voxels().to_vec()));
        let scene = BenchScene {
            name: path.display().to_string(),
            volume: &volume,
            placement: args.pose.vol_placement(),
            camera: args.pose.vol_camera()?,
            cpu: cpu.as_ref(),
        };
        return run(&ctx, &renderer, &[scene], size, &settings, args.frames);
    }
    // The default scenes: the eight demo nebulae, far / near / inside, presets at 256³.
    let voxels = args.volume_size.unwrap_or(256);
    let universe = Universe::load(&[], Some(voxels))?;
    let mut loaded = Vec::new();
    let mut ids: Vec<usize> = universe.volumes.keys().copied().collect();
    ids.sort_unstable();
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
            .ok_or_else(|| anyhow!("{} has no preset volume", o.name()))?;
        let (_, volume) = upload_file(
            &ctx,
            &renderer,
            &nebulon::bench::preset_volume(preset, voxels)?,
        )?;
        loaded.push((
            o.name().to_owned(),
            universe.placement(id).expect("valid id"),
            volume,
        ));
    }
    let mut scenes = Vec::new();
    for (name, placement, volume) in &loaded {
        for view in View::ALL {
            scenes.push(BenchScene {
                name: format!("{name} {}", view.name()),
                volume,
                placement: *placement,
                camera: nebula_camera(placement, volume.dims, view, None, fov),
                cpu: None,
            });
        }
    }
    run(&ctx, &renderer, &scenes, size, &settings, args.frames)
}

/// Per-frame GPU times along a tour.
#[derive(Debug, serde::Serialize)]
struct TourBenchReport {
    tour: String,
    adapter: String,
    size: [u32; 2],
    frames: usize,
    p50_ms: f64,
    p90_ms: f64,
    p99_ms: f64,
    max_ms: f64,
    loads: u64,
    unloads: u64,
}

impl TourBenchReport {
    fn print_table(&self) {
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

fn bench_tour(args: &BenchArgs) -> anyhow::Result<TourBenchReport> {
    let path = args.tour.as_ref().expect("called with --tour");
    let size = image_size(&args.size, [640, 360])?;
    let universe = Universe::load(&[], args.volume_size)?;
    let start = universe.start_camera(nebulon::universe::DEMO_START, args.pose.fov_rad()?);
    let (_, timeline) =
        load_tour(&universe, path, start).ok_or_else(|| anyhow!("the tour has errors"))?;
    let ctx = gpu()?;
    let mut headless = nebulon::universe::Headless::new(&universe, &ctx, size);
    let mut times = Vec::new();
    for i in 0..timeline.frame_count(args.fps) {
        let f = timeline.at(i as f64 / args.fps);
        times.push(headless.time_frame(&f.camera, |id| {
            f.settings.render_settings(universe.catalog_intensity(id))
        })?);
    }
    times.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        times
            .get(((times.len() as f64 - 1.0) * p).round() as usize)
            .copied()
            .unwrap_or(0.0)
    };
    let c = headless.residency().status().counters;
    Ok(TourBenchReport {
        tour: path.display().to_string(),
        adapter: ctx.adapter_info.name.clone(),
        size,
        frames: times.len(),
        p50_ms: pct(0.5),
        p90_ms: pct(0.9),
        p99_ms: pct(0.99),
        max_ms: pct(1.0),
        loads: c.loads_completed,
        unloads: c.unloads,
    })
}

fn bench_accuracy(args: &BenchArgs) -> anyhow::Result<nebulon::bench::accuracy::AccuracyReport> {
    use nebulon::bench::accuracy::{AccuracyCase, run};
    let size = image_size(&args.size, [128, 72])?;
    let fov = args.pose.fov_rad()?;
    let voxels = args.volume_size.unwrap_or(64);
    let ctx = gpu()?;
    let renderer = FrameRenderer::new(&ctx);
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
        let (file, gpu_volume) =
            upload_file(&ctx, &renderer, &nebulon::bench::preset_volume(p, voxels)?)?;
        let cpu = CpuVolume::new(file.dims(), file.voxels().to_vec());
        volumes.push((p, gpu_volume, cpu));
    }
    let placement = NebulaPlacement {
        center_ly: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
        radius_ly: 1.0,
    };
    let mut cases = Vec::new();
    for (p, g, c) in &volumes {
        for view in View::ALL {
            cases.push(AccuracyCase {
                volume_name: p.name().to_owned(),
                view_name: view.name().to_owned(),
                gpu: g,
                cpu: c,
                placement,
                camera: nebula_camera(&placement, c.dims, view, None, fov),
            });
        }
    }
    run(
        &ctx,
        &renderer,
        &cases,
        size,
        args.frames,
        args.frames.div_ceil(2),
    )
}
