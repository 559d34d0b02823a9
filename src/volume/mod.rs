//! Emission volumes: the `.vol` format ([`format`]), the procedural generator for the
//! thesis's eight nebulae and the analytic test volumes ([`generate`]), the reconstruction
//! of a volume from a photograph ([`reconstruct`]), the occupancy grid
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
    /// A demo volume reconstructed on first use into `path` from a photograph in
    /// `assets/images/` (the nebulae that have one; see [`reconstruct`]).
    Reconstructed {
        image: PathBuf,
        size: u32,
        path: PathBuf,
    },
}

/// Where a reconstructed demo volume's intensity is kept: `NAME.vol` → `NAME.intensity`.
pub fn intensity_path(vol: &Path) -> PathBuf {
    vol.with_extension("intensity")
}

/// The intensity a reconstruction wrote beside its volume, if it is there and valid.
pub fn reconstructed_intensity(vol: &Path) -> Option<f32> {
    let text = std::fs::read_to_string(intensity_path(vol)).ok()?;
    text.trim()
        .parse::<f32>()
        .ok()
        .filter(|k| k.is_finite() && *k > 0.0)
}

/// The folder of the bundled photographs (`assets/images/`).
pub fn bundled_image_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/images"))
}

impl VolumeLocation {
    pub fn path(&self) -> &Path {
        match self {
            VolumeLocation::File(p) => p,
            VolumeLocation::Generated { path, .. } => path,
            VolumeLocation::Reconstructed { path, .. } => path,
        }
    }

    /// Makes a generated or reconstructed demo volume if it is not in the cache yet
    /// (atomically: a temporary file renamed into place); a file location is left alone.
    pub fn materialize(&self) -> Result<(), String> {
        let complete = match self {
            VolumeLocation::Reconstructed { path, .. } => {
                path.exists() && reconstructed_intensity(path).is_some()
            }
            other => other.path().exists(),
        };
        if complete {
            return Ok(());
        }
        let path = self.path();
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        }
        match self {
            VolumeLocation::File(_) => Ok(()),
            VolumeLocation::Generated { preset, size, path } => {
                log::info!(
                    "generating the demo volume {} at {size} voxels into {}",
                    preset.name(),
                    path.display()
                );
                generate::generate_to_file(*preset, *size, path, false)
                    .map(|_| ())
                    .map_err(|e| {
                        format!("cannot generate {}: {e}: {}", preset.name(), path.display())
                    })
            }
            VolumeLocation::Reconstructed { image, size, path } => {
                log::info!(
                    "reconstructing the demo volume from {} at {size} voxels into {}",
                    image.display(),
                    path.display()
                );
                let photo = reconstruct::photo::load(image).map_err(|e| e.to_string())?;
                let opts = reconstruct::Options {
                    size: *size,
                    ..reconstruct::Options::default()
                };
                let r = reconstruct::reconstruct(&photo, &opts, &|_| {})
                    .map_err(|e| format!("{e}: {}", image.display()))?;
                // The intensity that reproduces the photograph goes beside the volume, before
                // it: the volume's presence is what says the entry is complete.
                let side = intensity_path(path);
                std::fs::write(&side, format!("{}\n", r.view.intensity))
                    .map_err(|e| format!("cannot write {}: {e}", side.display()))?;
                reconstruct::write_atomic(path, r.dims, &r.voxels)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))
            }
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
        // A demo nebula with a photograph is reconstructed from it.
        let image = mesh
            .file_stem()
            .map(|stem| bundled_image_dir().join(stem).with_extension("png"))
            .filter(|p| p.exists());
        if let (Some(image), true) = (image, in_demo) {
            let stem = image
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("nebula");
            let path = cache_dir()
                .join(format!(
                    "photo-v{}-{demo_size}",
                    reconstruct::RECONSTRUCTION_VERSION
                ))
                .join(format!("{stem}.vol"));
            return VolumeLocation::Reconstructed {
                image,
                size: demo_size,
                path,
            };
        }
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
