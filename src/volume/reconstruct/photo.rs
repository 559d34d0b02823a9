//! Photographs as the reconstruction sees them: RGB planes in `[0, 1]`, read through
//! `crate::imagery` (PNG, JPEG, TIFF, FITS; a byte `v` is `v/255` with no sRGB curve, as the
//! renderer writes bytes, so that a rendered pixel and a photograph's pixel compare
//! directly), stretched if asked and turned into the sky's parity
//! (`crate::imagery::Image::prepared`).

use std::path::Path;

pub use crate::imagery::{Lerp, Plane, Stretch, from_image, sample_with};

use super::ReconstructError;

/// Reads and decodes a photograph, prepared with the default (linear) stretch. An
/// unreadable or empty file and bytes that are not an image are errors that name the path.
pub fn load(path: &Path) -> Result<Plane, ReconstructError> {
    Ok(crate::imagery::load(path)?.prepared(Stretch::Linear))
}
