//! Emission volumes: the `.vol` format ([`format`]), the procedural generator for the
//! thesis's eight nebulae and the analytic test volumes ([`generate`]), the occupancy grid
//! for empty-space skipping ([`occupancy`]) and GPU residency within 250 ly
//! ([`residency`]). Uploading to the GPU lives in `render::volume_texture`.

pub mod format;
pub mod generate;
pub mod occupancy;
pub mod reconstruct;
pub mod residency;

use std::path::{Path, PathBuf};

pub use format::{VolumeError, VolumeFile, VolumeStats};
pub use generate::Preset;

/// The folder of the bundled demo catalog (`catalogs/`).
pub fn bundled_catalog_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/catalogs"))
}

/// Where generated demo volumes are cached: the user's cache folder, never the source tree.
pub fn cache_dir() -> PathBuf {
    if let Ok(dir) = std::env::var("NEBULON_CACHE_DIR") {
        return PathBuf::from(dir);
    }
    directories::ProjectDirs::from("org", "Nebulon", "nebulon")
        .map(|d| d.cache_dir().to_path_buf())
        .unwrap_or_else(|| std::env::temp_dir().join("nebulon-cache"))
}

/// The default size (longest axis) of generated demo volumes: small enough that the demo
/// starts in seconds on two cores.
pub const DEFAULT_DEMO_SIZE: u32 = 128;

/// Where the volume of a nebula comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum VolumeLocation {
    /// A `.vol` file on disk.
    File(PathBuf),
    /// A demo volume generated on first use into `path` from a preset.
    Generated {
        preset: Preset,
        size: u32,
        path: PathBuf,
    },
}

impl VolumeLocation {
    pub fn path(&self) -> &Path {
        match self {
            VolumeLocation::File(p) => p,
            VolumeLocation::Generated { path, .. } => path,
        }
    }

    /// Resolves a catalog Mesh path. A missing file of the bundled demo catalog whose stem
    /// names a preset is generated into the cache; anything else is the file itself (and a
    /// missing one fails with its path when it is loaded).
    pub fn resolve(mesh: &Path, demo_size: u32) -> Self {
        if mesh.exists() {
            return VolumeLocation::File(mesh.to_owned());
        }
        let in_demo = mesh
            .parent()
            .and_then(|p| p.canonicalize().ok())
            .zip(bundled_catalog_dir().canonicalize().ok())
            .is_some_and(|(dir, demo)| dir.starts_with(demo));
        let preset = mesh
            .file_stem()
            .and_then(|s| s.to_str())
            .and_then(Preset::from_name);
        match preset {
            Some(preset) if in_demo => VolumeLocation::Generated {
                preset,
                size: demo_size,
                path: cache_dir()
                    .join(format!("demo-v{}-{demo_size}", generate::GENERATOR_VERSION))
                    .join(format!("{}.vol", preset.name())),
            },
            _ => VolumeLocation::File(mesh.to_owned()),
        }
    }
}
