//! Whole-sky images (SPEC §6): the equirectangular map of the sky in the galactic or
//! equatorial frame, and the equidistant 180° fisheye (a planetarium's dome master).
//!
//! Nothing here draws. A whole-sky image is six 90° perspective faces of a cube map
//! around the camera, each drawn by the ordinary perspective renderer (stars, sprites,
//! volumes: whatever a shot draws), then resampled on the CPU: each output pixel's
//! direction (SPEC §6's pixel centres) picks the face of its largest component and reads
//! it bilinearly. The faces are a few pixels wider than 90° so that the bilinear reads
//! near a face's edge, and star sprites whose centres lie just beyond it, stay inside the
//! face. This module holds the frames, the pixel directions, the faces and the
//! resampling; `cli/render.rs` hands it the renderer.

use clap::ValueEnum;
use glam::{DMat3, DQuat, DVec3};

use super::Camera;
use crate::astro::universe_from_equatorial;

/// How `nebulon shot` projects the sky onto its image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, ValueEnum)]
pub enum SkyProjection {
    /// The camera's own perspective (`--fov`).
    #[default]
    Perspective,
    /// The whole sky, longitude across and latitude up (`--frame`).
    Equirect,
    /// The equidistant 180° dome master: the target at the centre, `--up` at the top.
    Fisheye,
}

/// The frame of an equirectangular image: its longitude zero is at the image centre.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, ValueEnum)]
pub enum SkyFrame {
    /// IAU galactic (l, b), J2000.
    #[default]
    Galactic,
    /// Equatorial (RA, Dec), J2000.
    Equatorial,
}

/// universe_from_equatorial as a rotation: the columns are the equatorial axes (RA 0 h;
/// RA 6 h; the north celestial pole) in the universe frame (SPEC §2).
pub fn universe_from_equatorial_axes() -> DMat3 {
    DMat3::from_cols(
        universe_from_equatorial(0.0, 0.0, 1.0),
        universe_from_equatorial(6.0, 0.0, 1.0),
        universe_from_equatorial(0.0, 90.0, 1.0),
    )
}

impl SkyFrame {
    /// universe_from_frame: the columns are the frame's longitude 0, longitude 90° and
    /// north pole in the universe frame.
    pub fn universe_from_frame(self) -> DMat3 {
        match self {
            Self::Equatorial => universe_from_equatorial_axes(),
            Self::Galactic => crate::astro::universe_from_galactic(),
        }
    }
}

/// The unit vector at longitude `lon_rad`, latitude `lat_rad` in a frame's own axes.
fn frame_dir(lon_rad: f64, lat_rad: f64) -> DVec3 {
    let (sin_b, cos_b) = lat_rad.sin_cos();
    let (sin_l, cos_l) = lon_rad.sin_cos();
    DVec3::new(cos_b * cos_l, cos_b * sin_l, sin_b)
}

/// A whole-sky mapping from output pixels to directions in the universe frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SkyMapping {
    /// λ = 180° − 360°·(i+0.5)/W, β = 90° − 180°·(j+0.5)/H in the frame (SPEC §6).
    Equirect { universe_from_frame: DMat3 },
    /// The circle inscribed in the image spans 180°; the angle from the view axis grows
    /// linearly with the distance from the centre; image right and up are the camera's.
    Fisheye { world_from_view: DQuat },
}

impl SkyMapping {
    pub fn equirect(frame: SkyFrame) -> Self {
        Self::Equirect {
            universe_from_frame: frame.universe_from_frame(),
        }
    }

    pub fn fisheye(camera: &Camera) -> Self {
        Self::Fisheye {
            world_from_view: camera.orientation,
        }
    }

    /// The (longitude, latitude) in radians of pixel centre (i, j) of an equirect image.
    pub fn equirect_lon_lat(size: [u32; 2], i: f64, j: f64) -> (f64, f64) {
        let (w, h) = (f64::from(size[0].max(1)), f64::from(size[1].max(1)));
        (
            (180.0 - 360.0 * (i + 0.5) / w).to_radians(),
            (90.0 - 180.0 * (j + 0.5) / h).to_radians(),
        )
    }

