//! Level of detail (#14 item 2): the mip levels the upload builds, and their occupancy,
//! against the whole-volume reference; each GPU level rendered against the CPU reference
//! rendering the CPU-reduced level; and every level spanning level 0's box.

mod common;

use glam::DVec3;
use nebulon::gpu::target::OffscreenTarget;
use nebulon::gpu::volume_texture::{gpu_bytes, volume_bytes};
use nebulon::gpu::{Draw, GpuLevel, GpuVolume};
use nebulon::raymarch::NebulaView;
use nebulon::raymarch::cpu::{CpuVolume, render_rgba8};
use nebulon::universe::{Headless, Universe};
use nebulon::view::{Camera, Lod, Method, RenderSettings};
use nebulon::volume::mip::{MipBuilder, level_count, level_dims, mip_reference};
use nebulon::volume::occupancy::{BRICK, Occupancy, OccupancyBuilder};

use common::{assert_close, cam, diff, gpu, renderer, unit_box, upload, volume_from};

const SIZE: [u32; 2] = [96, 64];

/// Odd on every axis, with empty regions (so occupancy matters), a smooth shell and one
/// lone bright voxel.
fn odd_volume() -> ([u32; 3], Vec<u8>) {
    let dims = [45, 30, 21];
    let voxels = volume_from(dims, |i, j, k| {
        if (i, j, k) == (40, 3, 17) {
            return [255, 200, 90];
        }
        let p = DVec3::new(i as f64 / 44.0, j as f64 / 29.0, k as f64 / 20.0) - 0.45;
        let r = p.length();
        if !(0.15..0.4).contains(&r) {
            return [0, 0, 0];
        }
        let v = 1.0 - (r - 0.27).abs() / 0.13;
        [(200.0 * v) as u8, (120.0 * v * v) as u8, (60.0 * v) as u8]
    });
    (dims, voxels)
}

/// The levels and per-level occupancy as the upload builds them: level 0's slices fed in
/// order to the streaming builder, each finished slice folded into its level's occupancy.
fn streamed_levels(dims: [u32; 3], voxels: &[u8]) -> Vec<(Vec<u8>, Occupancy)> {
    let count = level_count(dims);
    let mut levels: Vec<(Vec<u8>, OccupancyBuilder)> = (0..count)
        .map(|k| (Vec::new(), OccupancyBuilder::new(level_dims(dims, k))))
        .collect();
    let mut mip = MipBuilder::new(dims, count);
    let slice = (dims[0] * dims[1] * 3) as usize;
    for (z, data) in (0..).zip(voxels.chunks_exact(slice)) {
        levels[0].0.extend_from_slice(data);
        levels[0].1.add_slice(z, data, 3);
        mip.add_slice(z, data, 3, |k, kz, rgba| {
            let (rgb, occ) = &mut levels[k as usize];
            occ.add_slice(kz, rgba, 4);
            rgb.extend(rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]));
        });
    }
    assert!(mip.is_complete());
    levels
        .into_iter()
        .map(|(rgb, occ)| (rgb, occ.finish()))
        .collect()
}

#[test]
fn issue_14_mip_levels_and_their_occupancy_match_the_whole_volume_reference() {
    let (dims, voxels) = odd_volume();
    let reference = mip_reference(dims, &voxels);
    assert_eq!(reference.len(), 4, "45 → 23 → 12 → 6 voxels");
    let streamed = streamed_levels(dims, &voxels);
    for (k, ((rdims, rvox), (svox, socc))) in reference.iter().zip(&streamed).enumerate() {
        assert_eq!(*rdims, level_dims(dims, k as u32));
        assert!(
            rvox == svox,
            "level {k}: streamed voxels differ from the reference"
        );
        assert_eq!(
            *socc,
            Occupancy::from_rgb(*rdims, rvox),
            "level {k}: occupancy differs from the reference level's"
        );
        if k == 0 {
            assert!(
                socc.empty_fraction() > 0.0,
                "level 0 has empty bricks to skip"
            );
        }
    }
}

