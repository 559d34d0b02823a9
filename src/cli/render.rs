//! The commands that render or open the window: `fly`, `shot` and `tour`, and the explicit
//! camera (`--camera`, `--target`, `--up`, `--fov`) they share with `bench render`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context as _, anyhow};
use clap::Args;
use glam::{DQuat, DVec3};

use nebulon::catalog::CatalogRef;
use nebulon::gpu::target::OffscreenTarget;
use nebulon::gpu::volume_texture::Upload;
use nebulon::gpu::{Draw, FrameRenderer, GpuVolume};
use nebulon::raymarch::NebulaView;
use nebulon::raymarch::cpu::{CpuVolume, render_rgba8};
use nebulon::residency::ResidencySettings;
use nebulon::universe::Universe;
use nebulon::view::scene::{View, nebula_camera};
use nebulon::view::sky_projection::{SkyFrame, SkyMapping, SkyProjection, render_sky};
use nebulon::view::starlight::{FaintestMag, StarLight};
use nebulon::view::{
    Camera, DEFAULT_FOV_Y_DEG, Intensity, Method, NebulaPlacement, PassMode, RenderSettings, Step,
};
use nebulon::volume::VolumeFile;

use super::values::{Count, FovDeg, Fps, GlowBrightness, Positive, VoxelSize};
use super::{gpu, parse_size, parse_vec3, save_png};

#[derive(Args, Debug, Default)]
pub(super) struct FlyArgs {
    /// A .dsc file or a folder of them (repeatable); the bundled demo when absent.
    #[arg(long = "catalog")]
    catalogs: Vec<PathBuf>,
    /// Select this object and fly to it.
    #[arg(long)]
    goto: Option<String>,
    /// Size (longest axis) of generated demo volumes.
    #[arg(long, allow_negative_numbers = true)]
    demo_size: Option<VoxelSize>,
    /// Run a tour in the window (Space pauses, Esc aborts).
    #[arg(long)]
    tour: Option<PathBuf>,
    /// The frame budget in ms (default: the saved one, 33): while the view changes, the
    /// volumes render at a lower resolution to hold it, then refine.
    #[arg(long, value_parser = parse_budget_ms, allow_negative_numbers = true)]
    budget_ms: Option<f64>,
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
    /// Start with the galaxy off: no glow, no generated stars (F9 turns it on; the saved
    /// setting is not changed unless F9 is pressed).
    #[arg(long)]
    no_galaxy: bool,
    /// Leave the Milky Way's glow out and keep the generated stars (on a CPU renderer the
    /// glow's cube takes minutes to draw).
    #[arg(long)]
    no_glow: bool,
}

#[derive(Args, Debug)]
pub(super) struct TourArgs {
    /// The tour file (see `nebulon::tour` for the format; tours/ has examples).
    file: PathBuf,
    /// The folder for frame-00000.png, frame-00001.png, …
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value = "30", allow_negative_numbers = true)]
    fps: Fps,
    #[arg(long, default_value = "640x360", value_parser = parse_size)]
    size: [u32; 2],
    #[arg(long = "catalog")]
    catalogs: Vec<PathBuf>,
    #[arg(long, allow_negative_numbers = true)]
    demo_size: Option<VoxelSize>,
    /// Render only every n-th frame (a quick preview; the frame numbers stay those of the
    /// full movie).
    #[arg(long, default_value = "1", allow_negative_numbers = true)]
    every: Count,
    #[command(flatten)]
    stars: StarArgs,
    /// Hide every nebula, its volume and its sprite (Celestia's `^` in the window).
    #[arg(long)]
    no_nebulae: bool,
}

/// How `shot` and `tour` draw stars.
#[derive(Args, Debug)]
pub(super) struct StarArgs {
    /// Leave the stars out.
    #[arg(long)]
    no_stars: bool,
    /// The Milky Way glow's brightness, in [0, 100] (1: the dark-adapted eye's band; the
    /// glow is drawn when a catalog has a `Milky Way` entry, and not with `--no-galaxy`).
    #[arg(long, default_value_t = GlowBrightness::DEFAULT, allow_negative_numbers = true)]
    pub(super) glow_brightness: GlowBrightness,
    /// The faintest apparent magnitude drawn, in [1, 15] (the window's `[` and `]`).
    #[arg(
        long,
        default_value_t = FaintestMag::DEFAULT,
        value_parser = parse_faintest_mag,
        allow_negative_numbers = true
    )]
    faintest_mag: f32,
    /// Leave the galaxy out: no glow and no generated stars (the frame is the catalogs'
    /// alone).
    #[arg(long)]
    no_galaxy: bool,
}

