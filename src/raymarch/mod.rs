//! The raycaster's device-free half: the uniform block and shared constants
//! ([`gpu_data`]) that `shaders/raymarch.wgsl` reads, and the CPU reference ([`cpu`]) that
//! follows the shader function by function, the level-of-detail choice ([`lod`]), and
//! [`reproject`], which renders a
//! reconstructed volume back to compare it with its photograph. The GPU half (pipelines, textures, draws)
//! is `crate::gpu::volume_renderer`; it uploads what this module builds.

pub mod cpu;
pub mod gpu_data;
pub mod lod;
pub mod reproject;

pub use gpu_data::{NebulaUniforms, NebulaView};

/// The WGSL source of the raymarcher, embedded.
pub const SHADER_SOURCE: &str = include_str!("../../shaders/raymarch.wgsl");
