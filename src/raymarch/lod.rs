//! Level of detail: which mip level of a volume ([`crate::volume::mip`]) a draw samples.
//! [`pixel_matched_level`] picks the coarsest level whose voxels still project to at most
//! about one pixel at the nearest point of the nebula's box, so the near side is resolved
//! and a far nebula reads a small level; [`NebulaView::at_level`](super::NebulaView::at_level)
//! then builds that level's uniforms, step included. Which policy a frame uses is
//! [`crate::view::Lod`]; the window asks for it while the camera moves.

use glam::DVec3;

use crate::view::{Camera, NebulaPlacement};

/// The coarsest of `levels` levels of a volume whose level 0 has `dims`, placed at
/// `placement` and seen by `camera` on a target of `size` pixels, whose voxels are at most
/// one pixel wide at the nearest point of the box (a camera inside or on the box: 0).
///
/// A pixel is measured at the centre of the view, where pixels subtend the most angle;
/// towards the corners of a wide view they subtend less (by cos² of the off-axis angle),
/// so there a picked level's voxels may reach somewhat over a pixel. Level k's voxels
/// are 2^k level-0 voxels wide, so the level is ⌊log₂(pixel / level-0 voxel)⌋.
pub fn pixel_matched_level(
    camera: &Camera,
    size: [u32; 2],
    placement: &NebulaPlacement,
    dims: [u32; 3],
    levels: u32,
) -> u32 {
    let max_dim = dims.into_iter().max().unwrap_or(1).max(1) as f64;
    let box_scale_ly = 2.0 * placement.radius_ly;
    let half_extent_ly =
        DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64) / max_dim * 0.5 * box_scale_ly;
    let rel_ly = placement.orientation.inverse() * (camera.position_ly - placement.center_ly);
    let distance_ly = (rel_ly.abs() - half_extent_ly).max(DVec3::ZERO).length();
    let pixel_ly = distance_ly / camera.projection(size).focal_px();
    let voxel_ly = box_scale_ly / max_dim;
    let ratio = pixel_ly / voxel_ly;
    if ratio.is_nan() || ratio < 2.0 {
        return 0;
    }
    (ratio.log2().floor() as u32).min(levels.saturating_sub(1))
}

#[cfg(test)]
mod tests {
    use glam::DQuat;

    use super::*;

    fn unit_box() -> NebulaPlacement {
        NebulaPlacement {
            center_ly: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
            radius_ly: 0.5,
        }
    }

    fn from(z: f64) -> Camera {
        Camera::look_at(
            DVec3::new(0.0, 0.0, z),
            DVec3::ZERO,
            DVec3::Y,
            60f64.to_radians(),
        )
    }

    #[test]
    fn far_is_coarse_near_and_inside_are_full_and_it_grows_with_distance() {
        let dims = [128, 128, 128];
        let size = [640, 360];
        let levels = 5;
        let level = |z| pixel_matched_level(&from(z), size, &unit_box(), dims, levels);
        assert_eq!(level(0.2), 0, "inside the box");
        assert_eq!(level(0.5), 0, "on its face");
        assert_eq!(
            level(0.6),
            0,
            "just outside it, voxels are larger than pixels"
        );
        assert_eq!(level(1e6), levels - 1, "far away, the smallest level");
        // The box (1 unit wide, 128 voxels) at distance d from its face covers
        // 1 / d · focal_px pixels: voxels per pixel 128 · d / focal_px.
        let focal = from(1.0).projection(size).focal_px();
        let d = 4.0 * focal / 128.0;
        assert_eq!(level(0.5 + d * 1.01), 2, "four voxels a pixel: level 2");
        assert_eq!(level(0.5 + d * 0.99), 1, "just under four: level 1");
        let mut last = 0;
        for i in 0..200 {
            let l = level(0.5 + 0.05 * i as f64 * i as f64);
            assert!(l >= last, "the level never drops as the camera backs away");
            last = l;
        }
    }
}
