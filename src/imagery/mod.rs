//! Every image Nebulon reads, read one way: the format sniffed from the first bytes (PNG,
//! JPEG, TIFF, FITS; the extension is not trusted), decoded into one linear-or-display RGB
//! [`Plane`] in `[0, 1]` with its bit depth and [`Kind`], and, for a FITS file, its world
//! coordinates ([`wcs`]) and where the image lies on the sky ([`SkyFrame`]).
//!
//! The photograph reconstruction (`crate::volume::reconstruct`), `nebulon vol reconstruct`,
//! `nebulon addon photo` and the sprite textures of `.cmod` models
//! (`crate::volume::cmod::splat`) all read through [`load`] / [`decode`]; nothing else
//! decodes image files. Placing an image's nebula in the universe frame from a [`SkyFrame`]
//! is `crate::catalog::addon`.
//!
//! What a value means:
//! - 8-bit data (PNG, JPEG, TIFF, FITS `BITPIX 8` unscaled) are *display* images: a byte `v`
//!   is emission `v/255`, as the renderer writes bytes (no sRGB curve), so a rendering and
//!   the photograph compare byte for byte.
//! - 16-bit integer data (PNG, TIFF) are *linear*: `v/65535`, the type's own white point.
//! - FITS data of any other kind are *linear* physical values (`BZERO + BSCALE·stored`)
//!   with no white point: they are mapped to `[0, 1]` from their smallest to their largest
//!   finite value, jointly over the channels so that colours keep their ratios; `BLANK` and
//!   NaN pixels become 0. Float TIFF data are treated the same way.
//! - An alpha channel is composited over black (emission over the black sky).
//!
//! A [`Stretch`] may then be applied (`--stretch`); the default, `linear`, leaves the
//! values as they are, so linear data are reconstructed as linear emission.

pub mod fits;
pub mod plane;
pub mod sky;
pub mod wcs;

use std::path::{Path, PathBuf};

pub use plane::{Lerp, Plane, sample_with};
pub use sky::SkyFrame;
pub use wcs::Wcs;

/// What can go wrong reading an image; messages state the numbers, the path last.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("cannot read the image: {source}: {path}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the image is an empty file (0 bytes): {path}")]
    EmptyFile { path: PathBuf },
    #[error(
        "not an image (PNG, JPEG, TIFF or FITS expected): the file starts with {start:?}: {path}"
    )]
    Unknown { start: String, path: PathBuf },
    #[error("not an image: a broken {format} file: {reason}: {path}")]
    Decode {
        format: &'static str,
        reason: String,
        path: PathBuf,
    },
    #[error("the image is {width}x{height} pixels: a side of 0 holds no picture: {path}")]
    ZeroSize {
        width: usize,
        height: usize,
        path: PathBuf,
    },
    #[error("FITS: {reason}: {path}")]
    Fits { reason: String, path: PathBuf },
    #[error(
        "FITS: no image in the file (the primary HDU has NAXIS {naxis} and no IMAGE \
         extension follows): {path}"
    )]
    FitsNoImage { naxis: i64, path: PathBuf },
    #[error("FITS WCS: {reason}: {path}")]
    Wcs { reason: String, path: PathBuf },
}

/// The file formats read, as sniffed from their first bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Png,
    Jpeg,
    Tiff,
    Fits,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Png => "PNG",
            Format::Jpeg => "JPEG",
            Format::Tiff => "TIFF",
            Format::Fits => "FITS",
        }
    }

    /// The format of `bytes`, by their magic numbers.
    pub fn sniff(bytes: &[u8]) -> Option<Format> {
        if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
            Some(Format::Png)
        } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
            Some(Format::Jpeg)
        } else if bytes.starts_with(b"II*\0") || bytes.starts_with(b"MM\0*") {
            Some(Format::Tiff)
        } else if bytes.starts_with(b"SIMPLE  =") {
            Some(Format::Fits)
        } else {
            None
        }
    }
}

/// File extensions (lower case) that name an image a catalog Mesh may point at.
pub const EXTENSIONS: [&str; 8] = ["png", "jpg", "jpeg", "tif", "tiff", "fits", "fit", "fts"];

/// Whether `path`'s extension names an image ([`EXTENSIONS`]).
pub fn has_image_extension(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// Display (stretched, 8-bit) or linear data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Display,
    Linear,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Display => "display",
            Kind::Linear => "linear",
        }
    }
}

/// A tone curve on the `[0, 1]` values before reconstruction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Stretch {
    /// The values as they are.
    #[default]
    Linear,
    /// `√v`.
    Sqrt,
    /// `asinh(10 v) / asinh(10)`: linear near 0, logarithmic in the bright parts.
    Asinh,
}

impl Stretch {
    pub fn name(self) -> &'static str {
        match self {
            Stretch::Linear => "linear",
            Stretch::Sqrt => "sqrt",
            Stretch::Asinh => "asinh",
        }
    }

    pub fn apply(self, v: f32) -> f32 {
        let v = v.clamp(0.0, 1.0);
        match self {
            Stretch::Linear => v,
            Stretch::Sqrt => v.sqrt(),
            Stretch::Asinh => (10.0 * v).asinh() / 10f32.asinh(),
        }
    }
}

