//! Issue 28 on the GPU: the dusty raymarch (`fs_dusty`) against the CPU reference of the
//! scattering march ([`shade_pixel_dusty`]), against closed forms (the thin sphere's arctan
//! law, Henyey–Greenstein's forward/backward ratio), and dark nebulae dimming what lies
//! behind them by e^(−τ). Each test prints what it measured (`--nocapture`).

mod common;

use std::f64::consts::PI;

use common::controls::{shifted_by, turned_90};
use common::{diff, gpu, renderer, unit_box, upload};
use glam::{DQuat, DVec3, Mat4, UVec3, Vec3};
use nebulon::dust::DustField;
use nebulon::dust::optical_depth::TauVolume;
use nebulon::dust::phase::Optics;
use nebulon::dust::scatter::{DustyVolume, LitStar, Star, shade_pixel_dusty};
use nebulon::gpu::dust_march::upload_lit;
use nebulon::gpu::target::OffscreenTarget;
use nebulon::gpu::{Draw, GpuVolume, Sprites};
use nebulon::raymarch::NebulaView;
use nebulon::raymarch::cpu::CpuVolume;
use nebulon::view::starlight::{StarLight, StarView};
use nebulon::view::{Camera, Method, NebulaPlacement, Pass, RenderSettings};

/// A dusty nebula: emission bytes, dust, its lighting stars and optics.
struct Scene {
    dims: [u32; 3],
    voxels: Vec<u8>,
    field: DustField,
    stars: Vec<Star>,
    optics: Optics,
}

impl Scene {
    fn dark(field: DustField) -> Self {
        let dims = field.dims;
        Self {
            dims,
            voxels: vec![0; 3 * dims.iter().map(|&d| d as usize).product::<usize>()],
            field,
            stars: Vec::new(),
            optics: Optics::default(),
        }
    }

    fn taus(&self) -> Vec<TauVolume> {
        self.stars
            .iter()
            .map(|s| TauVolume::compute(&self.field, s.pos_box))
            .collect()
    }

    /// The volume on the device with its dust and lighting.
    fn upload(&self) -> GpuVolume {
        let mut vol = upload(self.dims, &self.voxels);
        let (dust, lighting) =
            upload_lit(gpu(), &self.field, &self.taus(), &self.stars, self.optics)
                .expect("dust upload");
        vol.set_dust(dust);
        vol.set_lighting(lighting);
        vol
    }

    /// The CPU reference's image: `round(255 · clamp(L))` per channel over black.
    fn reference(&self, view: &NebulaView) -> image::RgbaImage {
        let emission = CpuVolume::new(self.dims, self.voxels.clone());
        let taus = self.taus();
        let lit: Vec<LitStar> = self
            .stars
            .iter()
            .zip(&taus)
            .map(|(&star, tau)| LitStar { star, tau })
            .collect();
        let vol = DustyVolume::new(&emission, Some(&self.field), self.optics);
        let [w, h] = view.uniforms.viewport_px.map(|v| v as u32);
        image::RgbaImage::from_fn(w, h, |i, j| {
            let px = [i as f32 + 0.5, j as f32 + 0.5];
            let (l, _) = shade_pixel_dusty(view, &vol, &lit, px);
            let b = |v: f32| (255.0 * v.clamp(0.0, 1.0)).round() as u8;
            image::Rgba([b(l.x), b(l.y), b(l.z), 255])
        })
    }
}

fn camera(eye: [f64; 3], target: [f64; 3], fov_deg: f64) -> Camera {
    let up = if eye[0].abs() + eye[1].abs() < 1e-9 {
        DVec3::Y
    } else {
        DVec3::Z
    };
    Camera::look_at(
        DVec3::from_array(eye),
        DVec3::from_array(target),
        up,
        fov_deg.to_radians(),
    )
}

