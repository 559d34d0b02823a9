//! Measuring a reconstruction honestly: render the written volume with the CPU reference
//! from the view the reconstruction reports, with the `exact` method, at the photograph's
//! own size, and compare the bytes with the original photograph (stars and sky included),
//! as `nebulon shot --vol FILE --camera 0,0,D --fov F --intensity K --method exact
//! --size W×H` would.

use glam::{DQuat, DVec3};
use serde::Serialize;

use super::NebulaView;
use super::cpu::{CpuVolume, render_rgba8};
use crate::view::{Camera, Method, NebulaPlacement, RenderSettings};
use crate::volume::reconstruct::ViewSpec;

/// Per-channel byte differences between a rendering and the photograph.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Reprojection {
    pub mae_255: f64,
    pub rmse_255: f64,
    pub max_255: u8,
}

/// The camera of a [`ViewSpec`] (box at the origin, Radius 1).
pub fn camera(view: &ViewSpec) -> Camera {
    Camera::look_at(
        DVec3::new(0.0, 0.0, view.camera_distance),
        DVec3::ZERO,
        DVec3::Y,
        view.fov_deg.to_radians(),
    )
}

/// The settings of a [`ViewSpec`]: its intensity, the exact integral.
pub fn settings(view: &ViewSpec) -> RenderSettings {
    RenderSettings {
        intensity: view.intensity,
        method: Method::Exact,
        ..RenderSettings::default()
    }
}

/// Renders `voxels` from `view` with the CPU reference.
pub fn render(view: &ViewSpec, dims: [u32; 3], voxels: Vec<u8>) -> image::RgbaImage {
    let placement = NebulaPlacement {
        center_ly: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
        radius_ly: 1.0,
    };
    let nv = NebulaView::new(&camera(view), view.size, &placement, dims, &settings(view));
    let volume = CpuVolume::new(dims, voxels);
    render_rgba8(view.size, &[(nv, &volume)])
}

/// Differences of the RGB bytes of two images of the same size.
pub fn compare(rendered: &image::RgbaImage, photo: &image::RgbaImage) -> Reprojection {
    assert_eq!(
        rendered.dimensions(),
        photo.dimensions(),
        "image sizes differ"
    );
    let (mut sum, mut sq, mut max, mut n) = (0u64, 0u64, 0u8, 0u64);
    for (a, b) in rendered.pixels().zip(photo.pixels()) {
        for c in 0..3 {
            let d = a[c].abs_diff(b[c]);
            sum += d as u64;
            sq += d as u64 * d as u64;
            max = max.max(d);
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    Reprojection {
        mae_255: sum as f64 / n,
        rmse_255: (sq as f64 / n).sqrt(),
        max_255: max,
    }
}