/// A decoded image.
#[derive(Clone, Debug)]
pub struct Image {
    /// RGB in `[0, 1]`, row 0 at the top (a FITS image's last row).
    pub plane: Plane,
    pub format: Format,
    /// Bits per channel of the stored data, FITS's sign convention: negative for floats.
    pub bits: i32,
    pub kind: Kind,
    /// World coordinates (a FITS header with `CTYPE1/2`), if any.
    pub wcs: Option<Wcs>,
}

impl Image {
    /// Where the image lies on the sky by its own WCS, if it has one.
    pub fn sky(&self) -> Option<SkyFrame> {
        self.wcs
            .as_ref()
            .map(|w| SkyFrame::from_wcs(w, self.plane.width, self.plane.height))
    }

    /// The plane the reconstruction works on: stretched, and mirrored left–right when the
    /// WCS says the image is the sky seen in a mirror (so that a proper rotation places it;
    /// see [`SkyFrame::mirrored`]).
    pub fn prepared(&self, stretch: Stretch) -> Plane {
        let mut p = self.plane.clone();
        if stretch != Stretch::Linear {
            for v in &mut p.data {
                *v = v.map(|c| stretch.apply(c));
            }
        }
        if self.sky().is_some_and(|s| s.mirrored) {
            for row in p.data.chunks_mut(p.width) {
                row.reverse();
            }
        }
        p
    }
}

/// Reads and decodes the image at `path`.
pub fn load(path: &Path) -> Result<Image, ImageError> {
    let bytes = std::fs::read(path).map_err(|source| ImageError::Read {
        path: path.to_owned(),
        source,
    })?;
    decode(&bytes, path)
}

/// Decodes `bytes` (`path` only names them in messages).
pub fn decode(bytes: &[u8], path: &Path) -> Result<Image, ImageError> {
    if bytes.is_empty() {
        return Err(ImageError::EmptyFile {
            path: path.to_owned(),
        });
    }
    let Some(format) = Format::sniff(bytes) else {
        let start: String = bytes
            .iter()
            .take(16)
            .map(|&b| {
                if b.is_ascii_graphic() || b == b' ' {
                    b as char
                } else {
                    '.'
                }
            })
            .collect();
        return Err(ImageError::Unknown {
            start,
            path: path.to_owned(),
        });
    };
    let image = match format {
        Format::Fits => fits::decode(bytes, path)?,
        _ => decode_raster(bytes, format, path)?,
    };
    if image.plane.width == 0 || image.plane.height == 0 {
        return Err(ImageError::ZeroSize {
            width: image.plane.width,
            height: image.plane.height,
            path: path.to_owned(),
        });
    }
    Ok(image)
}

/// Reads an image with its alpha channel, 8 bits a channel, for uses that need the alpha
/// itself (a sprite texture's coverage): the same sniffing and decoders as [`load`]; a
/// FITS image is opaque.
pub fn load_rgba8(path: &Path) -> Result<image::RgbaImage, ImageError> {
    let bytes = std::fs::read(path).map_err(|source| ImageError::Read {
        path: path.to_owned(),
        source,
    })?;
    let img = decode(&bytes, path)?;
    if img.format == Format::Fits {
        return Ok(img.plane.to_rgba8());
    }
    let f = raster_format(img.format);
    image::load_from_memory_with_format(&bytes, f)
        .map(|d| d.to_rgba8())
        .map_err(|e| ImageError::Decode {
            format: img.format.name(),
            reason: e.to_string(),
            path: path.to_owned(),
        })
}

fn raster_format(format: Format) -> image::ImageFormat {
    match format {
        Format::Png => image::ImageFormat::Png,
        Format::Jpeg => image::ImageFormat::Jpeg,
        _ => image::ImageFormat::Tiff,
    }
}

/// PNG, JPEG and TIFF through the `image` crate.
fn decode_raster(bytes: &[u8], format: Format, path: &Path) -> Result<Image, ImageError> {
    let img = image::load_from_memory_with_format(bytes, raster_format(format)).map_err(|e| {
        ImageError::Decode {
            format: format.name(),
            reason: e.to_string(),
            path: path.to_owned(),
        }
    })?;
    use image::DynamicImage as D;
    let (bits, kind) = match &img {
        D::ImageLuma8(_) | D::ImageLumaA8(_) | D::ImageRgb8(_) | D::ImageRgba8(_) => {
            (8, Kind::Display)
        }
        D::ImageRgb32F(_) | D::ImageRgba32F(_) => (-32, Kind::Linear),
        _ => (16, Kind::Linear),
    };
    let plane = if bits < 0 {
        float_plane(&img)
    } else {
        from_image(&img)
    };
    Ok(Image {
        plane,
        format,
        bits,
        kind,
        wcs: None,
    })
}