#[test]
fn issue_14_a_one_voxel_feature_averages_into_each_level_and_marks_its_brick() {
    // Interior voxel: 255 / 8 → 32, 32 / 8 → 4, 4 / 8 → 1 (rounded to nearest).
    let dims = [64, 64, 64];
    let at = [37, 20, 9];
    let voxels = volume_from(dims, |i, j, k| {
        if [i, j, k] == at {
            [255, 0, 0]
        } else {
            [0, 0, 0]
        }
    });
    let streamed = streamed_levels(dims, &voxels);
    for (k, want) in [(1u32, 32u8), (2, 4), (3, 1)] {
        let d = level_dims(dims, k);
        let p = at.map(|a| a >> k);
        let (rgb, occ) = &streamed[k as usize];
        let idx = 3 * (p[0] + d[0] * (p[1] + d[1] * p[2])) as usize;
        assert_eq!(rgb[idx], want, "level {k} at {p:?}");
        assert_eq!(
            rgb.iter().map(|&v| u32::from(v)).sum::<u32>(),
            u32::from(want)
        );
        assert_eq!(
            occ.get(p.map(|c| c / BRICK)),
            want,
            "level {k}'s brick holds it"
        );
    }
    // At an odd edge the lone block averages only the voxels present: on [9, 8, 8] voxel
    // (8, 0, 0) shares its level-1 block with 2·2 voxels (x has one), 255 / 4 → 64.
    let dims = [9, 8, 8];
    let voxels = volume_from(dims, |i, j, k| {
        if (i, j, k) == (8, 0, 0) {
            [255, 255, 255]
        } else {
            [0, 0, 0]
        }
    });
    let levels = mip_reference(dims, &voxels);
    assert_eq!(levels[1].0, [5, 4, 4]);
    assert_eq!(&levels[1].1[3 * 4..3 * 5], &[64, 64, 64]);
}

#[test]
fn issue_14_each_gpu_level_renders_like_the_cpu_reference_of_that_level() {
    let (dims, voxels) = odd_volume();
    let vol = upload(dims, &voxels);
    let count = level_count(dims);
    assert_eq!(vol.levels.len(), count as usize);
    assert_eq!(vol.bytes, volume_bytes(dims));
    let reference = mip_reference(dims, &voxels);
    let target = OffscreenTarget::new(gpu(), SIZE).expect("a frame target");
    for method in [Method::Riemann, Method::Exact] {
        let settings = RenderSettings {
            method,
            intensity: 4.0,
            ..RenderSettings::default()
        };
        for (eye, name) in [([0.9, 0.6, 2.6], "outside"), ([0.1, -0.1, 0.2], "inside")] {
            let camera = cam(eye);
            for (k, (kdims, kvox)) in (0..count).zip(&reference) {
                assert_eq!(vol.levels[k as usize].dims, *kdims);
                let view = NebulaView::at_level(&camera, SIZE, &unit_box(), vol.dims, k, &settings);
                let g = target
                    .render(gpu(), renderer(), &[Draw { volume: &vol, view }])
                    .expect("render");
                let cpu = CpuVolume::new(*kdims, kvox.clone());
                let c = render_rgba8(SIZE, &[(view, &cpu)]);
                assert!(
                    common::mean_brightness(&c) > 1.0,
                    "level {k} shows something"
                );
                assert_close(&format!("lod-{method}-{name}-level{k}"), &g, &c);
            }
        }
    }
}

#[test]
fn issue_14_every_level_spans_level_0s_box() {
    // A flat field on odd dims: every level holds the same value (the edge rule invents no
    // darker voxels), so `exact`, which integrates it over the box, gives every level the
    // image of level 0 unless a level's box differed.
    let dims = [45, 30, 21];
    let voxels = volume_from(dims, |_, _, _| [90, 60, 30]);
    let vol = upload(dims, &voxels);
    let settings = RenderSettings {
        method: Method::Exact,
        ..RenderSettings::default()
    };
    let camera = cam([0.7, 0.5, 1.4]);
    let target = OffscreenTarget::new(gpu(), SIZE).expect("a frame target");
    let render = |k| {
        let view = NebulaView::at_level(&camera, SIZE, &unit_box(), vol.dims, k, &settings);
        let img = target
            .render(gpu(), renderer(), &[Draw { volume: &vol, view }])
            .expect("render");
        (view, img)
    };
    let (v0, full) = render(0);
    assert!(common::mean_brightness(&full) > 5.0);
    for k in 1..level_count(dims) {
        let (v, img) = render(k);
        assert_eq!(v.uniforms.half_extent, v0.uniforms.half_extent, "level {k}");
        assert_eq!(v.uniforms.camera_box, v0.uniforms.camera_box, "level {k}");
        assert_eq!(v.uniforms.dims, level_dims(dims, k));
        let d = diff(&img, &full);
        assert!(
            d.max <= 1,
            "level {k} differs from level 0 by {} / 255",
            d.max
        );
    }
}

