//! Issue 28, the GPU pass that fills the optical-depth atlas (`shaders/optical_depth.wgsl`,
//! `gpu::optical_depth`): against the CPU reference (`TauVolume::compute_coarse`) texel by
//! texel on small fields with stars inside and outside the box; against optical depth
//! integrated independently (a fine-step f64 sum of the test's own trilinear κ) along rays
//! to random voxels; against τ = κ·(length inside the box) for a uniform box; stiff cases.
//! `measure_tau_atlas` (ignored) times a 256³ field lit by 10 stars and measures the
//! coarse lattice's error.

mod common;

use glam::{DVec3, UVec3, Vec3};
use nebulon::dust::DustField;
use nebulon::dust::optical_depth::{TauVolume, tau_to_point};
use nebulon::gpu::dust::GpuDust;
use nebulon::gpu::optical_depth::{TAU_WALK_BUDGET, TauPass, chunks, tau_factor, walk_pieces};

use common::gpu;

/// A small deterministic generator (no `rand` in the crate): xorshift64*.
struct Rng(u64);

impl Rng {
    fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32) / (1u64 << 24) as f32
    }
}

/// Clumpy dust: a few Gaussian blobs and a floor, with voxel-scale noise on top (so the
/// trilinear field is not smooth and every cell of the walk matters).
fn clumpy(dims: [u32; 3], seed: u64) -> DustField {
    let mut rng = Rng(seed);
    let blobs: Vec<(Vec3, f32, f32)> = (0..5)
        .map(|_| {
            let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5;
            (
                c * 0.8,
                0.08 + 0.15 * rng.next_f32(),
                2.0 + 8.0 * rng.next_f32(),
            )
        })
        .collect();
    let noise: Vec<f32> = (0..dims.iter().product::<u32>())
        .map(|_| rng.next_f32())
        .collect();
    let mut field = DustField::from_fn(dims, |p| {
        blobs
            .iter()
            .map(|&(c, r, peak)| peak * (-(p - c).length_squared() / (r * r)).exp())
            .sum::<f32>()
            + 0.3
    });
    for (v, n) in field.kappa.iter_mut().zip(&noise) {
        *v *= 0.7 + 0.6 * n;
    }
    field
}

fn compute(field: &DustField, stars: &[Vec3], factor: u32) -> (GpuDust, Vec<f32>) {
    let ctx = gpu();
    let pass = TauPass::new(&ctx.device);
    let mut calls = 0;
    let dust = pass
        .compute(ctx, field, stars, factor, &mut |_| {
            calls += 1;
            true
        })
        .expect("the pass runs")
        .expect("not cancelled");
    assert_eq!(
        calls,
        chunks(field.dims, dust.lattice, stars.len() as u32).len(),
        "one progress call per chunk"
    );
    let atlas = dust.read_tau(ctx).expect("read back");
    (dust, atlas)
}

/// The largest |GPU − CPU| over the atlas relative to max(τ, 1) (f32 rounding in another
/// order, FMA contraction on the device).
fn worst_against_cpu(field: &DustField, stars: &[Vec3], factor: u32) -> f32 {
    let (dust, atlas) = compute(field, stars, factor);
    assert_eq!(dust.stars, stars.len() as u32);
    assert_eq!(dust.factor, factor);
    let per = atlas.len() / stars.len();
    let mut worst = 0.0f32;
    for (k, &star) in stars.iter().enumerate() {
        let cpu = TauVolume::compute_coarse(field, star, factor);
        assert_eq!(cpu.dims, dust.lattice);
        assert_eq!(cpu.tau.len(), per);
        for (g, c) in atlas[k * per..(k + 1) * per].iter().zip(&cpu.tau) {
            assert!(g.is_finite(), "star {k}: τ {g} is not finite");
            worst = worst.max((g - c).abs() / c.max(1.0));
        }
    }
    worst
}