/// Any decoded integer image as an RGB plane, `v / max` of its type (alpha composited over
/// black).
pub fn from_image(img: &image::DynamicImage) -> Plane {
    let rgba = img.to_rgba32f();
    let (w, h) = (rgba.width() as usize, rgba.height() as usize);
    let data = rgba
        .pixels()
        .map(|p| {
            let a = p[3].clamp(0.0, 1.0);
            [0, 1, 2].map(|c| (p[c] * a).clamp(0.0, 1.0))
        })
        .collect();
    Plane {
        width: w,
        height: h,
        data,
    }
}

/// Float data: no white point, so from the smallest to the largest finite value.
fn float_plane(img: &image::DynamicImage) -> Plane {
    let rgba = img.to_rgba32f();
    let (w, h) = (rgba.width() as usize, rgba.height() as usize);
    let values: Vec<[f64; 3]> = rgba
        .pixels()
        .map(|p| {
            let a = if p[3].is_finite() {
                p[3].clamp(0.0, 1.0)
            } else {
                1.0
            };
            [0, 1, 2].map(|c| f64::from(p[c] * a))
        })
        .collect();
    normalised(w, h, &values)
}

/// Maps finite values from `[min, max]` (over all channels) onto `[0, 1]`; a non-finite
/// value becomes 0, and a constant image all 0.
pub fn normalised(width: usize, height: usize, values: &[[f64; 3]]) -> Plane {
    let (lo, hi) = values
        .iter()
        .flatten()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    // In halves: `hi − lo` overflows for values of both signs near f64's limits.
    let span = hi / 2.0 - lo / 2.0;
    let data = values
        .iter()
        .map(|p| {
            p.map(|v| {
                if v.is_finite() && span > 0.0 {
                    ((v / 2.0 - lo / 2.0) / span).clamp(0.0, 1.0) as f32
                } else {
                    0.0
                }
            })
        })
        .collect();
    Plane {
        width,
        height,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_bit_grey_and_alpha_decode_to_the_same_values() {
        let grey16 = image::DynamicImage::ImageLuma16(image::ImageBuffer::from_fn(2, 1, |x, _| {
            image::Luma([if x == 0 { 0 } else { 65535 }])
        }));
        let p = from_image(&grey16);
        assert_eq!(p.data, vec![[0.0; 3], [1.0; 3]]);
        let rgba = image::DynamicImage::ImageRgba8(image::ImageBuffer::from_fn(1, 1, |_, _| {
            image::Rgba([255, 128, 0, 51])
        }));
        let p = from_image(&rgba);
        // 51/255 = 0.2 of the colour, over black.
        assert!((p.data[0][0] - 0.2).abs() < 1e-6, "{:?}", p.data);
        assert!((p.data[0][1] - 0.2 * 128.0 / 255.0).abs() < 1e-6);
    }

    #[test]
    fn formats_are_sniffed_from_their_magic_not_their_names() {
        assert_eq!(Format::sniff(b"\x89PNG\r\n\x1a\nrest"), Some(Format::Png));
        assert_eq!(Format::sniff(&[0xff, 0xd8, 0xff, 0xe0]), Some(Format::Jpeg));
        assert_eq!(Format::sniff(b"II*\0...."), Some(Format::Tiff));
        assert_eq!(Format::sniff(b"MM\0*...."), Some(Format::Tiff));
        assert_eq!(
            Format::sniff(b"SIMPLE  =                    T"),
            Some(Format::Fits)
        );
        assert_eq!(Format::sniff(b"hello, I am text"), None);
        let e = decode(b"hello, I am text", Path::new("x.jpg")).expect_err("text");
        assert!(e.to_string().contains("not an image"), "{e}");
        assert!(e.to_string().contains("\"hello, I am text\""), "{e}");
        assert!(e.to_string().ends_with("x.jpg"), "{e}");
    }

    #[test]
    fn stretches_fix_0_and_1_and_lift_the_faint_parts() {
        for s in [Stretch::Linear, Stretch::Sqrt, Stretch::Asinh] {
            assert_eq!(s.apply(0.0), 0.0, "{s:?}");
            assert!((s.apply(1.0) - 1.0).abs() < 1e-6, "{s:?}");
        }
        assert!((Stretch::Sqrt.apply(0.25) - 0.5).abs() < 1e-7);
        // asinh(1)/asinh(10) = 0.88137/2.99822.
        assert!((Stretch::Asinh.apply(0.1) - 0.293_965).abs() < 1e-5);
    }

    #[test]
    fn float_data_map_from_min_to_max_and_non_finite_to_zero() {
        let p = normalised(
            2,
            2,
            &[
                [-1.0, 0.0, 1.0],
                [3.0, f64::NAN, 1.0],
                [1.0; 3],
                [f64::INFINITY, 0.0, 0.0],
            ],
        );
        assert_eq!(p.data[0], [0.0, 0.25, 0.5]);
        assert_eq!(p.data[1], [1.0, 0.0, 0.5]);
        assert_eq!(p.data[3], [0.0, 0.25, 0.25]);
        // Both signs near f64's limits: the span overflows unless it is halved.
        let p = normalised(1, 1, &[[-f64::MAX, 0.0, f64::MAX]]);
        assert_eq!(p.data[0], [0.0, 0.5, 1.0]);
    }
}
