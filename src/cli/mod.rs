//! The `nebulon` command line (SPEC §6). `--json` output is one JSON document on stdout;
//! human text and progress go to stderr. Exit status: 0 success, 1 invalid input, 2 usage.
//! This file holds the top-level commands and the parsers they share; [`render`] has
//! `fly`, `shot` and `tour`, [`data`] `catalog` and `vol`, [`reconstruct`] `vol
//! reconstruct`, [`addon`] `addon photo`, [`bench`] the measurements.

mod addon;
mod bench;
mod data;
mod reconstruct;
mod render;
mod sky;
mod values;

use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use glam::DVec3;

use data::{CatalogCommand, VolCommand};
use nebulon::gpu::{AdapterPreference, GpuContext};
use render::{FlyArgs, ShotArgs, TourArgs};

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
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Make add-on folders (a photograph as a nebula you can fly into).
    #[command(subcommand)]
    Addon(addon::AddonCommand),
    /// The sky from a place: the stars drawn there, counted.
    #[command(subcommand)]
    Sky(sky::SkyCommand),
}

fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, got {s:?}"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            // The GPU refuses what is beyond its own limits, naming them (OffscreenTarget).
            .filter(|&n| (1..=1 << 20).contains(&n))
            .ok_or_else(|| format!("bad size {s:?}: each side must be 1..1048576"))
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

impl Cli {
    /// Whether this command is the window (`fly`, the default) rather than a tool.
    pub fn opens_a_window(&self) -> bool {
        matches!(self.command, None | Some(Command::Fly(_)))
    }
}

pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command.unwrap_or(Command::Fly(FlyArgs::default())) {
        Command::Fly(args) => render::fly(args),
        Command::Shot(args) => render::shot(*args),
        Command::Catalog(command) => data::catalog(command),
        Command::Vol(command) => data::vol(command),
        Command::Tour(args) => render::tour(args),
        Command::Bench(command) => bench::run(command),
        Command::Addon(command) => addon::run(command),
        Command::Sky(command) => sky::run(command),
    }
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
