//! Issue 13: the skipping structures — rays that start and end at the box around the
//! occupied bricks, leaps past a whole cube of empty bricks from one lookup, and the exact
//! walk that restarts past empty space and refills its shared corners — leave the image
//! unchanged. Each case renders with skipping on and off
//! on the GPU and compares with the CPU reference; the CPU walk itself must evaluate every
//! sample where the field is non-zero (its counts with skipping equal those without).
//!
//! Issue 29: the savings themselves, counted on the GPU (the shader's statistics output,
//! `VolumeRenderer::ray_stats`): its counters equal the CPU port's ray by ray, and skipping
//! and early exit cut the samples and loads by at least what this file predicts from its
//! own brute-force geometry (bricks found by direct iteration over the voxels, lattice
//! points along each ray in f64), independently of src/volume/occupancy.rs.

mod common;

use glam::DVec3;
use nebulon::gpu::Draw;
use nebulon::gpu::volume_renderer::RayStats;
use nebulon::raymarch::NebulaView;
use nebulon::raymarch::cpu::{CpuVolume, RayCounts, shade_pixel_counted};
use nebulon::raymarch::gpu_data::{BIG, OccupiedUniforms};
use nebulon::view::{Camera, Method, RenderSettings};
use nebulon::volume::occupancy::{BRICK, OCTANTS, Occupancy};

use common::{
    assert_close, diff, gpu, mean_brightness, render_both, render_gpu, renderer, unit_box, upload,
    volume_from,
};

/// Odd, so that the centre pixel's ray is the camera's axis.
const SIZE: [u32; 2] = [81, 61];
const N: u32 = 32;
/// The occupancy brick's edge: the cases below are built from it.
const B: u32 = BRICK;

/// World position of lattice coordinate `g` on one axis of an N³ volume in the unit box
/// (box half-extent 0.5 = world 1; g = b·N + (N − 1)/2).
fn world(g: f64) -> f64 {
    world_in(N, g)
}

/// The same for an n³ volume.
fn world_in(n: u32, g: f64) -> f64 {
    2.0 * (g - (n as f64 - 1.0) / 2.0) / n as f64
}

fn cam(eye: [f64; 3], target: [f64; 3]) -> Camera {
    Camera::look_at(
        DVec3::from_array(eye),
        DVec3::from_array(target),
        DVec3::Z,
        40f64.to_radians(),
    )
}

fn settings(method: Method, skip_empty: bool) -> RenderSettings {
    RenderSettings {
        method,
        intensity: 3.0,
        skip_empty,
        early_exit: false,
        ..Default::default()
    }
}

/// Skipping on against off on the GPU, the GPU against the CPU reference, and the CPU's
/// non-zero evaluations with skipping against those without, ray by ray.
fn check(what: &str, voxels: &[u8], poses: &[(&str, Camera)], min_brightness: f64) {
    check_dims(what, [N; 3], voxels, poses, min_brightness);
}

fn check_dims(
    what: &str,
    dims: [u32; 3],
    voxels: &[u8],
    poses: &[(&str, Camera)],
    min_brightness: f64,
) {
    let cpu = CpuVolume::new(dims, voxels.to_vec());
    for (pose, camera) in poses {
        for method in [Method::Riemann, Method::Midpoint, Method::Exact] {
            let name = format!("issue_13_{what}_{pose}_{method}");
            let on = settings(method, true);
            let off = settings(method, false);
            let (g_on, c_on) = render_both(SIZE, dims, voxels, camera, &unit_box(), &on);
            let g_off = render_gpu(SIZE, dims, voxels, camera, &unit_box(), &off);
            let d = diff(&g_on, &g_off);
            assert!(
                d.max <= 1,
                "{name}: skipping changes the GPU image by {} / 255",
                d.max
            );
            assert_close(&name, &g_on, &c_on);
            assert!(
                mean_brightness(&g_off) >= min_brightness,
                "{name}: the feature is not in view (mean {:.3})",
                mean_brightness(&g_off)
            );
            let v_on = NebulaView::new(camera, SIZE, &unit_box(), dims, &on);
            let v_off = NebulaView::new(camera, SIZE, &unit_box(), dims, &off);
            let mut total = RayCounts::default();
            for j in 0..SIZE[1] {
                for i in 0..SIZE[0] {
                    let px = [i as f32 + 0.5, j as f32 + 0.5];
                    let (a, ca) = shade_pixel_counted(&v_on, &cpu, px);
                    let (b, cb) = shade_pixel_counted(&v_off, &cpu, px);
                    assert_eq!(
                        ca.nonzero, cb.nonzero,
                        "{name} ({i},{j}): skipping leaves out a non-zero sample"
                    );
                    assert!(
                        (a - b).abs().max_element() <= 1e-4 * b.abs().max_element().max(1.0),
                        "{name} ({i},{j}): CPU {a} with skipping, {b} without"
                    );
                    total += ca;
                }
            }
            assert!(total.nonzero > 0, "{name}: no ray meets the feature");
        }
    }
}