impl StarArgs {
    /// Whether the galaxy is drawn (`--no-galaxy`).
    pub(super) fn galaxy(&self) -> bool {
        !self.no_galaxy
    }

    pub(super) fn light(&self) -> Option<StarLight> {
        (!self.no_stars).then(|| StarLight {
            faintest_mag: FaintestMag::clamped(self.faintest_mag),
            ..StarLight::default()
        })
    }
}

fn parse_faintest_mag(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (FaintestMag::MIN..=FaintestMag::MAX).contains(&v) => Ok(v),
        _ => Err(format!(
            "{s:?} is not a magnitude in [{}, {}]",
            FaintestMag::MIN,
            FaintestMag::MAX
        )),
    }
}

/// An explicit camera, shared by `shot` and `bench render`.
#[derive(Args, Debug)]
pub(super) struct PoseArgs {
    /// Vertical field of view in degrees, in (0, 180).
    #[arg(long, default_value_t = FovDeg::DEFAULT, allow_negative_numbers = true)]
    fov: FovDeg,
    /// Radius of a --vol box (its longest half-edge), above 0.
    #[arg(long, default_value = "1", allow_negative_numbers = true)]
    radius: Positive,
    /// Camera position (for --vol in the box's units, default 0,0,3R; else in ly: with
    /// --goto the default is the object's view, without it the Sun).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    camera: Option<DVec3>,
    /// Where the camera looks (default: the --vol box's centre or the --goto object;
    /// without --goto and --vol, it is the pose of a free camera in the universe).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    target: Option<DVec3>,
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    up: Option<DVec3>,
}

impl PoseArgs {
    /// The vertical field of view in radians.
    pub(super) fn fov_rad(&self) -> f64 {
        self.fov.radians()
    }

    /// The camera of a --vol scene: the volume at the origin, default eye on +z at 3 radii.
    pub(super) fn vol_camera(&self) -> Camera {
        let r = self.radius.get();
        Camera::look_at(
            self.camera.unwrap_or(DVec3::new(0.0, 0.0, 3.0 * r)),
            self.target.unwrap_or(DVec3::ZERO),
            self.up.unwrap_or(DVec3::Y),
            self.fov_rad(),
        )
    }

    pub(super) fn vol_placement(&self) -> NebulaPlacement {
        NebulaPlacement {
            center_ly: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
            radius_ly: self.radius.get(),
        }
    }
}

#[derive(Args, Debug)]
pub(super) struct ShotArgs {
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value = "640x360", value_parser = parse_size)]
    size: [u32; 2],
    #[command(flatten)]
    pose: PoseArgs,
    #[command(flatten)]
    stars: StarArgs,
    /// `perspective` (--fov), or the whole sky: `equirect` (longitude across, latitude up,
    /// in --frame) or `fisheye` (the equidistant 180° dome master around --target).
    #[arg(long, default_value = "perspective")]
    projection: SkyProjection,
    /// The frame of --projection equirect: `galactic` (l = 0 at the centre) or
    /// `equatorial` (RA 0 h at the centre); longitude grows to the left, north is up.
    #[arg(long, default_value = "galactic")]
    frame: SkyFrame,
    /// Raymarch step in path units, in [1e-4, 1e-2] (default: one sample per voxel).
    #[arg(long, allow_negative_numbers = true)]
    step: Option<Step>,
    /// Emission intensity in [1e-3, 1e3] (default: each nebula's catalog `Intensity`, 1
    /// for --vol).
    #[arg(long, allow_negative_numbers = true)]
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
    /// The object to look at; without it (and without --vol), --target (and --camera, the
    /// Sun by default) give a free camera in the universe.
    #[arg(long, required_unless_present_any = ["vol", "target"])]
    goto: Option<String>,
    /// Camera distance from the object's centre in ly, above 0 (overrides --view's
    /// distance).
    #[arg(long, allow_negative_numbers = true)]
    distance: Option<Positive>,
    #[arg(long, default_value = "near")]
    view: View,
    #[arg(long, allow_negative_numbers = true)]
    demo_size: Option<VoxelSize>,
    /// Generate the demo volumes again instead of using the cached ones.
    #[arg(long)]
    regenerate: bool,
    /// Hide every nebula, its volume and its sprite (Celestia's `^` in the window).
    #[arg(long)]
    no_nebulae: bool,
}

