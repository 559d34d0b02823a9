//! The raycaster on the GPU (lavapipe) against the CPU reference and against closed-form
//! integrals computed here, independently of the renderer.

mod common;

use glam::DVec3;
use nebulon::gpu::Draw;
use nebulon::gpu::target::OffscreenTarget;
use nebulon::raymarch::NebulaView;
use nebulon::raymarch::cpu::{CpuVolume, render_rgba8};
use nebulon::view::{Camera, Method, NebulaPlacement, PassMode, RenderSettings};

use nebulon::volume::Preset;
use nebulon::volume::generate::generate;

use common::{
    assert_close, cam, diff, gpu, mean_brightness, renderer, unit_box, upload, volume_from,
};

const SIZE: [u32; 2] = [96, 64];

fn render_both(
    dims: [u32; 3],
    voxels: &[u8],
    camera: &Camera,
    settings: &RenderSettings,
) -> (image::RgbaImage, image::RgbaImage) {
    common::render_both(SIZE, dims, voxels, camera, &unit_box(), settings)
}

fn analytic_volumes() -> Vec<(&'static str, [u32; 3], Vec<u8>)> {
    let c = 7.5f64;
    vec![
        (
            "const",
            [16, 16, 16],
            volume_from([16, 16, 16], |_, _, _| [64, 128, 192]),
        ),
        (
            "ramp",
            [16, 16, 16],
            volume_from([16, 16, 16], |i, j, k| {
                [17 * i as u8, 17 * j as u8, 17 * k as u8]
            }),
        ),
        (
            "gauss",
            [24, 24, 24],
            volume_from([24, 24, 24], |i, j, k| {
                let r2 = [i, j, k]
                    .iter()
                    .map(|&x| (x as f64 - 11.5).powi(2))
                    .sum::<f64>();
                let v = (255.0 * (-r2 / (2.0 * 4.0f64.powi(2))).exp()).round() as u8;
                [v, v / 2, 255 - v]
            }),
        ),
        (
            "spike",
            [9, 9, 9],
            volume_from([9, 9, 9], |i, j, k| {
                if [i, j, k] == [4, 4, 4] {
                    [255, 255, 255]
                } else {
                    [0, 0, 0]
                }
            }),
        ),
        (
            "shell",
            [16, 16, 16],
            volume_from([16, 16, 16], |i, j, k| {
                let r = [i, j, k]
                    .iter()
                    .map(|&x| (x as f64 - c).powi(2))
                    .sum::<f64>()
                    .sqrt();
                if (4.5..6.5).contains(&r) {
                    [255, 160, 60]
                } else {
                    [0, 0, 0]
                }
            }),
        ),
        (
            "non-cubic",
            [32, 8, 4],
            volume_from([32, 8, 4], |i, j, k| {
                [(i * 8) as u8, (j * 30) as u8, (k * 60) as u8]
            }),
        ),
    ]
}

#[test]
fn issue_4_gpu_matches_cpu_reference_outside_inside_and_on_a_face() {
    let poses: [(&str, [f64; 3]); 4] = [
        ("outside", [0.7, 0.5, 2.6]),
        ("inside", [0.1, 0.05, 0.2]),
        ("on-face", [0.2, 0.1, 0.5]),
        ("grazing", [0.0, 0.5, 2.5]),
    ];
    for (name, dims, voxels) in analytic_volumes() {
        for (pose, eye) in poses {
            for method in [Method::Riemann, Method::Exact] {
                let settings = RenderSettings {
                    method,
                    intensity: 1.5,
                    ..Default::default()
                };
                let (g, c) = render_both(dims, &voxels, &cam(eye), &settings);
                assert_close(&format!("{name}-{pose}-{method}"), &g, &c);
            }
        }
    }
}

