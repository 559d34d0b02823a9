//! Nebulon: a small Celestia-like universe browser that flies through real deep-sky
//! catalogs and into raymarched, emission-only planetary nebulae.
//!
//! The folders are the architecture:
//! - [`app`]: the desktop fly-through (window, controls, HUD, settings);
//! - [`catalog`]: the Celestia `.dsc` lexer and parser, deep-sky objects, universe positions;
//! - [`octree`]: the spatial index over deep-sky objects (distance, frustum, pick);
//! - [`volume`]: the `.vol` format, the nebula generator, and GPU residency;
//! - [`render`]: the GPU context, the raycaster (with its CPU reference), screenshots;
//! - [`universe`]: catalogs + octree + volume locations, turned into per-frame draws;
//! - [`bench`]: the measurements behind `nebulon bench`;
//! - [`scene`]: named camera poses shared by the CLI, tests and benches;
//! - `cli`: the `nebulon` command line (in the binary).

pub mod app;
pub mod bench;
pub mod catalog;
pub mod flight;
pub mod octree;
pub mod render;
pub mod scene;
pub mod tour;
pub mod universe;
pub mod volume;
