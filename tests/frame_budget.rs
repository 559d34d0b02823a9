//! Issue 14: the frame budget's volume layer against the direct path (`nebulon shot`'s).
//! A frame composited from the layer once refinement completes, and each refined tile on
//! the way, is the direct frame within 1/255; a scaled frame is not (so the comparison can
//! fail), and a scene cheap enough for scale 1 is exact at once. Issue 28: moving frames
//! too costly at the smallest scale march a coarser step, and the scene at rest still
//! refines to the direct frame.

mod common;

use glam::DVec3;
use nebulon::gpu::layer::BudgetedVolumes;
use nebulon::gpu::points::{PointKind, sprite};
use nebulon::gpu::target::OffscreenTarget;
use nebulon::gpu::{Draw, GpuVolume, Sprites};
use nebulon::raymarch::NebulaView;
use nebulon::view::budget::{LayerPlan, MAX_STEP_FACTOR, MIN_SCALE, TILE_SIZES_PX, tile_grid};
use nebulon::view::{Camera, NebulaPlacement, RenderSettings};

use common::{diff, gpu, renderer, unit_box, upload, volume_from};

/// 4 × 3 tiles, the last column and row partial.
const SIZE: [u32; 2] = [200, 130];

/// Two bright overlapping volumes (their sum clamps) and a sprite under them.
struct Scene {
    camera: Camera,
    volumes: Vec<(GpuVolume, NebulaPlacement)>,
}

impl Scene {
    fn new() -> Self {
        let dims = [24, 20, 16];
        let a = volume_from(dims, |i, j, k| {
            [(i * 10) as u8, (j * 12) as u8, ((i + k) * 6) as u8]
        });
        let b = volume_from(dims, |i, j, _| [200, (i * j) as u8, 90]);
        let mut shifted = unit_box();
        shifted.center_ly = DVec3::new(0.6, 0.3, -0.4);
        Self {
            camera: Camera::look_at(DVec3::new(0.4, 0.5, 3.2), DVec3::ZERO, DVec3::Y, 0.9),
            volumes: vec![(upload(dims, &a), unit_box()), (upload(dims, &b), shifted)],
        }
    }

    fn draws(&self, size: [u32; 2]) -> Vec<Draw<'_>> {
        self.draws_from(&self.camera, size)
    }

    fn draws_from(&self, camera: &Camera, size: [u32; 2]) -> Vec<Draw<'_>> {
        let settings = RenderSettings {
            intensity: 3.0,
            ..RenderSettings::default()
        };
        self.volumes
            .iter()
            .map(|(volume, placement)| Draw {
                volume,
                view: NebulaView::new(camera, size, placement, volume.dims, &settings),
            })
            .collect()
    }
}