/// ∫ clamp(a + b·s, lo, hi) ds over [s0, s1], in closed form.
fn integral_clamped_linear(a: f64, b: f64, lo: f64, hi: f64, s0: f64, s1: f64) -> f64 {
    if b.abs() < 1e-15 {
        return a.clamp(lo, hi) * (s1 - s0);
    }
    // Breakpoints where the line crosses lo and hi.
    let mut pts = vec![s0, s1];
    for v in [lo, hi] {
        let s = (v - a) / b;
        if s > s0 && s < s1 {
            pts.push(s);
        }
    }
    pts.sort_by(f64::total_cmp);
    pts.windows(2)
        .map(|w| {
            let m = 0.5 * (w[0] + w[1]);
            let vm = a + b * m;
            let val = if vm <= lo {
                lo
            } else if vm >= hi {
                hi
            } else {
                vm
            };
            val * (w[1] - w[0])
        })
        .sum()
}

/// The ray through pixel (i, j) in box space for a camera at `eye` looking at the origin
/// with up +y, a unit-radius cube (box = world / 2), in f64.
fn box_ray(eye: DVec3, i: u32, j: u32) -> (DVec3, DVec3) {
    let f = (-eye).normalize();
    let r = f.cross(DVec3::Y).normalize();
    let u = r.cross(f);
    let t = (22.5f64).to_radians().tan();
    let (w, h) = (SIZE[0] as f64, SIZE[1] as f64);
    let x = (2.0 * (i as f64 + 0.5) / w - 1.0) * t * w / h;
    let y = (1.0 - 2.0 * (j as f64 + 0.5) / h) * t;
    ((eye / 2.0), (r * x + u * y + f).normalize())
}

fn slab_span(o: DVec3, d: DVec3, h: f64) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        if d[a].abs() < 1e-15 {
            if o[a].abs() > h {
                return None;
            }
            continue;
        }
        let (p, q) = ((-h - o[a]) / d[a], (h - o[a]) / d[a]);
        t0 = t0.max(p.min(q));
        t1 = t1.min(p.max(q));
    }
    (t1 > t0).then_some((t0, t1))
}

#[test]
fn issue_4_exact_matches_the_closed_form_integrals_of_the_analytic_presets() {
    // ramp: R = 17·i on 16³, so the trilinear field is R(g) = 17/255 · clamp(g_x, 0, 15)
    // with g = b·16 + 7.5 (box coordinate b ∈ [-½, ½]). const: c·L.
    let dims = [16, 16, 16];
    let ramp = volume_from(dims, |i, j, k| [17 * i as u8, 17 * j as u8, 17 * k as u8]);
    let eye = DVec3::new(0.9, 0.6, 2.4);
    let settings = RenderSettings {
        method: Method::Exact,
        intensity: 0.8,
        ..Default::default()
    };
    let (g, c) = render_both(dims, &ramp, &cam(eye.to_array()), &settings);
    let mut expected = image::RgbaImage::new(SIZE[0], SIZE[1]);
    for (i, j, px) in expected.enumerate_pixels_mut() {
        let (o, d) = box_ray(eye, i, j);
        let mut rgb = [0u8; 3];
        if let Some((s0, s1)) = slab_span(o, d, 0.5) {
            for a in 0..3 {
                let integral =
                    integral_clamped_linear(o[a] * 16.0 + 7.5, d[a] * 16.0, 0.0, 15.0, s0, s1);
                let v = 0.8 * 17.0 / 255.0 * integral;
                rgb[a] = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
            }
        }
        *px = image::Rgba([rgb[0], rgb[1], rgb[2], 255]);
    }
    for (what, img) in [("gpu", &g), ("cpu", &c)] {
        let d = diff(img, &expected);
        assert!(
            d.max <= 1,
            "ramp exact ({what}) vs closed form: max {} / 255, mean {:.3}",
            d.max,
            d.mean
        );
    }
    assert!(
        mean_brightness(&expected) > 20.0,
        "the test image is not blank"
    );

    // The generator's analytic presets are exactly these volumes (their documented
    // definitions), so the closed forms hold for them too.
    assert_eq!(
        generate(Preset::Ramp, 16),
        ramp,
        "the ramp preset at 16³ is 17·i"
    );

    // const and full: c·L, with L the path length through the box.
    let cvol = volume_from(dims, |_, _, _| [64, 128, 192]);
    assert_eq!(generate(Preset::Const, 16), cvol);
    let full = volume_from(dims, |_, _, _| [255, 255, 255]);
    assert_eq!(generate(Preset::Full, 16), full);
    for (name, vol, rgb) in [
        ("const", &cvol, [64.0, 128.0, 192.0]),
        ("full", &full, [255.0; 3]),
    ] {
        let (g, _) = render_both(dims, vol, &cam(eye.to_array()), &settings);
        for (i, j, px) in g.enumerate_pixels() {
            let (o, d) = box_ray(eye, i, j);
            let l = slab_span(o, d, 0.5).map_or(0.0, |(a, b)| b - a);
            for (ch, v) in rgb.iter().enumerate() {
                let want = (0.8 * v / 255.0 * l).clamp(0.0, 1.0) * 255.0;
                assert!(
                    (px[ch] as f64 - want).abs() <= 1.0,
                    "{name} exact at ({i},{j}) channel {ch}: {} vs {want:.2}",
                    px[ch]
                );
            }
        }
    }

    // spike: one lit voxel. Its trilinear field is the tent Π max(0, 1 − |g − c|) per axis;
    // along the ray through the voxel centre parallel to z that is ∫ max(0, 1 − |t|) dt
    // over lattice units = 1 voxel = 1/9 path units, so C = 0.8 · 1/9.
    let sdims = [9, 9, 9];
    let spike = volume_from(sdims, |i, j, k| {
        if [i, j, k] == [4, 4, 4] {
            [255; 3]
        } else {
            [0; 3]
        }
    });
    assert_eq!(generate(Preset::Spike, 9), spike);
    let camera = Camera::look_at(
        DVec3::new(0.0, 0.0, 3.0),
        DVec3::ZERO,
        DVec3::Y,
        45f64.to_radians(),
    );
    let odd = [33, 21];
    let (g, c) = common::render_both(odd, sdims, &spike, &camera, &unit_box(), &settings);
    let want = (0.8f64 / 9.0 * 255.0).round();
    for img in [&g, &c] {
        let centre = img.get_pixel(16, 10)[0] as f64;
        assert!(
            (centre - want).abs() <= 1.0,
            "spike centre {centre} vs {want}"
        );
    }
}

