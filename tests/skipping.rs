//! Issue 13: the skipping structures — rays that start and end at the box around the
//! occupied bricks, leaps past a whole cube of empty bricks from one lookup, and the exact
//! walk that restarts past empty space and refills its shared corners — leave the image
//! unchanged. Each case renders with skipping on and off
//! on the GPU and compares with the CPU reference; the CPU walk itself must evaluate every
//! sample where the field is non-zero (its counts with skipping equal those without).

mod common;

use glam::DVec3;
use nebulon::raymarch::NebulaView;
use nebulon::raymarch::cpu::{CpuVolume, RayCounts, shade_pixel_counted};
use nebulon::raymarch::gpu_data::{BIG, OccupiedUniforms};
use nebulon::view::{Camera, Method, RenderSettings};
use nebulon::volume::occupancy::{BRICK, Occupancy};

use common::{assert_close, diff, mean_brightness, render_both, render_gpu, unit_box, volume_from};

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
    // Expected from a brute-force Chebyshev distance over the lit voxels' aprons, octant by
    // octant, written apart from this crate.
    assert_eq!(B, 4, "the leaps expected below are for 4³ bricks");
    let leaps: Vec<u8> = occ.leap.iter().flatten().copied().collect();
    assert_eq!(leaps.iter().filter(|&&l| l < 255).max(), Some(&14));
    assert_eq!(
        leaps.iter().filter(|&&l| (3..255).contains(&l)).count(),
        13761
    );
    assert_eq!(leaps.iter().filter(|&&l| l == 255).count(), 17797);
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
