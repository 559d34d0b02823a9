//! Issue 22: point stars on the GPU (`shaders/stars.wgsl`) against the CPU reference of
//! that shader (`view::starlight::cpu`), on the shared lavapipe context: bright, faint,
//! below the limit, at the image's edges, behind the camera, overlapping; the floating
//! origin (a star 2·10⁹ ly away against one 100 ly away); the camera at a star; stars
//! under a deep-sky sprite; and a reviewed golden of a synthetic star field.

mod common;

use glam::DVec3;
use nebulon::gpu::points::{PointKind, sprite};
use nebulon::gpu::target::OffscreenTarget;
use nebulon::gpu::{FrameRenderer, Sprites};
use nebulon::view::Camera;
use nebulon::view::starlight::{
    StarInstance, StarLight, StarView, TEN_PARSECS_LY, cpu, star_color, star_look,
};

use common::{assert_close, check_golden, diff, gpu, renderer};

const SIZE: [u32; 2] = [320, 240];

fn camera() -> Camera {
    Camera::look_at(
        DVec3::new(12.0, -3.0, 40.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::Y,
        45f64.to_radians(),
    )
}

/// The GPU frame of `stars` (and deep-sky `sprites`) seen by `camera`.
fn render(
    camera: &Camera,
    stars: &[StarInstance],
    sprites: &[nebulon::gpu::points::PointInstance],
) -> image::RgbaImage {
    // A renderer holds one frame's instances until that frame is submitted (the window
    // and `shot` draw one frame at a time); the tests run in parallel threads, so they
    // take turns with the shared renderer.
    static ONE_FRAME_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn = ONE_FRAME_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    OffscreenTarget::new(gpu(), SIZE)
        .expect("a frame target")
        .render_with_sprites(
            gpu(),
            renderer(),
            &[],
            Some(Sprites {
                camera,
                size: SIZE,
                instances: sprites,
                stars,
                galaxy: None,
            }),
        )
        .expect("render")
}

fn reference(camera: &Camera, stars: &[StarInstance]) -> image::RgbaImage {
    cpu::render_rgba8(&camera.projection(SIZE), stars)
}

/// The universe position `distance_ly` away through the centre of pixel (i, j).
fn through_pixel(camera: &Camera, (i, j): (f64, f64), distance_ly: f64) -> DVec3 {
    camera.position_ly + camera.pixel_dir(SIZE, i, j) * distance_ly
}

/// The absolute magnitude that looks like `app_mag` from `distance_ly` (SPEC §1.3).
fn abs_mag_for(app_mag: f64, distance_ly: f64) -> f64 {
    app_mag - 5.0 * (distance_ly / TEN_PARSECS_LY).log10()
}

fn lit_pixels(img: &image::RgbaImage) -> usize {
    img.pixels()
        .filter(|p| p[0] > 0 || p[1] > 0 || p[2] > 0)
        .count()
}

#[test]
fn issue_22_stars_match_the_cpu_reference() {
    let cam = camera();
    let view = StarView::new(&cam, SIZE, StarLight::default());
    let at = |ij, m: f64, t: f32| view.star(through_pixel(&cam, ij, 80.0), abs_mag_for(m, 80.0), t);
    let faint = at((60.0, 40.0), 5.0, 5800.0).expect("a magnitude-5 star is visible");
    let mut stars = vec![
        at((160.3, 120.7), -1.5, 9600.0).expect("bright"),
        faint,
        // At the edges, partly outside.
        at((0.2, 100.0), 2.0, 4000.0).expect("left edge"),
        at((319.6, 5.3), 1.0, 15000.0).expect("top right corner"),
        // Outside the image, but its glare reaches in.
        at((-10.0, 200.0), -1.0, 3000.0).expect("glare reaching in"),
        // Two overlapping bright stars: their sum clamps.
        at((250.0, 180.0), 0.0, 3000.0).expect("overlap a"),
        at((252.0, 181.0), 0.0, 20000.0).expect("overlap b"),
    ];
    assert_eq!(at((100.0, 100.0), 7.0, 5800.0), None, "below the limit");
    assert_eq!(at((100.0, 100.0), 6.5, 5800.0), None, "at the limit");
    let behind = 2.0 * cam.position_ly - through_pixel(&cam, (100.0, 100.0), 80.0);
    assert_eq!(view.star(behind, -5.0, 5800.0), None, "behind the camera");

    let gpu_img = render(&cam, &stars, &[]);
    assert_close("issue_22_stars", &gpu_img, &reference(&cam, &stars));

    // A star behind the camera handed to the GPU anyway draws nothing there either.
    let mut flipped = stars[0];
    for c in &mut flipped.direction_core[..3] {
        *c = -*c;
    }
    stars.push(flipped);
    let with_flipped = render(&cam, &stars, &[]);
    assert_eq!(
        diff(&with_flipped, &gpu_img).max,
        0,
        "a star behind the camera drew"
    );

    // Independent checks of what the reference says: the faint star's centre is its
    // brightness (6.5 − 5) / 6 = 0.25 times its colour; the bright one saturates.
    let colour = star_color(5800.0);
    let want = colour.map(|c| (255.0 * 0.25 * c).round() as u8);
    assert_eq!(gpu_img.get_pixel(60, 40).0[..3], want);
    assert!(gpu_img.get_pixel(160, 120).0[..3].iter().all(|&c| c == 255));
    assert!(
        gpu_img.get_pixel(251, 180).0[..3].contains(&255),
        "the overlap clamps"
    );
    assert!(gpu_img.get_pixel(0, 100)[0] > 100, "the left-edge star");
    assert!(gpu_img.get_pixel(0, 200)[0] > 0, "the glare from outside");
}

#[test]
fn issue_22_a_star_2e9_ly_away_draws_like_one_100_ly_away() {
    let cam = camera();
    let view = StarView::new(&cam, SIZE, StarLight::default());
    let ij = (100.4, 77.9);
    let star_at = |d: f64| {
        view.star(through_pixel(&cam, ij, d), abs_mag_for(-0.5, d), 7000.0)
            .expect("visible")
    };
    let near = render(&cam, &[star_at(100.0)], &[]);
    let far = render(&cam, &[star_at(2e9)], &[]);
    assert!(lit_pixels(&near) > 100, "the star has a glare");
    assert_eq!(diff(&near, &far).max, 0, "2e9 ly against 100 ly");
    assert_eq!(near, far);

    // The same relative pose with the camera itself 2e9 ly from the origin.
    let offset = DVec3::new(2e9, -1.3e9, 7e8);
    let mut cam_far = cam;
    cam_far.position_ly += offset;
    let view_far = StarView::new(&cam_far, SIZE, StarLight::default());
    let pos = through_pixel(&cam, ij, 100.0) + offset;
    let star = view_far
        .star(pos, abs_mag_for(-0.5, 100.0), 7000.0)
        .expect("visible");
    let moved = render(&cam_far, &[star], &[]);
    assert!(
        diff(&near, &moved).max <= 1,
        "camera 2e9 ly from the origin"
    );
}

#[test]
fn issue_22_camera_at_a_star_is_finite_and_no_full_screen_glare() {
    let cam = camera();
    let view = StarView::new(&cam, SIZE, StarLight::default());
    // Exactly at the camera: no direction, not drawn.
    assert_eq!(view.star(cam.position_ly, 4.83, 5800.0), None);
    assert_eq!(view.star(cam.position_ly, -30.0, 5800.0), None);
    // A hair in front of it, as bright as a star can be.
    let star = view
        .star(cam.position_ly + cam.forward() * 1e-12, -30.0, 5800.0)
        .expect("just ahead");
    let values = star
        .direction_core
        .iter()
        .chain(&star.colour)
        .chain(&star.glare);
    assert!(values.clone().all(|v| v.is_finite()), "{star:?}");
    // An instance with no direction at all (zero vector) is collapsed by the shader.
    let look = star_look(-40.0, view.light()).expect("bright");
    let no_direction = StarInstance::new(DVec3::ZERO, look, [1.0; 3]);
    let stars = [star, no_direction];
    let img = render(&cam, &stars, &[]);
    assert_close("issue_22_camera_at_star", &img, &reference(&cam, &stars));
    let lit = lit_pixels(&img) as f64 / f64::from(SIZE[0] * SIZE[1]);
    assert!(lit < 0.2, "{:.0} % of the screen lit", lit * 100.0);
    assert!(lit > 0.01, "the star is drawn");
    for (x, y) in [
        (0, 0),
        (SIZE[0] - 1, 0),
        (0, SIZE[1] - 1),
        (SIZE[0] - 1, SIZE[1] - 1),
    ] {
        assert_eq!(img.get_pixel(x, y).0, [0, 0, 0, 255], "corner {x}, {y}");
    }
}

#[test]
fn issue_22_deep_sky_sprites_add_on_top_of_stars() {
    let cam = camera();
    let view = StarView::new(&cam, SIZE, StarLight::default());
    let pos = through_pixel(&cam, (200.0, 60.0), 80.0);
    let star = view
        .star(pos, abs_mag_for(1.5, 80.0), 4500.0)
        .expect("visible");
    let nebula = sprite(&cam, SIZE[1], pos, 3.0, PointKind::Nebula).expect("in view");
    let both = render(&cam, &[star], &[nebula]);
    let star_only = render(&cam, &[star], &[]);
    let sprite_only = render(&cam, &[], &[nebula]);
    for ((b, s), n) in both
        .pixels()
        .zip(star_only.pixels())
        .zip(sprite_only.pixels())
    {
        for c in 0..3 {
            let sum = (u16::from(s[c]) + u16::from(n[c])).min(255);
            assert!(
                u16::from(b[c]).abs_diff(sum) <= 1,
                "{b:?} against {s:?} + {n:?}"
            );
        }
    }
    assert!(lit_pixels(&star_only) > 0 && lit_pixels(&sprite_only) > 0);
}

#[test]
fn issue_22_no_stars_builds_no_star_pipeline() {
    let fresh = FrameRenderer::new(gpu());
    let cam = camera();
    let img = OffscreenTarget::new(gpu(), [32, 24])
        .expect("a frame target")
        .render_with_sprites(
            gpu(),
            &fresh,
            &[],
            Some(Sprites {
                camera: &cam,
                size: [32, 24],
                instances: &[],
                stars: &[],
                galaxy: None,
            }),
        )
        .expect("render");
    assert_eq!(fresh.stars.pipelines_built(), 0);
    assert!(img.pixels().all(|p| p.0 == [0, 0, 0, 255]));
}

/// 50 stars of magnitudes −1 … 7 and temperatures 2500 K … 30 000 K at fixed
/// pseudo-random pixels (a linear congruential sequence, so the field never changes).
fn star_field(cam: &Camera) -> Vec<StarInstance> {
    let view = StarView::new(cam, SIZE, StarLight::default());
    let temperatures = [
        2500.0, 3500.0, 4500.0, 5800.0, 7500.0, 10000.0, 15000.0, 30000.0,
    ];
    let mut seed: u32 = 22;
    let mut next = move || {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        f64::from(seed >> 8) / f64::from(1u32 << 24)
    };
    (0..50)
        .filter_map(|k| {
            let ij = (next() * 320.0, next() * 240.0);
            let m = -1.0 + 8.0 * f64::from(k) / 49.0;
            let d = 10.0 + 90.0 * next();
            view.star(
                through_pixel(cam, ij, d),
                abs_mag_for(m, d),
                temperatures[k as usize % 8],
            )
        })
        .collect()
}

#[test]
fn issue_22_golden_star_field() {
    let cam = camera();
    let stars = star_field(&cam);
    // Magnitudes at or past 6.5 (the last four) are not drawn: 46 of the 50 are.
    assert_eq!(stars.len(), 46);
    let img = render(&cam, &stars, &[]);
    assert_close("issue_22_star_field", &img, &reference(&cam, &stars));
    check_golden("stars-field", &img).unwrap_or_else(|e| panic!("{e}"));
}
