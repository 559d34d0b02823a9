//! The CPU reference of the star pass: a port of `shaders/stars.wgsl`, function by
//! function and in `f32`, fed the same [`StarsUniforms`] and [`StarInstance`]s. It is what
//! the GPU tests compare against. Keep the two in step: a change to one function in the
//! shader is the same change here.
//!
//! The frame is 8-bit and the blender adds each star to the bytes already there, so this
//! port rounds after every star as the target does (two overlapping stars can differ from
//! one rounding of their sum by one unit, as overlapping nebulae do).

use glam::{Mat4, Vec2, Vec4};

use super::{StarInstance, StarsUniforms, core_profile, glare_profile};
use crate::view::Projection;

/// The frame the star pass draws from `projection` over black: the expected RGBA8 bytes.
pub fn render_rgba8(projection: &Projection, stars: &[StarInstance]) -> image::RgbaImage {
    let uniforms = StarsUniforms::new(projection);
    let [w, h] = projection.size.map(|s| s.max(1));
    let mut img = image::RgbaImage::from_pixel(w, h, image::Rgba([0, 0, 0, 255]));
    for star in stars {
        draw_star(&uniforms, star, &mut img);
    }
    img
}

/// `vs_main`'s centre of the star in pixels from the top left, or `None` when the vertex
/// shader collapses its quad (behind the camera, or nothing to draw).
pub fn centre_px(uniforms: &StarsUniforms, star: &StarInstance) -> Option<Vec2> {
    let clip_from_view = Mat4::from_cols_array_2d(&uniforms.clip_from_view);
    let [x, y, z, core_radius] = star.direction_core;
    let clip = clip_from_view * Vec4::new(x, y, z, 1.0);
    let extent = core_radius.max(star.glare[1]);
    if clip.w <= 0.0 || extent <= 0.0 {
        return None;
    }
    let ndc = Vec2::new(clip.x, clip.y) / clip.w;
    Some(Vec2::new(
        (ndc.x + 1.0) * 0.5 * uniforms.viewport[0],
        (1.0 - ndc.y) * 0.5 * uniforms.viewport[1],
    ))
}

/// `fs_main`: the light the star adds at pixel centre `pixel`, per channel.
pub fn light_at(star: &StarInstance, centre: Vec2, pixel: Vec2) -> [f32; 3] {
    let r = pixel.distance(centre);
    let mut light = star.colour[3] * core_profile(r, star.direction_core[3]);
    if star.glare[1] > 0.0 {
        light += star.glare[0] * glare_profile(r, star.glare[1]);
    }
    [star.colour[0], star.colour[1], star.colour[2]].map(|c| c * light)
}

/// Adds one star's quad to `img` as the blender does (One + One, then the 8-bit store).
fn draw_star(uniforms: &StarsUniforms, star: &StarInstance, img: &mut image::RgbaImage) {
    let Some(centre) = centre_px(uniforms, star) else {
        return;
    };
    let extent = star.direction_core[3].max(star.glare[1]);
    let (w, h) = (img.width() as i64, img.height() as i64);
    // Pixel centres strictly inside the quad; the profiles are 0 on and beyond its edge,
    // so the rasterizer's tie-breaking there adds nothing either way.
    let span = |c: f32| {
        let lo = (c - extent - 0.5).floor() as i64;
        let hi = (c + extent - 0.5).ceil() as i64;
        (lo, hi)
    };
    let (x0, x1) = span(centre.x);
    let (y0, y1) = span(centre.y);
    for j in y0.max(0)..=y1.min(h - 1) {
        for i in x0.max(0)..=x1.min(w - 1) {
            let pixel = Vec2::new(i as f32 + 0.5, j as f32 + 0.5);
            let add = light_at(star, centre, pixel);
            let px = img.get_pixel_mut(i as u32, j as u32);
            for c in 0..3 {
                px[c] = crate::view::pixel::unorm8(f32::from(px[c]) / 255.0 + add[c]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::view::Camera;
    use crate::view::starlight::{StarLight, StarView};

    fn camera() -> Camera {
        Camera::look_at(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y, 45f64.to_radians())
    }

    /// A white star exactly on the centre of pixel (i, j).
    fn on_pixel(
        view: &StarView,
        cam: &Camera,
        size: [u32; 2],
        ij: (f64, f64),
        m: f64,
    ) -> StarInstance {
        let ray = cam.projection(size).pixel_ray_view(ij.0, ij.1);
        let pos = cam.position_ly + cam.orientation * (ray * 50.0);
        view.star_with(pos, m, [1.0, 1.0, 1.0]).expect("visible")
    }

    #[test]
    fn a_faint_star_peaks_at_its_brightness() {
        let cam = camera();
        let size = [64, 48];
        let view = StarView::new(&cam, size, StarLight::default());
        let star = on_pixel(&view, &cam, size, (20.0, 30.0), 5.0);
        let img = render_rgba8(&cam.projection(size), &[star]);
        // Brightness (6.5 − 5) / 6 = 0.25 → 63.75 → 64, white.
        assert_eq!(img.get_pixel(20, 30).0, [64, 64, 64, 255]);
        // One pixel off: (1 − (1/2.5)²)² · 0.25 = 0.1764 → 45.
        assert_eq!(img.get_pixel(21, 30).0, [45, 45, 45, 255]);
        // Three pixels off is beyond the 2.5-pixel core.
        assert_eq!(img.get_pixel(23, 30).0, [0, 0, 0, 255]);
        let lit = img.pixels().filter(|p| p[0] > 0).count();
        // Pixel centres within 2.5 px: 21 of them.
        assert_eq!(lit, 21);
    }

    #[test]
    fn overlapping_stars_add_and_clamp() {
        let cam = camera();
        let size = [64, 48];
        let view = StarView::new(&cam, size, StarLight::default());
        let one = on_pixel(&view, &cam, size, (30.0, 20.0), 2.0);
        let img = render_rgba8(&cam.projection(size), &[one, one]);
        // Each adds (6.5 − 2) / 6 = 0.75 at the centre: 191, then 191/255 + 0.75 > 1.
        assert_eq!(img.get_pixel(30, 20).0, [255, 255, 255, 255]);
        let single = render_rgba8(&cam.projection(size), &[one]);
        assert_eq!(single.get_pixel(30, 20).0, [191, 191, 191, 255]);
    }

    #[test]
    fn a_star_behind_the_camera_draws_nothing() {
        let cam = camera();
        let size = [32, 24];
        let view = StarView::new(&cam, size, StarLight::default());
        let mut star = on_pixel(&view, &cam, size, (16.0, 12.0), 0.0);
        star.direction_core[2] = -star.direction_core[2];
        let img = render_rgba8(&cam.projection(size), &[star]);
        assert!(img.pixels().all(|p| p.0 == [0, 0, 0, 255]));
    }
}
