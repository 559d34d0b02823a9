//! Issue 28's ground room: dust optics against closed forms and an independent f64
//! quadrature (no GPU). Each test prints what it measured (`--nocapture`).

mod common;

use std::f64::consts::PI;

use glam::{DQuat, DVec3, UVec3, Vec3};
use nebulon::dust::DustField;
use nebulon::dust::optical_depth::{TauVolume, tau_to_voxel};
use nebulon::dust::phase::Optics;
use nebulon::dust::scatter::{
    DustyVolume, LitStar, Star, march, scattered_power, shade_pixel_dusty, transmittance,
};
use nebulon::raymarch::NebulaView;
use nebulon::raymarch::cpu::{CpuVolume, shade_pixel};
use nebulon::view::{Camera, Method, NebulaPlacement, RenderSettings};

fn dark(dims: [u32; 3]) -> CpuVolume {
    CpuVolume::new(
        dims,
        vec![0; 3 * dims.iter().map(|&d| d as usize).product::<usize>()],
    )
}

fn dv(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

#[test]
fn issue_28_optical_depth_volume_matches_an_independent_quadrature_to_random_voxels() {
    // Smooth blobs in a non-cubic box, plus one dense voxel.
    let dims = [24, 20, 14];
    let mut field = DustField::from_fn(dims, |p| {
        let blob = |c: Vec3, s: f32, k: f32| k * (-(p - c).length_squared() / (s * s)).exp();
        blob(Vec3::new(0.1, 0.0, 0.05), 0.15, 4.0)
            + blob(Vec3::new(-0.2, 0.1, -0.1), 0.1, 9.0)
            + 0.3
    });
    field.kappa[5 + 24 * (7 + 20 * 3)] = 200.0;
    let mut seed = 12345u64;
    let mut rnd = |n: u32| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) % n as u64) as u32
    };
    let mut worst = 0.0f64;
    for star in [
        Vec3::new(0.03, -0.05, 0.02),
        Vec3::new(1.5, 0.7, -2.0),
        Vec3::new(-0.4, 0.33, 0.2),
    ] {
        let vol = TauVolume::compute(&field, star);
        for _ in 0..60 {
            let i = UVec3::new(rnd(dims[0]), rnd(dims[1]), rnd(dims[2]));
            let got = vol.tau[(i.x + dims[0] * (i.y + dims[1] * i.z)) as usize] as f64;
            assert_eq!(
                got as f32,
                tau_to_voxel(&field, star, i),
                "the volume is the kernel's"
            );
            let want = common::tau_f64(&field, dv(star), dv(field.centre_of(i)), 40_000);
            let err = (got - want).abs() / want.max(1e-3);
            worst = worst.max(err);
            assert!(
                err < 1e-5,
                "star {star} voxel {i}: τ {got} vs quadrature {want}"
            );
        }
    }
    println!("optical depth vs f64 quadrature: worst relative error {worst:.2e} (180 voxels)");

    // A lattice 3 times coarser (8x7x5, overhanging the 24x20x14 box): each τ voxel holds
    // the optical depth to its centre, clamped into the box.
    let star = Vec3::new(0.2, -0.1, 0.05);
    let coarse = TauVolume::compute_coarse(&field, star, 3);
    assert_eq!(coarse.dims, [8, 7, 5]);
    let h = DVec3::new(24.0, 20.0, 14.0) / 48.0;
    let mut worst = 0.0f64;
    for _ in 0..60 {
        let i = UVec3::new(rnd(8), rnd(7), rnd(5));
        let c = ((i.as_dvec3() + 0.5) * 3.0 / 24.0 - h).clamp(-h, h);
        let got = coarse.tau[(i.x + 8 * (i.y + 7 * i.z)) as usize] as f64;
        let want = common::tau_f64(&field, dv(star), c, 40_000);
        let err = (got - want).abs() / want.max(1e-3);
        worst = worst.max(err);
        assert!(err < 1e-5, "coarse voxel {i}: τ {got} vs quadrature {want}");
    }
    println!("coarse (factor 3) optical depth vs f64 quadrature: worst relative error {worst:.2e}");

    // Off the lattice: from random points, and from points a rounding error off a lattice
    // plane.
    let mut worst = 0.0f64;
    for k in 0..200 {
        let frac = |v: u32| (v as f32 / 997.0) - 0.5;
        let mut o = Vec3::new(
            frac(rnd(997)) * 0.99,
            frac(rnd(997)) * 0.8,
            frac(rnd(997)) * 0.56,
        );
        if k % 2 == 0 {
            let g = field.grid_of(o).round() + Vec3::splat(if k % 4 == 0 { 1e-5 } else { -1e-5 });
            o = field.point_of(g);
        }
        let got = nebulon::dust::optical_depth::tau_to_point(&field, star, o) as f64;
        let want = common::tau_f64(&field, dv(star), dv(o), 40_000);
        let err = (got - want).abs() / want.max(1e-3);
        worst = worst.max(err);
        assert!(
            err < 1e-5,
            "point {o} (g {}): τ {got} vs quadrature {want}",
            field.grid_of(o)
        );
    }
    println!("off-lattice optical depth vs f64 quadrature: worst relative error {worst:.2e}");
}

