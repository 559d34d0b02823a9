//! Issue 7: an off-centre central star (`CentralStar [x y z]`, a Nebulon extension). The
//! object's position is the star; the box is translated so the star lands there; picking,
//! goto and distances use the star; the raymarched image is the same as the unshifted box
//! placed where the shifted one ends up.

mod common;

use glam::DVec3;
use nebulon::catalog::ObjectKind;
use nebulon::tour::{Timeline, Tour, TourSettings};
use nebulon::universe::Universe;
use nebulon::view::{Camera, RenderSettings};

use common::{gpu, mean_brightness, volume_from};

const SIZE: [u32; 2] = [96, 64];

/// Rodrigues' rotation, written out here so the expected box centre does not come from the
/// code under test.
fn rotate(v: DVec3, axis: DVec3, angle_deg: f64) -> DVec3 {
    let k = axis.normalize();
    let (s, c) = angle_deg.to_radians().sin_cos();
    v * c + k.cross(v) * s + k * k.dot(v) * (1.0 - c)
}

fn write_universe(dir: &std::path::Path, body: &str) -> Universe {
    common::in_process_cache();
    std::fs::create_dir_all(dir).expect("dir");
    let dims = [20, 12, 8];
    let v = volume_from(dims, |i, j, k| {
        [(40 + i * 9) as u8, (30 + j * 15) as u8, (50 + k * 20) as u8]
    });
    nebulon::volume::format::write(&dir.join("n.vol"), dims, &v).expect("vol");
    let path = dir.join("n.dsc");
    std::fs::write(&path, body).expect("dsc");
    Universe::load(&[path], Some(16)).expect("loads")
}

#[test]
fn issue_7_the_box_moves_so_the_star_sits_at_the_position() {
    let base = std::env::temp_dir().join(format!("nebulon-star-{}", std::process::id()));
    let star = "Nebula \"Star\" { Mesh \"n.vol\" Position [100 20 -30] Radius 2 Axis [0 1 1] Angle 30 CentralStar [0.4 -0.2 0.1] }";
    let u_star = write_universe(&base.join("a"), star);
    let id = u_star.catalog.find("Star").expect("found");
    let o = u_star.catalog.get(id).expect("object");
    assert!(
        matches!(o.kind, ObjectKind::Nebula { central_star, .. } if central_star == DVec3::new(0.4, -0.2, 0.1))
    );
    assert_eq!(
        o.position_ly,
        DVec3::new(100.0, 20.0, -30.0),
        "the position is the star's"
    );

    // Expected box centre, computed independently: P − R(q)·(Radius·star).
    let expected = DVec3::new(100.0, 20.0, -30.0)
        - rotate(
            DVec3::new(0.4, -0.2, 0.1) * 2.0,
            DVec3::new(0.0, 1.0, 1.0),
            30.0,
        );
    let p = u_star.placement(id).expect("placement");
    assert!(
        (p.center_ly - expected).length() < 1e-12,
        "{:?} vs {expected:?}",
        p.center_ly
    );

    // The same box without a star, placed at that centre, renders the same image.
    let plain = format!(
        "Nebula \"Plain\" {{ Mesh \"n.vol\" Position [{} {} {}] Radius 2 Axis [0 1 1] Angle 30 }}",
        expected.x, expected.y, expected.z
    );
    let u_plain = write_universe(&base.join("b"), &plain);
    let camera = Camera::look_at(
        expected + DVec3::new(2.0, 3.0, 5.0),
        expected,
        DVec3::Y,
        45f64.to_radians(),
    );
    let settings = |_| RenderSettings::default();
    let a = u_star
        .render_shot(gpu(), &camera, SIZE, settings, false)
        .expect("render");
    let b = u_plain
        .render_shot(gpu(), &camera, SIZE, settings, false)
        .expect("render");
    assert!(mean_brightness(&a) > 1.0, "the nebula is in view");
    let d = common::diff(&a, &b);
    assert!(
        d.max <= 1,
        "the shifted box renders differently: max {} / 255",
        d.max
    );

    // Picking along a ray through the star picks the nebula, at the star's distance − radius.
    let origin = DVec3::new(100.0, 20.0, 0.0);
    let (hit, t) = u_star
        .octree
        .pick(origin, DVec3::new(0.0, 0.0, -1.0), |_| true)
        .expect("picked");
    assert_eq!(hit as usize, id);
    assert!((t - 28.0).abs() < 1e-9, "hit at {t}");

    // A tour's goto ends its distance from the star, not from the box centre.
    let tour = Tour::parse(
        "select \"Star\"\ngoto distance 5 duration 1\n",
        std::path::Path::new("t.tour"),
    )
    .expect("parses");
    let start = Camera::look_at(DVec3::new(300.0, 0.0, 0.0), DVec3::ZERO, DVec3::Y, 1.0);
    let timeline =
        Timeline::compile(&tour, &u_star, start, TourSettings::default()).expect("compiles");
    let end = timeline.at(timeline.duration_secs()).camera;
    assert!((end.position_ly.distance(o.position_ly) - 5.0).abs() < 1e-9);
}
