//! `nebulon addon photo IMAGE --name NAME --distance LY [--ra H --dec D --field ARCSEC
//! [--rotation DEG]] --out DIR`: a photograph becomes a Celestia-style add-on folder,
//! `DIR/NAME.dsc` with the Nebula entry (`nebulon::catalog::addon`) and the image beside it
//! as the entry's Mesh. The placement comes from the image's FITS WCS, or from the flags.
//!
//! Everything is checked, and the volume reconstructed into the cache (what the entry's
//! first use would do), before anything is written to `DIR`; the folder is written beside
//! it under a temporary name and moved into place, so a failure leaves no partial folder.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, bail};
use clap::{Args, Subcommand};
use serde_json::json;

use nebulon::catalog::addon::{self, FIELD_RANGE_ARCSEC};
use nebulon::fsutil::TempDir;
use nebulon::imagery::{self, SkyFrame, Stretch};

use super::reconstruct::{Progress, image_json};
use super::values::{AddonDistanceLy, AngleDeg, DecDeg, FieldArcsec, RaHours, VoxelSize};

#[derive(Subcommand, Debug)]
pub(super) enum AddonCommand {
    /// A photograph of a nebula as an add-on folder you can fly into.
    Photo(PhotoArgs),
}

#[derive(Args, Debug)]
pub(super) struct PhotoArgs {
    /// PNG, JPEG, TIFF or FITS (a FITS with a TAN WCS needs no placement flags).
    image: PathBuf,
    /// The object's name, aliases after colons ("Ring Nebula:M 57").
    #[arg(long)]
    name: String,
    /// Distance from the Sun, light-years.
    #[arg(long, allow_negative_numbers = true)]
    distance: AddonDistanceLy,
    /// Right ascension of the image's centre, hours (as in .dsc).
    #[arg(long, allow_negative_numbers = true)]
    ra: Option<RaHours>,
    /// Declination of the image's centre, degrees.
    #[arg(long, allow_negative_numbers = true)]
    dec: Option<DecDeg>,
    /// The field across the image's width, arcseconds.
    #[arg(long, allow_negative_numbers = true)]
    field: Option<FieldArcsec>,
    /// The angle of the image's up from north towards east, degrees.
    #[arg(long, allow_negative_numbers = true)]
    rotation: Option<AngleDeg>,
    /// The Nebula's Type.
    #[arg(long = "type", default_value = "Planetary")]
    nebula_type: String,
    /// A tone curve before the reconstruction (the image beside the entry is then the
    /// stretched one, as a 16-bit PNG).
    #[arg(long, value_enum, default_value_t = Stretch::Linear)]
    stretch: Stretch,
    /// Voxels on the longest axis of the volume made now into the cache.
    #[arg(long, default_value_t = VoxelSize::DEMO, allow_negative_numbers = true)]
    size: VoxelSize,
    #[arg(long)]
    out: PathBuf,
    #[arg(long)]
    json: bool,
}

pub(super) fn run(command: AddonCommand) -> anyhow::Result<ExitCode> {
    match command {
        AddonCommand::Photo(args) => photo(&args),
    }
}

/// Where the image lies on the sky: the flags when given, else its WCS.
fn sky_frame(args: &PhotoArgs, img: &imagery::Image) -> anyhow::Result<(SkyFrame, &'static str)> {
    let path = args.image.display();
    let (w, h) = (img.plane.width, img.plane.height);
    let frame = match (args.ra, args.dec, args.field) {
        (Some(ra), Some(dec), Some(field)) => {
            // Each flag's range is its type's (`super::values`): clap refused the rest.
            let rotation = args.rotation.map_or(0.0, AngleDeg::get);
            (
                SkyFrame::from_flags(ra.get(), dec.get(), field.get(), rotation, w, h),
                "flags",
            )
        }
        (None, None, None) if args.rotation.is_none() => match img.sky() {
            Some(f) => (f, "wcs"),
            None => bail!(
                "the image has no world coordinates (a FITS WCS): give --ra, --dec and \
                 --field (and --rotation): {path}"
            ),
        },
        _ => bail!("--ra, --dec and --field go together (--rotation with them): {path}"),
    };
    let field = frame.0.field_arcsec();
    if !(field.is_finite() && FIELD_RANGE_ARCSEC.contains(&field)) {
        bail!(
            "the field is {field}\" across the image's width, outside {}..={}\": {path}",
            FIELD_RANGE_ARCSEC.start(),
            FIELD_RANGE_ARCSEC.end()
        );
    }
    Ok(frame)
}