#[test]
fn issue_28_a_star_behind_a_uniform_slab_is_dimmed_by_exp_minus_tau() {
    let dims = [16, 16, 8]; // z-extent 0.5
    for kappa in [0.0f32, 1e-6, 0.7, 3.0, 1e4] {
        let field = DustField::from_fn(dims, |_| kappa);
        let tau = 0.5 * kappa as f64;
        // Straight through along z, and obliquely.
        let t = transmittance(&field, Vec3::new(0.1, -0.2, 4.0), Vec3::NEG_Z, f32::MAX) as f64;
        let want = (-tau).exp();
        assert!(
            (t - want).abs() <= 1e-6 * want + 1e-30,
            "κ {kappa}: {t} vs {want}"
        );
        let d = Vec3::new(0.3, 0.1, -1.0).normalize();
        let t = transmittance(&field, Vec3::new(-0.15, -0.05, 0.25) - d * 3.0, d, f32::MAX) as f64;
        let want = (-tau / (-d.z as f64)).exp();
        assert!(
            (t - want).abs() <= 2e-6 * want + 1e-30,
            "κ {kappa} oblique: {t} vs {want}"
        );
        // The star's optical-depth volume: a star below the slab, voxels on the top layer.
        let star = Vec3::new(0.05, 0.02, -3.0);
        let vol = TauVolume::compute(&field, star);
        for x in [0u32, 7, 15] {
            let i = UVec3::new(x, 9, 7);
            let c = dv(field.centre_of(i));
            let inside = (c.z + 0.25) / (c.z - star.z as f64) * (c - dv(star)).length();
            let want = kappa as f64 * inside;
            let got = vol.tau[(x + 16 * (9 + 16 * 7)) as usize] as f64;
            assert!(
                (got - want).abs() <= 1e-5 * want + 1e-12,
                "κ {kappa} voxel {i}: {got} vs {want}"
            );
        }
    }
    println!("slab: e^-τ to 1e-6 relative for τ 0, 5e-7, 0.35, 1.5, 5e3 (straight and oblique)");
}

/// A uniform sphere of κ0 and radius r about the origin.
fn sphere(n: u32, r: f32, kappa0: f32) -> DustField {
    DustField::from_fn([n; 3], |p| if p.length() < r { kappa0 } else { 0.0 })
}