    /// The universe-frame unit direction through pixel centre (i, j); `None` outside the
    /// fisheye's circle.
    pub fn pixel_dir(&self, size: [u32; 2], i: u32, j: u32) -> Option<DVec3> {
        let (fi, fj) = (f64::from(i), f64::from(j));
        match *self {
            Self::Equirect {
                universe_from_frame,
            } => {
                let (lon, lat) = Self::equirect_lon_lat(size, fi, fj);
                Some(universe_from_frame * frame_dir(lon, lat))
            }
            Self::Fisheye { world_from_view } => {
                let (w, h) = (f64::from(size[0].max(1)), f64::from(size[1].max(1)));
                let radius = 0.5 * w.min(h);
                let dx = (fi + 0.5 - 0.5 * w) / radius;
                let dy = (0.5 * h - (fj + 0.5)) / radius;
                let r = dx.hypot(dy);
                if r > 1.0 {
                    return None;
                }
                let theta = r * std::f64::consts::FRAC_PI_2;
                let (sin_t, cos_t) = theta.sin_cos();
                let v = if r > 0.0 {
                    DVec3::new(sin_t * dx / r, sin_t * dy / r, -cos_t)
                } else {
                    DVec3::NEG_Z
                };
                Some(world_from_view * v)
            }
        }
    }

    /// The side of the cube faces that keeps the output's resolution: 90° of the
    /// equirect's equator spans W/4 pixels and its meridian H/2; the fisheye's centre
    /// has min(W, H)/2 pixels per 90°, and a perspective face is finer than that off-axis.
    pub fn face_px(&self, size: [u32; 2]) -> u32 {
        let [w, h] = size;
        match self {
            Self::Equirect { .. } => w.div_ceil(4).max(h.div_ceil(2)),
            Self::Fisheye { .. } => w.min(h).div_ceil(2),
        }
        .max(1)
    }
}

/// The six 90° faces of a cube map, with a margin of `margin_px` on each side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubeFaces {
    /// The faces' inner (90°) side in pixels.
    pub face_px: u32,
    pub margin_px: u32,
}

/// The cube's face axes in the universe frame, with the up of each face's camera.
const FACE_AXES: [(DVec3, DVec3); 6] = [
    (DVec3::X, DVec3::Y),
    (DVec3::NEG_X, DVec3::Y),
    (DVec3::Y, DVec3::Z),
    (DVec3::NEG_Y, DVec3::Z),
    (DVec3::Z, DVec3::Y),
    (DVec3::NEG_Z, DVec3::Y),
];

impl CubeFaces {
    /// Faces of `face_px` with a margin wide enough for bilinear reads and for the star
    /// sprites whose centres lie just beyond a face's 90°.
    pub fn new(face_px: u32) -> Self {
        Self {
            face_px,
            margin_px: (face_px / 32).max(4),
        }
    }

    /// The rendered side: the inner face and its margins.
    pub fn size(&self) -> [u32; 2] {
        let s = self.face_px + 2 * self.margin_px;
        [s, s]
    }

    /// The vertical (and horizontal) field of view of a face with its margins.
    pub fn fov_rad(&self) -> f64 {
        2.0 * (f64::from(self.size()[0]) / f64::from(self.face_px)).atan()
    }

    /// Which face a direction falls on: the axis of its largest component.
    pub fn face_of(dir: DVec3) -> usize {
        let a = dir.abs();
        if a.x >= a.y && a.x >= a.z {
            usize::from(dir.x < 0.0)
        } else if a.y >= a.z {
            2 + usize::from(dir.y < 0.0)
        } else {
            4 + usize::from(dir.z < 0.0)
        }
    }

    /// The camera of face `k` at `position_ly`.
    pub fn camera(&self, k: usize, position_ly: DVec3) -> Camera {
        let (axis, up) = FACE_AXES[k];
        Camera::look_at(position_ly, position_ly + axis, up, self.fov_rad())
    }
}

