//! The commands that inspect or make data: `catalog check | find | build-stars` and
//! `vol info | gen | from-cmod`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context as _, anyhow};
use clap::Subcommand;
use serde_json::json;

use nebulon::catalog::{Catalog, CatalogFile, CatalogRef, ObjectKind, Severity};
use nebulon::universe::Universe;
use nebulon::volume::{Preset, VolumeFile, generate};

use super::values::VoxelSize;

#[derive(Subcommand, Debug)]
pub(super) enum CatalogCommand {
    /// Counts per type and every error as path:line:col.
    Check {
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Look an object or a star up by name, alias or `HIP n` (case-insensitive).
    Find {
        name: String,
        #[arg(long = "catalog")]
        catalogs: Vec<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Make the compact star catalog (CELSTARS 0x0100) from Hipparcos 2's `hip2.dat`.
    BuildStars {
        hip2: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand, Debug)]
pub(super) enum VolCommand {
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
        #[arg(long, allow_negative_numbers = true)]
        size: VoxelSize,
        #[arg(long)]
        out: PathBuf,
    },
    /// Convert a Celestia point-sprite model (.cmod) into an emission volume.
    FromCmod {
        model: PathBuf,
        /// At most this many voxels on the longest axis (fewer when the sprites need fewer).
        #[arg(long, default_value_t = VoxelSize::DEMO, allow_negative_numbers = true)]
        size: VoxelSize,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Reconstruct a volume from a photograph of a planetary nebula (axial symmetry).
    Reconstruct(super::reconstruct::ReconstructArgs),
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
                // The file as a whole: no line or column (null, not 0).
                let error = json!({"line": null, "col": null, "message": e.to_string()});
                files.push(json!({"path": path, "objects": {}, "errors": [error], "warnings": []}));
                continue;
            }
        };
        for r in reports {
            let n = r.total();
            total += n;
            let objects: serde_json::Map<String, serde_json::Value> = r
                .counts
                .iter()
                .map(|(t, n)| (t.to_string(), json!(n)))
                .chain(r.star_counts.iter().map(|(k, n)| (k.to_string(), json!(n))))
                .collect();
            let located = |severity: Severity| -> Vec<serde_json::Value> {
                r.diagnostics
                    .iter()
                    .filter(|d| d.severity == severity)
                    .map(|d| json!({"line": d.line, "col": d.col, "message": d.message}))
                    .collect()
            };
            let (errors, warnings) = (located(Severity::Error), located(Severity::Warning));
            any_error |= !errors.is_empty();
            // The first few of each kind; the JSON keeps every one.
            for line in nebulon::catalog::summary::shown_lines(&r) {
                eprintln!("{line}");
            }
            // A star file lists its stars and barycenters, a deep-sky file its four types.
            let star_file = r.star_counts.values().any(|&n| n > 0)
                || CatalogFile::of(&r.path).is_some_and(|k| k != CatalogFile::DeepSky);
            let counts: Vec<String> = if star_file {
                r.star_counts
                    .iter()
                    .map(|(k, n)| format!("{n} {k}"))
                    .collect()
            } else {
                r.counts.iter().map(|(t, n)| format!("{n} {t}")).collect()
            };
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
    let id = match universe.catalog.lookup(name) {
        Some(CatalogRef::Star(i)) => return star_find(&universe.catalog, i, json),
        Some(CatalogRef::DeepSky(i)) => i,
        None => {
            eprintln!("no object named {name:?}");
            if json {
                println!("null");
            }
            return Ok(ExitCode::from(1));
        }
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

/// A star as `catalog find` prints it: seen from the Sun (the origin), `app_mag` by SPEC
/// §1.3. For a barycenter, the magnitudes are those of the light of its member stars.
fn star_find(catalog: &Catalog, index: usize, json: bool) -> anyhow::Result<ExitCode> {
    let db = catalog.stars();
    let s = db.get(index).expect("found index is valid");
    let names = db.names(index);
    let abs = db.system_abs_mag(index);
    let distance_ly = s.pos_ly.length();
    let app = nebulon::catalog::stars::app_mag(f64::from(abs), distance_ly);
    let spectral = (!s.is_barycenter()).then(|| s.spectral_type.to_string());
    let members_lit = abs < nebulon::catalog::stars::BARYCENTER_ABS_MAG;
    let members: Vec<String> = if s.is_barycenter() {
        db.members(index)
            .iter()
            .map(|&i| db.display_name(i))
            .collect()
    } else {
        Vec::new()
    };
    if json {
        let doc = json!({
            "name": db.display_name(index),
            "aliases": names.iter().skip(1).collect::<Vec<_>>(),
            "type": s.kind.to_string(),
            "hip": s.hip(),
            // A number Celestia counts down for a star with only a name is no designation.
            "catalog_number": nebulon::catalog::stars::catalog_designation(s.catalog_number)
                .map(|_| s.catalog_number),
            "position_ly": s.pos_ly.to_array(),
            "distance_ly": distance_ly,
            // The Sun seen from itself has none (−∞).
            "app_mag": app.is_finite().then_some(app),
            // A barycenter with no star in it has no light (not its "invisible" 30).
            "abs_mag": (!s.is_barycenter() || members_lit).then_some(abs),
            "spectral_type": spectral,
            "temperature_k": (!s.is_barycenter()).then(|| s.temperature_k()),
            // By name: a barycenter's catalog number is usually one counted down for it.
            "barycenter": s.barycenter.and_then(|n| db.index_of(n)).map(|i| db.display_name(i)),
            "members": members,
            "source": format!("{}:{}", s.source.path.display(), s.source.line),
        });
        println!("{doc}");
    } else {
        eprintln!("{} ({})", db.display_name(index), s.kind);
        if names.len() > 1 {
            eprintln!("  aliases:  {}", names[1..].join(" : "));
        }
        if let Some(d) = nebulon::catalog::stars::catalog_designation(s.catalog_number) {
            eprintln!("  catalog:  {d}");
        }
        let p = s.pos_ly;
        eprintln!(
            "  position: ({:.3}, {:.3}, {:.3}) ly, {distance_ly:.3} ly away",
            p.x, p.y, p.z
        );
        eprintln!("  mag:      {app:.2} apparent (from the Sun), {abs:.2} absolute");
        if let Some(sp) = spectral {
            eprintln!("  spectral: {sp}, {:.0} K", s.temperature_k());
        }
        if !members.is_empty() {
            eprintln!("  members:  {}", members.join(", "));
        }
        eprintln!("  defined:  {}:{}", s.source.path.display(), s.source.line);
    }
    Ok(ExitCode::SUCCESS)
}

fn build_stars(
    hip2: &std::path::Path,
    out: &std::path::Path,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let (bytes, report) = nebulon::catalog::stars::hipparcos::build_file(hip2)?;
    std::fs::write(out, &bytes).with_context(|| format!("writing {}", out.display()))?;
    for (line, why) in &report.first_bad {
        eprintln!("{}:{line}: error: {why}; line skipped", hip2.display());
    }
    eprintln!(
        "wrote {} ({} bytes): {} stars of {} lines; dropped {} for their parallax, {} for their \
         position error, {} bad lines",
        out.display(),
        bytes.len(),
        report.written,
        report.lines,
        report.dropped_parallax,
        report.dropped_position,
        report.bad_lines
    );
    if json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(if report.bad_lines > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn vol_info(file: &std::path::Path, json: bool) -> anyhow::Result<ExitCode> {
    let vol = VolumeFile::open(file)?;
    let s = vol.stats()?;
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
        match &s.dust {
            Some(d) => eprintln!(
                "  dust (format version {}): extinction per path-length unit min {} mean {:.4} max {}, {:.2} % non-zero",
                d.format_version,
                d.min,
                d.mean,
                d.max,
                100.0 * d.nonzero_fraction
            ),
            None => eprintln!("  dust: none (format version 1, emission only)"),
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn vol_gen(preset: &str, size: VoxelSize, out: &std::path::Path) -> anyhow::Result<ExitCode> {
    let preset: Preset = preset.parse().map_err(|e| anyhow!("{e}"))?;
    let t = std::time::Instant::now();
    let dims = generate::generate_to_file(preset, size.get(), out, true)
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

fn vol_from_cmod(
    model: &std::path::Path,
    size: VoxelSize,
    out: &std::path::Path,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let t = std::time::Instant::now();
    let c = nebulon::volume::cmod::splat::convert_file(model, size.get(), out)?;
    for w in &c.warnings {
        log::warn!("{w}");
    }
    if json {
        println!("{}", serde_json::to_string(&c)?);
    }
    eprintln!(
        "wrote {} ({}x{}x{}, {} sprites, {:.1} voxels across the smallest) in {:.2} s; \
         intensity {:.4} matches Celestia's brightness",
        out.display(),
        c.dims[0],
        c.dims[1],
        c.dims[2],
        c.sprites,
        c.voxels_across_smallest,
        t.elapsed().as_secs_f64(),
        c.celestia_intensity
    );
    Ok(ExitCode::SUCCESS)
}

pub(super) fn catalog(command: CatalogCommand) -> anyhow::Result<ExitCode> {
    match command {
        CatalogCommand::Check { paths, json } => catalog_check(&paths, json),
        CatalogCommand::Find {
            name,
            catalogs,
            json,
        } => catalog_find(&name, &catalogs, json),
        CatalogCommand::BuildStars { hip2, out, json } => build_stars(&hip2, &out, json),
    }
}

pub(super) fn vol(command: VolCommand) -> anyhow::Result<ExitCode> {
    match command {
        VolCommand::Info { file, json } => vol_info(&file, json),
        VolCommand::Gen { preset, size, out } => vol_gen(&preset, size, &out),
        VolCommand::FromCmod {
            model,
            size,
            out,
            json,
        } => vol_from_cmod(&model, size, &out, json),
        VolCommand::Reconstruct(args) => super::reconstruct::run(args),
    }
}
