//! Photographs as the reconstruction sees them: linear RGB planes in `[0, 1]`, a byte `v`
//! taken as `v/255` with no sRGB curve (SPEC §3: the renderer writes bytes the same way),
//! so that a rendered pixel and a photograph's pixel compare directly.
//!
//! Every PNG flavour decodes to the same thing: 16-bit channels are scaled to `[0, 1]`,
//! palette and grey images are expanded to RGB, and an alpha channel is composited over
//! black (emission over the black sky), since the renderer has no opacity.

use std::path::Path;

use super::ReconstructError;

/// A row-major RGB plane, row 0 at the top (image convention).
#[derive(Clone, Debug, PartialEq)]
pub struct Plane {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[f32; 3]>,
}

impl Plane {
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            data: vec![[0.0; 3]; width * height],
        }
    }

    pub fn get(&self, col: usize, row: usize) -> [f32; 3] {
        self.data[row * self.width + col]
    }

    pub fn set(&mut self, col: usize, row: usize, v: [f32; 3]) {
        self.data[row * self.width + col] = v;
    }

    /// Mean of the three channels.
    pub fn luminance(&self) -> Vec<f32> {
        self.data
            .iter()
            .map(|p| (p[0] + p[1] + p[2]) / 3.0)
            .collect()
    }

    /// Bilinear sample at a continuous position in pixel units (pixel centres at `+0.5`),
    /// zero outside the image.
    pub fn sample(&self, px: f32, py: f32) -> [f32; 3] {
        sample_with(
            self.width,
            self.height,
            px,
            py,
            |c, r| self.get(c, r),
            [0.0; 3],
        )
    }

    /// The photograph's own bytes (`round(255·v)`), as a renderer's output would be.
    pub fn to_rgba8(&self) -> image::RgbaImage {
        let mut img = image::RgbaImage::new(self.width as u32, self.height as u32);
        for (px, v) in img.pixels_mut().zip(&self.data) {
            let b = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
            *px = image::Rgba([b(v[0]), b(v[1]), b(v[2]), 255]);
        }
        img
    }
}

/// Bilinear interpolation of a grid given by `at(col, row)`, `zero` outside it.
pub fn sample_with<T>(
    w: usize,
    h: usize,
    px: f32,
    py: f32,
    at: impl Fn(usize, usize) -> T,
    zero: T,
) -> T
where
    T: Copy + Lerp,
{
    let x = px - 0.5;
    let y = py - 0.5;
    let x0 = x.floor();
    let y0 = y.floor();
    let fx = x - x0;
    let fy = y - y0;
    let get = |c: f32, r: f32| {
        if c < 0.0 || r < 0.0 || c >= w as f32 || r >= h as f32 {
            zero
        } else {
            at(c as usize, r as usize)
        }
    };
    let top = get(x0, y0).lerp(get(x0 + 1.0, y0), fx);
    let bottom = get(x0, y0 + 1.0).lerp(get(x0 + 1.0, y0 + 1.0), fx);
    top.lerp(bottom, fy)
}

/// Linear interpolation for the value types the planes hold.
pub trait Lerp {
    fn lerp(self, other: Self, t: f32) -> Self;
}

impl Lerp for f32 {
    fn lerp(self, other: f32, t: f32) -> f32 {
        self + (other - self) * t
    }
}

impl Lerp for [f32; 3] {
    fn lerp(self, other: [f32; 3], t: f32) -> [f32; 3] {
        [0, 1, 2].map(|c| self[c] + (other[c] - self[c]) * t)
    }
}

/// Reads and decodes a photograph. An unreadable or empty file and bytes that are not an
/// image are errors that name the path.
pub fn load(path: &Path) -> Result<Plane, ReconstructError> {
    let bytes = std::fs::read(path).map_err(|source| ReconstructError::Read {
        path: path.to_owned(),
        source,
    })?;
    if bytes.is_empty() {
        return Err(ReconstructError::EmptyFile {
            path: path.to_owned(),
        });
    }
    let img = image::load_from_memory(&bytes).map_err(|e| ReconstructError::NotAnImage {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    Ok(from_image(&img))
}

/// Any decoded image as a linear RGB plane (alpha composited over black).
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
    fn bilinear_sample_is_exact_at_centres_and_zero_outside() {
        let mut p = Plane::new(2, 2);
        p.set(1, 0, [1.0, 2.0, 3.0]);
        assert_eq!(p.sample(1.5, 0.5), [1.0, 2.0, 3.0]);
        assert_eq!(p.sample(1.0, 0.5), [0.5, 1.0, 1.5]);
        assert_eq!(p.sample(-3.0, 0.5), [0.0; 3]);
    }
}