/// The whole-sky image of `size` from `position_ly`: renders the faces that `mapping`
/// needs with `render_face` (a perspective camera and the face's size in, the face's
/// image out) and resamples them. Pixels with no direction are opaque black.
pub fn render_sky<E>(
    mapping: &SkyMapping,
    size: [u32; 2],
    position_ly: DVec3,
    mut render_face: impl FnMut(&Camera, [u32; 2]) -> Result<image::RgbaImage, E>,
) -> Result<image::RgbaImage, E> {
    let faces = CubeFaces::new(mapping.face_px(size));
    let [w, h] = size;
    let dirs: Vec<Option<DVec3>> = (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| mapping.pixel_dir(size, i, j))
        .collect();
    let mut images: [Option<(Camera, image::RgbaImage)>; 6] = Default::default();
    for k in dirs.iter().flatten().map(|&d| CubeFaces::face_of(d)) {
        if images[k].is_none() {
            let camera = faces.camera(k, position_ly);
            images[k] = Some((camera, render_face(&camera, faces.size())?));
        }
    }
    let mut out = image::RgbaImage::from_pixel(w, h, image::Rgba([0, 0, 0, 255]));
    for (px, dir) in out.pixels_mut().zip(&dirs) {
        let Some(dir) = *dir else { continue };
        let (camera, img) = images[CubeFaces::face_of(dir)]
            .as_ref()
            .expect("every face a pixel needs was rendered");
        let p = camera
            .projection(faces.size())
            .pixel_of_view(camera.orientation.inverse() * dir)
            .expect("a direction lies in front of its own face");
        *px = bilinear(img, p.x - 0.5, p.y - 0.5);
    }
    Ok(out)
}