#[test]
fn issue_13_an_empty_brick_next_to_a_full_one() {
    // Voxels x < 2B − 1 lit: bricks 0 and 1 along x hold emission (the last lit voxel's
    // apron ends in brick 1), the rest are empty, and the occupied box ends at the lattice
    // plane x = 2B.
    let voxels = volume_from([N; 3], |i, j, k| {
        if i < 2 * B - 1 {
            [120 + (j * 4) as u8, 60 + (k * 5) as u8, 200]
        } else {
            [0; 3]
        }
    });
    let occ = OccupiedUniforms::new(&Occupancy::from_rgb([N; 3], &voxels));
    assert_eq!((occ.lo, occ.hi), ([-BIG; 3], [(2 * B) as f32, BIG, BIG]));
    // The boundary and the middle of the full part, in world x.
    let edge = world((2 * B) as f64);
    let full = 0.5 * (-1.0 + edge);
    let poses = [
        // From the empty side: every ray crosses the empty bricks first.
        ("from_empty_side", cam([3.0, 0.4, 0.3], [0.0, 0.0, 0.0])),
        // Along the boundary, at a slant across it.
        (
            "across",
            cam([edge + 0.17, -3.0, 0.5], [edge - 0.13, 0.0, 0.0]),
        ),
        // Inside the empty part, looking into the full one, and inside the full part
        // looking out through the empty one.
        ("inside_empty", cam([0.7, 0.1, 0.05], [-1.0, 0.0, 0.0])),
        ("inside_full", cam([full, 0.1, 0.05], [1.0, 0.2, 0.1])),
    ];
    check("empty_next_to_full", &voxels, &poses, 2.0);
}

#[test]
fn issue_13_a_one_voxel_feature() {
    // One voxel on brick boundaries in x, y and z: its apron reaches 2 bricks per axis;
    // the occupied box is those 8 bricks, everything else is skipped.
    let at = [2 * B, B, 3 * B - 1];
    let voxels = volume_from([N; 3], |i, j, k| {
        if [i, j, k] == at {
            [255, 180, 90]
        } else {
            [0; 3]
        }
    });
    let occ = Occupancy::from_rgb([N; 3], &voxels);
    assert_eq!(occ.occupied_range(), Some(([1, 0, 2], [2, 1, 3])));
    let [x, y, z] = at.map(|c| world(c as f64));
    let poses = [
        ("outside", cam([3.0, 0.5, 0.4], [x, y, z])),
        ("along_x", cam([3.0, y, z], [x, y, z])),
        ("inside", cam([x + 0.3, y - 0.2, z + 0.1], [x, y, z])),
    ];
    check("one_voxel", &voxels, &poses, 0.0);
}

#[test]
fn issue_13_a_ray_grazing_an_occupied_bricks_edge() {
    // Voxels with y and z in 2B + 1 ..= 3B − 2 lit: with their aprons only bricks y = 2,
    // z = 2 hold emission, so the planes y = 2B and z = 2B are faces between an occupied
    // and an empty brick.
    // Rows of rays run in those planes, along their edge line, and cross them at grazing
    // angles.
    let voxels = volume_from([N; 3], |i, j, k| {
        let lit = |c: u32| (2 * B + 1..=3 * B - 2).contains(&c);
        if lit(j) && lit(k) {
            [200, (i * 6) as u8, 90]
        } else {
            [0; 3]
        }
    });
    let face = world((2 * B) as f64);
    let poses = [
        ("in_the_face", cam([3.0, face, 0.1], [-1.0, face, 0.1])),
        ("along_the_edge", cam([3.0, face, face], [-1.0, face, face])),
        (
            "grazing",
            cam([3.0, face, face], [-1.0, face + 0.02, face + 0.01]),
        ),
        (
            "inside_grazing",
            cam([0.9, face - 0.005, face], [-1.0, face + 0.01, face + 0.004]),
        ),
    ];
    check("grazing", &voxels, &poses, 0.0);
}

