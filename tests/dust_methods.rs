//! Issue 28: the dusty march's methods (`--method` on a dusty volume). On the CPU, each
//! method's error against an independent f64 quadrature of the same ray falls with the
//! step at its order (`riemann` and `riemann-last` first, `midpoint` second, `exact` below
//! `midpoint`); through `nebulon shot`, `--method` changes a dusty nebula's image. Each
//! test prints what it measured (`--nocapture`).

mod common;

use glam::Vec3;
use nebulon::dust::DustField;
use nebulon::dust::phase::Optics;
use nebulon::dust::scatter::{DustyVolume, march_dusty};
use nebulon::raymarch::NebulaUniforms;
use nebulon::raymarch::cpu::CpuVolume;
use nebulon::raymarch::gpu_data::{
    METHOD_EXACT, METHOD_MIDPOINT, METHOD_RIEMANN, METHOD_RIEMANN_LAST,
};

/// The ramp volume: 32 voxels along x (8 across), emission `(40 + 6i)/255` rising and κ
/// `3.6 − 0.1 i` falling in voxel column i, so both are linear in x between the outer
/// voxel centres and constant (clamp-to-edge) outside them.
const NX: u32 = 32;

fn emission_f64(g: f64) -> f64 {
    (40.0 + 6.0 * g.clamp(0.0, (NX - 1) as f64)) / 255.0
}

fn kappa_f64(g: f64) -> f64 {
    3.6 - 0.1 * g.clamp(0.0, (NX - 1) as f64)
}

/// The radiance along +x through the whole box (x from −½ to ½, path length 1), written
/// from the emission integral `∫ c(s) e^{−τ(s)} ds` with this file's own fields: a fine
/// midpoint rule in f64, τ carried from step to step; and the transmittance.
fn ramp_reference() -> (f64, f64) {
    let n = 400_000;
    let h = 1.0 / n as f64;
    let (mut sum, mut tau) = (0.0, 0.0);
    for k in 0..n {
        let g = (k as f64 + 0.5) * h * NX as f64 - 0.5;
        let kappa = kappa_f64(g);
        sum += emission_f64(g) * (-(tau + 0.5 * h * kappa)).exp() * h;
        tau += h * kappa;
    }
    (sum, (-tau).exp())
}