/// The shared renderer holds one frame's instances until it is submitted: every use of it
/// takes this turn (the tests of this file run on parallel threads).
fn turn() -> std::sync::MutexGuard<'static, ()> {
    static ONE_FRAME_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    ONE_FRAME_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn render(size: [u32; 2], draws: &[Draw<'_>], sprites: Option<Sprites<'_>>) -> image::RgbaImage {
    let _turn = turn();
    OffscreenTarget::new(gpu(), size)
        .expect("a frame target")
        .render_with_sprites(gpu(), renderer(), draws, sprites)
        .expect("render")
}

/// The dusty test nebula: a clumpy dust cloud with a glowing core, lit by a star inside the
/// box and one outside it.
fn clumpy() -> Scene {
    let dims = [24u32, 20, 22];
    let field = DustField::from_fn(dims, |p| {
        let blob = 5.0 * (-(p - Vec3::new(0.1, -0.05, 0.0)).length_squared() / 0.04).exp();
        let ripple = 1.5 * (0.5 + 0.5 * (9.0 * p.x).sin() * (7.0 * p.y + 2.0 * p.z).cos());
        blob + ripple
    });
    let voxels = common::volume_from(dims, |i, j, k| {
        let c = Vec3::new(i as f32 - 11.5, j as f32 - 9.5, k as f32 - 10.5);
        let v = (220.0 * (-c.length_squared() / 18.0).exp()) as u8;
        [v, v / 2, v / 3]
    });
    Scene {
        dims,
        voxels,
        field,
        stars: vec![
            Star {
                pos_box: Vec3::new(0.18, 0.1, -0.08),
                power: Vec3::new(1.2, 1.0, 0.8),
            },
            Star {
                pos_box: Vec3::new(-0.9, 0.35, 0.7),
                power: Vec3::new(6.0, 7.0, 9.0),
            },
        ],
        optics: common::optics(0.6, 0.6),
    }
}

/// The GPU-vs-reference tolerance of the dusty march. Measured on lavapipe over the four
/// methods: max 0 for `midpoint` and `exact`; max 1 for `riemann` and `riemann-last` in 1
/// and 2 of 6912 pixels inside, each a rounding tie (the sums agree to ~1e-6 relative, the
/// shader's f32 arithmetic following the reference's order, and lavapipe's `exp` differs
/// from the CPU's in the last bits). So the tolerance is one byte of rounding and a mean of
/// 0.01.
const DUSTY_MAX_DIFF: u8 = 1;
const DUSTY_MEAN_DIFF: f64 = 0.01;

#[test]
fn issue_28_the_gpu_dusty_march_matches_the_cpu_reference_outside_and_inside() {
    let scene = clumpy();
    let vol = scene.upload();
    let size = [96u32, 72];
    let mut report = Vec::new();
    let mut images = Vec::new();
    for method in Method::ALL {
        for (name, eye, pass) in [
            ("outside", [1.3, 0.8, 1.6], Pass::Front),
            ("inside", [0.12, -0.2, 0.3], Pass::Back),
        ] {
            let cam = camera(eye, [0.0; 3], 50.0);
            let settings = RenderSettings {
                method,
                ..Default::default()
            };
            let view = NebulaView::new(&cam, size, &unit_box(), vol.dims, &settings);
            assert_eq!(view.pass, pass, "{name}");
            let got = render(size, &[Draw { volume: &vol, view }], None);
            let want = scene.reference(&view);
            let d = diff(&got, &want);
            let lit = want.pixels().filter(|p| p[0] > 8).count();
            report.push(format!(
                "{method} {name}: max {} mean {:.4} ({lit} lit px)",
                d.max, d.mean
            ));
            assert!(
                lit > (size[0] * size[1] / 8) as usize,
                "{method} {name}: the scene is lit"
            );
            if d.max > DUSTY_MAX_DIFF || d.mean > DUSTY_MEAN_DIFF {
                let dir = common::out_dir();
                let _ = got.save(dir.join(format!("dusty_{method}_{name}.gpu.png")));
                let _ = want.save(dir.join(format!("dusty_{method}_{name}.ref.png")));
                panic!(
                    "{method} {name}: GPU vs reference max {} mean {:.4}",
                    d.max, d.mean
                );
            }
            // Negative controls: the reference turned or shifted fails the tolerance.
            for (control, other) in [
                ("turned", turned_90(&want)),
                ("shifted", shifted_by(&want, 2, 1)),
            ] {
                let c = diff(&got, &other);
                assert!(
                    c.max > DUSTY_MAX_DIFF || c.mean > DUSTY_MEAN_DIFF,
                    "{method} {name}: the {control} control passes (max {} mean {:.4})",
                    c.max,
                    c.mean
                );
            }
            images.push((method, name, got));
        }
    }
    // The method reaches the dusty pipelines: each method's image differs from every
    // other's from the same eye (at the default step of one voxel).
    for (i, (ma, na, a)) in images.iter().enumerate() {
        for (mb, nb, b) in &images[i + 1..] {
            if na == nb {
                assert!(diff(a, b).max > 0, "{ma} and {mb} draw the same {na} image");
            }
        }
    }
    println!("dusty GPU vs CPU reference: {}", report.join("; "));
}

/// The box-space ray of pixel (i, j) of `view` (as the shader builds it).
fn pixel_ray(view: &NebulaView, i: u32, j: u32) -> (Vec3, Vec3) {
    let u = &view.uniforms;
    let x = (2.0 * (i as f32 + 0.5) / u.viewport_px[0] - 1.0) * u.tan_half_fov * u.aspect;
    let y = (1.0 - 2.0 * (j as f32 + 0.5) / u.viewport_px[1]) * u.tan_half_fov;
    let d = Mat4::from_cols_array_2d(&u.box_from_view)
        .mul_vec4(Vec3::new(x, y, -1.0).normalize().extend(0.0))
        .truncate()
        .normalize();
    (Vec3::from_array(u.camera_box), d)
}

#[test]
fn issue_28_gpu_thin_uniform_sphere_with_a_central_isotropic_star_follows_the_arctan_law() {
    let (n, r, kappa0, albedo) = (32u32, 0.4f64, 1e-3f32, 1.0f64);
    let field = DustField::from_fn(
        [n; 3],
        |p| if (p.length() as f64) < r { kappa0 } else { 0.0 },
    );
    let power = 1800.0f32;
    let mut scene = Scene::dark(field);
    scene.stars = vec![Star {
        pos_box: Vec3::ZERO,
        power: Vec3::splat(power),
    }];
    scene.optics = common::optics(albedo, 0.0);
    let vol = scene.upload();
    let size = [80u32, 80];
    // Far away and narrow: the box fills the image; every ray has its own impact parameter.
    let cam = camera(
        [0.0, 0.0, 40.0],
        [0.0; 3],
        2.0 * (1.1f64 / 40.0).atan().to_degrees(),
    );
    let settings = RenderSettings {
        step: Some(1.0 / (4.0 * n as f32)),
        ..Default::default()
    };
    let view = NebulaView::new(&cam, size, &unit_box(), vol.dims, &settings);
    let img = render(size, &[Draw { volume: &vol, view }], None);
    let (mut worst, mut count) = (0.0f64, 0);
    for j in 0..size[1] {
        for i in 0..size[0] {
            let (o, d) = pixel_ray(&view, i, j);
            // The ray's closest approach to the star.
            let b = (o - d * o.dot(d)).length() as f64;
            if !(0.1 * r..0.7 * r).contains(&b) {
                continue;
            }
            let want = albedo * kappa0 as f64 * power as f64 / (16.0 * PI * PI)
                * (2.0 / b)
                * ((r * r - b * b).sqrt() / b).atan();
            let got = img.get_pixel(i, j)[0] as f64 / 255.0;
            // 8 bits: half a step of rounding on top of the relative error.
            let err = ((got - want).abs() - 0.5 / 255.0).max(0.0) / want;
            worst = worst.max(err);
            count += 1;
        }
    }
    println!(
        "GPU thin sphere vs (2/b)·atan(√(R²−b²)/b), 0.1 ≤ b/R < 0.7: worst {worst:.3} over {count} px"
    );
    assert!(count > 500, "{count} pixels in range");
    // Measured 0.021 (the sphere's edge is a trilinear ramp one voxel wide), + 25 %.
    assert!(worst < 0.027, "worst relative error {worst}");
}

#[test]
fn issue_28_gpu_hg_forward_backward_ratio_on_a_thin_half_shell() {
    let n = 32u32;
    let field = DustField::from_fn([n; 3], |p| {
        let r = p.length();
        if (0.3..0.4).contains(&r) && p.z > 0.0 {
            1e-3
        } else {
            0.0
        }
    });
    let mut report = Vec::new();
    for g in [0.3f64, 0.6] {
        let want = ((1.0 + g) / (1.0 - g)).powi(3);
        let mut scene = Scene::dark(field.clone());
        scene.stars = vec![Star {
            pos_box: Vec3::ZERO,
            // The front view's centre pixel near 0.8: κ · thickness · E(0.35) · p_HG(0).
            power: Vec3::splat(
                0.8 / (1e-4 * 0.65 * nebulon::dust::phase::henyey_greenstein(1.0, g as f32)),
            ),
        }];
        scene.optics = common::optics(1.0, g);
        let vol = scene.upload();
        let size = [33u32, 33];
        // The centre pixel's ray runs through the star: from +z the shell is in front of it
        // (θ = 0), from −z behind it (θ = 180°). The back view's intensity is `want` times
        // the front's, so both land near the same byte and 8 bits cost little.
        let centre = |eye: [f64; 3], intensity: f32| {
            let cam = camera(eye, [0.0; 3], 30.0);
            let settings = RenderSettings {
                intensity,
                ..Default::default()
            };
            let view = NebulaView::new(&cam, size, &unit_box(), vol.dims, &settings);
            let img = render(size, &[Draw { volume: &vol, view }], None);
            img.get_pixel(16, 16)[0] as f64 / intensity as f64
        };
        let front_intensity = 1.0;
        let front = centre([0.0, 0.0, 3.0], front_intensity);
        let back = centre([0.0, 0.0, -3.0], front_intensity * want as f32);
        assert!(front * front_intensity as f64 > 100.0, "front {front}");
        let ratio = front / back;
        let err = ratio / want - 1.0;
        report.push(format!("g {g}: {ratio:.3} vs {want:.3} ({err:+.1e})"));
        assert!(err.abs() < 0.02, "g {g}: {ratio} vs {want}");
    }
    println!(
        "GPU HG forward/backward on a thin half-shell: {}",
        report.join(", ")
    );
}

/// What the dark-slab tests put behind the slab (the unit box at the origin, seen from +z):
/// an 8³ glow of colour `rgb` 3 ly behind it (radius 0.6 ly), and a 9,000 K star of
/// absolute magnitude `abs_mag` 30 ly behind it.
fn behind_the_slab(
    cam: &Camera,
    size: [u32; 2],
    rgb: [u8; 3],
    abs_mag: f64,
) -> (
    GpuVolume,
    NebulaPlacement,
    nebulon::view::starlight::StarInstance,
) {
    let glow = upload([8, 8, 8], &common::volume_from([8, 8, 8], |_, _, _| rgb));
    let glow_at = NebulaPlacement {
        center_ly: DVec3::new(0.0, 0.0, -3.0),
        orientation: DQuat::IDENTITY,
        radius_ly: 0.6,
    };
    let star = StarView::new(cam, size, StarLight::default())
        .star(DVec3::new(0.25, 0.2, -30.0), abs_mag, 9000.0)
        .expect("a visible star");
    (glow, glow_at, star)
}

#[test]
fn issue_28_a_dark_slab_dims_a_star_and_a_volume_behind_it_by_exp_minus_tau() {
    let size = [64u32, 48];
    let cam = camera([0.0, 0.0, 3.0], [0.0; 3], 40.0);
    // A bright emission volume well behind the slab, and a star further still.
    let (glow, glow_at, star) = behind_the_slab(&cam, size, [90, 150, 200], -2.2);
    let glow_view = NebulaView::new(&cam, size, &glow_at, glow.dims, &RenderSettings::default());
    let sprites = Some(Sprites {
        camera: &cam,
        size,
        instances: &[],
        stars: std::slice::from_ref(&star),
        galaxy: None,
    });
    let behind = render(
        size,
        &[Draw {
            volume: &glow,
            view: glow_view,
        }],
        sprites,
    );
    let mut report = Vec::new();
    for kappa in [0.0f32, 0.7, 2.0, 1e4] {
        // 32 × 32 × 8: the slab is 1 wide and 0.25 deep in path units (2 ly × 0.5 ly).
        let slab = Scene::dark(DustField::from_fn([32, 32, 8], |_| kappa));
        let vol = slab.upload();
        // Midpoint: a uniform slab's τ is then exact. (Riemann's last step counts whole,
        // past the slab's far face: its τ is first order in Δ, 2 % here.)
        let settings = RenderSettings {
            method: Method::Midpoint,
            ..Default::default()
        };
        let view = NebulaView::new(&cam, size, &unit_box(), vol.dims, &settings);
        // Given front to back: the renderer must draw the glow first.
        let img = render(
            size,
            &[
                Draw { volume: &vol, view },
                Draw {
                    volume: &glow,
                    view: glow_view,
                },
            ],
            sprites,
        );
        let (mut worst, mut lit, mut dimmed) = (0.0f64, 0, 0);
        for j in 0..size[1] {
            for i in 0..size[0] {
                let (o, d) = pixel_ray(&view, i, j);
                // The slab spans z in [−0.125, 0.125] of box space and the whole x, y
                // extent the image sees; τ along the ray through it:
                let tau = kappa as f64 * 0.25 / (-d.z as f64);
                let inside = (o + d * ((o.z - 0.125) / -d.z)).abs().max_element() < 0.49
                    && (o + d * ((o.z + 0.125) / -d.z)).abs().max_element() < 0.49;
                if !inside {
                    continue;
                }
                for c in 0..3 {
                    let was = behind.get_pixel(i, j)[c] as f64;
                    let now = img.get_pixel(i, j)[c] as f64;
                    lit += usize::from(was > 0.0);
                    dimmed += usize::from(now < was);
                    worst = worst.max((now - was * (-tau).exp()).abs());
                }
            }
        }
        report.push(format!(
            "κ {kappa}: worst {worst:.2}/255 over {lit} lit channels"
        ));
        assert!(lit > 300, "κ {kappa}: {lit} channels lit behind the slab");
        assert!(worst <= 1.0, "κ {kappa}: off e^-τ by {worst}/255");
        // The control: dust dims (most lit channels), none dims nothing.
        assert_eq!(
            dimmed > lit / 2,
            kappa > 0.0,
            "κ {kappa}: {dimmed} of {lit} dimmed"
        );
    }
    println!("dark slab: dst·e^-τ within rounding: {}", report.join("; "));
}

#[test]
fn issue_28_a_dust_free_volume_renders_bit_identically_on_the_gpu() {
    let dims = [20u32, 12, 9];
    let voxels: Vec<u8> = (0..3 * 20 * 12 * 9)
        .map(|i| ((i * 37) % 251) as u8)
        .collect();
    let size = [64u32, 40];
    let plain = upload(dims, &voxels);
    let mut zero = Scene::dark(DustField::new(dims, vec![0.0; 20 * 12 * 9]));
    zero.voxels = voxels.clone();
    zero.stars = vec![Star {
        pos_box: Vec3::ZERO,
        power: Vec3::ONE,
    }];
    let dusty = zero.upload();
    for eye in [[1.5, 0.7, 1.1], [0.1, -0.05, 0.02]] {
        let cam = camera(eye, [0.0; 3], 45.0);
        let view = NebulaView::new(&cam, size, &unit_box(), dims, &RenderSettings::default());
        let a = render(
            size,
            &[Draw {
                volume: &plain,
                view,
            }],
            None,
        );
        let b = render(
            size,
            &[Draw {
                volume: &dusty,
                view,
            }],
            None,
        );
        assert!(
            Draw {
                volume: &dusty,
                view
            }
            .dusty()
            .is_none()
        );
        assert_eq!(a.as_raw(), b.as_raw(), "eye {eye:?}");
        assert!(a.pixels().any(|p| p[0] > 0));
    }
}

#[test]
fn issue_28_bench_rows_for_a_dusty_volume_converge_and_time_the_lighting() {
    use nebulon::bench::dusty::{accuracy_rows, dusty_volume, lighting_cost, row_name};
    let _turn = turn();
    let bench = dusty_volume(gpu(), renderer(), 24).expect("the dusty volume");
    let fov = 50f64.to_radians();
    // Halvings over the coarse end, where the error is far above the reference's.
    let steps = [6.25e-4, 1.25e-3, 2.5e-3, 5e-3, 1e-2];
    let rows = accuracy_rows(
        gpu(),
        renderer(),
        &bench,
        [32, 24],
        fov,
        &Method::ALL,
        &steps,
        2,
    )
    .expect("accuracy");
    for r in &rows {
        println!(
            "dusty accuracy: {} step {:.2e}: rmse {:.4}/255 max {:.3}/255, gpu {:.2} ms, cpu {:.1} ms",
            r.method,
            r.step.expect("a step"),
            r.rmse_255,
            r.max_255,
            r.gpu_ms,
            r.cpu_ms
        );
    }
    assert_eq!(rows.len(), Method::ALL.len() * steps.len());
    let rmse = |m: Method| -> Vec<f64> {
        rows.iter()
            .filter(|r| r.method == row_name(m))
            .map(|r| r.rmse_255)
            .collect()
    };
    // Per halving of the step riemann's error about halves (first order). Midpoint and
    // exact are second order or better on smooth fields (tests/dust_methods.rs); here the
    // star's softened 1/r² and the voxels' kinks make their small errors uneven from step to
    // step and leave a floor of f32 rounding (about 2e-4/255), so they are held to a tenth
    // of riemann's at every step, and exact to below midpoint at the coarsest.
    let riemann = rmse(Method::Riemann);
    for m in [Method::Riemann, Method::RiemannLast] {
        let e = rmse(m);
        for w in e.windows(2) {
            let ratio = w[1] / w[0];
            assert!((1.5..3.0).contains(&ratio), "{m}: {e:?}");
        }
    }
    let (mid, exact) = (rmse(Method::Midpoint), rmse(Method::Exact));
    for ((m, x), r) in mid.iter().zip(&exact).zip(&riemann) {
        assert!(
            *m < 0.15 * r && *x < 0.1 * r,
            "{mid:?} {exact:?} vs {riemann:?}"
        );
    }
    let coarsest = steps.len() - 1;
    assert!(exact[coarsest] < mid[coarsest], "{exact:?} vs {mid:?}");
    let cost = lighting_cost(
        gpu(),
        renderer(),
        &bench,
        [160, 120],
        fov,
        &RenderSettings::default(),
        5,
    )
    .expect("cost");
    println!(
        "lighting cost at 160x120: lit {:.2} ms, emission-only {:.2} ms, x{:.2}",
        cost.lit_ms, cost.emission_only_ms, cost.ratio
    );
    assert!(cost.lit_ms > 0.0 && cost.emission_only_ms > 0.0);
}

#[test]
fn issue_28_a_dark_slab_dims_what_is_behind_it_through_the_frame_budgets_layer_too() {
    use nebulon::gpu::layer::BudgetedVolumes;
    let size = [64u32, 48];
    let cam = camera([0.0, 0.0, 3.0], [0.0; 3], 40.0);
    // Dim, with a faint star: nothing behind the slab saturates. (Where star and glow
    // together pass 1, the direct path clamps their sum before the slab dims it, and the
    // layer, which holds the volumes apart from the stars, keeps more of it.)
    let (glow, glow_at, star) = behind_the_slab(&cam, size, [6, 10, 14], 3.0);
    let sprites = Some(Sprites {
        camera: &cam,
        size,
        instances: &[],
        stars: std::slice::from_ref(&star),
        galaxy: None,
    });
    let slab = Scene::dark(DustField::from_fn([32, 32, 8], |_| 2.0)).upload();
    let draws_at = |s: [u32; 2]| {
        let settings = RenderSettings::default();
        vec![
            Draw {
                volume: &slab,
                view: NebulaView::new(&cam, s, &unit_box(), slab.dims, &settings),
            },
            Draw {
                volume: &glow,
                view: NebulaView::new(&cam, s, &glow_at, glow.dims, &settings),
            },
        ]
    };
    let draws = draws_at(size);
    let direct = render(size, &draws, sprites);
    let unlit = render(size, &draws[1..], sprites);
    let target = OffscreenTarget::new(gpu(), size).expect("a frame target");
    let mut budgeted = BudgetedVolumes::new(33.0);
    for _ in 0..8 {
        let _turn = turn();
        target
            .render_budgeted(
                gpu(),
                renderer(),
                &mut budgeted,
                (&draws, draws_at),
                sprites,
            )
            .expect("frame");
        budgeted.budget.observe(1.0);
        if budgeted.status().complete() {
            break;
        }
    }
    assert!(budgeted.status().complete());
    let layered = target.read_back(gpu()).expect("read back");
    let brightest = unlit.pixels().map(|p| p[0].max(p[1]).max(p[2])).max();
    assert!(brightest < Some(255), "nothing saturates: {brightest:?}");
    let d = diff(&layered, &direct);
    println!(
        "dark slab through the layer vs direct: max {} mean {:.3}",
        d.max, d.mean
    );
    // The layer's alpha holds the opacity in 8 bits: at most one byte from the direct path.
    assert!(d.max <= 1, "max {} mean {}", d.max, d.mean);
    // Control: the slab does dim (τ = 0.5 along the axis: e^-τ ≈ 0.61).
    assert!(common::mean_brightness(&layered) < 0.8 * common::mean_brightness(&unlit));
}

#[test]
fn issue_28_stiff_dust_stays_finite_and_matches_the_reference_on_the_gpu() {
    // SPEC §7: optical depth 0, 1e-6 and 1e4 across the box, and a lighting star inside a
    // voxel of dense dust; outside and inside the box.
    let dims = [12u32, 10, 8];
    let glow = common::volume_from(dims, |i, j, k| {
        [(20 * i) as u8, (25 * j) as u8, (30 * k) as u8]
    });
    let size = [40u32, 30];
    let mut report = Vec::new();
    for kappa in [0.0f32, 1e-6, 1e4] {
        let mut scene = Scene::dark(DustField::from_fn(dims, |_| kappa));
        scene.voxels = glow.clone();
        // A star exactly at a voxel centre, and one far outside.
        let at_voxel = scene.field.centre_of(UVec3::new(5, 4, 3));
        scene.stars = vec![
            Star {
                pos_box: at_voxel,
                power: Vec3::splat(50.0),
            },
            Star {
                pos_box: Vec3::new(1e5, -3e4, 2e4),
                power: Vec3::splat(1e12),
            },
        ];
        let vol = scene.upload();
        for eye in [[1.2, 0.9, 1.4], [0.05, 0.02, -0.04]] {
            let cam = camera(eye, [0.0; 3], 60.0);
            let view = NebulaView::new(&cam, size, &unit_box(), dims, &RenderSettings::default());
            let got = render(size, &[Draw { volume: &vol, view }], None);
            let want = scene.reference(&view);
            let d = diff(&got, &want);
            report.push(format!("κ {kappa:e} eye {eye:?}: max {}", d.max));
            assert!(
                d.max <= DUSTY_MAX_DIFF,
                "κ {kappa} eye {eye:?}: max {} mean {}",
                d.max,
                d.mean
            );
        }
    }
    println!("stiff dust, GPU vs reference: {}", report.join("; "));
}

#[test]
fn issue_28_skipping_counts_the_dust_a_dust_only_corner_is_not_empty() {
    // Emission in one corner, dust with no emission in the opposite one, a star between.
    let dims = [24u32, 24, 24];
    let voxels = common::volume_from(dims, |i, j, k| {
        let lit = i < 8 && j < 8 && k < 8;
        if lit { [120, 90, 60] } else { [0, 0, 0] }
    });
    let mut scene = Scene::dark(DustField::from_fn(dims, |p| {
        if p.x > 0.15 && p.y > 0.15 && p.z > 0.1 {
            4.0
        } else {
            0.0
        }
    }));
    scene.voxels = voxels;
    scene.stars = vec![Star {
        pos_box: Vec3::new(0.05, 0.05, 0.0),
        power: Vec3::splat(3.0),
    }];
    let vol = scene.upload();
    let size = [64u32, 48];
    for eye in [[1.1, 1.3, 1.6], [-1.4, -1.1, -1.2], [0.3, 0.3, 0.3]] {
        let cam = camera(eye, [0.0; 3], 50.0);
        let image = |skip_empty: bool| {
            let settings = RenderSettings {
                skip_empty,
                ..Default::default()
            };
            let view = NebulaView::new(&cam, size, &unit_box(), dims, &settings);
            (render(size, &[Draw { volume: &vol, view }], None), view)
        };
        let (skipped, view) = image(true);
        let (marched, _) = image(false);
        let changed = skipped
            .as_raw()
            .iter()
            .zip(marched.as_raw())
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(changed, 0, "eye {eye:?}: skipping changed {changed} bytes");
        let want = scene.reference(&view);
        let d = diff(&skipped, &want);
        assert!(
            d.max <= DUSTY_MAX_DIFF,
            "eye {eye:?}: max {} mean {}",
            d.max,
            d.mean
        );
        // The dust-only corner shows: its scattered light is in the image.
        assert!(
            skipped.pixels().filter(|p| p[2] > 4).count() > 50,
            "eye {eye:?}"
        );
    }
}

#[test]
fn issue_28_dusty_stats_show_skipping_saves_steps_and_equal_the_cpus_counts() {
    use nebulon::dust::scatter::shade_pixel_dusty_counted;
    // Dust in one corner of a large, otherwise empty box: most of each ray's span is empty.
    let dims = [32u32, 32, 32];
    let mut scene = Scene::dark(DustField::from_fn(dims, |p| {
        if p.x > 0.2 && p.y > 0.2 && p.z > 0.2 {
            3.0
        } else {
            0.0
        }
    }));
    scene.voxels = common::volume_from(dims, |i, j, k| {
        if i > 24 && j > 24 && k > 24 {
            [90, 60, 30]
        } else {
            [0, 0, 0]
        }
    });
    scene.stars = vec![Star {
        pos_box: Vec3::new(0.3, 0.3, 0.1),
        power: Vec3::splat(2.0),
    }];
    let vol = scene.upload();
    let emission = CpuVolume::new(dims, scene.voxels.clone());
    let taus = scene.taus();
    let lit: Vec<LitStar> = scene
        .stars
        .iter()
        .zip(&taus)
        .map(|(&star, tau)| LitStar { star, tau })
        .collect();
    let cpu_vol = DustyVolume::new(&emission, Some(&scene.field), scene.optics);
    let size = [40u32, 30];
    let cam = camera([1.2, 1.5, 1.9], [0.0; 3], 45.0);
    let mut report = Vec::new();
    for method in Method::ALL {
        let mut steps = [0u64; 2];
        for (i, skip_empty) in [false, true].into_iter().enumerate() {
            let settings = RenderSettings {
                method,
                skip_empty,
                ..Default::default()
            };
            let view = NebulaView::new(&cam, size, &unit_box(), dims, &settings);
            let draw = Draw { volume: &vol, view };
            assert!(draw.dusty().is_some());
            let stats = {
                let _turn = turn();
                renderer()
                    .volumes
                    .ray_stats(gpu(), &draw)
                    .expect("dusty stats")
            };
            let (mut dusty_steps, mut mismatched) = (0u64, 0usize);
            for j in 0..size[1] {
                for x in 0..size[0] {
                    let g = stats[(j * size[0] + x) as usize];
                    let px = [x as f32 + 0.5, j as f32 + 0.5];
                    let c = shade_pixel_dusty_counted(&view, &cpu_vol, &scene.field, &lit, px);
                    let want = [c.counts.steps, c.counts.dusty, c.counts.loads];
                    if [g.evaluated, g.nonzero, g.loads] != want {
                        mismatched += 1;
                        if mismatched < 4 {
                            println!(
                                "{method} skip {skip_empty} px ({x}, {j}): gpu {g:?} cpu {c:?}"
                            );
                        }
                    }
                    steps[i] += u64::from(g.evaluated);
                    dusty_steps += u64::from(g.nonzero);
                }
            }
            assert_eq!(
                mismatched, 0,
                "{method} skip {skip_empty}: pixels whose counts differ"
            );
            assert!(dusty_steps > 0, "{method}: the dust is marched");
        }
        report.push(format!(
            "{method}: {} steps marched, {} skipping (x{:.2})",
            steps[0],
            steps[1],
            steps[0] as f64 / steps[1].max(1) as f64
        ));
        assert!(
            2 * steps[1] < steps[0],
            "{method}: skipping saves no steps: {steps:?}"
        );
    }
    println!("dusty stats on the GPU: {}", report.join("; "));
}