#[test]
fn gpu_atlas_matches_the_cpu_reference() {
    // Inside the box, on a face, and outside it (the walk stops at the face).
    let cases: [([u32; 3], Vec<Vec3>, u32); 4] = [
        (
            [16, 16, 16],
            vec![Vec3::new(0.1, -0.2, 0.05), Vec3::new(3.0, 0.4, -1.5)],
            1,
        ),
        (
            [24, 20, 16],
            vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(-0.5, 0.1, 0.2),
                Vec3::new(0.3, -40.0, 2.0),
            ],
            1,
        ),
        (
            [32, 32, 32],
            vec![Vec3::new(0.2, 0.2, -0.3), Vec3::new(-2.0, -2.0, 2.0)],
            2,
        ),
        (
            [30, 17, 23],
            vec![Vec3::new(0.25, 0.1, -0.1), Vec3::new(0.0, 0.0, 1e4)],
            4,
        ),
    ];
    for (n, (dims, stars, factor)) in cases.into_iter().enumerate() {
        let field = clumpy(dims, 7 + n as u64);
        let worst = worst_against_cpu(&field, &stars, factor);
        eprintln!(
            "{dims:?} × {} stars, factor {factor}: worst {worst:.2e}",
            stars.len()
        );
        assert!(worst < 2e-5, "{dims:?} factor {factor}: worst {worst:e}");
    }
}

#[test]
fn gpu_atlas_matches_optical_depth_integrated_along_rays_to_random_voxels() {
    let dims = [24, 20, 28];
    let field = clumpy(dims, 99);
    let stars = [Vec3::new(0.15, -0.1, 0.2), Vec3::new(-1.7, 0.9, 0.4)];
    let (dust, atlas) = compute(&field, &stars, 1);
    let per = atlas.len() / stars.len();
    let mut rng = Rng(12345);
    let mut worst = 0.0f64;
    for _ in 0..300 {
        let i = UVec3::new(
            (rng.next_f32() * dims[0] as f32) as u32,
            (rng.next_f32() * dims[1] as f32) as u32,
            (rng.next_f32() * dims[2] as f32) as u32,
        );
        for (k, &star) in stars.iter().enumerate() {
            let c = field.centre_of(i).as_dvec3();
            let idx = i.x + dust.lattice[0] * (i.y + dust.lattice[1] * i.z);
            let gpu_tau = atlas[k * per + idx as usize] as f64;
            // The midpoint rule's error on the kinks of the trilinear field at cell faces
            // falls as 1/steps²: 20,000 steps over at most ~1.7 box lengths is ≪ 1e-5.
            let reference = common::tau_f64(&field, c, star.as_dvec3(), 20_000);
            let err = (gpu_tau - reference).abs() / reference.max(1.0);
            worst = worst.max(err);
        }
    }
    eprintln!("600 rays to random voxels: worst relative error {worst:.2e}");
    assert!(worst < 1e-5, "worst relative error {worst:e}");
}

/// The length of the segment `a → b` inside the box `[-h, h]`.
fn length_inside(a: DVec3, b: DVec3, h: DVec3) -> f64 {
    common::span_inside(a, b, h).map_or(0.0, |(t0, t1)| (t1 - t0) * a.distance(b))
}

#[test]
fn uniform_box_gives_kappa_times_the_length_inside_it() {
    let dims = [20, 12, 16];
    let kappa = 2.5f32;
    let field = DustField::new(dims, vec![kappa; 20 * 12 * 16]);
    let h = field.half_extent().as_dvec3();
    let stars = [
        Vec3::new(0.1, 0.05, -0.2),
        Vec3::new(4.0, -1.0, 0.5),
        Vec3::new(0.0, 0.0, -30.0),
    ];
    for factor in [1, 3] {
        let (dust, atlas) = compute(&field, &stars, factor);
        let per = atlas.len() / stars.len();
        let cpu_lattice = TauVolume::compute_coarse(&field, Vec3::ZERO, factor);
        let mut worst = 0.0f64;
        for (k, &star) in stars.iter().enumerate() {
            for (n, &tau) in atlas[k * per..(k + 1) * per].iter().enumerate() {
                let n = n as u32;
                let [lx, ly, _] = dust.lattice;
                let i = UVec3::new(n % lx, (n / lx) % ly, n / (lx * ly));
                let c = cpu_lattice.centre_of(i).as_dvec3();
                let expected = kappa as f64 * length_inside(c, star.as_dvec3(), h);
                worst = worst.max((tau as f64 - expected).abs() / expected.max(1.0));
            }
        }
        eprintln!("uniform box, factor {factor}: worst relative error {worst:.2e}");
        assert!(worst < 1e-5, "factor {factor}: worst {worst:e}");
    }
}

