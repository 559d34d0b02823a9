//! Negative controls for image tolerances: the same comparison against the reference
//! turned or shifted must fail the tolerance, or the tolerance passes anything.

/// `img` turned 90° clockwise about its centre, on a canvas of its own size (black where
/// the turned image does not reach).
pub fn turned_90(img: &image::RgbaImage) -> image::RgbaImage {
    let (w, h) = img.dimensions();
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    image::RgbaImage::from_fn(w, h, |x, y| {
        // The source of (x, y): turned back by 90° about the centre.
        let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
        let (sx, sy) = (cx + dy, cy - dx);
        if sx < 0.0 || sy < 0.0 || sx >= w as f64 || sy >= h as f64 {
            image::Rgba([0, 0, 0, 255])
        } else {
            *img.get_pixel(sx as u32, sy as u32)
        }
    })
}

/// `img` moved right by `dx` and down by `dy` pixels (black where it leaves the canvas).
pub fn shifted_by(img: &image::RgbaImage, dx: u32, dy: u32) -> image::RgbaImage {
    let (w, h) = img.dimensions();
    image::RgbaImage::from_fn(w, h, |x, y| {
        if x < dx || y < dy {
            image::Rgba([0, 0, 0, 255])
        } else {
            *img.get_pixel(x - dx, y - dy)
        }
    })
}
