//! Emission volumes as data, with no device: the `.vol` format ([`format`]), read through a
//! memory map whose faults on a shrunk file are contained ([`mapped`]), the
//! procedural generator for the thesis's eight nebulae and the analytic test volumes
//! ([`generate`]), the reconstruction of a volume from a photograph ([`reconstruct`]),
//! Celestia's own sprite nebulae (`.cmod` models) turned into volumes ([`cmod`]), the
//! occupancy grid for empty-space skipping ([`occupancy`], which owns the brick size), the
//! box filter that halves an oversized volume ([`reduce`]), the mip pyramid for level of
//! detail ([`mip`]), the cache of a large file's coarse levels that lets it show at once
//! ([`coarse_cache`]) and where a nebula's volume
//! comes from ([`VolumeLocation`]), made on first use where it is derived. Uploading to the
//! GPU is `crate::gpu::volume_texture`; keeping volumes resident is `crate::residency`.

pub mod cmod;
pub mod coarse_cache;
pub mod format;
pub mod generate;
pub mod light;
pub mod mapped;
pub mod mip;
pub mod occupancy;
pub mod reconstruct;
pub mod reduce;

use std::path::{Path, PathBuf};

use crate::cache::{self, Producer, cache_dir};

pub use format::{VolumeError, VolumeFile, VolumeStats};
pub use generate::Preset;

/// The default size (longest axis) of generated demo volumes: small enough that the demo
/// starts in seconds on two cores.
pub const DEFAULT_DEMO_SIZE: u32 = 128;

/// Voxels on the longest axis of a volume Nebulon makes, whichever way (a preset, a
/// reconstruction, a `.cmod`): one range, since the demo makes its volumes all three ways
/// at one size. Below 8 a reconstruction has no shape; above 1024 a volume needs gigabytes.
pub const SIZE_RANGE: std::ops::RangeInclusive<u32> = 8..=1024;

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
    /// A Celestia sprite model converted on first use into the cache entry `path`
    /// (keyed by the model's content and the converter version), `size` capping its
    /// longest axis.
    Cmod {
        model: PathBuf,
        size: u32,
        path: PathBuf,
    },
    /// A volume reconstructed on first use from the photograph a catalog's Mesh names (any
    /// image `crate::imagery` reads; see [`reconstruct`]) into the cache entry `path`,
    /// keyed by the image's content and [`reconstruct::RECONSTRUCTION_VERSION`].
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

/// Where the universe caches the reconstruction of the photograph `image` at `size`:
/// `photo-vV/STEM-HASH-SIZE.vol`, keyed by the image file's content,
/// [`reconstruct::RECONSTRUCTION_VERSION`] and the reconstructor's source hash, so an
/// edited image or a changed reconstructor never reuses an old volume. `None` when the image cannot be read.
pub fn reconstruction_cache_path(image: &Path, size: u32) -> Option<PathBuf> {
    let bytes = std::fs::read(image).ok()?;
    let stem = image
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("photo");
    Some(reconstruction_cache_entry(stem, &bytes, size))
}

/// [`reconstruction_cache_path`] for an image's file stem and bytes.
pub fn reconstruction_cache_entry(stem: &str, bytes: &[u8], size: u32) -> PathBuf {
    cache_dir()
        .join(format!("photo-v{}", reconstruct::RECONSTRUCTION_VERSION))
        .join(format!(
            "{stem}-{:016x}-{size}.vol",
            cache::content_hash_parts(&[
                bytes,
                &cache::source_hash(Producer::Reconstruction).to_le_bytes(),
            ])
        ))
}

impl VolumeLocation {
    pub fn path(&self) -> &Path {
        match self {
            VolumeLocation::File(p) => p,
            VolumeLocation::Generated { path, .. } => path,
            VolumeLocation::Cmod { path, .. } => path,
            VolumeLocation::Reconstructed { path, .. } => path,
        }
    }

    /// The files a derived volume keeps in the cache: the volume and its side files (the
    /// intensity that makes it look right, its mean light, [`light::light_path`]). Empty
    /// for a plain file.
    pub fn cache_files(&self) -> Vec<PathBuf> {
        match self {
            VolumeLocation::File(_) => Vec::new(),
            VolumeLocation::Generated { path, .. } => vec![path.clone(), light::light_path(path)],
            VolumeLocation::Cmod { path, .. } => vec![
                path.clone(),
                cmod::splat::info_path(path),
                light::light_path(path),
            ],
            VolumeLocation::Reconstructed { path, .. } => {
                vec![path.clone(), intensity_path(path), light::light_path(path)]
            }
        }
    }

    /// Whether the volume is there to read: a file that exists, or a derived volume whose
    /// cache entry is complete (what [`Self::materialize`] would otherwise make).
    pub fn is_made(&self) -> bool {
        match self {
            VolumeLocation::File(p) | VolumeLocation::Generated { path: p, .. } => p.exists(),
            VolumeLocation::Cmod { path, .. } => {
                path.exists() && cmod::splat::read_info(path).is_some()
            }
            VolumeLocation::Reconstructed { path, .. } => {
                path.exists() && reconstructed_intensity(path).is_some()
            }
        }
    }