#[test]
fn issue_28_thin_uniform_sphere_with_a_central_isotropic_star_follows_the_arctan_law() {
    let (n, r, kappa0, albedo) = (64u32, 0.4f32, 1e-3f32, 0.6f64);
    let field = sphere(n, r, kappa0);
    let star = Star {
        pos_box: Vec3::ZERO,
        power: Vec3::new(1.0, 0.5, 0.25),
    };
    let tau = TauVolume::compute(&field, star.pos_box);
    let emission = dark(field.dims);
    let vol = DustyVolume::new(&emission, Some(&field), common::optics(albedo, 0.0));
    let lit = [LitStar { star, tau: &tau }];
    let mut report = Vec::new();
    for b in [0.08f64, 0.16, 0.24, 0.32] {
        let (got, t) = march(
            &vol,
            &field,
            &lit,
            Vec3::new(b as f32, 0.0013, 2.0),
            Vec3::NEG_Z,
            1.0 / (4.0 * n as f32),
        );
        let rr = r as f64;
        let want = albedo * kappa0 as f64 / (16.0 * PI * PI)
            * (2.0 / b)
            * ((rr * rr - b * b).sqrt() / b).atan();
        let err = got.x as f64 / want - 1.0;
        report.push(format!("b/R {:.1}: {err:+.2e}", b / rr));
        assert!(err.abs() < 0.03, "b {b}: {} vs closed form {want}", got.x);
        // Per channel as the star's colour.
        assert!((got.y / got.x - 0.5).abs() < 1e-4 && (got.z / got.x - 0.25).abs() < 1e-4);
        assert!(t < 1.0 && t > 0.998);
    }
    println!(
        "thin sphere vs (2/b)·atan(√(R²−b²)/b): {}",
        report.join(", ")
    );
}

#[test]
fn issue_28_hg_forward_backward_ratio_on_a_thin_half_shell() {
    let n = 64u32;
    // The half of a thin shell (0.34 < r < 0.4) on the +z side of a star at the centre.
    let field = DustField::from_fn([n; 3], |p| {
        let r = p.length();
        if (0.34..0.4).contains(&r) && p.z > 0.0 {
            1e-3
        } else {
            0.0
        }
    });
    let star = Star {
        pos_box: Vec3::ZERO,
        power: Vec3::ONE,
    };
    let tau = TauVolume::compute(&field, star.pos_box);
    let emission = dark(field.dims);
    let lit = [LitStar { star, tau: &tau }];
    let mut report = Vec::new();
    for g in [0.3f64, 0.6, 0.9] {
        let vol = DustyVolume::new(&emission, Some(&field), common::optics(0.6, g));
        let step = 1.0 / (4.0 * n as f32);
        // Seen from +z the shell lies in front of the star (forward scattering, θ = 0);
        // from −z behind it (θ = 180°). Same line of sight through the star.
        let (front, _) = march(
            &vol,
            &field,
            &lit,
            Vec3::new(0.0, 0.0, 3.0),
            Vec3::NEG_Z,
            step,
        );
        let (back, _) = march(&vol, &field, &lit, Vec3::new(0.0, 0.0, -3.0), Vec3::Z, step);
        let ratio = front.x as f64 / back.x as f64;
        let want = ((1.0 + g) / (1.0 - g)).powi(3);
        let err = ratio / want - 1.0;
        report.push(format!("g {g}: {ratio:.4} vs {want:.4} ({err:+.1e})"));
        assert!(
            err.abs() < 2e-3,
            "g {g}: forward/backward {ratio} vs {want}"
        );
    }
    println!(
        "HG forward/backward on a thin half-shell: {}",
        report.join(", ")
    );
}