#[test]
fn issue_14_a_refined_layer_equals_the_direct_frame() {
    let scene = Scene::new();
    let target = OffscreenTarget::new(gpu(), SIZE).expect("a frame target");
    let star = sprite(
        &scene.camera,
        SIZE[1],
        DVec3::new(0.2, 0.0, 0.5),
        0.3,
        PointKind::Nebula,
    )
    .expect("the sprite is in view");
    let sprites = Some(Sprites {
        camera: &scene.camera,
        size: SIZE,
        instances: std::slice::from_ref(&star),
        stars: &[],
        galaxy: None,
    });
    let draws = scene.draws(SIZE);
    let direct = target
        .render_with_sprites(gpu(), renderer(), &draws, sprites)
        .expect("direct frame");
    assert!(common::mean_brightness(&direct) > 20.0, "the scene shows");

    // A slow renderer: the coarsest scale, then one tile at a time.
    let mut budgeted = BudgetedVolumes::new(33.0);
    let frame = |budgeted: &mut BudgetedVolumes| {
        let layer = target
            .render_budgeted(
                gpu(),
                renderer(),
                budgeted,
                (&draws, |s| scene.draws(s)),
                sprites,
            )
            .expect("budgeted frame");
        budgeted.budget.observe(5000.0);
        (layer.plan, target.read_back(gpu()).expect("read back"))
    };
    let (plan, scaled) = frame(&mut budgeted);
    assert!(
        matches!(plan, LayerPlan::Scaled { scale, .. } if scale < 1.0),
        "{plan:?}"
    );
    assert!(
        diff(&scaled, &direct).max > 8,
        "a scaled frame is not the direct one"
    );

    let mut refining = 0;
    let mut tiles = None;
    loop {
        let (plan, img) = frame(&mut budgeted);
        let tile = budgeted.budget.tile_px();
        let [cols, rows] = tile_grid(SIZE, tile);
        let refined = match plan {
            LayerPlan::Refine { to, tile: t, .. } => {
                // One tile edge for the whole rest.
                assert_eq!(*tiles.get_or_insert(t), t);
                to
            }
            LayerPlan::Full => cols * rows,
            LayerPlan::Scaled { .. } => panic!("the scene rests"),
        };
        // Every refined tile is the direct frame already.
        for (x, y, p) in img.enumerate_pixels() {
            if (y / tile) * cols + x / tile < refined {
                let q = direct.get_pixel(x, y);
                let d = (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap_or(0);
                assert!(d <= 1, "pixel {x},{y} of a refined tile: {p:?} vs {q:?}");
            }
        }
        if plan == LayerPlan::Full {
            let d = diff(&img, &direct);
            assert!(d.max <= 1, "refined frame vs direct: max {} / 255", d.max);
            break;
        }
        refining += 1;
        assert!(refining <= cols * rows, "refinement does not finish");
    }
    // No tile fits 33 ms on a renderer that takes 5 s a frame: the smallest, one a frame
    // where the boxes are (the empty tiles around them cost nothing).
    let smallest = TILE_SIZES_PX[TILE_SIZES_PX.len() - 1];
    assert_eq!(tiles, Some(smallest));
    assert!(
        refining > 1,
        "the slow renderer refines over several frames"
    );
    assert!(budgeted.status().complete());
}

#[test]
fn issue_14_a_cheap_scene_is_drawn_at_full_resolution_and_exact() {
    let scene = Scene::new();
    let target = OffscreenTarget::new(gpu(), SIZE).expect("a frame target");
    let draws = scene.draws(SIZE);
    let direct = target.render(gpu(), renderer(), &draws).expect("direct");
    let mut budgeted = BudgetedVolumes::new(33.0);
    // One frame of the scene at rest.
    let still_frame = |budgeted: &mut BudgetedVolumes| {
        target
            .render_budgeted(
                gpu(),
                renderer(),
                budgeted,
                (&draws, |s| scene.draws(s)),
                None,
            )
            .expect("frame")
    };
    // A fast renderer (1 ms a frame) while the camera moves.
    for i in 0..6 {
        let mut camera = scene.camera;
        camera.position_ly.x += 0.01 * f64::from(i + 1);
        let draws = scene.draws_from(&camera, SIZE);
        let scaled = |s| scene.draws_from(&camera, s);
        target
            .render_budgeted(gpu(), renderer(), &mut budgeted, (&draws, scaled), None)
            .expect("frame");
        budgeted.budget.observe(1.0);
    }
    let layer = still_frame(&mut budgeted);
    assert_eq!(
        layer.plan,
        LayerPlan::Scaled {
            scale: 1.0,
            size: SIZE,
            step_factor: 1
        }
    );
    assert!(budgeted.status().complete());
    let img = target.read_back(gpu()).expect("read back");
    assert!(diff(&img, &direct).max <= 1);
    // The next frame of the same scene only composites, and is still exact.
    let layer = still_frame(&mut budgeted);
    assert_eq!(layer.plan, LayerPlan::Full);
    assert!(diff(&target.read_back(gpu()).expect("read"), &direct).max <= 1);
}

#[test]
fn issue_28_after_coarse_steps_the_resting_scene_is_still_exact() {
    let scene = Scene::new();
    let target = OffscreenTarget::new(gpu(), SIZE).expect("a frame target");
    let draws = scene.draws(SIZE);
    let direct = target.render(gpu(), renderer(), &draws).expect("direct");
    let mut budgeted = BudgetedVolumes::new(33.0);
    // A very slow renderer (5 s a frame) while the camera moves: past the first
    // (uncalibrated) frame, the smallest scale and the coarsest step.
    for i in 0..4 {
        let mut camera = scene.camera;
        camera.position_ly.x += 0.01 * f64::from(i + 1);
        let draws = scene.draws_from(&camera, SIZE);
        let scaled = |s| scene.draws_from(&camera, s);
        let layer = target
            .render_budgeted(gpu(), renderer(), &mut budgeted, (&draws, scaled), None)
            .expect("frame");
        budgeted.budget.observe(5000.0);
        if i > 0 {
            assert!(
                matches!(layer.plan, LayerPlan::Scaled { scale, step_factor, .. }
                    if (scale - MIN_SCALE).abs() < 1e-12 && step_factor == MAX_STEP_FACTOR),
                "{:?}",
                layer.plan
            );
            let line = budgeted.status().line();
            assert!(
                line.ends_with(&format!("step ×{MAX_STEP_FACTOR}")),
                "{line}"
            );
        }
    }
    // At rest: the true step, tile after tile, until the frame is the direct one.
    let mut frames = 0;
    loop {
        let layer = target
            .render_budgeted(
                gpu(),
                renderer(),
                &mut budgeted,
                (&draws, |s| scene.draws(s)),
                None,
            )
            .expect("frame");
        budgeted.budget.observe(5000.0);
        frames += 1;
        if frames == 1 {
            // The first frame of the resting scene is a new scene: scaled, coarse.
            assert_eq!(layer.plan.step_factor(), MAX_STEP_FACTOR);
            continue;
        }
        assert!(
            matches!(layer.plan, LayerPlan::Refine { .. } | LayerPlan::Full),
            "{:?}",
            layer.plan
        );
        if layer.plan == LayerPlan::Full {
            break;
        }
        let [cols, rows] = tile_grid(SIZE, budgeted.budget.tile_px());
        assert!(frames < cols * rows + 3, "refinement does not finish");
    }
    let d = diff(&target.read_back(gpu()).expect("read"), &direct);
    assert!(
        d.max <= 1,
        "refined after coarse steps vs direct: max {} / 255",
        d.max
    );
    assert_eq!(budgeted.status().line(), "budget 33 ms · full");
}
