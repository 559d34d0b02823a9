//! `nebulon sky count`: the stars the renderer draws from a place, counted (issue 27).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Subcommand};
use glam::DVec3;

use nebulon::catalog::CatalogRef;
use nebulon::universe::Universe;

use super::parse_vec3;

#[derive(Subcommand, Debug)]
pub(super) enum SkyCommand {
    /// The stars brighter than --faintest seen from --from (catalog and generated), in
    /// half-magnitude bins and galactic-latitude bands: exactly what the star pass draws.
    Count(CountArgs),
}

#[derive(Args, Debug)]
pub(super) struct CountArgs {
    /// Where from: X,Y,Z in ly (universe frame), or the name of a catalog object or star.
    #[arg(long, allow_hyphen_values = true)]
    from: String,
    /// The faintest apparent magnitude counted (stars brighter than it are drawn).
    #[arg(long, allow_negative_numbers = true, value_parser = parse_faintest)]
    faintest: f64,
    /// A .dsc file or a folder of them (repeatable); the bundled universe when absent.
    #[arg(long = "catalog")]
    catalogs: Vec<PathBuf>,
    #[arg(long)]
    json: bool,
}

fn parse_faintest(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if (-30.0..=30.0).contains(&v) => Ok(v),
        _ => Err(format!("{s:?} is not a magnitude in [-30, 30]")),
    }
}

pub(super) fn run(command: SkyCommand) -> anyhow::Result<ExitCode> {
    match command {
        SkyCommand::Count(args) => count(&args),
    }
}

/// `--from`: coordinates, else a name resolved as `shot --goto` does.
fn resolve_from(universe: &Universe, from: &str) -> Option<DVec3> {
    if let Ok(p) = parse_vec3(from) {
        return Some(p);
    }
    match universe.catalog.lookup(from)? {
        CatalogRef::Star(i) => universe.catalog.stars().get(i).map(|s| s.pos_ly),
        CatalogRef::DeepSky(id) => universe.catalog.get(id).map(|o| o.position_ly),
    }
}

fn count(args: &CountArgs) -> anyhow::Result<ExitCode> {
    let universe = Universe::load(&args.catalogs, None)?;
    let Some(from) = resolve_from(&universe, &args.from) else {
        eprintln!(
            "error: --from {:?} is neither X,Y,Z nor a name in the loaded catalogs",
            args.from
        );
        return Ok(ExitCode::from(1));
    };
    let t = std::time::Instant::now();
    let report = universe.sky_count(from, args.faintest);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "from {:.1},{:.1},{:.1} ly to V {}: {} catalog + {} generated stars{}",
            from.x,
            from.y,
            from.z,
            args.faintest,
            report.catalog,
            report.generated,
            if report.galaxy {
                ""
            } else {
                " (no Milky Way entry: no galaxy)"
            }
        );
        for b in report.bins.iter().filter(|b| b.catalog + b.generated > 0) {
            println!(
                "  V <= {:5.1}: {:>9} catalog {:>9} generated",
                b.max, b.catalog, b.generated
            );
        }
        for b in &report.bands {
            println!(
                "  b {:+4.0}..{:+4.0}: {:>9} catalog {:>9} generated ({:.2}/deg²)",
                b.b_min_deg, b.b_max_deg, b.catalog, b.generated, b.per_square_degree
            );
        }
    }
    eprintln!("counted in {:.2} s", t.elapsed().as_secs_f64());
    Ok(ExitCode::SUCCESS)
}