#[test]
fn stiff_cases_stay_finite() {
    // Optical depth 0, 1e-6 and 1e4 across the box, and a star inside a voxel of κ 1e30.
    for total in [0.0f32, 1e-6, 1e4] {
        let field = DustField::new([8, 8, 8], vec![total; 512]);
        let (_, atlas) = compute(&field, &[Vec3::new(2.0, 0.0, 0.0)], 1);
        let far = atlas[7 * 64 + 7 * 8]; // voxel (0, 7, 7): nearly a box length from the face
        assert!(atlas.iter().all(|t| t.is_finite() && *t >= 0.0));
        let c = field.centre_of(UVec3::new(0, 7, 7)).as_dvec3();
        let inside = length_inside(c, DVec3::new(2.0, 0.0, 0.0), field.half_extent().as_dvec3());
        let expected = total * inside as f32;
        assert!(
            (far - expected).abs() <= 1e-5 * expected.max(1e-30) + 1e-12,
            "κ {total}: τ {far}, expected about {expected}"
        );
    }
    let mut kappa = vec![0.1f32; 512];
    kappa[4 + 8 * (4 + 8 * 4)] = 1e30;
    let field = DustField::new([8, 8, 8], kappa);
    let star = field.centre_of(UVec3::new(4, 4, 4)) + Vec3::splat(0.01);
    let (_, atlas) = compute(&field, &[star], 1);
    assert!(atlas.iter().all(|t| t.is_finite() && *t >= 0.0));
    let cpu = tau_to_point(&field, star, field.centre_of(UVec3::ZERO));
    assert!(
        (atlas[0] - cpu).abs() <= 1e-5 * cpu,
        "{} vs {cpu}",
        atlas[0]
    );
}

#[test]
fn no_star_gives_the_one_texel_atlas() {
    let field = DustField::new([4, 4, 4], vec![1.0; 64]);
    let (dust, atlas) = compute(&field, &[], 1);
    assert_eq!((dust.stars, atlas.as_slice()), (0, &[0.0][..]));
    assert_eq!(dust.kappa.size().width, 4);
}

#[test]
fn tau_factor_keeps_the_walk_within_its_budget() {
    assert_eq!(tau_factor([16, 16, 16], 3), 1);
    assert_eq!(tau_factor([48, 48, 48], 2), 1);
    // 256³ × 10 stars: 22³ τ voxels (issue 28 item 7's case, `measure_tau_atlas`).
    assert_eq!(tau_factor([256, 256, 256], 10), 12);
    // Fewer stars, a finer lattice.
    assert!(tau_factor([256, 256, 256], 1) < 12);
    for (dims, stars) in [
        ([256, 256, 256], 10),
        ([100, 300, 20], 40),
        ([512, 64, 64], 3),
    ] {
        let f = tau_factor(dims, stars);
        assert!(
            walk_pieces(dims, stars, f) <= TAU_WALK_BUDGET,
            "{dims:?} {stars}"
        );
        assert!(f == 1 || walk_pieces(dims, stars, f - 1) > TAU_WALK_BUDGET);
    }
}

