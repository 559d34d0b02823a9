//! The raycaster on the GPU (lavapipe) against the CPU reference and against closed-form
//! integrals computed here, independently of the renderer.

mod common;

use glam::DVec3;
use nebulon::gpu::Draw;
use nebulon::gpu::target::OffscreenTarget;
use nebulon::gpu::volume_renderer::RayStats;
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
    // Every frame shows the volume (a blank one would make every step zero). Its voxels
    // are 20 to 220 and each ray crosses at least ~0.8 path units of them: the mean is
    // tens of byte units on either side of the face.
    for (z, pass, mean) in &series {
        assert!(
            *mean > 20.0,
            "z = {z:.2} ({pass:?}): blank frame, mean {mean:.2}"
        );
    }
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

/// The GPU's unclamped sums and counters per pixel (the shader's `fs_stats`).
fn gpu_stats(
    dims: [u32; 3],
    voxels: &[u8],
    camera: &Camera,
    settings: &RenderSettings,
) -> Vec<RayStats> {
    let vol = upload(dims, voxels);
    let view = NebulaView::new(camera, SIZE, &unit_box(), vol.dims, settings);
    renderer()
        .volumes
        .ray_stats(gpu(), &Draw { volume: &vol, view })
        .expect("stats pass")
}

/// ∫ Π_a max(0, 1 − |g_a(s) − c|) ds along g(s) = g0 + s·dg over [s0, s1]: the trilinear
/// field of one lit voxel at lattice point (c, c, c). Between the breakpoints where some
/// g_a − c ∈ {−1, 0, 1} it is a cubic in s, which two-point Gauss–Legendre integrates
/// exactly.
fn integral_tent(g0: DVec3, dg: DVec3, c: f64, s0: f64, s1: f64) -> f64 {
    let mut pts = vec![s0, s1];
    for a in 0..3 {
        if dg[a].abs() > 1e-15 {
            for off in [-1.0, 0.0, 1.0] {
                let s = (c + off - g0[a]) / dg[a];
                if s > s0 && s < s1 {
                    pts.push(s);
                }
            }
        }
    }
    pts.sort_by(f64::total_cmp);
    let f = |s: f64| {
        (0..3)
            .map(|a| (1.0 - (g0[a] + s * dg[a] - c).abs()).max(0.0))
            .product::<f64>()
    };
    pts.windows(2)
        .map(|w| {
            let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
            let node = half / 3f64.sqrt();
            half * (f(mid - node) + f(mid + node))
        })
        .sum()
}

/// A volume of the closed-form study: its name, dims, voxels, and per pixel ray (box space)
/// the integral of its field per channel over the ray's span (without the intensity).
type Analytic = (
    &'static str,
    [u32; 3],
    Vec<u8>,
    fn(DVec3, DVec3) -> [f64; 3],
);

/// The const preset's field along a ray: c·L.
fn const_form(o: DVec3, d: DVec3) -> [f64; 3] {
    let l = slab_span(o, d, 0.5).map_or(0.0, |(a, b)| b - a);
    [64.0, 128.0, 192.0].map(|v| v / 255.0 * l)
}

/// The ramp preset's: 17/255 · clamp(g_a, 0, 15) per channel, g = b·16 + 7.5.
fn ramp_form(o: DVec3, d: DVec3) -> [f64; 3] {
    let Some((s0, s1)) = slab_span(o, d, 0.5) else {
        return [0.0; 3];
    };
    std::array::from_fn(|a| {
        17.0 / 255.0 * integral_clamped_linear(o[a] * 16.0 + 7.5, d[a] * 16.0, 0.0, 15.0, s0, s1)
    })
}

/// The spike preset's (9³, voxel (4, 4, 4) lit): the tent, g = b·9 + 4.
fn spike_form(o: DVec3, d: DVec3) -> [f64; 3] {
    let Some((s0, s1)) = slab_span(o, d, 0.5) else {
        return [0.0; 3];
    };
    [integral_tent(o * 9.0 + DVec3::splat(4.0), d * 9.0, 4.0, s0, s1); 3]
}

