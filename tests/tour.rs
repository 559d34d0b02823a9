//! Camera tours and flights: the format's errors, Celestia's goto distance, smooth joins
//! between steps, determinism, degenerate inputs and the bundled tours.

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use nebulon::flight;
use nebulon::tour::{Timeline, Tour, TourError, TourFrame, TourSettings, TourWorld};
use nebulon::view::{Camera, Method};

const FPS: f64 = 240.0;

/// Objects by name, matched case-insensitively as the catalogs do.
struct FakeWorld {
    objects: Vec<(String, DVec3, f64)>,
}

impl TourWorld for FakeWorld {
    fn lookup(&self, name: &str) -> Option<(DVec3, f64)> {
        self.objects
            .iter()
            .find(|(n, _, _)| n.eq_ignore_ascii_case(name))
            .map(|&(_, c, r)| (c, r))
    }
}

impl FakeWorld {
    fn new(objects: &[(&str, DVec3, f64)], offset: DVec3) -> Self {
        Self {
            objects: objects
                .iter()
                .map(|&(n, c, r)| (n.to_owned(), c + offset, r))
                .collect(),
        }
    }
}

/// A few made-up objects: one at 10 ly, one thousands of ly away, one straight above the
/// origin.
fn small_world(offset: DVec3) -> FakeWorld {
    FakeWorld::new(
        &[
            ("Alpha", DVec3::new(10.0, 0.0, -3.0), 1.0),
            ("Beta", DVec3::new(-300.0, 2900.0, -400.0), 0.5),
            ("Above", DVec3::new(0.0, 5.0, 0.0), 0.2),
        ],
        offset,
    )
}

/// The eight demo nebulae of `catalogs/nebulae.dsc`, placed with SPEC §2's formula.
fn demo_nebulae() -> Vec<(&'static str, DVec3, f64)> {
    let eps = 23.4392911f64.to_radians();
    let place = |ra_h: f64, dec_deg: f64, d: f64| {
        let (a, de) = ((ra_h * 15.0).to_radians(), dec_deg.to_radians());
        DVec3::new(
            d * de.cos() * a.cos(),
            d * (eps.cos() * de.sin() - eps.sin() * de.cos() * a.sin()),
            -d * (eps.sin() * de.sin() + eps.cos() * de.cos() * a.sin()),
        )
    };
    vec![
        ("Calabash Nebula", place(7.7047, -14.7139, 5000.0), 0.7),
        ("Red Rectangle", place(6.3328, -10.6375, 2300.0), 0.35),
        ("M2-9", place(17.0938, -10.1423, 2100.0), 0.7),
        ("Mz 3", place(16.2871, -51.9861, 8000.0), 1.0),
        ("NGC 6302", place(17.2289, -37.1044, 3100.0), 1.6),
        ("Cat's Eye Nebula", place(17.9759, 66.6331, 3300.0), 0.2),
        ("NGC 6826", place(19.7467, 50.5250, 2000.0), 0.2),
        ("NGC 7009", place(21.0697, -11.3633, 3000.0), 0.4),
    ]
}

fn demo_world() -> FakeWorld {
    FakeWorld::new(&demo_nebulae(), DVec3::ZERO)
}

fn start_camera(offset: DVec3) -> Camera {
    Camera::look_at(offset, offset + DVec3::NEG_Z, DVec3::Y, 45f64.to_radians())
}

fn parse(text: &str) -> Tour {
    Tour::parse(text, Path::new("test.tour")).unwrap_or_else(|errors| {
        let shown: Vec<String> = errors.iter().map(ToString::to_string).collect();
        panic!("tour does not parse:\n{}", shown.join("\n"))
    })
}

fn compile_with(text: &str, world: &FakeWorld, start: Camera) -> Timeline {
    Timeline::compile(&parse(text), world, start, TourSettings::default()).unwrap_or_else(
        |errors| {
            let shown: Vec<String> = errors.iter().map(ToString::to_string).collect();
            panic!("tour does not compile:\n{}", shown.join("\n"))
        },
    )
}

fn compile(text: &str) -> Timeline {
    compile_with(text, &small_world(DVec3::ZERO), start_camera(DVec3::ZERO))
}

/// A movie's frames, as `nebulon tour` renders them.
fn frames(timeline: &Timeline, fps: f64) -> Vec<TourFrame> {
    (0..timeline.frame_count(fps))
        .map(|i| timeline.at(i as f64 / fps))
        .collect()
}