/// Issue 28 item 7: a 256³ dusty field lit by 10 stars, timed on this machine's adapter,
/// and the coarse lattice's error: at random points, τ read trilinearly from the coarse
/// lattice and from the full one (its 8 neighbouring voxels' exact τ) against the exact τ
/// to the point, in τ and in the light that arrives, e^(−τ).
#[test]
#[ignore = "a measurement: cargo test --release --test tau_gpu -- --ignored --nocapture"]
fn measure_tau_atlas() {
    let ctx = gpu();
    let dims = [256, 256, 256];
    let field = clumpy(dims, 2026);
    let mut rng = Rng(77);
    let stars: Vec<Vec3> = (0..10)
        .map(|k| {
            let spread = if k < 7 { 0.8 } else { 3.0 };
            (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5) * spread
        })
        .collect();
    let factor = tau_factor(dims, stars.len() as u32);
    let pass = TauPass::new(&ctx.device);
    // Warm-up: the pipeline is compiled on first dispatch by some drivers.
    let _ = pass.compute(
        ctx,
        &DustField::new([8, 8, 8], vec![1.0; 512]),
        &stars[..1],
        1,
        &mut |_| true,
    );
    let started = std::time::Instant::now();
    let cpu_started = process_cpu_secs();
    let mut chunks_done = 0;
    let dust = pass
        .compute(ctx, &field, &stars, factor, &mut |_| {
            chunks_done += 1;
            true
        })
        .expect("the pass runs")
        .expect("not cancelled");
    let secs = started.elapsed().as_secs_f64();
    let cpu_secs = process_cpu_secs() - cpu_started;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    eprintln!(
        "256³ × 10 stars on {}: factor {factor}, lattice {:?}, {chunks_done} chunks, \
         {secs:.2} s wall, {cpu_secs:.2} CPU-s ({:.2} s on {cores} idle cores), {:.1} MiB",
        ctx.adapter_info.name,
        dust.lattice,
        cpu_secs / cores as f64,
        dust.bytes() as f64 / (1 << 20) as f64
    );
    let atlas = dust.read_tau(ctx).expect("read back");
    let per = atlas.len() / stars.len();
    let coarse = TauVolume {
        dims: dust.lattice,
        factor,
        half_extent: field.half_extent(),
        field_voxels_per_unit: field.voxels_per_unit,
        field_dims: dims,
        tau: atlas[..per].to_vec(),
    };
    let star = stars[0];
    let (mut coarse_tau, mut full_tau, mut coarse_light, mut full_light) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut exact_tau, mut coarse_vs_full) = (Vec::new(), Vec::new());
    for _ in 0..400 {
        let p = (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5) * 0.98;
        let exact = tau_to_point(&field, star, p);
        let c = coarse.at_box(p);
        // The full lattice at p: trilinear between the exact τ of its 8 voxel centres.
        let g = field.grid_of(p);
        let full =
            nebulon::dust::trilinear(dims, g, |i| tau_to_point(&field, star, field.centre_of(i)));
        exact_tau.push(exact);
        coarse_vs_full.push((c - full).abs());
        coarse_tau.push((c - exact).abs());
        full_tau.push((full - exact).abs());
        coarse_light.push(((-c).exp() - (-exact).exp()).abs());
        full_light.push(((-full).exp() - (-exact).exp()).abs());
    }
    let stats = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        (v[v.len() / 2], v[v.len() * 99 / 100], v[v.len() - 1])
    };
    for (what, v) in [
        ("exact τ (scale)", &mut exact_tau),
        ("coarse − full |Δτ|", &mut coarse_vs_full),
        ("coarse |Δτ|", &mut coarse_tau),
        ("full   |Δτ|", &mut full_tau),
        ("coarse |Δe^-τ|", &mut coarse_light),
        ("full   |Δe^-τ|", &mut full_light),
    ] {
        let (median, p99, max) = stats(v);
        eprintln!("{what}: median {median:.2e}, p99 {p99:.2e}, max {max:.2e}");
    }
}

/// This process's user + system CPU time (lavapipe runs its shaders on our threads), from
/// /proc/self/stat: a time that does not depend on how loaded the machine is.
fn process_cpu_secs() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit_once(')')
        .map_or("", |(_, rest)| rest)
        .split_whitespace()
        .collect();
    // Fields 14 and 15 (utime, stime) in clock ticks, 100 per second on Linux.
    let ticks = |k: usize| {
        fields
            .get(k)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (ticks(11) + ticks(12)) / 100.0
}
