//! `nebulon vol reconstruct IMAGE --out FILE.vol [--size N] [--axis DEG|auto]
//! [--inclination DEG] [--stretch linear|sqrt|asinh] [--json]`: a photograph (any image
//! `nebulon::imagery` reads) becomes a volume (see `nebulon::volume::reconstruct`), written
//! atomically, then rendered back with the CPU reference from the reported view and
//! compared with the photograph. [`Progress`] is the bar `addon photo` shares.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context as _, bail};
use clap::Args;
use serde_json::json;

use nebulon::imagery::{Image, Stretch};
use nebulon::raymarch::reproject;
use nebulon::volume::VolumeFile;
use nebulon::volume::reconstruct::{self, Options};

use super::values::VoxelSize;

#[derive(Args, Debug)]
pub struct ReconstructArgs {
    /// The photograph: PNG, JPEG, TIFF (8 or 16 bit) or FITS (the format is read from the
    /// file's first bytes).
    image: PathBuf,
    #[arg(long)]
    out: PathBuf,
    /// Voxels on the longest axis.
    #[arg(long, default_value_t = VoxelSize::DEMO, allow_negative_numbers = true)]
    size: VoxelSize,
    /// The symmetry axis's position angle in the image (degrees from up towards left), or
    /// `auto` to find the best mirror line.
    #[arg(long, default_value = "auto", allow_negative_numbers = true)]
    axis: String,
    /// The axis's tilt out of the sky plane, in degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    inclination: f64,
    /// A tone curve before the reconstruction; `linear` keeps the values (linear data stay
    /// linear emission, display images as they are).
    #[arg(long, value_enum, default_value_t = Stretch::Linear)]
    stretch: Stretch,
    #[arg(long)]
    json: bool,
}

/// The reconstruction's stages on stderr: an indicatif bar on a terminal, timed lines
/// otherwise.
pub struct Progress {
    bar: indicatif::ProgressBar,
    started: Instant,
}