    /// The volume's luminance-weighted mean voxel value ([`light::mean_luminance`]) once it
    /// is made (`None` before): a derived volume's from beside it in the cache, measured and
    /// kept there the first time; a plain file's measured from its memory map. Reads every
    /// voxel the first time: call it off the render thread.
    pub fn mean_luminance(&self) -> Option<Result<f64, VolumeError>> {
        if !self.is_made() {
            return None;
        }
        let path = self.path();
        if matches!(self, VolumeLocation::File(_)) {
            return Some(light::mean_luminance_of_file(path));
        }
        if let Some(m) = light::stored_mean(path) {
            return Some(Ok(m));
        }
        Some(light::mean_luminance_of_file(path).inspect(|&m| {
            if let Err(e) = light::store_mean(path, m) {
                log::warn!("cannot keep the mean light of {} ({e})", path.display());
            }
        }))
    }

    /// The intensity a derived volume needs to look as its source does (a reconstruction:
    /// the photograph; a sprite model: Celestia's rendering), stored beside it once it has
    /// been made. `None` for the others, or before it exists.
    pub fn stored_intensity(&self) -> Option<f32> {
        match self {
            VolumeLocation::Cmod { path, .. } => {
                cmod::splat::read_info(path).map(|c| c.celestia_intensity)
            }
            VolumeLocation::Reconstructed { path, .. } => reconstructed_intensity(path),
            VolumeLocation::File(_) | VolumeLocation::Generated { .. } => None,
        }
    }

    /// Makes a derived volume (a generated preset, a reconstruction, a converted sprite
    /// model) if it is not in the cache yet, atomically; a file location is left alone.
    /// The one place every loader and header query goes through.
    pub fn materialize(&self) -> Result<(), String> {
        if let VolumeLocation::Cmod { model, size, path } = self {
            return cmod::splat::ensure_cached(model, *size, path)
                .map(|_| ())
                .map_err(|e| format!("cannot convert the sprite model: {e}"));
        }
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
            VolumeLocation::File(_) | VolumeLocation::Cmod { .. } => Ok(()),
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
                    "reconstructing {} at {size} voxels into {}",
                    image.display(),
                    path.display()
                );
                reconstruct_into(image, *size, path, &|_| {}).map(|_| ())
            }
        }
    }

    /// Resolves a catalog Mesh path. A `.cmod` model and a photograph (an image that
    /// exists) are converted or reconstructed into the cache on first use; a missing file of
    /// the bundled demo catalog whose stem names a preset is generated into the cache;
    /// anything else is the file itself (and a missing one fails with its path when it is
    /// loaded).
    pub fn resolve(mesh: &Path, demo_size: u32) -> Self {
        if is_cmod(mesh)
            && let Some(path) = cmod::splat::cache_path(mesh, demo_size)
        {
            return VolumeLocation::Cmod {
                model: mesh.to_owned(),
                size: demo_size,
                path,
            };
        }
        if crate::imagery::has_image_extension(mesh)
            && let Some(path) = reconstruction_cache_path(mesh, demo_size)
        {
            return VolumeLocation::Reconstructed {
                image: mesh.to_owned(),
                size: demo_size,
                path,
            };
        }
        if mesh.exists() {
            return VolumeLocation::File(mesh.to_owned());
        }
        let in_demo = mesh.parent().is_some_and(crate::bundled::contains);
        let preset = mesh
            .file_stem()
            .and_then(|s| s.to_str())
            .and_then(Preset::from_name);
        match preset {
            Some(preset) if in_demo => VolumeLocation::Generated {
                preset,
                size: demo_size,
                path: generate::cache_path(preset, demo_size),
            },
            _ => VolumeLocation::File(mesh.to_owned()),
        }
    }
}

/// Reconstructs the photograph `image` at `size` into the cache entry `vol` (the volume and
/// its intensity beside it, atomically): what a catalog Mesh naming an image gets on first
/// use, and what `nebulon addon photo` does ahead of it, so the two are one path.
pub fn reconstruct_into(
    image: &Path,
    size: u32,
    vol: &Path,
    progress: &dyn Fn(&str),
) -> Result<reconstruct::Reconstruction, String> {
    if let Some(dir) = vol.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    let photo = reconstruct::photo::load(image).map_err(|e| e.to_string())?;
    let opts = reconstruct::Options {
        size,
        ..reconstruct::Options::default()
    };
    let r = reconstruct::reconstruct(&photo, &opts, progress)
        .map_err(|e| format!("{e}: {}", image.display()))?;
    // The intensity that reproduces the photograph goes beside the volume, before it: the
    // volume's presence is what says the entry is complete.
    let side = intensity_path(vol);
    std::fs::write(&side, format!("{}\n", r.view.intensity))
        .map_err(|e| format!("cannot write {}: {e}", side.display()))?;
    format::write_atomic(vol, r.dims, &r.voxels)
        .map_err(|e| format!("cannot write {}: {e}", vol.display()))?;
    // Its mean light while the voxels are in memory (optional: measured again if missing).
    if let Err(e) = light::store_mean(vol, light::mean_luminance(&r.voxels)) {
        log::warn!("cannot keep the mean light of {} ({e})", vol.display());
    }
    Ok(r)
}

/// A Celestia model (`.cmod`), by its extension.
pub fn is_cmod(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("cmod"))
}