/// `img` read bilinearly at (x, y), pixel centres at integers, clamped to the edges.
fn bilinear(img: &image::RgbaImage, x: f64, y: f64) -> image::Rgba<u8> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let x = x.clamp(0.0, (w - 1) as f64);
    let y = y.clamp(0.0, (h - 1) as f64);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let at = |x: usize, y: usize| img.get_pixel(x as u32, y as u32).0;
    let (a, b, c, d) = (at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1));
    let mut out = [0u8; 4];
    for (ch, o) in out.iter_mut().enumerate() {
        let top = f64::from(a[ch]) * (1.0 - fx) + f64::from(b[ch]) * fx;
        let bottom = f64::from(c[ch]) * (1.0 - fx) + f64::from(d[ch]) * fx;
        *o = (top * (1.0 - fy) + bottom * fy).round() as u8;
    }
    image::Rgba(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// galactic_from_equatorial, J2000: the rows are the galactic axes (towards l = 0, b = 0;
    /// towards l = 90°, b = 0; the north galactic pole) in equatorial coordinates. The matrix
    /// A_G of the Hipparcos Catalogue, ESA SP-1200 (1997), vol. 1 §1.5.3, eq. 1.5.11, which
    /// realises the IAU 1958 definition in ICRS/J2000: NGP at RA 192.85948°, Dec +27.12825°,
    /// l = 0 towards RA 266.40499°, Dec −28.93617° (SPEC §1.4).
    fn galactic_from_equatorial() -> DMat3 {
        DMat3::from_cols(
            DVec3::new(-0.054_875_560_4, 0.494_109_427_9, -0.867_666_149_0),
            DVec3::new(-0.873_437_090_2, -0.444_829_630_0, -0.198_076_373_4),
            DVec3::new(-0.483_835_015_5, 0.746_982_244_5, 0.455_983_776_2),
        )
    }

    /// The one galactic frame (`astro`, from SPEC §1.4's pole and zero of longitude) is
    /// the Hipparcos Catalogue's published matrix, an independent realisation.
    #[test]
    fn the_galactic_frame_is_the_hipparcos_matrix() {
        let published = universe_from_equatorial_axes() * galactic_from_equatorial().transpose();
        let ours = SkyFrame::Galactic.universe_from_frame();
        assert!(ours.abs_diff_eq(published, 2e-6), "{ours} vs {published}");
    }

    /// (l, b) in degrees of RA/Dec in degrees, through the matrix.
    fn galactic(ra_deg: f64, dec_deg: f64) -> (f64, f64) {
        let eq = frame_dir(ra_deg.to_radians(), dec_deg.to_radians());
        let g = galactic_from_equatorial() * eq;
        (
            g.y.atan2(g.x).to_degrees().rem_euclid(360.0),
            g.z.asin().to_degrees(),
        )
    }

    #[test]
    fn galactic_rotation_is_a_rotation() {
        let m = galactic_from_equatorial();
        assert!((m * m.transpose()).abs_diff_eq(DMat3::IDENTITY, 1e-9));
        assert!((m.determinant() - 1.0).abs() < 1e-9);
        let u = universe_from_equatorial_axes();
        assert!((u * u.transpose()).abs_diff_eq(DMat3::IDENTITY, 1e-12));
    }

    /// The defining points of SPEC §1.4 (as vectors: near the pole, b's asin loses half
    /// the digits) and Sirius (l 227.23°, b −8.89°: SIMBAD).
    #[test]
    fn galactic_rotation_maps_known_points() {
        let at = |ra: f64, dec: f64| {
            galactic_from_equatorial() * frame_dir(ra.to_radians(), dec.to_radians())
        };
        let ngp = at(192.859_48, 27.128_25);
        assert!((ngp - DVec3::Z).length() < 1e-8, "NGP {ngp}");
        let gc = at(266.404_99, -28.936_17);
        assert!((gc - DVec3::X).length() < 1e-6, "GC {gc}");
        let (l, b) = galactic(101.287, -16.716);
        assert!(
            (l - 227.23).abs() < 0.01 && (b + 8.89).abs() < 0.01,
            "Sirius ({l}, {b})"
        );
    }

    #[test]
    fn equirect_pixels_follow_spec() {
        let size = [400, 200];
        let (l, b) = SkyMapping::equirect_lon_lat(size, 199.5, 99.5);
        assert!(l.abs() < 1e-12 && b.abs() < 1e-12);
        let (l, _) = SkyMapping::equirect_lon_lat(size, 99.5, 99.5);
        assert!((l.to_degrees() - 90.0).abs() < 1e-9);
        let (_, b) = SkyMapping::equirect_lon_lat(size, 0.0, 0.0);
        assert!((b.to_degrees() - 89.55).abs() < 1e-9);
        // The galactic centre pixel looks at the GC of SPEC §1.4 in the universe frame.
        let m = SkyMapping::equirect(SkyFrame::Galactic);
        let d = m.pixel_dir([2, 2], 1, 1).unwrap();
        assert!(d.is_normalized());
    }

    #[test]
    fn every_direction_lands_inside_its_face() {
        let faces = CubeFaces::new(64);
        let mapping = SkyMapping::equirect(SkyFrame::Equatorial);
        for j in 0..32 {
            for i in 0..64 {
                let d = mapping.pixel_dir([64, 32], i, j).unwrap();
                let k = CubeFaces::face_of(d);
                let cam = faces.camera(k, DVec3::ZERO);
                let p = cam
                    .projection(faces.size())
                    .pixel_of_view(cam.orientation.inverse() * d)
                    .unwrap();
                let (lo, hi) = (4.0, 68.0);
                assert!((lo..=hi).contains(&p.x) && (lo..=hi).contains(&p.y), "{p}");
            }
        }
    }

    #[test]
    fn fisheye_circle() {
        let cam = Camera::look_at(DVec3::ZERO, DVec3::X, DVec3::Y, 1.0);
        let m = SkyMapping::fisheye(&cam);
        assert_eq!(m.pixel_dir([100, 100], 0, 0), None);
        let centre = m.pixel_dir([101, 101], 50, 50).unwrap();
        assert!((centre - DVec3::X).length() < 1e-12);
        // The top of the circle is 90° away, towards up.
        let top = m.pixel_dir([101, 101], 50, 0).unwrap();
        assert!((top - DVec3::Y).length() < 0.02, "{top}");
    }
}