impl Progress {
    pub fn new(what: &str) -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(STAGES),
            indicatif::ProgressDrawTarget::stderr(),
        );
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} [{elapsed}] {prefix}: {msg}")
                .expect("a valid template"),
        );
        bar.set_prefix(what.to_owned());
        Self {
            bar,
            started: Instant::now(),
        }
    }

    pub fn stage(&self, what: &str) {
        if self.bar.is_hidden() {
            eprintln!("[{:6.2} s] {what}", self.started.elapsed().as_secs_f64());
        } else {
            self.bar.set_message(what.to_owned());
            if self.bar.position() + 1 < STAGES {
                self.bar.inc(1);
            }
        }
    }

    pub fn elapsed_secs(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// The stages a reconstruction reports (stars, axis, profile, fill, write, render back).
const STAGES: u64 = 6;

/// How the image was read, for `--json`.
pub fn image_json(img: &Image, stretch: Stretch) -> serde_json::Value {
    json!({
        "format": img.format,
        "bits": img.bits,
        "kind": img.kind,
        "stretch": stretch,
        "emission": if stretch == Stretch::Linear { img.kind.name() } else { "stretched" },
        "size": [img.plane.width, img.plane.height],
        "wcs": img.wcs.is_some(),
        "mirrored": img.sky().is_some_and(|s| s.mirrored),
    })
}

pub fn run(args: ReconstructArgs) -> anyhow::Result<ExitCode> {
    let axis_deg = match args.axis.trim() {
        a if a.eq_ignore_ascii_case("auto") => None,
        a => match a.parse::<f64>() {
            Ok(v) if v.is_finite() => Some(v),
            _ => bail!("--axis {a:?}: expected degrees or auto"),
        },
    };
    let image = nebulon::imagery::load(&args.image)?;
    let photo = image.prepared(args.stretch);
    let progress = Progress::new(&format!("reconstructing {}", args.image.display()));
    let opts = Options {
        size: args.size.get(),
        axis_deg,
        inclination_deg: args.inclination,
    };
    let r = reconstruct::reconstruct(&photo, &opts, &|what| progress.stage(what))
        .with_context(|| args.image.display().to_string());
    let r = r.inspect_err(|_| progress.finish())?;
    progress.stage("writing the volume");
    write(&args.out, r.dims, &r.voxels)?;
    let made = progress.elapsed_secs();

    progress.stage("rendering it back (CPU reference, exact)");
    let file = VolumeFile::open(&args.out)?;
    let rendered = reproject::render(&r.view, file.dims(), file.read_voxels()?);
    let rep = reproject::compare(&rendered, &photo.to_rgba8());
    progress.finish();
    let [w, h, d] = r.dims;
    eprintln!(
        "wrote {} ({w}x{h}x{d}) in {made:.2} s: axis {:.1}°, inclination {}°, {} field stars \
         and {} spike arms removed; reprojection mean {:.2}/255, rms {:.2}, max {}",
        args.out.display(),
        r.axis_deg,
        r.inclination_deg,
        r.stars.removed.len(),
        r.stars.spikes.len(),
        rep.mae_255,
        rep.rmse_255,
        rep.max_255
    );
    eprintln!(
        "view: nebulon shot --vol {} --camera 0,0,{} --target 0,0,0 --up 0,1,0 --fov {} \
         --intensity {} --method exact --size {}x{}",
        args.out.display(),
        r.view.camera_distance,
        r.view.fov_deg,
        r.view.intensity,
        r.view.size[0],
        r.view.size[1]
    );
    if args.json {
        let doc = json!({
            "dims": r.dims,
            "axis_deg": r.axis_deg,
            "inclination_deg": r.inclination_deg,
            "stars_removed": r.stars.removed.len(),
            "image": image_json(&image, args.stretch),
            "view": {
                "camera": [0.0, 0.0, r.view.camera_distance],
                "target": [0.0, 0.0, 0.0],
                "up": [0.0, 1.0, 0.0],
                "fov_deg": r.view.fov_deg,
                "intensity": r.view.intensity,
            },
            "reprojection": rep,
        });
        println!("{doc}");
    }
    Ok(ExitCode::SUCCESS)
}

fn write(out: &Path, dims: [u32; 3], voxels: &[u8]) -> anyhow::Result<()> {
    if let Some(dir) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    nebulon::volume::format::write_atomic(out, dims, voxels)
        .with_context(|| format!("writing {}", out.display()))
}

/// `nebulon bench reconstruct`: a 512×512 photograph (the Calabash, upscaled) into a 256³
/// volume, written to a temporary file, `runs` times; the median and every run.
#[derive(Debug, serde::Serialize)]
pub struct ReconstructBench {
    pub photo: [u32; 2],
    pub dims: [u32; 3],
    pub runs_secs: Vec<f64>,
    pub median_secs: f64,
    pub reprojection_secs: f64,
}

pub fn bench(runs: usize) -> anyhow::Result<ReconstructBench> {
    let src = nebulon::bundled::catalog_dir().join("calabash.png");
    let img = nebulon::imagery::load_rgba8(&src)?;
    let big = image::DynamicImage::ImageRgba8(image::imageops::resize(
        &img,
        512,
        512,
        image::imageops::FilterType::Triangle,
    ));
    let photo = reconstruct::photo::from_image(&big);
    let out = std::env::temp_dir().join(format!(
        "nebulon-bench-reconstruct-{}.vol",
        std::process::id()
    ));
    let opts = Options {
        size: 256,
        ..Options::default()
    };
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let r = reconstruct::reconstruct(&photo, &opts, &|_| {})?;
        write(&out, r.dims, &r.voxels)?;
        times.push(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    let r = last.expect("at least one run");
    let t = Instant::now();
    let file = VolumeFile::open(&out)?;
    let rendered = reproject::render(&r.view, file.dims(), file.read_voxels()?);
    let rep = reproject::compare(&rendered, &photo.to_rgba8());
    let reprojection_secs = t.elapsed().as_secs_f64();
    let _ = std::fs::remove_file(&out);
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    eprintln!(
        "reconstruct 512x512 -> {}x{}x{}: median {median:.2} s over {} runs {times:.2?}; \
         rendering it back at 512x512 (exact, CPU): {reprojection_secs:.2} s, mean {:.2}/255",
        r.dims[0],
        r.dims[1],
        r.dims[2],
        times.len(),
        rep.mae_255
    );
    Ok(ReconstructBench {
        photo: [512, 512],
        dims: r.dims,
        runs_secs: times,
        median_secs: median,
        reprojection_secs,
    })
}