/// The angle between two directions, accurate near 0 (where `acos` of the dot is not).
fn angle_between(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// The worst change of velocity from one frame to the next, relative to the fastest
/// speed within half a second around it. Smooth motion stays near 0; a kink (velocity
/// that changes abruptly) or a jump (a one-frame velocity spike) gives about 1.
/// `noise` is the velocity that rounding alone can fake (a few ulps of the position per
/// frame): changes that small are not kinks, and motion slower than that is rest.
fn worst_kink(velocities: &[DVec3], noise: f64) -> (f64, usize) {
    let window = (FPS / 2.0) as usize;
    let mut worst = (0.0, 0);
    for i in 0..velocities.len().saturating_sub(1) {
        let (lo, hi) = (
            i.saturating_sub(window),
            (i + window + 2).min(velocities.len()),
        );
        let scale = velocities[lo..hi]
            .iter()
            .map(|v| v.length())
            .fold(0.0, f64::max);
        if scale <= 8.0 * noise {
            continue;
        }
        let kink = ((velocities[i + 1] - velocities[i]).length() - 2.0 * noise).max(0.0) / scale;
        if kink > worst.0 {
            worst = (kink, i);
        }
    }
    worst
}

/// Rounding's share of a finite-difference velocity for positions up to `magnitude`.
fn rounding_noise(magnitude: f64) -> f64 {
    8.0 * magnitude.max(1.0) * f64::EPSILON * FPS
}

fn linear_velocities(frames: &[TourFrame]) -> Vec<DVec3> {
    frames
        .windows(2)
        .map(|w| (w[1].camera.position_ly - w[0].camera.position_ly) * FPS)
        .collect()
}

fn angular_velocities(frames: &[TourFrame]) -> Vec<DVec3> {
    frames
        .windows(2)
        .map(|w| {
            let mut q = w[1].camera.orientation * w[0].camera.orientation.inverse();
            if q.w < 0.0 {
                q = -q;
            }
            q.to_scaled_axis() * FPS
        })
        .collect()
}

fn assert_finite(frame: &TourFrame, what: &str) {
    let c = &frame.camera;
    assert!(
        c.position_ly.is_finite() && c.orientation.is_finite() && c.fov_y_rad.is_finite(),
        "{what}: {c:?}"
    );
    assert!(c.orientation.is_normalized(), "{what}: {c:?}");
    assert!(frame.settings.intensity.is_finite(), "{what}");
}

// ---------------------------------------------------------------------------------------
// Parsing

#[test]
fn parse_errors_are_located_and_all_reported() {
    // (line, where the error points: a substring of the line or "$" for its end, what the
    // message must say). Valid lines, comments and blanks sit in between.
    let cases: &[(&str, &str, &str)] = &[
        ("fly \"M2-9\"", "fly", "unknown command `fly`"),
        ("select \"M2-9", "\"M2-9", "unterminated name"),
        ("select M2-9", "M2-9", "double quotes"),
        ("goto distance 12pc", "pc", "unknown unit `pc`"),
        ("wait 5 deg", "deg", "expected `s`"),
        ("goto duration 2 duration 3", "duration 3", "given twice"),
        ("rotate axis 0 1 0 angle 90", "$", "missing `duration T`"),
        (
            "orbit axis 0 0 0 angle 5 duration 1",
            "0 0 0",
            "axis must not be zero",
        ),
        ("wait -1", "-1", "must be ≥ 0"),
        ("set method simpson", "simpson", "expected one of riemann"),
        (
            "rotate axis 1, 0, 0 angle 5 duration 1",
            ",",
            "unexpected character `,`",
        ),
        (
            "move velocity 0 0 duration 2",
            "duration",
            "the Z component",
        ),
        (
            "set colour 3",
            "colour",
            "expected `intensity`, `step` or `method`",
        ),
        (
            "goto distance 2 radii duration 5 now",
            "now",
            "or end of line",
        ),
        ("wait 1e999", "1e999", "out of range"),
        ("select \"Cat\\q\"", "\\q", "unknown escape"),
        ("set intensity bright", "bright", "expected an intensity"),
        ("123", "123", "expected a command"),
        ("goto distance -3", "-3", "distance must be ≥ 0"),
        ("center duration 1 deg", "deg", "not a unit of a duration"),
        (
            "move velocity 0 0 1 deg duration 2",
            "deg",
            "not a unit of a velocity",
        ),
    ];
    let mut text = String::new();
    let mut expected = Vec::new();
    for (i, (line, at, message)) in cases.iter().enumerate() {
        // A valid command and a comment before each mistake, so line numbers are tested.
        text.push_str("wait 1 # fine\n");
        if i % 3 == 0 {
            text.push('\n');
        }
        text.push_str(line);
        text.push('\n');
        let line_no = text.lines().count();
        let col = if *at == "$" {
            line.chars().count() + 1
        } else {
            line[..line.find(at).expect("case names its own text")]
                .chars()
                .count()
                + 1
        };
        expected.push((line_no, col, *message));
    }
    let errors = Tour::parse(&text, Path::new("bad.tour")).expect_err("every case is wrong");
    let shown: Vec<String> = errors.iter().map(ToString::to_string).collect();
    assert_eq!(errors.len(), expected.len(), "{}", shown.join("\n"));
    for ((error, shown), (line, col, message)) in errors.iter().zip(&shown).zip(&expected) {
        assert_eq!(error.location(), Some((*line, *col)), "{shown}");
        assert!(
            shown.starts_with(&format!("bad.tour:{line}:{col}: ")),
            "{shown}"
        );
        assert!(shown.contains(message), "{shown} should say {message:?}");
        assert!(matches!(error, TourError::Syntax { .. }));
    }
}

#[test]
fn compile_errors_are_located_without_cascades() {
    let text = "goto\n\
                select \"Nowhere\"\n\
                goto duration 2   # the unknown name is reported once, not again here\n\
                orbit axis 0 1 0 angle 90 duration 3\n\
                select \"alpha\"\n\
                goto\n";
    let tour = parse(text);
    let errors = Timeline::compile(
        &tour,
        &small_world(DVec3::ZERO),
        start_camera(DVec3::ZERO),
        TourSettings::default(),
    )
    .expect_err("unknown name");
    let shown: Vec<String> = errors.iter().map(ToString::to_string).collect();
    assert_eq!(errors.len(), 2, "{}", shown.join("\n"));
    assert!(matches!(
        errors[0],
        TourError::NoSelection {
            line: 1,
            col: 1,
            ..
        }
    ));
    assert_eq!(
        shown[0],
        "test.tour:1:1: `goto` needs a selection; put `select \"NAME\"` before it"
    );
    assert!(
        matches!(&errors[1], TourError::UnknownObject { line: 2, col: 8, name, .. } if name == "Nowhere")
    );

    // A velocity in radii needs a selection too; one in ly does not.
    let tour = parse("move velocity 0 0 1 duration 1\nmove velocity 0 0 1 radii/s duration 1");
    let errors = Timeline::compile(
        &tour,
        &small_world(DVec3::ZERO),
        start_camera(DVec3::ZERO),
        TourSettings::default(),
    )
    .expect_err("radii without a selection");
    assert_eq!(errors.len(), 1);
    assert_eq!(errors[0].location(), Some((2, 1)));
}

#[test]
fn missing_file_is_a_read_error() {
    let path = Path::new("/nonexistent/nebulon/nothing.tour");
    let errors = Tour::load(path).expect_err("no such file");
    assert_eq!(errors.len(), 1);
    assert!(matches!(errors[0], TourError::Read { .. }));
    assert!(
        errors[0]
            .to_string()
            .starts_with("/nonexistent/nebulon/nothing.tour: ")
    );
}

#[test]
fn the_format_example_in_the_docs_parses_and_runs() {
    let source = include_str!("../src/tour/mod.rs");
    let example: Vec<&str> = source
        .lines()
        .skip_while(|l| l.trim() != "//! ## Example")
        .skip_while(|l| l.trim() != "//! ```text")
        .skip(1)
        .take_while(|l| l.trim() != "//! ```")
        .map(|l| {
            l.strip_prefix("//! ")
                .unwrap_or(l.trim_start_matches("//!"))
        })
        .collect();
    assert!(example.len() > 10, "example not found in the module docs");
    let text = example.join("\n");
    let tour = parse(&text);
    assert!(tour.warnings().is_empty(), "{:?}", tour.warnings());
    let world = FakeWorld::new(
        &[
            ("Cat's Eye Nebula", DVec3::new(-8.3, 3300.0, -4.2), 0.2),
            ("NGC 6826", DVec3::new(561.4, 1870.2, 432.6), 0.2),
        ],
        DVec3::ZERO,
    );
    let timeline = compile_with(&text, &world, start_camera(DVec3::ZERO));
    assert!(timeline.warnings().is_empty(), "{:?}", timeline.warnings());
    let end = timeline.at(timeline.duration_secs());
    assert_eq!(end.selection.as_deref(), Some("NGC 6826"));
    assert_eq!(end.settings.method, Method::Exact);
    assert_eq!(end.settings.step, None);
    assert!((end.settings.intensity - 4.0).abs() < 1e-6);
    for frame in frames(&timeline, 10.0) {
        assert_finite(&frame, "docs example");
    }
}

#[test]
fn words_are_case_insensitive_and_units_optional() {
    let a = parse("SELECT \"Alpha\"\nGoTo Distance 3 RADII Duration 2S\nWait 1");
    let b = parse("select \"Alpha\"\ngoto duration 2 distance 3radii\nwait 1 s");
    let commands = |t: &Tour| {
        t.steps()
            .iter()
            .map(|s| s.command.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(commands(&a), commands(&b));
    let deg = parse("rotate axis 0 1 0 angle 90 duration 1");
    let rad = parse("rotate axis 0 1 0 angle 1.5707963267948966 rad duration 1");
    assert_eq!(commands(&deg), commands(&rad));
}

// ---------------------------------------------------------------------------------------
// Goto, centre, rotate, orbit, move, wait

/// Celestia's getOrbitDistance, written out independently of `flight::goto_distance`.
fn celestia_orbit_distance(current: f64, radius: f64) -> f64 {
    let preferred = 5.0 * radius;
    let wanted = if current > preferred * 10.0 {
        preferred
    } else {
        current * 0.1
    };
    wanted.max(1.01 * radius)
}

#[test]
fn goto_ends_at_celestias_distance_looking_at_the_object() {
    let center = DVec3::new(10.0, 0.0, -3.0);
    let radius = 1.0;
    // From afar (5 radii), from closer than 50 radii (10× closer), and from just outside
    // (clamped to 1.01 radii).
    for (from_distance, branch) in [(3000.0, 5.0), (30.0, 3.0), (4.0, 1.01)] {
        let expected = celestia_orbit_distance(from_distance, radius);
        assert_eq!(expected, branch);
        assert_eq!(flight::goto_distance(from_distance, radius), expected);
        let eye = center + DVec3::new(1.0, 2.0, 2.0).normalize() * from_distance;
        let start = Camera::look_at(eye, eye + DVec3::X, DVec3::Y, 0.8);
        let timeline = compile_with("select \"Alpha\"\ngoto", &small_world(DVec3::ZERO), start);
        assert_eq!(timeline.duration_secs(), 5.0);
        let end = timeline.at(5.0).camera;
        let d = (end.position_ly - center).length();
        assert!(
            (d - expected).abs() < 1e-12 * from_distance,
            "{d} vs {expected}"
        );
        assert!(angle_between(end.forward(), center - end.position_ly) < 1e-12);
        // On the line from the centre towards where the camera was.
        assert!(angle_between(end.position_ly - center, eye - center) < 1e-12);
        assert_eq!(end.fov_y_rad, 0.8);
        assert!(
            timeline.at(4.9).camera != end,
            "still flying before the end"
        );
    }
    // Explicit distances.
    for (text, expected) in [
        ("select \"Alpha\"\ngoto distance 12 radii duration 3", 12.0),
        ("select \"Beta\"\ngoto distance 2.6 radii duration 3", 1.3),
        ("select \"Alpha\"\ngoto distance 7 ly duration 3", 7.0),
        ("select \"Alpha\"\ngoto distance 7 duration 3", 7.0),
    ] {
        let timeline = compile(text);
        assert_eq!(timeline.duration_secs(), 3.0);
        let frame = timeline.at(3.0);
        let world = small_world(DVec3::ZERO);
        let (c, _) = world
            .lookup(frame.selection.as_deref().expect("selected"))
            .expect("known");
        let d = (frame.camera.position_ly - c).length();
        assert!((d - expected).abs() < 1e-9, "{text}: {d}");
        assert!(angle_between(frame.camera.forward(), c - frame.camera.position_ly) < 1e-9);
    }
}

#[test]
fn goto_distance_is_geometric_in_time() {
    // 2000 ly to 2 ly: half way in time is half way in decades.
    let world = FakeWorld::new(&[("Far", DVec3::new(0.0, 0.0, -2000.0), 0.4)], DVec3::ZERO);
    let timeline = compile_with(
        "select \"Far\"\ngoto distance 2 duration 10",
        &world,
        start_camera(DVec3::ZERO),
    );
    let c = DVec3::new(0.0, 0.0, -2000.0);
    let d = |t: f64| (timeline.at(t).camera.position_ly - c).length();
    assert!((d(5.0) - 63.245_553_203_367_59).abs() < 1e-9, "{}", d(5.0));
    // Symmetric in log distance about the middle.
    let (a, b) = (d(2.0), d(8.0));
    assert!(((a * b).sqrt() - d(5.0)).abs() < 1e-9);
}

#[test]
fn center_turns_in_place_in_half_a_second() {
    let timeline = compile("select \"Beta\"\ncenter");
    assert_eq!(timeline.duration_secs(), 0.5);
    let end = timeline.at(0.5).camera;
    assert_eq!(end.position_ly, DVec3::ZERO);
    let beta = DVec3::new(-300.0, 2900.0, -400.0);
    assert!(angle_between(end.forward(), beta) < 1e-12);
    // The up stays as upright as it can: no roll about the view line is added.
    assert!(end.right().y.abs() < 1e-12);
}

#[test]
fn rotate_90_about_view_y_turns_forward_by_90() {
    let timeline = compile("rotate axis 0 1 0 angle 90 duration 2");
    let start = start_camera(DVec3::ZERO);
    let end = timeline.at(2.0).camera;
    assert!((angle_between(start.forward(), end.forward()) - 90f64.to_radians()).abs() < 1e-12);
    // Right-hand rule about +y: the view turns to the left.
    assert!((end.forward() - -start.right()).length() < 1e-12);
    assert!((end.up() - start.up()).length() < 1e-12);
    assert_eq!(end.position_ly, start.position_ly);
    let mid = timeline.at(1.0).camera;
    assert!((angle_between(start.forward(), mid.forward()) - 45f64.to_radians()).abs() < 1e-12);
}

#[test]
fn orbit_circles_the_selection_keeping_it_centred() {
    let timeline = compile(
        "select \"Alpha\"\ngoto distance 3 duration 1\norbit axis 0 1 0 angle 360 duration 6",
    );
    let c = DVec3::new(10.0, 0.0, -3.0);
    let (t0, t1) = timeline.step_span(2).expect("three steps");
    let first = timeline.at(t0).camera;
    for i in 0..=60 {
        let cam = timeline.at(t0 + (t1 - t0) * i as f64 / 60.0).camera;
        assert!(((cam.position_ly - c).length() - 3.0).abs() < 1e-12);
        assert!(angle_between(cam.forward(), c - cam.position_ly) < 1e-9);
    }
    let quarter = timeline.at(t0 + (t1 - t0) * 0.5).camera;
    assert!((quarter.position_ly - (2.0 * c - first.position_ly)).length() < 1e-9);
    let last = timeline.at(t1).camera;
    assert!((last.position_ly - first.position_ly).length() < 1e-12);
}

#[test]
fn move_starts_and_ends_at_rest() {
    let timeline =
        compile("rotate axis 0 1 0 angle 30 duration 1\nmove velocity 0.5 0 -2 duration 4");
    let (t0, t1) = timeline.step_span(1).expect("two steps");
    let p = |t: f64| timeline.at(t).camera.position_ly;
    let mean_speed = DVec3::new(0.5, 0.0, -2.0).length();
    let h = 1.0 / FPS;
    let speed = |a: f64, b: f64| (p(b) - p(a)).length() / (b - a);
    assert!(
        speed(t0, t0 + h) < 1e-4 * mean_speed,
        "{}",
        speed(t0, t0 + h)
    );
    assert!(
        speed(t1 - h, t1) < 1e-4 * mean_speed,
        "{}",
        speed(t1 - h, t1)
    );
    // Smootherstep's peak slope is 15/8 of the mean.
    let mid = (t0 + t1) / 2.0;
    assert!((speed(mid - 1e-4, mid + 1e-4) - 1.875 * mean_speed).abs() < 1e-6);
    // V·T in the camera frame as it was when the move began.
    let frame = timeline.at(t0).camera.orientation;
    let expected = frame * DVec3::new(0.5, 0.0, -2.0) * 4.0;
    assert!((p(t1) - p(t0) - expected).length() < 1e-12);
    assert_eq!(timeline.at(t1).camera.orientation, frame);
}

#[test]
fn wait_keeps_the_pose() {
    let timeline =
        compile("select \"Alpha\"\ngoto duration 2\nwait 3\norbit axis 0 1 0 angle 10 duration 1");
    let (t0, t1) = timeline.step_span(2).expect("wait step");
    assert_eq!((t0, t1), (2.0, 5.0));
    let held = timeline.at(t0);
    // The goto arrives exactly where the wait holds.
    let arriving = timeline.at(t0 - 1e-9).camera;
    assert!((arriving.position_ly - held.camera.position_ly).length() < 1e-9);
    for i in 0..(3.0 * FPS) as usize {
        let frame = timeline.at(t0 + i as f64 / FPS);
        assert_eq!(frame.camera, held.camera, "frame {i} of the wait");
        assert_eq!(frame.step_index, 2);
    }
    let leaving = timeline.at(t1).camera;
    assert!((leaving.position_ly - held.camera.position_ly).length() < 1e-12);
}

// ---------------------------------------------------------------------------------------
// Continuity, determinism, degenerate inputs

const MULTI_STEP: &str = "\
select \"Alpha\"
goto duration 4
orbit axis 0 1 0 angle 90 duration 3
move velocity 0.5 0 0 duration 2
rotate axis 1 0 0 angle 30 duration 2
center duration 1
select \"Beta\"
goto distance 3 radii duration 5
wait 1
orbit axis 1 1 0 angle -120 duration 4
goto distance 2 duration 2
move velocity 0 0.3 -0.4 duration 3
";

/// Smootherstep itself changes the velocity by up to 1.3 %/T of its peak per frame at
/// 240 fps (T: the step's duration in s), and a kink or jump shows as about 100 %.
const KINK_TOLERANCE: f64 = 0.05;

fn assert_smooth(timeline: &Timeline, what: &str) {
    let frames = frames(timeline, FPS);
    for f in &frames {
        assert_finite(f, what);
    }
    let magnitude = frames
        .iter()
        .map(|f| f.camera.position_ly.abs().max_element())
        .fold(0.0, f64::max);
    let (kink, at) = worst_kink(&linear_velocities(&frames), rounding_noise(magnitude));
    assert!(
        kink < KINK_TOLERANCE,
        "{what}: velocity kink {kink} at frame {at}"
    );
    let (kink, at) = worst_kink(&angular_velocities(&frames), rounding_noise(1.0));
    assert!(
        kink < KINK_TOLERANCE,
        "{what}: angular velocity kink {kink} at frame {at}"
    );
    // At each step boundary: no jump, and the camera is at rest there.
    let mut i = 0;
    while let Some((_, end)) = timeline.step_span(i) {
        let (before, after) = (timeline.at(end - 1e-9), timeline.at(end + 1e-9));
        let scale = 1.0 + before.camera.position_ly.length();
        assert!(
            (before.camera.position_ly - after.camera.position_ly).length() < 1e-9 * scale,
            "{what}: jump at the end of step {i}"
        );
        assert!(
            before
                .camera
                .orientation
                .angle_between(after.camera.orientation)
                < 1e-6
        );
        // The first and last frame of a step move a tiny fraction of its peak speed.
        let speed = |a: f64, b: f64| {
            (timeline.at(b).camera.position_ly - timeline.at(a).camera.position_ly).length()
                / (b - a)
        };
        let h = 1.0 / FPS;
        let peak = |from: f64, sign: f64| {
            (1..=FPS as usize)
                .map(|k| from + sign * k as f64 * h)
                .map(|t| speed(t.min(t + sign * h), t.max(t + sign * h)))
                .fold(rounding_noise(scale), f64::max)
        };
        if end > h {
            let (v, p) = (speed(end - h, end), peak(end, -1.0));
            assert!(
                v <= 1e-3 * p,
                "{what}: {v} ly/s into the end of step {i} (peak {p})"
            );
        }
        let (v, p) = (speed(end, end + h), peak(end, 1.0));
        assert!(
            v <= 1e-3 * p,
            "{what}: {v} ly/s out of the end of step {i} (peak {p})"
        );
        i += 1;
    }
}

#[test]
fn steps_join_without_jumps_or_kinks() {
    let timeline = compile(MULTI_STEP);
    assert_eq!(timeline.duration_secs(), 27.0);
    assert_smooth(&timeline, "multi-step tour");
}

#[test]
fn the_kink_check_catches_kinks_and_jumps() {
    // Constant speed that stops dead, and a one-frame jump: both must be caught, or the
    // continuity test above proves nothing.
    let stop: Vec<DVec3> = (0..200)
        .map(|i| if i < 100 { DVec3::X } else { DVec3::ZERO })
        .collect();
    assert!(worst_kink(&stop, rounding_noise(1.0)).0 > 0.9);
    let mut jump = vec![DVec3::new(0.0, 0.1, 0.0); 200];
    jump[50] = DVec3::new(0.0, 50.0, 0.0);
    assert!(worst_kink(&jump, rounding_noise(1.0)).0 > 0.9);
    // An unsmoothed (linear-easing) flight would show up as a kink at both ends.
    let linear = flight::Flight::new(
        start_camera(DVec3::ZERO),
        start_camera(DVec3::new(1.0, 0.0, 0.0)),
        1.0,
    );
    let positions: Vec<DVec3> = (0..=480)
        .map(|i| {
            let t = i as f64 / FPS - 0.5;
            // Linear motion: position proportional to time inside [0, 1].
            linear
                .from
                .position_ly
                .lerp(linear.to.position_ly, t.clamp(0.0, 1.0))
        })
        .collect();
    let v: Vec<DVec3> = positions.windows(2).map(|w| (w[1] - w[0]) * FPS).collect();
    assert!(worst_kink(&v, rounding_noise(1.0)).0 > 0.9);
}

#[test]
fn evaluation_is_deterministic_and_independent_of_history() {
    let timeline = compile(MULTI_STEP);
    let t = 100.0 / FPS;
    let direct = timeline.at(t);
    assert_eq!(direct, timeline.at(t));
    let again = compile(MULTI_STEP);
    let mut last = None;
    for i in 0..=100 {
        last = Some(again.at(i as f64 / FPS));
    }
    assert_eq!(last, Some(direct));
    // A movie frame equals a still at the same time, for every frame.
    for (i, frame) in frames(&timeline, 30.0).iter().enumerate() {
        assert_eq!(*frame, timeline.at(i as f64 / 30.0));
    }
}

#[test]
fn degenerate_tours_give_no_nan() {
    let world = small_world(DVec3::ZERO);
    let looking_up = Camera::look_at(DVec3::ZERO, DVec3::Y, DVec3::Z, 1.0);
    let at_alpha = Camera {
        position_ly: DVec3::new(10.0, 0.0, -3.0),
        ..start_camera(DVec3::ZERO)
    };
    let texts = [
        // Zero durations everywhere.
        "select \"Alpha\"\ngoto duration 0\ncenter duration 0\nrotate axis 0 1 0 angle 90 duration 0\n\
         orbit axis 1 0 0 angle 45 duration 0\nmove velocity 1 2 3 duration 0\nwait 0\n\
         set intensity 5 over 0",
        // Zero distance: fly into the centre, then out and in again.
        "select \"Alpha\"\ngoto distance 0 duration 2\ngoto distance 0 duration 1\n\
         center duration 1\norbit axis 0 1 0 angle 90 duration 1\ngoto distance 2 duration 1",
        // An object straight above a level camera, whose up points at it.
        "select \"Above\"\ncenter duration 1\ngoto duration 2\norbit axis 0 0 1 angle 90 duration 1",
        // An empty tour.
        "# nothing\n",
    ];
    for start in [start_camera(DVec3::ZERO), looking_up, at_alpha] {
        for text in texts {
            let timeline = compile_with(text, &world, start);
            for t in [
                -1.0,
                0.0,
                1e-12,
                0.5,
                1.0,
                2.5,
                1e9,
                f64::NAN,
                f64::INFINITY,
            ] {
                assert_finite(&timeline.at(t), text);
            }
            for frame in frames(&timeline, 60.0) {
                assert_finite(&frame, text);
            }
        }
    }
    // Going to the object straight above pitches the camera up to look at it.
    let timeline = compile("select \"Above\"\ngoto distance 1 duration 2");
    let end = timeline.at(2.0).camera;
    assert!((end.forward() - DVec3::Y).length() < 1e-12);
    assert!((end.position_ly - DVec3::new(0.0, 4.0, 0.0)).length() < 1e-12);
}

#[test]
fn two_billion_ly_out_flies_like_near_the_origin() {
    let offset = DVec3::new(2e9, -1e9, 2e9);
    let near = compile_with(
        MULTI_STEP,
        &small_world(DVec3::ZERO),
        start_camera(DVec3::ZERO),
    );
    let far = compile_with(MULTI_STEP, &small_world(offset), start_camera(offset));
    assert_eq!(near.duration_secs(), far.duration_secs());
    for (a, b) in frames(&near, 60.0).iter().zip(frames(&far, 60.0).iter()) {
        assert_finite(b, "2e9 ly");
        let dp = (b.camera.position_ly - offset - a.camera.position_ly).length();
        assert!(dp < 1e-5, "position differs by {dp} ly");
        let dq = a.camera.orientation.angle_between(b.camera.orientation);
        assert!(dq < 1e-5, "orientation differs by {dq} rad");
    }
    assert_smooth(&far, "2e9 ly");
}

// ---------------------------------------------------------------------------------------
// Settings

#[test]
fn settings_change_instantly_or_geometrically_in_the_background() {
    let timeline = compile(
        "set intensity 10 over 4\n\
         rotate axis 0 1 0 angle 90 duration 4\n\
         set method exact\n\
         set step 0.001\n\
         wait 1\n\
         set step 0.004 over 2\n\
         wait 2\n\
         set step auto\n\
         set intensity 2 over 3",
    );
    // The fade ran while the camera turned; the tour lasts until the last fade ends.
    assert_eq!(timeline.duration_secs(), 10.0);
    let at = |t: f64| timeline.at(t).settings;
    assert_eq!(at(0.0).intensity, 1.0);
    assert!((at(2.0).intensity - 10f32.sqrt()).abs() < 1e-5);
    assert!(
        angle_between(
            timeline.at(2.0).camera.forward(),
            start_camera(DVec3::ZERO).forward()
        ) > 0.7
    );
    assert_eq!(at(4.0).intensity, 10.0);
    assert_eq!(at(3.999).method, Method::Riemann);
    assert_eq!(at(4.0).method, Method::Exact);
    assert_eq!(at(4.5).step, Some(0.001));
    assert!((at(6.0).step.expect("numeric step") - 0.002).abs() < 1e-7);
    assert_eq!(at(7.0).step, None);
    assert!((at(8.5).intensity - 20f32.sqrt()).abs() < 1e-5);
    assert_eq!(at(10.0).intensity, 2.0);
    assert!(timeline.warnings().is_empty());
}

#[test]
fn out_of_range_values_are_clamped_with_located_warnings() {
    let tour = parse("set intensity 5000\nwait 1\nset step 0.5\nset intensity -1\nset step 1e-4");
    let warnings: Vec<String> = tour.warnings().iter().map(ToString::to_string).collect();
    assert_eq!(warnings.len(), 3, "{warnings:?}");
    assert!(
        warnings[0].starts_with("test.tour:1:15: warning: intensity 5000"),
        "{}",
        warnings[0]
    );
    assert!(
        warnings[1].starts_with("test.tour:3:10: warning: step 0.5"),
        "{}",
        warnings[1]
    );
    assert!(
        warnings[2].starts_with("test.tour:4:15: warning: intensity -1"),
        "{}",
        warnings[2]
    );
    let world = small_world(DVec3::ZERO);
    let timeline = Timeline::compile(
        &tour,
        &world,
        start_camera(DVec3::ZERO),
        TourSettings::default(),
    )
    .expect("compiles");
    assert_eq!(timeline.at(0.0).settings.intensity, 1000.0);
    assert_eq!(timeline.at(1.0).settings.step, Some(1e-4));
    assert_eq!(timeline.at(1.0).settings.intensity, 1e-3);

    // A step fade from each volume's own default cannot be a fade: it jumps, and says so.
    let tour = parse("wait 1\nset step 0.002 over 3");
    let timeline = Timeline::compile(
        &tour,
        &world,
        start_camera(DVec3::ZERO),
        TourSettings::default(),
    )
    .expect("compiles");
    assert_eq!(timeline.warnings().len(), 1);
    assert!(
        timeline.warnings()[0]
            .to_string()
            .starts_with("test.tour:2:1: warning:")
    );
    assert_eq!(timeline.at(1.0).settings.step, Some(0.002));
}

#[test]
fn a_movie_has_a_frame_at_each_end() {
    let timeline = compile("wait 10");
    assert_eq!(timeline.frame_count(30.0), 301);
    assert_eq!(timeline.frame_count(7.0), 71);
    assert_eq!(compile("").frame_count(30.0), 1);
    assert_eq!(timeline.frame_count(0.0), 1);
    // A closure is a world too.
    let world = |name: &str| (name == "dot").then_some((DVec3::X, 1.0));
    let tour = parse("select \"dot\"\ngoto duration 1");
    let timeline = Timeline::compile(&tour, &world, Camera::default(), TourSettings::default())
        .expect("compiles");
    assert_eq!(timeline.frame_count(24.0), 25);
}

#[test]
fn frames_carry_the_step_and_selection() {
    let timeline = compile("wait 1\nselect \"Alpha\"\ngoto duration 2\nselect \"beta\"\nwait 1");
    assert_eq!(timeline.at(0.5).step_index, 0);
    assert_eq!(timeline.at(0.5).selection, None);
    assert_eq!(timeline.at(1.5).step_index, 2);
    assert_eq!(timeline.at(1.5).selection.as_deref(), Some("Alpha"));
    assert_eq!(timeline.at(3.5).step_index, 4);
    assert_eq!(timeline.at(3.5).selection.as_deref(), Some("beta"));
    assert_eq!(timeline.step_span(1), Some((1.0, 1.0)));
    assert_eq!(timeline.step_span(5), None);
}

// ---------------------------------------------------------------------------------------
// The bundled tours

fn tours_dir() -> PathBuf {
    // Next to this file's folder, whichever crate compiles it.
    Path::new(file!())
        .parent()
        .and_then(Path::parent)
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
        .join("tours")
}

fn bundled(name: &str) -> (Tour, Timeline) {
    let path = tours_dir().join(name);
    let tour = Tour::load(&path).unwrap_or_else(|errors| {
        let shown: Vec<String> = errors.iter().map(ToString::to_string).collect();
        panic!("{}", shown.join("\n"))
    });
    assert!(tour.warnings().is_empty(), "{:?}", tour.warnings());
    let timeline = Timeline::compile(
        &tour,
        &demo_world(),
        Camera::default(),
        TourSettings::default(),
    )
    .unwrap_or_else(|errors| {
        let shown: Vec<String> = errors.iter().map(ToString::to_string).collect();
        panic!("{}", shown.join("\n"))
    });
    assert!(timeline.warnings().is_empty(), "{:?}", timeline.warnings());
    (tour, timeline)
}

#[test]
fn bundled_tours_are_the_same_as_the_included_text() {
    for (name, text) in [
        (
            "thesis-views.tour",
            include_str!("../tours/thesis-views.tour"),
        ),
        ("grand.tour", include_str!("../tours/grand.tour")),
    ] {
        let (loaded, _) = bundled(name);
        let parsed = parse(text);
        assert_eq!(loaded.steps(), parsed.steps());
    }
}

#[test]
fn thesis_views_shows_every_nebula_far_near_and_inside() {
    let (tour, timeline) = bundled("thesis-views.tour");
    let world = demo_world();
    let mut views = Vec::new();
    for (i, step) in tour.steps().iter().enumerate() {
        if let nebulon::tour::Command::Goto { .. } = step.command {
            let (_, end) = timeline.step_span(i).expect("compiled step");
            let frame = timeline.at(end);
            let name = frame.selection.clone().expect("a goto needs a selection");
            let (c, r) = world.lookup(&name).expect("demo nebula");
            let radii = (frame.camera.position_ly - c).length() / r;
            assert!(angle_between(frame.camera.forward(), c - frame.camera.position_ly) < 1e-9);
            views.push((name, (radii * 10.0).round() / 10.0));
        }
    }
    let expected: Vec<(String, f64)> = demo_nebulae()
        .iter()
        .flat_map(|(n, _, _)| [6.0, 2.6, 0.2].map(|k| (n.to_string(), k)))
        .collect();
    assert_eq!(views, expected);
    assert_smooth(&timeline, "thesis-views.tour");
}

#[test]
fn grand_tour_streams_nebulae_in_and_out() {
    let (_, timeline) = bundled("grand.tour");
    let nebulae = demo_nebulae();
    // SPEC §5: loaded within 250 ly, unloaded beyond 250 ly × 1.1.
    let (load_ly, unload_ly) = (250.0, 275.0);
    let mut visited = Vec::new();
    let mut resident: Option<&str> = None;
    let mut unloads = 0;
    for frame in frames(&timeline, 10.0) {
        let p = frame.camera.position_ly;
        for &(name, c, _) in &nebulae {
            let d = (p - c).length();
            if d < load_ly && resident.is_none() {
                resident = Some(name);
                if !visited.contains(&name) {
                    visited.push(name);
                }
            }
            if resident == Some(name) && d > unload_ly {
                resident = None;
                unloads += 1;
            }
            // Thousands of ly apart: never two at once.
            if resident != Some(name) {
                assert!(
                    d > load_ly || resident.is_none(),
                    "{name} and {resident:?} at once"
                );
            }
        }
        assert_finite(&frame, "grand.tour");
    }
    assert_eq!(visited.len(), 8, "{visited:?}");
    assert!(unloads >= 7, "{unloads}");
    let intensities: Vec<f32> = frames(&timeline, 1.0)
        .iter()
        .map(|f| f.settings.intensity)
        .collect();
    assert!(
        intensities.iter().any(|&i| i > 2.0) && intensities.iter().any(|&i| i < 0.6),
        "the grand tour changes the intensity: {intensities:?}"
    );
    assert_smooth(&timeline, "grand.tour");
}

#[test]
fn flight_pose_is_shared_with_the_window_keys() {
    // The window's G key: the same flight a tour's `goto` makes.
    let world = small_world(DVec3::ZERO);
    let (c, r) = world.lookup("Beta").expect("known");
    let start = start_camera(DVec3::ZERO);
    let g = flight::Flight::goto(
        &start,
        c,
        flight::goto_distance((start.position_ly - c).length(), r),
        flight::GOTO_DURATION_SECS,
    );
    let timeline = compile("select \"Beta\"\ngoto");
    for i in 0..=50 {
        let t = i as f64 / 10.0;
        assert_eq!(g.pose(t), timeline.at(t).camera);
    }
    assert!(g.is_done(5.0) && !g.is_done(4.99));
    let center = flight::Flight::center(&start, c, flight::CENTER_DURATION_SECS);
    assert_eq!(center.pose(0.5), flight::center_pose(&start, c));
    let _: DQuat = center.pose(0.25).orientation;
}