#[test]
fn issue_4_front_and_back_pass_agree_from_outside() {
    for (name, dims, voxels) in analytic_volumes() {
        let eye = [0.6, 0.4, 2.2];
        let front = RenderSettings {
            pass: PassMode::Front,
            ..Default::default()
        };
        let back = RenderSettings {
            pass: PassMode::Back,
            ..Default::default()
        };
        let (f, _) = render_both(dims, &voxels, &cam(eye), &front);
        let (b, _) = render_both(dims, &voxels, &cam(eye), &back);
        let d = diff(&f, &b);
        assert!(
            d.max <= 1,
            "{name}: front vs back pass differ by {} / 255",
            d.max
        );
        assert!(
            mean_brightness(&f) > 0.5 || name == "spike",
            "{name}: blank image"
        );
    }
}

#[test]
fn issue_4_flying_through_a_face_is_continuous() {
    let dims = [16, 16, 16];
    let voxels = volume_from(dims, |i, j, k| {
        [(i * 10 + 40) as u8, (j * 8 + 30) as u8, (k * 12 + 20) as u8]
    });
    let vol = upload(dims, &voxels);
    let target = OffscreenTarget::new(gpu(), SIZE).expect("a frame target");
    // The +z face is at world z = 1: fly from 1.2 to 0.8 looking at the centre.
    let mut series = Vec::new();
    for n in 0..=40 {
        let z = 1.2 - 0.01 * n as f64;
        let camera = cam([0.05, 0.03, z]);
        let view = NebulaView::new(&camera, SIZE, &unit_box(), dims, &RenderSettings::default());
        let img = target
            .render(gpu(), renderer(), &[Draw { volume: &vol, view }])
            .expect("render");
        series.push((z, view.pass, mean_brightness(&img)));
    }
    assert!(series.iter().any(|s| s.1 == nebulon::view::Pass::Front));
    assert!(series.iter().any(|s| s.1 == nebulon::view::Pass::Back));
    let steps: Vec<f64> = series.windows(2).map(|w| (w[1].2 - w[0].2).abs()).collect();
    let typical = steps.iter().sum::<f64>() / steps.len() as f64;
    for (w, s) in series.windows(2).zip(&steps) {
        assert!(
            *s <= 3.0 * typical + 0.5,
            "brightness jumps from {:.2} to {:.2} between z = {:.2} and {:.2} (typical step {typical:.2})",
            w[0].2,
            w[1].2,
            w[0].0,
            w[1].0
        );
    }
}

