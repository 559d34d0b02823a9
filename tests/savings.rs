//! Issue 5: leaving out what a scene does not need must not change the image. Empty-space
//! skipping and early ray termination on and off give images identical within 1/255; a
//! scene that never goes inside a box never builds the back-face pipeline.

mod common;

use glam::DVec3;
use nebulon::gpu::target::OffscreenTarget;
use nebulon::gpu::{Draw, FrameRenderer};
use nebulon::raymarch::NebulaView;
use nebulon::view::{Camera, Method, RenderSettings};
use nebulon::volume::{Preset, generate};

use common::{diff, gpu, mean_brightness, render_gpu, unit_box, upload, volume_from};

const SIZE: [u32; 2] = [80, 60];

fn sparse_volumes() -> Vec<(String, [u32; 3], Vec<u8>)> {
    let mut v: Vec<(String, [u32; 3], Vec<u8>)> =
        [Preset::Ngc6826, Preset::Calabash, Preset::CatsEye]
            .into_iter()
            .map(|p| (p.name().to_owned(), p.dims(48), generate::generate(p, 48)))
            .collect();
    v.push((
        "spike".into(),
        [33, 33, 33],
        volume_from([33, 33, 33], |i, j, k| {
            if [i, j, k] == [16, 16, 16] {
                [255, 200, 100]
            } else {
                [0; 3]
            }
        }),
    ));
    v
}

fn poses() -> [(&'static str, Camera); 3] {
    let c = |e: [f64; 3], t: [f64; 3]| {
        Camera::look_at(
            DVec3::from_array(e),
            DVec3::from_array(t),
            DVec3::Y,
            50f64.to_radians(),
        )
    };
    [
        ("outside", c([0.6, 0.5, 2.4], [0.0; 3])),
        ("near", c([0.2, 0.1, 1.1], [0.0; 3])),
        ("inside", c([0.1, 0.05, 0.15], [-0.2, 0.0, -1.0])),
    ]
}

#[test]
fn issue_5_empty_space_skipping_leaves_the_image_unchanged() {
    for (name, dims, voxels) in sparse_volumes() {
        for (pose, camera) in poses() {
            for method in [Method::Riemann, Method::Midpoint, Method::Exact] {
                for step in [None, Some(1e-3)] {
                    let on = RenderSettings {
                        method,
                        step,
                        intensity: 4.0,
                        skip_empty: true,
                        early_exit: false,
                        ..Default::default()
                    };
                    let off = RenderSettings {
                        skip_empty: false,
                        ..on
                    };
                    let g_on = render_gpu(SIZE, dims, &voxels, &camera, &unit_box(), &on);
                    let g_off = render_gpu(SIZE, dims, &voxels, &camera, &unit_box(), &off);
                    let d = diff(&g_on, &g_off);
                    assert!(
                        d.max <= 1,
                        "{name} {pose} {method} {step:?}: skipping changes the image by {} / 255",
                        d.max
                    );
                    if pose == "outside" && name != "spike" {
                        assert!(mean_brightness(&g_off) > 0.3, "{name}: blank image");
                    }
                }
            }
        }
    }
}

#[test]
fn issue_5_early_ray_termination_leaves_the_image_unchanged() {
    let dims = [24, 24, 24];
    let bright = volume_from(dims, |i, j, k| {
        [(i * 10) as u8, (j * 10) as u8, 128 + k as u8]
    });
    for (pose, camera) in poses() {
        for method in [Method::Riemann, Method::Exact] {
            for intensity in [1.0, 30.0, 1e3] {
                let on = RenderSettings {
                    method,
                    intensity,
                    early_exit: true,
                    ..Default::default()
                };
                let off = RenderSettings {
                    early_exit: false,
                    ..on
                };
                let a = render_gpu(SIZE, dims, &bright, &camera, &unit_box(), &on);
                let b = render_gpu(SIZE, dims, &bright, &camera, &unit_box(), &off);
                let d = diff(&a, &b);
                assert!(
                    d.max <= 1,
                    "{pose} {method} x{intensity}: early exit changes the image by {}",
                    d.max
                );
            }
        }
    }
}

#[test]
fn issue_5_no_back_face_pipeline_for_a_scene_seen_from_outside() {
    let renderer = FrameRenderer::new(gpu());
    assert_eq!(
        renderer.volumes.pipelines_built(),
        0,
        "nothing is built before it is needed"
    );
    let dims = [8, 8, 8];
    let vol = upload(dims, &volume_from(dims, |_, _, _| [50, 50, 50]));
    let target = OffscreenTarget::new(gpu(), SIZE).expect("a frame target");
    let camera = poses()[0].1;
    let view = NebulaView::new(&camera, SIZE, &unit_box(), dims, &RenderSettings::default());
    target
        .render(gpu(), &renderer, &[Draw { volume: &vol, view }])
        .expect("render");
    assert_eq!(
        renderer.volumes.pipelines_built(),
        1,
        "only the front-face pipeline"
    );
    let inside = poses()[2].1;
    let view = NebulaView::new(&inside, SIZE, &unit_box(), dims, &RenderSettings::default());
    target
        .render(gpu(), &renderer, &[Draw { volume: &vol, view }])
        .expect("render");
    assert_eq!(renderer.volumes.pipelines_built(), 2);
}