#[test]
fn issue_13_bricks_in_a_checkerboard() {
    // Alternating empty and occupied bricks: the exact walk restarts past every empty one
    // and refills the corners of the first cell after it.
    let voxels = volume_from([N; 3], |i, j, k| {
        let b = (i / B + j / B + k / B).is_multiple_of(2);
        let inner = [i, j, k].iter().all(|&c| (1..B - 1).contains(&(c % B)));
        if b && inner {
            [(40 + i * 5) as u8, (30 + j * 6) as u8, (20 + k * 7) as u8]
        } else {
            [0; 3]
        }
    });
    let occ = Occupancy::from_rgb([N; 3], &voxels);
    assert!(
        (occ.empty_fraction() - 0.5).abs() < 1e-9,
        "half the bricks are empty"
    );
    let poses = [
        ("outside", cam([2.5, 1.2, 0.9], [0.0, 0.0, 0.0])),
        ("inside", cam([0.1, 0.05, 0.15], [-0.2, -1.0, 0.3])),
    ];
    check("checkerboard", &voxels, &poses, 1.0);
}

#[test]
fn issue_13_leaps_across_wide_empty_space() {
    // 64³ (16³ bricks of 4³) with three small features far apart: toward most octants an
    // empty brick is 3 to 14 bricks from the nearest occupied one ahead, or has none ahead,
    // so one lookup leaps a cube up to 14 bricks wide, or out of the volume. A leap one
    // brick too far on any axis would jump over a feature's edge.
    const M: u32 = 64;
    let blob = |c: u32| (4..=9).contains(&c);
    let voxels = volume_from([M; 3], |i, j, k| {
        if blob(i) && blob(j) && blob(k) {
            [(100 + i * 9) as u8, (80 + j * 7) as u8, 150]
        } else if [i, j, k] == [55, 40, 31] {
            [255, 255, 120]
        } else if (28..=31).contains(&i) && j == 57 && k == 6 {
            [90, 230, 255]
        } else {
            [0; 3]
        }
    });
    let occ = Occupancy::from_rgb([M; 3], &voxels);
    // Against the brute-force Chebyshev distance over the lit voxels' aprons, octant by
    // octant, brick by brick (`brute_force_leaps`, written here apart from the crate).
    let brute = brute_force_leaps([M; 3], &voxels);
    assert_eq!(occ.bricks, [M / B; 3]);
    for (i, (got, want)) in occ.leap.iter().zip(&brute).enumerate() {
        assert_eq!(got, want, "brick {i}: leaps per octant");
    }
    let leaps: Vec<u8> = brute.iter().flatten().copied().collect();
    let far = leaps.iter().filter(|&&l| (3..255).contains(&l)).count();
    let none = leaps.iter().filter(|&&l| l == 255).count();
    eprintln!("leaps of 3 to 254 bricks: {far}, none ahead: {none}");
    // What the poses below rely on: most leaps cross several bricks, the longest 14.
    assert_eq!(leaps.iter().filter(|&&l| l < 255).max(), Some(&14));
    assert!(
        far + none > leaps.len() / 2,
        "{far} + {none} of {}",
        leaps.len()
    );
    let w = |g: f64| world_in(M, g);
    let poses = [
        // Along the diagonal from past the blob's corner: rays cross the whole empty
        // middle before and after the features.
        (
            "diagonal",
            cam([-2.0, -2.0, -1.5], [w(30.0), w(30.0), w(25.0)]),
        ),
        // At the one voxel along x: the leaps end on its apron.
        (
            "at_the_voxel",
            cam([3.0, w(40.0), w(31.0)], [w(55.0), w(40.0), w(31.0)]),
        ),
        // Grazing the blob's top face from across the volume.
        (
            "grazing_the_blob",
            cam([2.5, w(7.0), w(9.9)], [w(6.0), w(7.0), w(9.6)]),
        ),
        // Inside the empty middle, looking at the line.
        ("inside", cam([0.1, 0.0, -0.1], [w(29.5), w(57.0), w(6.0)])),
    ];
    check_dims("leaps", [M; 3], &voxels, &poses, 0.0);
}

