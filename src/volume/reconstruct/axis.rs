//! The symmetry axis: the line through the nebula's centre about which the image is most
//! nearly its own mirror image.
//!
//! Angles are position angles in the image: degrees from image up towards image left
//! (counter-clockwise on screen), in `[0, 180)`; on a north-up, east-left photograph that
//! is the astronomical position angle. The score of an angle is the mean absolute
//! difference between the image and its reflection, relative to the image's flux; the
//! search is a coarse sweep on a small copy, then a fine one around the best angle.
//!
//! An image symmetric about two perpendicular lines (an ellipse) fits a body of revolution
//! about either; the one along the image's longer extent (its second moment) is taken, the
//! usual reading of a bipolar or elliptical planetary nebula.

use super::photo::sample_with;

/// In-sky direction of position angle `deg`, in screen coordinates (x right, y up).
pub fn direction(deg: f64) -> [f64; 2] {
    let (s, c) = deg.to_radians().sin_cos();
    [-s, c]
}

/// A luminance grid (row 0 at the top) and the centre, in pixels.
#[derive(Clone, Copy)]
pub struct Luma<'a> {
    pub width: usize,
    pub height: usize,
    pub luma: &'a [f32],
    pub centre: [f32; 2],
}

impl Luma<'_> {
    fn at(&self, px: f32, py: f32) -> f32 {
        sample_with(
            self.width,
            self.height,
            px,
            py,
            |c, r| self.luma[r * self.width + c],
            0.0,
        )
    }

    /// Asymmetry of the reflection about the axis at `deg` through the centre: 0 for a
    /// perfect mirror.
    pub fn asymmetry(&self, deg: f64, stride: usize) -> f64 {
        self.asymmetry_offset(deg, 0.0, stride)
    }

    /// The centre moved by `offset` pixels across the axis at `deg`.
    pub fn shifted(&self, deg: f64, offset: f32) -> [f32; 2] {
        let [ux, uy] = direction(deg);
        // Across the axis on screen is (uy, −ux); rows run downwards.
        [
            self.centre[0] + offset * uy as f32,
            self.centre[1] + offset * ux as f32,
        ]
    }

    /// Asymmetry about the axis at `deg` through the centre moved `offset` across it.
    pub fn asymmetry_offset(&self, deg: f64, offset: f32, stride: usize) -> f64 {
        let centre = self.shifted(deg, offset);
        let [ux, uy] = direction(deg);
        // Pixel rows run downwards.
        let (ux, uy) = (ux as f32, -uy as f32);
        let (mut diff, mut flux) = (0.0f64, 0.0f64);
        for r in (0..self.height).step_by(stride) {
            for c in (0..self.width).step_by(stride) {
                let v = self.luma[r * self.width + c];
                let (x, y) = (c as f32 + 0.5 - centre[0], r as f32 + 0.5 - centre[1]);
                let along = x * ux + y * uy;
                let (mx, my) = (2.0 * along * ux - x, 2.0 * along * uy - y);
                let m = self.at(mx + centre[0], my + centre[1]);
                diff += (v - m).abs() as f64;
                flux += (v + m) as f64;
            }
        }
        if flux > 0.0 { diff / flux } else { 1.0 }
    }

    /// Position angle of the image's longer extent: second moments about the centre,
    /// weighted by the square of the luminance so that the bright body decides, not a
    /// faint halo clipped square by the photograph's frame.
    pub fn major_axis(&self) -> f64 {
        let (mut sxx, mut syy, mut sxy) = (0.0f64, 0.0f64, 0.0f64);
        for r in 0..self.height {
            for c in 0..self.width {
                let v = (self.luma[r * self.width + c].max(0.0) as f64).powi(2);
                let x = c as f64 + 0.5 - self.centre[0] as f64;
                let y = -(r as f64 + 0.5 - self.centre[1] as f64);
                sxx += v * x * x;
                syy += v * y * y;
                sxy += v * x * y;
            }
        }
        // Direction angle from +x, then converted to a position angle from +y.
        let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        normalize(theta.to_degrees() - 90.0)
    }
}

/// Wraps an angle into `[0, 180)`.
pub fn normalize(deg: f64) -> f64 {
    let a = deg.rem_euclid(180.0);
    if a >= 180.0 - 1e-9 { 0.0 } else { a }
}

