//! Nebulon: a small Celestia-like universe browser that flies through real deep-sky
//! catalogs and into raymarched, emission-only planetary nebulae.
//!
//! The folders are the architecture, and dependencies run one way, from data and maths
//! that need no device, through the GPU, to the window and the command line:
//! - [`astro`]: SPEC §2's universe frame from equatorial coordinates, and the physical
//!   constants with their sources;
//! - [`cache`]: the cache folder and the keys of its entries;
//! - [`fsutil`]: the one atomic write of files and folders (temporary name, fsync, rename);
//! - [`bundled`]: the universe embedded in the binary (catalogs, photographs), written out
//!   once into the cache;
//! - [`view`]: the camera and its one projection, nebula placement, the tunable settings
//!   (method, intensity and step with their ranges), named poses;
//! - [`imagery`]: every image read (PNG, JPEG, TIFF, FITS) into one RGB plane, FITS world
//!   coordinates, where an image lies on the sky;
//! - [`volume`]: the `.vol` format, the nebula generator, occupancy, the box filter, where a
//!   volume comes from (a file, a generated preset, a converted `.cmod` sprite model);
//! - [`catalog`]: the Celestia `.dsc` lexer and parser, deep-sky objects, universe positions;
//!   the star catalogs (`.stc`, `stars.dat`, `starnames.dat`, the bundled Hipparcos catalog);
//! - [`octree`]: the spatial index over deep-sky objects (distance, frustum, pick);
//! - [`star_octree`]: stars by position and brightness (what is brighter than a limit, in view);
//! - [`raymarch`]: the raymarch shader's uniforms and constants, and its CPU reference;
//! - [`flight`], [`tour`]: camera flights and scripted tours;
//! - [`gpu`]: the device: context, pipelines, volume upload, sprites, offscreen targets;
//! - [`residency`]: which volumes are resident (a pure policy) and the loader that uploads;
//! - [`universe`]: catalogs + octree + residency, turned into per-frame draws; headless frames;
//! - [`bench`]: the measurements behind `nebulon bench`;
//! - [`app`]: the desktop fly-through (window, controls, HUD, settings);
//! - `cli`: the `nebulon` command line (in the binary).
//!
//! Each module imports only the ones listed before it. Nothing below `gpu` imports `wgpu`,
//! and only `app` knows the window.

pub mod app;
pub mod astro;
pub mod bench;
pub mod bundled;
pub mod cache;
pub mod catalog;
pub mod dust;
pub mod flight;
pub mod fsutil;
pub mod galaxy;
pub mod gpu;
pub mod imagery;
pub mod octree;
pub mod raymarch;
pub mod residency;
pub mod star_octree;
pub mod tour;
pub mod universe;
pub mod view;
pub mod volume;