#[test]
fn issue_28_scattered_light_never_exceeds_albedo_times_intercepted_starlight() {
    let (n, r, albedo) = (40u32, 0.4f32, 0.6f64);
    let star = Star {
        pos_box: Vec3::new(0.03, -0.02, 0.01),
        power: Vec3::splat(2.0),
    };
    // Fibonacci directions for the intercepted power: (P/4π) ∫ (1 − e^{−τ(Ω)}) dΩ.
    let dirs: Vec<DVec3> = (0..1500)
        .map(|k| {
            let z = 1.0 - (2.0 * k as f64 + 1.0) / 1500.0;
            let phi = k as f64 * PI * (3.0 - 5f64.sqrt());
            let s = (1.0 - z * z).sqrt();
            DVec3::new(s * phi.cos(), s * phi.sin(), z)
        })
        .collect();
    let mut report = Vec::new();
    for kappa_r in [0.01f32, 1.0, 10.0] {
        let field = sphere(n, r, kappa_r / r);
        let tau = TauVolume::compute(&field, star.pos_box);
        let lit = LitStar { star, tau: &tau };
        let intercepted = 2.0 / dirs.len() as f64
            * dirs
                .iter()
                .map(|d| {
                    1.0 - (-common::tau_f64(&field, dv(star.pos_box), dv(star.pos_box) + *d, 4000))
                        .exp()
                })
                .sum::<f64>();
        let bound = albedo * intercepted;
        let p_s = scattered_power(&field, &lit, albedo as f32).x as f64;
        // The rendered image: orthographic rays along −z over the box, g = 0, so
        // 4π ∫ I dA is the power scattered towards all directions that escapes.
        let emission = dark(field.dims);
        let vol = DustyVolume::new(&emission, Some(&field), common::optics(albedo, 0.0));
        let m = 80;
        let da = (1.0 / m as f64).powi(2);
        let mut flux = 0.0;
        for j in 0..m {
            for i in 0..m {
                let o = Vec3::new(
                    (i as f32 + 0.5) / m as f32 - 0.5,
                    (j as f32 + 0.5) / m as f32 - 0.5,
                    2.0,
                );
                flux += march(&vol, &field, &[lit], o, Vec3::NEG_Z, 1.0 / (2.0 * n as f32))
                    .0
                    .x as f64
                    * da;
            }
        }
        let seen = 4.0 * PI * flux;
        report.push(format!(
            "κR {kappa_r}: source {:.4}, image {:.4} of albedo×intercepted",
            p_s / bound,
            seen / bound
        ));
        assert!(
            p_s <= bound * 1.01,
            "κR {kappa_r}: scattered {p_s} > bound {bound}"
        );
        assert!(
            seen <= bound * 1.01,
            "κR {kappa_r}: image {seen} > bound {bound}"
        );
        // Not vacuous: the source accounts for what the dust intercepts, and a thin
        // nebula lets it all out.
        // (At κR 10 the light is spent within two voxels of the star, which voxels resolve
        // only coarsely: there only the bound is checked.)
        if kappa_r <= 1.0 {
            assert!(
                p_s >= bound * 0.9,
                "κR {kappa_r}: scattered {p_s} ≪ bound {bound}"
            );
        }
        if kappa_r < 0.1 {
            assert!(seen >= bound * 0.95, "thin: image {seen} ≪ bound {bound}");
        }
    }
    println!("energy: {}", report.join("; "));
}

#[test]
fn issue_28_stiff_cases_stay_finite() {
    let n = 16u32;
    let star_at_centre = |f: &DustField| f.centre_of(UVec3::new(8, 7, 9));
    for (what, kappa) in [
        ("τ 0", 0.0f32),
        ("τ 1e-6", 1e-6),
        ("τ 1e4", 1e4),
        ("κ near f32::MAX", 1e37),
    ] {
        let mut field = DustField::from_fn([n; 3], |_| kappa);
        // A lighting star inside a voxel of dense dust, on its centre and off it.
        let dense = 8 + n as usize * (7 + n as usize * 9);
        field.kappa[dense] = field.kappa[dense].max(1e4);
        for star in [
            star_at_centre(&field),
            star_at_centre(&field) + Vec3::splat(0.01),
            Vec3::new(0.0, 0.0, 40.0),
        ] {
            let tau = TauVolume::compute(&field, star);
            assert!(
                tau.tau.iter().all(|t| t.is_finite() && *t >= 0.0),
                "{what}: τ volume"
            );
            let emission = CpuVolume::new([n; 3], vec![40; 3 * (n * n * n) as usize]);
            let vol = DustyVolume::new(&emission, Some(&field), common::optics(0.6, 0.6));
            let lit = [LitStar {
                star: Star {
                    pos_box: star,
                    power: Vec3::splat(1e3),
                },
                tau: &tau,
            }];
            for dir in [Vec3::NEG_Z, Vec3::new(0.2, -0.1, -1.0).normalize()] {
                let (c, t) = march(&vol, &field, &lit, Vec3::new(0.01, 0.02, 3.0), dir, 1e-3);
                assert!(
                    c.is_finite() && (0.0..=1.0).contains(&t),
                    "{what} star {star}: {c} {t}"
                );
                let t2 = transmittance(&field, Vec3::new(0.01, 0.02, 3.0), dir, f32::MAX);
                assert!(t2.is_finite() && (0.0..=1.0).contains(&t2), "{what}");
            }
        }
    }
}