#[test]
fn issue_4_several_nebulae_add_up() {
    let dims = [8, 8, 8];
    let a = volume_from(dims, |_, _, _| [40, 0, 20]);
    let b = volume_from(dims, |_, _, _| [0, 60, 20]);
    let (va, vb) = (upload(dims, &a), upload(dims, &b));
    let camera = cam([0.0, 0.0, 3.0]);
    let s = RenderSettings::default();
    let pa = unit_box();
    let pb = NebulaPlacement {
        center_ly: DVec3::new(0.0, 0.0, -1.0),
        ..unit_box()
    };
    let views = [
        NebulaView::new(&camera, SIZE, &pa, dims, &s),
        NebulaView::new(&camera, SIZE, &pb, dims, &s),
    ];
    let target = OffscreenTarget::new(gpu(), SIZE).expect("a frame target");
    let g = target
        .render(
            gpu(),
            renderer(),
            &[
                Draw {
                    volume: &va,
                    view: views[0],
                },
                Draw {
                    volume: &vb,
                    view: views[1],
                },
            ],
        )
        .expect("render");
    let (ca, cb) = (CpuVolume::new(dims, a), CpuVolume::new(dims, b));
    let c = render_rgba8(SIZE, &[(views[0], &ca), (views[1], &cb)]);
    assert_close("two-nebulae", &g, &c);
    let centre = g.get_pixel(SIZE[0] / 2, SIZE[1] / 2);
    assert!(
        centre[0] > 0 && centre[1] > 0,
        "both nebulae contribute: {centre:?}"
    );
}

#[test]
fn issue_3_a_volume_over_the_budget_is_halved_and_renders_like_its_halved_reference() {
    use nebulon::gpu::volume_texture::{Upload, volume_bytes};
    use nebulon::volume::reduce::reduce_rgb;
    let dims = [32, 24, 16];
    let voxels = volume_from(dims, |i, j, k| {
        [(i * 7) as u8, (j * 10) as u8, (k * 15) as u8]
    });
    // Room for the halved volume (all its levels) only.
    let budget = volume_bytes([16, 12, 8]);
    let upload = Upload {
        budget_bytes: budget,
        ..Upload::new("over budget", dims, &voxels)
    };
    let vol = nebulon::gpu::GpuVolume::upload(gpu(), &renderer().volumes, upload)
        .expect("upload")
        .expect("not cancelled");
    assert_eq!(
        (vol.dims, vol.reduction, vol.source_dims),
        ([16, 12, 8], 2, dims)
    );
    assert!(vol.bytes <= budget);
    let camera = cam([0.8, 0.5, 2.5]);
    let view = NebulaView::new(
        &camera,
        SIZE,
        &unit_box(),
        vol.dims,
        &RenderSettings::default(),
    );
    let g = nebulon::gpu::target::OffscreenTarget::new(gpu(), SIZE)
        .expect("a frame target")
        .render(gpu(), renderer(), &[Draw { volume: &vol, view }])
        .expect("render");
    // The reference halves on its own: every output voxel the mean of a 2×2×2 block.
    let (rdims, rvox) = reduce_rgb(dims, &voxels, 2);
    let i = |x: usize, y: usize, z: usize| 3 * (x + 32 * (y + 24 * z));
    let mean: u32 = [
        (0, 0, 0),
        (1, 0, 0),
        (0, 1, 0),
        (1, 1, 0),
        (0, 0, 1),
        (1, 0, 1),
        (0, 1, 1),
        (1, 1, 1),
    ]
    .iter()
    .map(|&(x, y, z)| voxels[i(2 + x, 4 + y, 6 + z)] as u32)
    .sum();
    assert_eq!(rvox[3 * (1 + 16 * (2 + 12 * 3))] as u32, (mean + 4) / 8);
    let c = render_rgba8(SIZE, &[(view, &CpuVolume::new(rdims, rvox))]);
    assert_close("halved", &g, &c);
}
