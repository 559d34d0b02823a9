//! Celestia's look, on the CPU: the sprites of a model drawn the way Celestia's
//! `NebulaRenderer` and its unlit point-sprite shader draw them, as the reference that
//! Nebulon's raymarched volume of the same model is compared with (tests, README).
//!
//! Each sprite, in file order, becomes a screen-aligned square of `gl_PointSize =
//! (2·Radius / pixelSize) · s / distance` pixels (`s` its normalised point size,
//! `pixelSize = 2·tan(fov/2) / height`, `distance` from the eye to the sprite), centred
//! on its projection. A pixel whose centre lies in the square gets the fragment
//! `(colour · T.rgb, opacity · T.a)`, `T` the texture sampled bilinearly at the point
//! coordinate (a flat square when there is no texture), blended by the material's mode:
//! `normal` `src·a + dst·(1 − a)`, `add` `dst + src·a`, `premultiplied` `src + dst·(1 −
//! a)`. Sprites whose centre is behind the eye are clipped, as OpenGL clips points.
//!
//! Left out, and why the comparison tolerates it: the framebuffer is `f32` (a GPU's RGBA8
//! rounds after every blend), no point-size limit (drivers cap `gl_PointSize`, often at
//! 2047 px) and no `pointFade` for sprites under one pixel.

use glam::DVec3;
use rayon::prelude::*;

use super::BlendMode;
use super::splat::Prepared;
use crate::view::{Camera, NebulaPlacement};

/// One sprite on the screen.
struct Screen {
    /// Square in pixels: `[x0, x1) × [y0, y1)`, y down.
    x0: f64,
    y0: f64,
    side: f64,
    color: [f32; 3],
    material: usize,
}

/// Draws `prep`'s sprites as Celestia would for `placement` seen by `camera`, into
/// linear `[0, 1]` RGB per pixel (row-major, top row first), unclamped.
pub fn render_linear(
    prep: &Prepared,
    placement: &NebulaPlacement,
    camera: &Camera,
    size: [u32; 2],
) -> Vec<[f32; 3]> {
    let [w, h] = size.map(|s| s.max(1));
    let tan = (camera.fov_y_rad * 0.5).tan();
    let aspect = w as f64 / h as f64;
    let pixel_size = 2.0 * tan / h as f64;
    let view_from_world = camera.orientation.conjugate();
    let screen: Vec<Screen> = prep
        .sprites
        .iter()
        .filter_map(|s| {
            let local = DVec3::from_array(s.center);
            let world = placement.center_ly + placement.orientation * (local * placement.radius_ly);
            let rel = world - camera.position_ly;
            let v = view_from_world * rel;
            if v.z >= 0.0 {
                return None;
            }
            let d = rel.length();
            let side = 2.0 * placement.radius_ly * s.radius / (d * pixel_size);
            let x_ndc = (v.x / -v.z) / (tan * aspect);
            let y_ndc = (v.y / -v.z) / tan;
            let cx = (x_ndc + 1.0) * 0.5 * w as f64;
            let cy = (1.0 - y_ndc) * 0.5 * h as f64;
            Some(Screen {
                x0: cx - 0.5 * side,
                y0: cy - 0.5 * side,
                side,
                color: s.color,
                material: s.material,
            })
        })
        .collect();

    let rows: Vec<Vec<[f32; 3]>> = (0..h)
        .into_par_iter()
        .map(|j| {
            let mut row = vec![[0f32; 3]; w as usize];
            let py = j as f64 + 0.5;
            for s in &screen {
                if !(py >= s.y0 && py < s.y0 + s.side) {
                    continue;
                }
                let look = &prep.looks[s.material];
                let t = ((py - s.y0) / s.side) as f32;
                let i0 = (s.x0 - 0.5).ceil().max(0.0) as u32;
                let i1 = ((s.x0 + s.side - 0.5).ceil().min(w as f64)).max(0.0) as u32;
                for i in i0..i1 {
                    let px = i as f64 + 0.5;
                    if !(px >= s.x0 && px < s.x0 + s.side) {
                        continue;
                    }
                    let u = ((px - s.x0) / s.side) as f32;
                    let tex = look
                        .texture
                        .as_deref()
                        .map_or([1.0; 4], |img| bilinear(img, u, t));
                    let a = look.opacity * tex[3];
                    let dst = &mut row[i as usize];
                    for c in 0..3 {
                        let src = s.color[c] * tex[c];
                        dst[c] = match look.blend {
                            BlendMode::Normal => src * a + dst[c] * (1.0 - a),
                            BlendMode::Add => dst[c] + src * a,
                            BlendMode::Premultiplied => src + dst[c] * (1.0 - a),
                        };
                    }
                }
            }
            row
        })
        .collect();
    rows.into_iter().flatten().collect()
}

/// The same frame as bytes, `round(255 · clamp(v, 0, 1))` (SPEC §3's pixel rule).
pub fn render_rgba8(
    prep: &Prepared,
    placement: &NebulaPlacement,
    camera: &Camera,
    size: [u32; 2],
) -> image::RgbaImage {
    let lin = render_linear(prep, placement, camera, size);
    let [w, h] = size.map(|s| s.max(1));
    image::RgbaImage::from_fn(w, h, |i, j| {
        crate::view::pixel::rgba8(lin[(j * w + i) as usize])
    })
}

/// `GL_LINEAR` with clamp-to-edge at texture coordinate (u, t), t down from the top.
fn bilinear(img: &image::RgbaImage, u: f32, t: f32) -> [f32; 4] {
    let (w, h) = img.dimensions();
    let x = (u * w as f32 - 0.5).clamp(0.0, w as f32 - 1.0);
    let y = (t * h as f32 - 0.5).clamp(0.0, h as f32 - 1.0);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let p = |x, y| img.get_pixel(x, y).0.map(|b| b as f32 / 255.0);
    let (a, b, c, d) = (p(x0, y0), p(x1, y0), p(x0, y1), p(x1, y1));
    [0, 1, 2, 3].map(|k| {
        let top = a[k] + (b[k] - a[k]) * fx;
        let bottom = c[k] + (d[k] - c[k]) * fx;
        top + (bottom - top) * fy
    })
}