/// The same integral by Simpson's rule on τ's closed form: κ is linear in s on the middle
/// part and constant on the two end pieces, so τ(s) is exact; the integrand is smooth on
/// each of the three pieces, where composite Simpson converges as h⁴.
fn ramp_simpson() -> (f64, f64) {
    let g_of = |s: f64| s * NX as f64 - 0.5;
    // τ(s) = ∫₀ˢ κ: κ(g) with g clamped; piecewise exact.
    let tau = |s: f64| {
        let (a, b) = (0.5 / NX as f64, 1.0 - 0.5 / NX as f64);
        let k0 = kappa_f64(0.0);
        let k1 = kappa_f64((NX - 1) as f64);
        if s <= a {
            return k0 * s;
        }
        let mid = |x: f64| {
            let kx = kappa_f64(g_of(x));
            0.5 * (k0 + kx) * (x - a)
        };
        if s <= b {
            return k0 * a + mid(s);
        }
        k0 * a + mid(b) + k1 * (s - b)
    };
    let f = |s: f64| emission_f64(g_of(s)) * (-tau(s)).exp();
    let pieces = [0.0, 0.5 / NX as f64, 1.0 - 0.5 / NX as f64, 1.0];
    let mut sum = 0.0;
    for w in pieces.windows(2) {
        let m = 2000;
        let h = (w[1] - w[0]) / m as f64;
        let mut s = f(w[0]) + f(w[1]);
        for k in 1..m {
            s += f(w[0] + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        sum += s * h / 3.0;
    }
    (sum, (-tau(1.0)).exp())
}

fn ramp_volume() -> (CpuVolume, DustField) {
    let dims = [NX, 8, 8];
    let voxels = common::volume_from(dims, |i, _, _| {
        let v = (40 + 6 * i) as u8;
        [v, v, v]
    });
    let kappa = (0..8 * 8 * NX)
        .map(|k| 3.6 - 0.1 * (k % NX) as f32)
        .collect();
    (CpuVolume::new(dims, voxels), DustField::new(dims, kappa))
}

fn uniforms(method: u32, step: f32, flags: u32) -> NebulaUniforms {
    let mut u: NebulaUniforms = bytemuck::Zeroable::zeroed();
    u.voxels_per_unit = NX as f32;
    u.dims = [NX, 8, 8];
    u.step = step;
    u.intensity = 1.0;
    u.method = method;
    u.flags = flags;
    u
}

#[test]
fn issue_28_each_dusty_method_converges_at_its_order_on_a_smooth_ray() {
    let (want, want_t) = ramp_simpson();
    let (check, _) = ramp_reference();
    // The two independent quadratures agree far below the errors measured.
    assert!((want - check).abs() < 1e-7 * want, "{want} vs {check}");
    let (emission, field) = ramp_volume();
    let vol = DustyVolume::new(&emission, Some(&field), Optics::default());
    // Along +x through the box off its axis: path length exactly 1, the box's whole length.
    let origin = Vec3::new(-2.0, 0.013, -0.021);
    // riemann: 1/Δ = N + 0.4, so the last step is partial, by the same fraction at each
    // step. midpoint, exact: 64, 128, 256 equal steps, whose boundaries fall on the kinks of
    // the fields (the outer voxel centres, 1/64 inside the faces): smooth within each step.
    let riemann_steps = [1.0 / 33.4f32, 1.0 / 66.4, 1.0 / 132.4];
    let equal_steps = [1.0 / 64.0f32, 1.0 / 128.0, 1.0 / 256.0];
    let mut report = Vec::new();
    let mut errors = std::collections::HashMap::new();
    // The transmittance's tolerance: riemann's left points are first order in τ too.
    for (name, method, t_tol) in [
        ("riemann", METHOD_RIEMANN, 0.1),
        ("riemann-last", METHOD_RIEMANN_LAST, 0.1),
        ("midpoint", METHOD_MIDPOINT, 1e-3),
        ("exact", METHOD_EXACT, 1e-4),
    ] {
        let steps = if name.starts_with("riemann") {
            riemann_steps
        } else {
            equal_steps
        };
        let e: Vec<f64> = steps
            .iter()
            .map(|&step| {
                let u = uniforms(method, step, 0);
                let ray = march_dusty(&vol, &field, &[], origin, Vec3::X, &u);
                let t = ray.transmittance as f64;
                assert!(
                    (t - want_t).abs() < t_tol * want_t,
                    "{name} {step}: T {t} vs {want_t}"
                );
                (ray.radiance.x as f64 - want).abs() / want
            })
            .collect();
        report.push(format!(
            "{name} at Δ {:.2e}…: {:.3e} {:.3e} {:.3e} (ratios {:.2}, {:.2})",
            steps[0],
            e[0],
            e[1],
            e[2],
            e[0] / e[1],
            e[1] / e[2]
        ));
        errors.insert(name, e);
    }
    println!(
        "relative error per halving (reference {want:.6}): {}",
        report.join("; ")
    );
    let order = |name: &str| {
        let e = &errors[name];
        [(e[0] / e[1]).log2(), (e[1] / e[2]).log2()]
    };
    for name in ["riemann", "riemann-last"] {
        for p in order(name) {
            assert!((0.7..1.4).contains(&p), "{name}: order {p} is not 1");
        }
    }
    for p in order("midpoint") {
        assert!((1.7..2.4).contains(&p), "midpoint: order {p} is not 2");
    }
    for (m, x) in errors["midpoint"].iter().zip(&errors["exact"]) {
        assert!(x * 3.0 < *m, "exact {x} is not well below midpoint {m}");
    }
}

/// `nebulon shot` of a dusty catalog nebula lit by a star inside it, with `--method`.
fn shot_with(
    dir: &common::TestDir,
    catalogs: &[std::path::PathBuf],
    method: &str,
) -> image::RgbaImage {
    let out = dir.join(format!("{method}.png"));
    let mut cmd = common::nebulon_with_cache(&dir.join("cache"));
    cmd.args(["shot", "--size", "48x36", "--no-galaxy", "--goto", "Dusty"]);
    for c in catalogs {
        cmd.arg("--catalog").arg(c);
    }
    let status = cmd
        .args(["--method", method, "--out"])
        .arg(&out)
        .env("RUST_LOG", "error")
        .status()
        .expect("run nebulon shot");
    assert!(status.success(), "nebulon shot --method {method}: {status}");
    image::open(&out).expect("the shot").to_rgba8()
}

#[test]
fn issue_28_shot_method_changes_a_dusty_nebulas_image() {
    let dir = common::TestDir::new("dust-method-shot");
    let n = 16u32;
    let dims = [n; 3];
    // A glowing core in clumpy dust.
    let voxels = common::volume_from(dims, |i, j, k| {
        let c = Vec3::new(i as f32, j as f32, k as f32) - Vec3::splat(7.5);
        let v = (200.0 * (-c.length_squared() / 20.0).exp()) as u8;
        [v, v / 2, v / 3]
    });
    let kappa: Vec<f32> = (0..n * n * n)
        .map(|k| {
            let (x, y) = ((k % n) as f32, (k / n % n) as f32);
            1.5 + (0.9 * x).sin() * (0.7 * y).cos()
        })
        .collect();
    nebulon::volume::format::write_dusty(&dir.join("d.vol"), dims, &voxels, &kappa)
        .expect("dusty vol");
    let stc = dir.join("lamp.stc");
    std::fs::write(
        &stc,
        "\"Lamp\" { RA 90 Dec 0 Distance 400 AbsMag 1 SpectralType \"B5V\" }\n",
    )
    .expect("stc");
    // The nebula's centre 0.3 ly from the star (RA 90°, Dec 0: SPEC §2 puts it on +x
    // turned by the obliquity; the star lies inside the 1 ly box either way).
    let dsc = dir.join("n.dsc");
    std::fs::write(
        &dsc,
        "Nebula \"Dusty\" { Mesh \"d.vol\" RA 6 Dec 0 Distance 400.3 Radius 1 }\n",
    )
    .expect("dsc");
    let catalogs = [stc, dsc];
    let images: Vec<(&str, image::RgbaImage)> = ["riemann", "riemann-last", "midpoint", "exact"]
        .into_iter()
        .map(|m| (m, shot_with(&dir, &catalogs, m)))
        .collect();
    let lit = images[0].1.pixels().filter(|p| p[0] > 10).count();
    assert!(lit > 100, "the nebula shows: {lit} lit pixels");
    let (mut report, mut changes) = (Vec::new(), Vec::new());
    for (i, (a, ia)) in images.iter().enumerate() {
        for (b, ib) in &images[i + 1..] {
            let changed = ia
                .as_raw()
                .iter()
                .zip(ib.as_raw())
                .filter(|(x, y)| x != y)
                .count();
            report.push(format!("{a}/{b}: {changed}"));
            changes.push(changed);
        }
    }
    println!(
        "shot --method on a dusty nebula, bytes changed: {}",
        report.join(", ")
    );
    // Midpoint and exact are both second order or better: at the default step (a voxel)
    // they part by a few bytes of rounding only; riemann's first-order error shows widely.
    assert!(
        changes.iter().all(|&c| c > 0),
        "two methods draw the same image: {report:?}"
    );
    assert!(changes[..5].iter().all(|&c| c > 50), "{report:?}");
    // The control: the same method twice draws the same bytes.
    let again = shot_with(&dir, &catalogs, "riemann");
    assert_eq!(
        again.as_raw(),
        images[0].1.as_raw(),
        "a shot is deterministic"
    );
    println!(
        "shot --method on a dusty nebula, bytes changed: {}",
        report.join(", ")
    );
}