#[test]
fn issue_13_a_volume_without_emission_draws_nothing() {
    let voxels = vec![0u8; (3 * N * N * N) as usize];
    let occ = OccupiedUniforms::new(&Occupancy::from_rgb([N; 3], &voxels));
    assert!(occ.lo.iter().zip(&occ.hi).all(|(lo, hi)| lo > hi));
    let camera = cam([2.0, 0.5, 0.4], [0.0, 0.0, 0.0]);
    for method in [Method::Riemann, Method::Exact] {
        let img = render_gpu(
            SIZE,
            [N; 3],
            &voxels,
            &camera,
            &unit_box(),
            &settings(method, true),
        );
        assert_eq!(mean_brightness(&img), 0.0);
    }
}

/// Per brick (x fastest, ceil(dims / B) per axis), whether it holds emission as the
/// raymarcher must see it: some voxel of the brick or of its one-voxel apron is non-zero.
/// Brute force: every lit voxel marks the brick of each voxel within one of it.
fn brute_force_occupied(dims: [u32; 3], voxels: &[u8]) -> ([u32; 3], Vec<bool>) {
    let bricks = dims.map(|d| d.div_ceil(B));
    let mut occupied = vec![false; (bricks[0] * bricks[1] * bricks[2]) as usize];
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let i = 3 * (x + dims[0] * (y + dims[1] * z)) as usize;
                if voxels[i..i + 3] == [0; 3] {
                    continue;
                }
                for dz in -1i64..=1 {
                    for dy in -1i64..=1 {
                        for dx in -1i64..=1 {
                            let v = [x as i64 + dx, y as i64 + dy, z as i64 + dz];
                            if (0..3).any(|a| v[a] < 0 || v[a] >= dims[a] as i64) {
                                continue;
                            }
                            let b = v.map(|c| c as u32 / B);
                            occupied[(b[0] + bricks[0] * (b[1] + bricks[1] * b[2])) as usize] =
                                true;
                        }
                    }
                }
            }
        }
    }
    (bricks, occupied)
}

/// Per brick and octant (bit a set: toward +a), the Chebyshev distance in bricks to the
/// nearest occupied brick ahead in that octant (b'ₐ ≥ bₐ toward +a, ≤ toward −a), 0 for an
/// occupied brick, 255 when there is none (or it is 255 or more away). Brute force over
/// every pair of bricks.
fn brute_force_leaps(dims: [u32; 3], voxels: &[u8]) -> Vec<[u8; OCTANTS]> {
    let (bricks, occupied) = brute_force_occupied(dims, voxels);
    let at = |i: usize| {
        let i = i as u32;
        [
            i % bricks[0],
            (i / bricks[0]) % bricks[1],
            i / (bricks[0] * bricks[1]),
        ]
        .map(i64::from)
    };
    let lit: Vec<[i64; 3]> = (0..occupied.len())
        .filter(|&i| occupied[i])
        .map(at)
        .collect();
    (0..occupied.len())
        .map(|i| {
            let b = at(i);
            std::array::from_fn(|o| {
                if occupied[i] {
                    return 0;
                }
                let ahead = |c: &[i64; 3]| {
                    (0..3).all(|a| {
                        if o & (1 << a) != 0 {
                            c[a] >= b[a]
                        } else {
                            c[a] <= b[a]
                        }
                    })
                };
                lit.iter()
                    .filter(|c| ahead(c))
                    .map(|c| (0..3).map(|a| (c[a] - b[a]).abs()).max().unwrap_or(0))
                    .min()
                    .map_or(255, |d| d.min(255) as u8)
            })
        })
        .collect()
}

/// The GPU's record per pixel (the shader's `fs_stats`) of one volume from one camera.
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

/// The counters of a whole image.
fn total(stats: &[RayStats]) -> RayCounts {
    let mut t = RayCounts::default();
    for s in stats {
        t += RayCounts {
            evaluated: s.evaluated.into(),
            nonzero: s.nonzero.into(),
            loads: s.loads.into(),
            bricks: s.bricks.into(),
        };
    }
    t
}