/// The file name of the add-on: the first name, with path separators and controls out.
fn file_stem(name: &str) -> String {
    let first = name.split(':').next().unwrap_or("").trim();
    first
        .chars()
        .map(|c| {
            if c == '/' || c == '\\' || c.is_control() {
                '_'
            } else {
                c
            }
        })
        .collect()
}

fn photo(args: &PhotoArgs) -> anyhow::Result<ExitCode> {
    let path = args.image.display();
    let stem = file_stem(&args.name);
    if stem.is_empty() || stem.starts_with('.') {
        bail!(
            "--name {:?}: a name is needed (not starting with '.')",
            args.name
        );
    }
    let img = imagery::load(&args.image)?;
    let (frame, placed_by) = sky_frame(args, &img)?;

    // The Mesh beside the entry: the image itself, or the stretched plane as 16-bit PNG.
    let (mesh_name, mesh_bytes) = if args.stretch == Stretch::Linear {
        let name = args
            .image
            .file_name()
            .and_then(|n| n.to_str())
            .map(str::to_owned)
            .with_context(|| format!("the image's file name is not UTF-8: {path}"))?;
        let bytes = std::fs::read(&args.image).with_context(|| path.to_string())?;
        (name, bytes)
    } else {
        (format!("{stem}.png"), png16(&img.prepared(args.stretch))?)
    };

    // Build the folder beside DIR, then reconstruct from its image exactly as the
    // universe's first use will.
    let tmp = temp_sibling(&args.out)?;
    let (dsc_text, placement, dims, cache) =
        build(args, tmp.path(), &stem, &mesh_name, &mesh_bytes, &frame)?;
    tmp.publish(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let dsc = args.out.join(format!("{stem}.dsc"));
    eprintln!(
        "wrote {} and {} ({} placement: RA {:.6} h, Dec {:+.5}°, field {:.2}\", rotation \
         {:.2}°, Radius {:.5} ly); the volume ({}x{}x{}) is cached in {}",
        dsc.display(),
        args.out.join(&mesh_name).display(),
        placed_by,
        placement.ra_hours,
        placement.dec_deg,
        frame.field_arcsec(),
        frame.rotation_deg(),
        placement.radius_ly,
        dims[0],
        dims[1],
        dims[2],
        cache.display()
    );
    eprintln!(
        "fly into it: nebulon fly --catalog {} --goto {:?}",
        args.out.display(),
        stem
    );
    if args.json {
        let doc = json!({
            "dsc": dsc,
            "mesh": args.out.join(&mesh_name),
            "placed_by": placed_by,
            "field_arcsec": frame.field_arcsec(),
            "rotation_deg": frame.rotation_deg(),
            "placement": placement,
            "image": image_json(&img, args.stretch),
            "dims": dims,
            "cache": cache,
            "entry": dsc_text,
        });
        println!("{doc}");
    }
    Ok(ExitCode::SUCCESS)
}

type Built = (String, addon::PhotoPlacement, [u32; 3], PathBuf);

/// Writes the image and reconstructs it into the cache, then writes the entry, all in `tmp`.
fn build(
    args: &PhotoArgs,
    tmp: &Path,
    stem: &str,
    mesh_name: &str,
    mesh_bytes: &[u8],
    frame: &SkyFrame,
) -> anyhow::Result<Built> {
    let mesh = tmp.join(mesh_name);
    std::fs::write(&mesh, mesh_bytes).with_context(|| format!("writing {}", mesh.display()))?;
    let mesh_stem = Path::new(mesh_name)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("photo");
    let cache = nebulon::volume::reconstruction_cache_entry(mesh_stem, mesh_bytes, args.size.get());
    let progress = Progress::new(&format!("reconstructing {}", args.image.display()));
    let r =
        nebulon::volume::reconstruct_into(&mesh, args.size.get(), &cache, &|s| progress.stage(s));
    progress.finish();
    // The message names the copy in the temporary folder; the user knows the original.
    let r = r.map_err(|e| {
        anyhow::anyhow!(
            "{}",
            e.replace(
                &mesh.display().to_string(),
                &args.image.display().to_string()
            )
        )
    })?;
    let star = r.stars.central.map(|c| [f64::from(c[0]), f64::from(c[1])]);
    let placement = addon::place(frame, args.distance.get(), star);
    let numbers = [placement.ra_hours, placement.dec_deg, placement.radius_ly];
    if !numbers.iter().chain(&placement.axis).all(|v| v.is_finite()) {
        bail!(
            "the placement is not a place (RA {} h, Dec {}°, Radius {} ly): {}",
            numbers[0],
            numbers[1],
            numbers[2],
            args.image.display()
        );
    }
    let entry = with_abs_mag(
        addon::dsc_entry(&args.name, &args.nebula_type, mesh_name, &placement),
        derived_abs_mag(&r, placement.radius_ly),
    );
    let text = format!(
        "# {stem}: a Nebulon add-on made by `nebulon addon photo` from {}.\n\
         # Celestia reads the entry; the Mesh is a photograph, which Nebulon reconstructs\n\
         # into a volume on first use.\n{}",
        args.image
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        entry
    );
    let dsc = tmp.join(format!("{stem}.dsc"));
    std::fs::write(&dsc, &text).with_context(|| format!("writing {}", dsc.display()))?;
    Ok((text, placement, r.dims, cache))
}

/// The magnitude of the reconstruction's own light at the intensity it is drawn with (the
/// entry has no `Intensity`, so 1 times the reconstruction's): what the universe would
/// derive for an entry without `AbsMag` (`nebulon::volume::light`), written down so that
/// Celestia and Nebulon both read it.
fn derived_abs_mag(
    r: &nebulon::volume::reconstruct::Reconstruction,
    radius_ly: f64,
) -> Option<f64> {
    use nebulon::volume::light;
    let intensity = nebulon::view::Intensity::clamped(r.view.intensity, 1.0).get();
    let mean = light::mean_luminance(&r.voxels);
    light::abs_mag(light::total_light(
        f64::from(intensity),
        radius_ly,
        r.dims,
        mean,
    ))
}

/// `entry` with an `AbsMag` line before its closing brace (none for a volume without light).
fn with_abs_mag(entry: String, abs_mag: Option<f64>) -> String {
    let Some(m) = abs_mag.filter(|m| m.is_finite()) else {
        return entry;
    };
    let Some(end) = entry.trim_end().strip_suffix('}') else {
        return entry;
    };
    format!(
        "{end}\tAbsMag    {m:.2}   # derived from the image's light (Nebulon's volume light, \
         src/volume/light.rs), not measured\n}}\n"
    )
}

/// An empty folder beside `out` for the add-on while it is made (removed unless it is
/// published: the project's one atomic write, `nebulon::fsutil`).
fn temp_sibling(out: &Path) -> anyhow::Result<TempDir> {
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.is_dir() {
        bail!(
            "the folder {} does not exist (--out DIR is made inside it)",
            parent.display()
        );
    }
    if out.exists() && !out.is_dir() {
        bail!("--out {} exists and is not a folder", out.display());
    }
    let dest = parent.join(out.file_name().unwrap_or("addon".as_ref()));
    TempDir::beside(&dest).with_context(|| format!("creating a folder in {}", parent.display()))
}

/// A plane as a 16-bit RGB PNG (read back as the same values within 1/65535).
fn png16(p: &imagery::Plane) -> anyhow::Result<Vec<u8>> {
    let img = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_fn(
        p.width as u32,
        p.height as u32,
        |x, y| {
            let v = p.get(x as usize, y as usize);
            image::Rgb(v.map(|c| (c.clamp(0.0, 1.0) * 65535.0).round() as u16))
        },
    );
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgb16(img)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .context("encoding the stretched image")?;
    Ok(bytes)
}