#[test]
fn issue_14_a_volume_assembled_from_levels_in_memory_draws_its_nearest_level() {
    // What a coarse-first load does: upload the coarse levels from memory with one uniform
    // buffer, assemble a volume of only those, and draw the nearest resident level.
    let (dims, voxels) = odd_volume();
    let reference = mip_reference(dims, &voxels);
    let uniforms = GpuVolume::new_uniforms(gpu());
    let levels: Vec<GpuLevel> = [3u32, 2]
        .iter()
        .map(|&k| {
            let (kdims, kvox) = &reference[k as usize];
            GpuLevel::upload(gpu(), &renderer().volumes, &uniforms, k, *kdims, kvox)
                .expect("upload")
        })
        .collect();
    let vol = GpuVolume::assemble(dims, dims, 1, uniforms, levels);
    assert_eq!(
        vol.levels.iter().map(|l| l.level).collect::<Vec<_>>(),
        [2, 3]
    );
    assert_eq!(vol.nearest_level(0).level, 2, "the finest resident level");
    assert_eq!(vol.nearest_level(5).level, 3);
    assert_eq!(
        vol.bytes,
        volume_bytes(dims) - gpu_bytes(dims) - gpu_bytes(level_dims(dims, 1))
    );
    let settings = RenderSettings {
        intensity: 4.0,
        ..RenderSettings::default()
    };
    let camera = cam([0.9, 0.6, 2.6]);
    let view = NebulaView::at_level(&camera, SIZE, &unit_box(), dims, 2, &settings);
    let g = OffscreenTarget::new(gpu(), SIZE)
        .expect("a frame target")
        .render(gpu(), renderer(), &[Draw { volume: &vol, view }])
        .expect("render");
    let (kdims, kvox) = &reference[2];
    let c = render_rgba8(SIZE, &[(view, &CpuVolume::new(*kdims, kvox.clone()))]);
    assert!(common::mean_brightness(&c) > 1.0);
    assert_close("lod-assembled-level2", &g, &c);
}

#[test]
fn issue_14_frame_draws_sample_level_0_at_full_and_a_small_level_far_away_when_pixel_matched() {
    common::in_process_cache();
    let dir = std::env::temp_dir().join(format!("nebulon-lod-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let (dims, voxels) = odd_volume();
    nebulon::volume::format::write(&dir.join("n.vol"), dims, &voxels).expect("vol");
    let dsc = dir.join("n.dsc");
    let body = "Nebula \"N\" { Mesh \"n.vol\" Position [10 0 0] Radius 1 }";
    std::fs::write(&dsc, body).expect("dsc");
    let universe = Universe::load(&[dsc], Some(16)).expect("loads");
    let centre = DVec3::new(10.0, 0.0, 0.0);
    let level_from = |distance_ly: f64, lod: Lod| {
        let camera = Camera::look_at(
            centre + DVec3::new(0.0, 0.0, distance_ly),
            centre,
            DVec3::Y,
            45f64.to_radians(),
        );
        let mut headless = Headless::new(&universe, gpu(), SIZE).expect("headless frames");
        headless.move_to(&camera).expect("loads");
        let draws = universe.frame_draws(
            headless.residency(),
            &camera,
            SIZE,
            |_| RenderSettings::default(),
            lod,
        );
        assert_eq!(draws.len(), 1, "the nebula is drawn");
        draws[0].view.level
    };
    let coarsest = level_count(dims) - 1;
    // 45 voxels over 2 ly, its near face 59.5 ly away on 64 rows: about 17 voxels a pixel.
    assert_eq!(level_from(60.0, Lod::PixelMatched), coarsest);
    assert_eq!(level_from(60.0, Lod::Full), 0);
    assert_eq!(
        level_from(3.0, Lod::PixelMatched),
        0,
        "near, voxels are larger than pixels"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