/// The GPU's counters and sums against the CPU port's, pixel by pixel.
fn assert_counts_match(
    name: &str,
    dims: [u32; 3],
    voxels: &[u8],
    camera: &Camera,
    s: &RenderSettings,
) {
    let stats = gpu_stats(dims, voxels, camera, s);
    let cpu = CpuVolume::new(dims, voxels.to_vec());
    let view = NebulaView::new(camera, SIZE, &unit_box(), dims, s);
    let mut mismatches = Vec::new();
    let exact_restarts = s.method == Method::Exact && s.skip_empty;
    let mut cpu_total = RayCounts::default();
    for j in 0..SIZE[1] {
        for i in 0..SIZE[0] {
            let g = stats[(j * SIZE[0] + i) as usize];
            let (c, k) = shade_pixel_counted(&view, &cpu, [i as f32 + 0.5, j as f32 + 0.5]);
            let gk = RayCounts {
                evaluated: g.evaluated.into(),
                nonzero: g.nonzero.into(),
                loads: g.loads.into(),
                bricks: g.bricks.into(),
            };
            let sum = glam::Vec3::from_array(g.sum);
            let same = if exact_restarts {
                // Where the exact walk restarts past empty bricks it lands on a brick face,
                // and which cell floor() gives there depends on the last bit of
                // g0 + s·dg, which the GPU may fuse into one fma: the walk may take one
                // cell group more or less there. Lit cells are never in doubt, except that
                // with early exit a group more or less changes where a saturated ray stops
                // (its pixel is white either way).
                let lit = if s.early_exit { 4 } else { 0 };
                gk.nonzero.abs_diff(k.nonzero) <= lit
                    && gk.evaluated.abs_diff(k.evaluated) <= 8
                    && gk.loads.abs_diff(k.loads) <= 40
                    && gk.bricks.abs_diff(k.bricks) <= 2
            } else {
                gk == k
            };
            let (sum, c) = if exact_restarts && s.early_exit {
                (sum.min(glam::Vec3::ONE), c.min(glam::Vec3::ONE))
            } else {
                (sum, c)
            };
            if !same || (sum - c).abs().max_element() > 1e-4 * c.abs().max_element().max(1.0) {
                mismatches.push(format!("({i},{j}): GPU {gk:?} {sum}, CPU {k:?} {c}"));
            }
            cpu_total += k;
        }
    }
    let t = total(&stats);
    eprintln!("{name}: GPU totals {t:?}, CPU {cpu_total:?}");
    assert!(t.evaluated > 0 && t.loads > 0, "{name}: no ray marched");
    let near = |a: u64, b: u64| a.abs_diff(b) as f64 <= 0.01 * b as f64;
    assert!(
        near(t.evaluated, cpu_total.evaluated)
            && near(t.loads, cpu_total.loads)
            && near(t.bricks, cpu_total.bricks),
        "{name}: GPU {t:?} vs CPU {cpu_total:?}"
    );
    assert!(
        mismatches.is_empty(),
        "{name}: {} pixels differ, first: {:?}",
        mismatches.len(),
        &mismatches[..mismatches.len().min(5)]
    );
}

#[test]
fn issue_29_the_gpu_counts_what_the_cpu_port_counts() {
    let checker = volume_from([N; 3], |i, j, k| {
        let b = (i / B + j / B + k / B).is_multiple_of(2);
        let inner = [i, j, k].iter().all(|&c| (1..B - 1).contains(&(c % B)));
        if b && inner {
            [(40 + i * 5) as u8, (30 + j * 6) as u8, (20 + k * 7) as u8]
        } else {
            [0; 3]
        }
    });
    let blob = volume_from([N; 3], |i, j, k| {
        if [i, j, k].iter().all(|c| (20..26).contains(c)) {
            [250, 200, 150]
        } else {
            [0; 3]
        }
    });
    let outside = cam([2.5, 1.2, 0.9], [0.0, 0.0, 0.0]);
    let inside = cam([0.1, 0.05, 0.15], [0.5, 0.4, 0.3]);
    for (what, voxels) in [("checkerboard", &checker), ("blob", &blob)] {
        for (pose, camera) in [("outside", &outside), ("inside", &inside)] {
            for method in [Method::Riemann, Method::Midpoint, Method::Exact] {
                for (skip_empty, early_exit, intensity) in
                    [(false, false, 3.0), (true, false, 3.0), (true, true, 40.0)]
                {
                    let s = RenderSettings {
                        method,
                        intensity,
                        skip_empty,
                        early_exit,
                        ..Default::default()
                    };
                    let name =
                        format!("{what} {pose} {method} skip {skip_empty} exit {early_exit}");
                    assert_counts_match(&name, [N; 3], voxels, camera, &s);
                }
            }
        }
    }
}