fn closed_form_volumes() -> Vec<Analytic> {
    // The presets are the volumes the closed forms describe (their documented
    // definitions): const, 17·(i, j, k), one lit voxel at the centre.
    let cases: Vec<Analytic> = vec![
        ("const", [16; 3], generate(Preset::Const, 16), const_form),
        ("ramp", [16; 3], generate(Preset::Ramp, 16), ramp_form),
        ("spike", [9; 3], generate(Preset::Spike, 9), spike_form),
    ];
    assert!(cases[0].2 == volume_from([16; 3], |_, _, _| [64, 128, 192]));
    assert!(
        cases[1].2
            == volume_from([16; 3], |i, j, k| [
                17 * i as u8,
                17 * j as u8,
                17 * k as u8
            ])
    );
    assert!(
        cases[2].2
            == volume_from([9; 3], |i, j, k| if [i, j, k] == [4; 3] {
                [255; 3]
            } else {
                [0; 3]
            })
    );
    cases
}

/// Least-squares slope of log(error) against log(step).
fn order(steps: &[f64], errors: &[f64]) -> f64 {
    let xs: Vec<f64> = steps.iter().map(|s| s.ln()).collect();
    let ys: Vec<f64> = errors.iter().map(|e| e.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

/// Issue 29: `riemann`, `riemann-last` and `midpoint` on the GPU against the closed forms
/// of the const, ramp and spike presets, with their known error orders: the unclamped
/// sums come from the shader's statistics output (the same `integrate` that colours the
/// pixel), so errors far below a byte are seen; the byte images are checked as well.
/// - const: riemann-last and midpoint weight the last, partial step by its length, so they
///   are exact (to f32); riemann over-weights it, by up to c·Δ and never under.
/// - ramp (linear along every ray, clamped near the faces): the left-end rules riemann
///   and riemann-last are O(Δ); midpoint is exact on linear pieces, and only the clamp's
///   kinks leave an O(Δ²) error, far below theirs.
/// - spike (the tent, cubic between kinks): midpoint is O(Δ²).
#[test]
fn issue_29_fixed_step_methods_converge_to_the_closed_forms_at_their_orders() {
    let eye = DVec3::new(0.9, 0.6, 2.4);
    let camera = cam(eye.to_array());
    let intensity = 0.8;
    // From the largest step down to where the spike's midpoint error (~6e-7) is still well
    // above the f32 sum's rounding (~1e-7 for its sums of ~0.1; ~2e-6 for const's ~1).
    let steps = [1e-2, 5e-3, 2.5e-3];
    let rays: Vec<(DVec3, DVec3)> = (0..SIZE[1])
        .flat_map(|j| (0..SIZE[0]).map(move |i| box_ray(eye, i, j)))
        .collect();
    for (name, dims, voxels, closed) in closed_form_volumes() {
        let want: Vec<[f64; 3]> = rays
            .iter()
            .map(|&(o, d)| closed(o, d).map(|v| intensity * v))
            .collect();
        let peak = want.iter().flatten().copied().fold(0.0, f64::max);
        // The pixels that see the feature (the spike's tent covers a few dozen).
        let seen: Vec<usize> = (0..want.len())
            .filter(|&p| want[p].iter().any(|&v| v > 1e-3 * peak))
            .collect();
        assert!(seen.len() > 30, "{name}: only {} pixels see it", seen.len());
        for method in [Method::Riemann, Method::RiemannLast, Method::Midpoint] {
            let mut mean_err = Vec::new();
            let mut max_err = Vec::new();
            for &step in &steps {
                let s = RenderSettings {
                    method,
                    intensity: intensity as f32,
                    step: Some(step as f32),
                    early_exit: false,
                    ..Default::default()
                };
                let stats = gpu_stats(dims, &voxels, &camera, &s);
                let (mut sum, mut max) = (0.0f64, 0.0f64);
                for &p in &seen {
                    for ch in 0..3 {
                        let e = stats[p].sum[ch] as f64 - want[p][ch];
                        if name == "const" && method == Method::Riemann {
                            // Over-weighted by the last step's missing part: 0 ≤ e < c·Δ.
                            let c = intensity * [64.0, 128.0, 192.0][ch] / 255.0;
                            assert!(
                                e > -1e-5 && e < c * step + 1e-5,
                                "const riemann Δ {step}: pixel {p} channel {ch} off by {e:.3e}"
                            );
                        }
                        sum += e.abs();
                        max = max.max(e.abs());
                    }
                }
                mean_err.push(sum / (3 * seen.len()) as f64);
                max_err.push(max);
            }
            let p = order(&steps, &mean_err);
            eprintln!(
                "{name} {method}: mean |error| {:.3e} at Δ = {} .. {:.3e} at Δ = {}, max {:.3e}, order {p:.2}",
                mean_err[0], steps[0], mean_err[2], steps[2], max_err[0],
            );
            match (name, method) {
                ("const", Method::RiemannLast | Method::Midpoint) => {
                    assert!(
                        max_err.iter().all(|&e| e < 2e-5),
                        "{name} {method} is exact: {max_err:?}"
                    );
                }
                ("const", Method::Riemann) => {
                    // The over-weighting is there, and of the size of a step.
                    assert!(
                        (0..steps.len())
                            .all(|k| mean_err[k] > 0.1 * intensity * 128.0 / 255.0 * steps[k]),
                        "{name} riemann over-weights its last step: {mean_err:?}"
                    );
                }
                ("ramp", Method::Riemann | Method::RiemannLast) => {
                    assert!(
                        (0.85..1.15).contains(&p),
                        "{name} {method}: order {p:.2}, not 1: {mean_err:?}"
                    );
                }
                ("ramp", Method::Midpoint) => {
                    // Exact on the linear pieces; the O(Δ²) error of the clamp's kinks is
                    // below f32 rounding here (measured ≤ 2.2e-6, riemann's 2e-3 .. 3e-4).
                    assert!(
                        mean_err.iter().all(|&e| e < 1e-5),
                        "{name} midpoint: {mean_err:?}"
                    );
                }
                ("spike", Method::Midpoint) => {
                    assert!(
                        (1.7..2.3).contains(&p),
                        "{name} midpoint: order {p:.2}, not 2: {mean_err:?}"
                    );
                }
                _ => {
                    // riemann and riemann-last on the spike (zero at both ends of the ray,
                    // so their O(Δ) term vanishes): they converge.
                    assert!(p > 0.9, "{name} {method}: order {p:.2}: {mean_err:?}");
                }
            }
        }
        // The bytes of the frame path, against the same closed forms and the CPU port.
        for method in [Method::Riemann, Method::RiemannLast, Method::Midpoint] {
            let s = RenderSettings {
                method,
                intensity: intensity as f32,
                early_exit: false,
                ..Default::default()
            };
            let (g, c) = render_both(dims, &voxels, &camera, &s);
            assert_close(&format!("issue_29_{name}_{method}"), &g, &c);
            let step = f64::from(s.step_for(dims).get());
            // riemann and riemann-last are O(Δ) on the ramp, riemann on const: up to about
            // c·Δ off; the rest within rounding.
            let first_order = match name {
                "const" => method == Method::Riemann,
                "ramp" => method != Method::Midpoint,
                _ => false,
            };
            let slack = if first_order {
                (255.0 * intensity * step).ceil() as u8 + 1
            } else {
                1
            };
            let mut worst = 0u8;
            for (p, px) in g.pixels().enumerate() {
                for ch in 0..3 {
                    let b = (want[p][ch].clamp(0.0, 1.0) * 255.0).round() as u8;
                    worst = worst.max(px[ch].abs_diff(b));
                }
            }
            eprintln!(
                "{name} {method} image: max {worst} / 255 from the closed form (bound {slack})"
            );
            assert!(
                worst <= slack,
                "{name} {method}: image off the closed form by {worst} / 255"
            );
            assert!(
                mean_brightness(&g) > 0.5 || name == "spike",
                "{name} {method}: blank"
            );
        }
    }
}