pub(super) fn fly(args: FlyArgs) -> anyhow::Result<ExitCode> {
    let demo_size = args.demo_size.map(VoxelSize::get);
    if args.regenerate {
        Universe::load(&args.catalogs, demo_size)?.forget_generated_volumes();
    }
    nebulon::app::run(nebulon::app::FlyOptions {
        catalogs: args.catalogs,
        goto: args.goto,
        demo_size,
        script: args.script,
        size: args.size,
        settings_path: args.settings,
        tour: args.tour,
        budget_ms: args.budget_ms,
        no_galaxy: args.no_galaxy,
        no_glow: args.no_glow,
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

/// The largest side `shot --cpu` draws: lavapipe's own 2-D texture limit, the largest the
/// GPU path draws here.
const CPU_MAX_SIDE: u32 = 16_384;
/// The most pixels `shot --cpu` draws: 64 Mpx, 256 MiB of RGBA. The CPU reference takes
/// seconds per megapixel on a small volume and minutes on a large one, so a larger image is
/// a mistake, refused with a message before anything is allocated.
const CPU_MAX_PIXELS: u64 = 1 << 26;

/// Refuses a `shot --cpu` size beyond [`CPU_MAX_SIDE`] or [`CPU_MAX_PIXELS`], naming both.
fn check_cpu_size([w, h]: [u32; 2]) -> anyhow::Result<()> {
    let pixels = u64::from(w) * u64::from(h);
    if w.max(h) > CPU_MAX_SIDE || pixels > CPU_MAX_PIXELS {
        anyhow::bail!(
            "shot --cpu draws at most {CPU_MAX_SIDE} pixels a side and {CPU_MAX_PIXELS} pixels \
             in all; {w}x{h} is {pixels} (the GPU path takes what the device allows)"
        );
    }
    Ok(())
}

pub(super) fn shot(args: ShotArgs) -> anyhow::Result<ExitCode> {
    if args.cpu {
        check_cpu_size(args.size)?;
    }
    let settings = settings_of(&args)?;
    let fov = args.pose.fov_rad();
    if let Some(vol_path) = &args.vol {
        let file = VolumeFile::open(vol_path)?;
        let camera = args.pose.vol_camera();
        let placement = args.pose.vol_placement();
        let img = if args.cpu {
            let vol = CpuVolume::new(file.dims(), file.read_voxels()?);
            project(&args, &camera, |camera, size| {
                let view = NebulaView::new(camera, size, &placement, file.dims(), &settings);
                Ok(render_rgba8(size, &[(view, &vol)]))
            })?
        } else {
            let ctx = gpu()?;
            let renderer = FrameRenderer::new(&ctx);
            let label = vol_path.display().to_string();
            let upload = Upload {
                budget_bytes: ResidencySettings::default().budget_bytes,
                ..Upload::from_file(&label, &file)
            };
            let volume =
                GpuVolume::upload(&ctx, &renderer.volumes, upload)?.expect("never cancelled");
            project(&args, &camera, |camera, size| {
                let target = OffscreenTarget::new(&ctx, size)?;
                let view = NebulaView::new(camera, size, &placement, volume.dims, &settings);
                Ok(target.render(
                    &ctx,
                    &renderer,
                    &[Draw {
                        volume: &volume,
                        view,
                    }],
                )?)
            })?
        };
        save_png(&img, &args.out)?;
        return Ok(ExitCode::SUCCESS);
    }

    let universe = Universe::load(&args.catalogs, args.demo_size.map(VoxelSize::get))?;
    if args.regenerate {
        universe.forget_generated_volumes();
    }
    let camera = match args.goto.as_deref() {
        Some(name) => {
            let found = universe
                .catalog
                .lookup(name)
                .ok_or_else(|| anyhow!("no object named {name:?} in the loaded catalogs"))?;
            shot_camera(&universe, found, &args, fov)
        }
        None => free_camera(&args.pose, fov),
    };
    let ctx = gpu()?;
    let intensity = args.intensity.map(Intensity::get);
    let mut headless: Option<nebulon::universe::Headless<'_>> = None;
    let img = project(&args, &camera, |camera, size| {
        let headless = match &mut headless {
            Some(h) => h,
            None => {
                let mut h = nebulon::universe::Headless::new(&universe, &ctx, size)?;
                h.set_nebulae(!args.no_nebulae);
                h.set_stars(args.stars.light());
                h.set_galaxy(args.stars.galaxy());
                h.set_glow(args.stars.galaxy());
                h.set_glow_brightness(args.stars.glow_brightness.get());
                headless.insert(h)
            }
        };
        headless.render(
            camera,
            |id| RenderSettings {
                intensity: intensity.unwrap_or_else(|| universe.catalog_intensity(id)),
                ..settings
            },
            args.cpu,
        )
    })?;
    save_png(&img, &args.out)?;
    Ok(ExitCode::SUCCESS)
}

/// The image of `shot` in its --projection: `render` draws one perspective frame of the
/// given camera and size; a whole-sky projection calls it once per cube face it needs
/// (SPEC §6). Every face has the same size, so a renderer made for the first fits all.
fn project(
    args: &ShotArgs,
    camera: &Camera,
    mut render: impl FnMut(&Camera, [u32; 2]) -> anyhow::Result<image::RgbaImage>,
) -> anyhow::Result<image::RgbaImage> {
    let mapping = match args.projection {
        SkyProjection::Perspective => return render(camera, args.size),
        SkyProjection::Equirect => SkyMapping::equirect(args.frame),
        SkyProjection::Fisheye => SkyMapping::fisheye(camera),
    };
    render_sky(&mapping, args.size, camera.position_ly, render)
}

/// The camera of `shot --goto`: an explicit pose (universe frame, ly) wins over `--view`
/// and `--distance`, its target defaulting to the object. Without one, a deep-sky object
/// is seen from its `--view`; a star from `--distance` ly (default 1) on the Sun's side.
fn shot_camera(universe: &Universe, found: CatalogRef, args: &ShotArgs, fov: f64) -> Camera {
    let (center, default_camera) = match found {
        CatalogRef::DeepSky(id) => {
            let placement = universe.placement(id).expect("found index is valid");
            let dims = universe.volume_dims(id).unwrap_or([1, 1, 1]);
            let distance = args.distance.map(Positive::get);
            let near = nebula_camera(&placement, dims, args.view, distance, fov);
            (placement.center_ly, near)
        }
        CatalogRef::Star(i) => {
            let star = universe
                .catalog
                .stars()
                .get(i)
                .expect("found index is valid")
                .pos_ly;
            let towards_sun = (-star).try_normalize().unwrap_or(DVec3::Z);
            let eye = star + towards_sun * args.distance.map_or(1.0, Positive::get);
            (star, Camera::look_at(eye, star, DVec3::Y, fov))
        }
    };
    match args.pose.camera {
        Some(eye) => Camera::look_at(
            eye,
            args.pose.target.unwrap_or(center),
            args.pose.up.unwrap_or(DVec3::Y),
            fov,
        ),
        None => default_camera,
    }
}

/// The camera of `shot` without --goto or --vol: a free camera in the universe (ly), at
/// --camera (the Sun by default), looking at --target (clap requires it then).
fn free_camera(pose: &PoseArgs, fov: f64) -> Camera {
    let target = pose
        .target
        .expect("clap requires --target without --goto or --vol");
    Camera::look_at(
        pose.camera.unwrap_or(DVec3::ZERO),
        target,
        pose.up.unwrap_or(DVec3::Y),
        fov,
    )
}

/// Loads and compiles a tour, printing every located problem; `None` when it has errors.
pub(super) fn load_tour(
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

pub(super) fn tour(args: TourArgs) -> anyhow::Result<ExitCode> {
    let fps = args.fps.get();
    let universe = Universe::load(&args.catalogs, args.demo_size.map(VoxelSize::get))?;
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
    let mut headless = nebulon::universe::Headless::new(&universe, &ctx, args.size)?;
    headless.set_nebulae(!args.no_nebulae);
    headless.set_stars(args.stars.light());
    headless.set_galaxy(args.stars.galaxy());
    headless.set_glow(args.stars.galaxy());
    headless.set_glow_brightness(args.stars.glow_brightness.get());
    let frames = timeline.frame_count(fps);
    let bar = indicatif::ProgressBar::new(frames as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames, {eta} left")
            .expect("valid template"),
    );
    for i in (0..frames).step_by(args.every.get()) {
        let f = timeline.at(i as f64 / fps);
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
        fps,
        args.out.display(),
        c.loads_completed,
        c.unloads
    );
    Ok(ExitCode::SUCCESS)
}

pub(super) fn parse_budget_ms(s: &str) -> Result<f64, String> {
    let (lo, hi) = nebulon::view::budget::BUDGET_RANGE_MS;
    match s.parse::<f64>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        _ => Err(format!("{s:?} is not a budget in [{lo}, {hi}] ms")),
    }
}