/// A pixel's ray in box space, in f64, for `cam(eye, target)` (z up, 40°) on `SIZE` and
/// the unit box (box = world / 2), as SPEC §6 defines it.
fn box_ray(eye: [f64; 3], target: [f64; 3], i: u32, j: u32) -> (DVec3, DVec3) {
    let (eye, target) = (DVec3::from_array(eye), DVec3::from_array(target));
    let f = (target - eye).normalize();
    let r = f.cross(DVec3::Z).normalize();
    let u = r.cross(f);
    let t = 20f64.to_radians().tan();
    let (w, h) = (SIZE[0] as f64, SIZE[1] as f64);
    let x = (2.0 * (i as f64 + 0.5) / w - 1.0) * t * w / h;
    let y = (1.0 - 2.0 * (j as f64 + 0.5) / h) * t;
    (eye / 2.0, (r * x + u * y + f).normalize())
}

/// The ray's span inside the box [−h, h] in front of its origin.
fn span(o: DVec3, d: DVec3, h: f64) -> Option<(f64, f64)> {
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

/// Per pixel ray of an n³ volume at step `step` (riemann: lattice points s0 + kΔ, kΔ < L):
/// how many lattice points it has, and how many of them read inside a brick that
/// `occupied` marks.
fn lattice_points(
    n: u32,
    occupied: &([u32; 3], Vec<bool>),
    eye: [f64; 3],
    target: [f64; 3],
    step: f64,
) -> Vec<(u64, u64)> {
    let (bricks, occ) = occupied;
    let mut out = Vec::new();
    for j in 0..SIZE[1] {
        for i in 0..SIZE[0] {
            let (o, d) = box_ray(eye, target, i, j);
            let Some((s0, s1)) = span(o, d, 0.5) else {
                out.push((0, 0));
                continue;
            };
            let count = ((s1 - s0) / step).ceil() as u64;
            let inside = (0..count)
                .filter(|&k| {
                    let s = s0 + k as f64 * step;
                    let b: [u32; 3] = std::array::from_fn(|a| {
                        let g = (o[a] + s * d[a]) * n as f64 + (n as f64 - 1.0) / 2.0;
                        (g.clamp(0.0, n as f64 - 1.0) / B as f64).floor() as u32
                    });
                    occ[(b[0] + bricks[0] * (b[1] + bricks[1] * b[2])) as usize]
                })
                .count() as u64;
            out.push((count, inside));
        }
    }
    out
}

#[test]
fn issue_29_skipping_saves_the_samples_and_loads_of_the_empty_bricks() {
    // 64³ with one blob in a corner: 3³ of the 16³ bricks hold emission.
    const M: u32 = 64;
    let voxels = volume_from([M; 3], |i, j, k| {
        if [i, j, k].iter().all(|c| (4..=9).contains(c)) {
            [(100 + i * 9) as u8, (80 + j * 7) as u8, 150]
        } else {
            [0; 3]
        }
    });
    let occupied = brute_force_occupied([M; 3], &voxels);
    assert_eq!(occupied.1.iter().filter(|&&o| o).count(), 27);
    let (eye, target) = ([2.2, 1.3, 1.0], [-0.3, -0.3, -0.3]);
    let camera = cam(eye, target);
    // The largest step (SPEC §3); 1/64 would be clamped to it.
    let step = 1e-2;
    let points = lattice_points(M, &occupied, eye, target, step);
    let rays = points.iter().filter(|p| p.0 > 0).count() as u64;
    let all: u64 = points.iter().map(|p| p.0).sum();
    let inside: u64 = points.iter().map(|p| p.1).sum();
    let meeting = points.iter().filter(|p| p.1 > 0).count() as u64;
    let s = |skip_empty| RenderSettings {
        method: Method::Riemann,
        step: Some(step as f32),
        skip_empty,
        early_exit: false,
        ..Default::default()
    };
    let off = total(&gpu_stats([M; 3], &voxels, &camera, &s(false)));
    let on = total(&gpu_stats([M; 3], &voxels, &camera, &s(true)));
    eprintln!(
        "{rays} rays, {all} lattice points, {inside} in occupied bricks ({meeting} rays meet them);          GPU without skipping {off:?}, with {on:?}"
    );
    assert!(rays > 3000 && meeting > 100, "the volume fills the view");
    // Without skipping every lattice point is taken (±1 per ray where f32 rounds the span
    // differently), 32 loads per group of 4 and no lookup.
    assert!(off.evaluated.abs_diff(all) <= rays, "{off:?} vs {all}");
    assert!(off.loads >= 8 * off.evaluated && off.bricks == 0, "{off:?}");
    // With it, only the points in occupied bricks (+1 per ray for f32 rounding at a brick
    // face) and their groups' loads (at most one group of 4 more per ray that meets them).
    let max_on = inside + meeting;
    assert!(
        on.evaluated <= max_on,
        "{on:?}: more than the {max_on} points in occupied bricks"
    );
    assert!(on.loads <= 8 * (max_on + 4 * meeting), "{on:?}");
    assert_eq!(
        on.nonzero, off.nonzero,
        "skipping leaves out a non-zero sample"
    );
    assert!(on.bricks > 0, "{on:?}");
    let expected = 1.0 - max_on as f64 / (all - rays) as f64;
    let saved = 1.0 - on.evaluated as f64 / off.evaluated as f64;
    let saved_loads = 1.0 - on.loads as f64 / off.loads as f64;
    eprintln!(
        "saved {saved:.3} of the samples, {saved_loads:.3} of the loads; expected at least {expected:.3}"
    );
    assert!(
        expected > 0.8,
        "the scene is mostly empty space: {expected}"
    );
    assert!(
        saved >= expected,
        "skipping saved {saved:.3} of the samples, expected {expected:.3}"
    );
    assert!(
        saved_loads >= expected - 0.02,
        "skipping saved {saved_loads:.3} of the loads, expected {expected:.3}"
    );
}

#[test]
fn issue_29_early_exit_stops_each_ray_at_saturation() {
    // All 255 at intensity 16, Δ = 1e-2: a ray's sum reaches 1 on every channel at its 7th
    // sample (7 · 0.16 ≥ 1 > 6 · 0.16), so with early exit it stops after the group of 4
    // holding that sample: 8 samples, or all it has if fewer.
    let voxels = vec![255u8; (3 * N * N * N) as usize];
    let (eye, target) = ([0.9, 0.7, 2.4], [0.0, 0.0, 0.0]);
    let camera = cam(eye, target);
    let step = 1e-2;
    let (_, occupied) = brute_force_occupied([N; 3], &voxels);
    assert!(occupied.iter().all(|&o| o));
    let points = lattice_points(N, &brute_force_occupied([N; 3], &voxels), eye, target, step);
    let rays = points.iter().filter(|p| p.0 > 0).count() as u64;
    let all: u64 = points.iter().map(|p| p.0).sum();
    let capped: u64 = points
        .iter()
        .filter(|p| p.0 > 0)
        .map(|p| (p.0 + 1).min(8))
        .sum();
    let s = |early_exit| RenderSettings {
        method: Method::Riemann,
        step: Some(step as f32),
        intensity: 16.0,
        early_exit,
        ..Default::default()
    };
    let off = total(&gpu_stats([N; 3], &voxels, &camera, &s(false)));
    let on = total(&gpu_stats([N; 3], &voxels, &camera, &s(true)));
    eprintln!(
        "{rays} rays, {all} lattice points, {capped} before saturation; GPU without early exit {off:?}, with {on:?}"
    );
    assert!(rays > 2000, "the volume fills the view");
    assert!(off.evaluated.abs_diff(all) <= rays, "{off:?} vs {all}");
    assert!(on.evaluated <= capped, "{on:?}: more than {capped} samples");
    // Two groups of 4 points per ray at most.
    assert!(on.loads <= 2 * 32 * rays, "{on:?}");
    let expected = 1.0 - capped as f64 / (all - rays) as f64;
    let saved = 1.0 - on.evaluated as f64 / off.evaluated as f64;
    let saved_loads = 1.0 - on.loads as f64 / off.loads as f64;
    eprintln!(
        "saved {saved:.3} of the samples, {saved_loads:.3} of the loads; expected at least {expected:.3}"
    );
    assert!(expected > 0.6, "{expected}");
    assert!(
        saved >= expected && saved_loads >= expected - 0.02,
        "early exit saved {saved:.3} / {saved_loads:.3}, expected {expected:.3}"
    );
    // The image is the same: saturated pixels stay white.
    assert_eq!(
        render_gpu(SIZE, [N; 3], &voxels, &camera, &unit_box(), &s(true)),
        render_gpu(SIZE, [N; 3], &voxels, &camera, &unit_box(), &s(false))
    );
}