fn view(dims: [u32; 3], eye: [f64; 3], method: Method) -> NebulaView {
    let camera = Camera::look_at(
        DVec3::from_array(eye),
        DVec3::ZERO,
        DVec3::Z,
        40f64.to_radians(),
    );
    let placement = NebulaPlacement {
        center_ly: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
        radius_ly: 1.0,
    };
    let settings = RenderSettings {
        method,
        intensity: 3.0,
        ..Default::default()
    };
    NebulaView::new(&camera, [33, 25], &placement, dims, &settings)
}

#[test]
fn issue_28_a_dust_free_volume_renders_exactly_as_the_emission_raymarcher() {
    let dims = [20u32, 12, 9];
    let voxels: Vec<u8> = (0..3 * 20 * 12 * 9)
        .map(|i| ((i * 37) % 251) as u8)
        .collect();
    let emission = CpuVolume::new(dims, voxels);
    let zeros = DustField::new(dims, vec![0.0; 20 * 12 * 9]);
    let star_tau = TauVolume::compute(&zeros, Vec3::ZERO);
    let lit = [LitStar {
        star: Star {
            pos_box: Vec3::ZERO,
            power: Vec3::ONE,
        },
        tau: &star_tau,
    }];
    let mut differ = 0;
    for method in [Method::Exact, Method::Riemann] {
        for eye in [[2.0, 1.0, 0.7], [0.1, -0.05, 0.02]] {
            let v = view(dims, eye, method);
            for j in 0..25 {
                for i in 0..33 {
                    let px = [i as f32 + 0.5, j as f32 + 0.5];
                    let want = shade_pixel(&v, &emission, px);
                    for dust in [None, Some(&zeros)] {
                        let vol = DustyVolume::new(&emission, dust, Optics::default());
                        let (got, t) = shade_pixel_dusty(&v, &vol, &lit, px);
                        assert_eq!(
                            got.to_array().map(f32::to_bits),
                            want.to_array().map(f32::to_bits)
                        );
                        assert_eq!(t, 1.0);
                    }
                    // Negative control: a faint dust dims the same pixel.
                    let faint = DustField::new(dims, vec![0.5; 20 * 12 * 9]);
                    let vol = DustyVolume::new(&emission, Some(&faint), Optics::default());
                    differ += usize::from(
                        want.x > 0.0 && shade_pixel_dusty(&v, &vol, &[], px).0.x < want.x,
                    );
                }
            }
        }
    }
    assert!(differ > 100, "dust must dim emission ({differ} pixels)");
}

#[test]
fn issue_28_vol_info_shows_the_dust_channel_and_bad_dust_exits_1() {
    use nebulon::volume::format::{write, write_dusty};
    let dir = std::env::temp_dir().join(format!("nebulon-dust-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let run = |path: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_nebulon"))
            .args(["vol", "info"])
            .arg(path)
            .arg("--json")
            .env("NEBULON_CACHE_DIR", dir.join("cache"))
            .output()
            .expect("run nebulon")
    };
    let dusty = dir.join("dusty.vol");
    let kappa: Vec<f32> = (0..8).map(|i| i as f32 * 0.5).collect();
    write_dusty(&dusty, [2, 2, 2], &[7; 24], &kappa).expect("write");
    let out = run(&dusty);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(json["dust"]["format_version"], 2);
    assert_eq!(json["dust"]["max"], 3.5);
    assert_eq!(json["dust"]["mean"], 1.75);
    assert_eq!(json["max"], serde_json::json!([7, 7, 7]));

    let plain = dir.join("plain.vol");
    write(&plain, [2, 2, 2], &[7; 24]).expect("write");
    let out = run(&plain);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(json.get("dust").is_none(), "{json}");

    let bad = dir.join("bad.vol");
    let mut kappa = kappa;
    kappa[6] = -2.0;
    write_dusty(&bad, [2, 2, 2], &[7; 24], &kappa).expect("write");
    let out = run(&bad);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("dust voxel 6 (x 0, y 1, z 1)")
            && err.contains("-2")
            && err.contains("bad.vol"),
        "{err}"
    );
}