/// An angle found on the search's 0.1° grid, rounded to it (so that 13.1 prints as 13.1).
fn on_grid(deg: f64) -> f64 {
    normalize((deg * 10.0).round() / 10.0)
}

/// A mirror line: its position angle and the point of it nearest the starting centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub deg: f64,
    pub centre: [f32; 2],
}

/// How far across the axis the line may move from the starting centre, in pixels: the
/// centroid and even the central star can sit a little off the line of symmetry.
fn max_offset(img: &Luma<'_>) -> i32 {
    ((0.06 * img.width.min(img.height) as f32).round() as i32).max(2)
}

/// The best mirror line through (or near) the centre at position angle `deg`.
pub fn best_offset(img: &Luma<'_>, deg: f64) -> Line {
    let stride = (img.width.max(img.height) / 192).max(1);
    let t_max = max_offset(img);
    let mut best = (f64::MAX, 0.0f32);
    for t in -4 * t_max..=4 * t_max {
        let off = 0.25 * t as f32;
        let s = img.asymmetry_offset(deg, off, stride);
        if s < best.0 {
            best = (s, off);
        }
    }
    Line {
        deg,
        centre: img.shifted(deg, best.1),
    }
}

/// The best mirror line of `img`: angle and offset across it, coarse then fine.
pub fn find(img: &Luma<'_>) -> Line {
    let stride = (img.width.max(img.height) / 64).max(1);
    let t_max = max_offset(img);
    let mut best = (f64::MAX, 0.0, 0.0f32);
    for i in 0..90 {
        let a = 2.0 * i as f64;
        for t in -t_max..=t_max {
            let s = img.asymmetry_offset(a, t as f32, stride);
            if s < best.0 {
                best = (s, a, t as f32);
            }
        }
    }
    let fine_stride = (img.width.max(img.height) / 192).max(1);
    let mut fine = (f64::MAX, best.1, best.2);
    for i in -20..=20 {
        let a = best.1 + 0.1 * i as f64;
        for t in -4..=4 {
            let off = best.2 + 0.25 * t as f32;
            let s = img.asymmetry_offset(a, off, fine_stride);
            if s < fine.0 {
                fine = (s, a, off);
            }
        }
    }
    let a = on_grid(fine.1);
    let line = Line {
        deg: a,
        centre: img.shifted(fine.1, fine.2),
    };
    // Both perpendicular lines mirror the image about as well (an ellipse): take the one
    // along the longer extent.
    let perpendicular = normalize(a + 90.0);
    let across = best_offset(img, perpendicular);
    let other = Luma {
        centre: across.centre,
        ..*img
    }
    .asymmetry(perpendicular, fine_stride);
    log::debug!(
        "mirror axis {a:.1}° (asymmetry {:.3}), perpendicular {perpendicular:.1}° ({other:.3})",
        fine.0
    );
    if other < 1.25 * fine.0 + 0.01 {
        let major = img.major_axis();
        let off = |x: f64| {
            let d = (x - major).rem_euclid(180.0);
            d.min(180.0 - d)
        };
        if off(perpendicular) < off(a) {
            return across;
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direction_and_normalize() {
        let d = direction(90.0);
        assert!(
            (d[0] + 1.0).abs() < 1e-12 && d[1].abs() < 1e-12,
            "90° points left"
        );
        assert_eq!(normalize(-10.0), 170.0);
        assert_eq!(normalize(180.0), 0.0);
    }

    #[test]
    fn finds_the_axis_of_a_lopsided_tilted_blob() {
        let (w, h) = (64usize, 64usize);
        let pa = 30.0f64;
        let [ux, uy] = direction(pa);
        let mut luma = vec![0.0f32; w * h];
        for r in 0..h {
            for c in 0..w {
                let x = c as f64 + 0.5 - 32.0;
                let y = 32.0 - (r as f64 + 0.5);
                let a = x * ux + y * uy;
                let b = -x * uy + y * ux;
                // Longer along the axis, one lobe brighter: mirror-symmetric about the axis only.
                let lobe = if a > 0.0 { 1.0 } else { 0.5 };
                luma[r * w + c] = (lobe * (-(a * a) / 200.0 - (b * b) / 30.0).exp()) as f32;
            }
        }
        let img = Luma {
            width: w,
            height: h,
            luma: &luma,
            centre: [32.0, 32.0],
        };
        let found = find(&img).deg;
        assert!((found - pa).abs() < 1.0, "found {found}");
    }
}
