//! The one in-memory picture every image reader produces: a row-major RGB plane of `f32`,
//! row 0 at the top, and the bilinear sampling the reconstruction and the star finder use.
//! A value `v` means emission `v` (SPEC §3: the renderer writes `round(255·v)` with no sRGB
//! curve), so a rendered pixel and a photograph's pixel compare directly.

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
            *px = crate::view::pixel::rgba8(*v);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_sample_is_exact_at_centres_and_zero_outside() {
        let mut p = Plane::new(2, 2);
        p.set(1, 0, [1.0, 2.0, 3.0]);
        assert_eq!(p.sample(1.5, 0.5), [1.0, 2.0, 3.0]);
        assert_eq!(p.sample(1.0, 0.5), [0.5, 1.0, 1.5]);
        assert_eq!(p.sample(-3.0, 0.5), [0.0; 3]);
    }
}
