//! Issue 7: tours headless. Frame i of a movie equals `nebulon shot` at pose i, and a soak
//! drives the grand tour several times: volumes stream in and out, no load ever starts
//! twice at once, resident bytes return to zero, and memory does not grow. The soak runs
//! in a child process of its own (this test binary again, running only the soak), so that
//! its memory is not that of the other tests in this process; a child that cannot read its
//! memory fails the test.

mod common;

use std::path::Path;
use std::process::Command;

use glam::DVec3;
use nebulon::tour::TourSettings;
use nebulon::universe::{DEMO_START, Headless, Universe, demo_catalog_path};
use nebulon::view::Camera;

use common::{gpu, mean_brightness};

const SIZE: [u32; 2] = [64, 36];

/// The demo universe with volumes of `demo_size`, and a bundled tour compiled against it
/// from the demo's start pose.
fn demo_tour(name: &str, demo_size: u32) -> (Universe, nebulon::tour::Timeline) {
    common::in_process_cache();
    let universe = Universe::load(&[demo_catalog_path()], Some(demo_size)).expect("demo");
    let start = universe.start_camera(DEMO_START, 45f64.to_radians());
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tours")
        .join(name);
    let (_, timeline) = universe
        .compile_tour(&path, start, TourSettings::default())
        .expect("bundled tour compiles");
    (universe, timeline)
}

#[test]
fn issue_7_a_movie_frame_equals_a_shot_at_its_pose() {
    let (universe, timeline) = demo_tour("thesis-views.tour", 24);
    let fps = 4.0;
    let mut movie = Headless::new(&universe, gpu(), SIZE).expect("headless frames");
    let mut checked = 0;
    for i in 0..timeline.frame_count(fps) {
        let f = timeline.at(i as f64 / fps);
        let settings = |id| f.settings.render_settings(universe.catalog_intensity(id));
        let frame = movie
            .render(&f.camera, settings, false)
            .expect("movie frame");
        // Every 25th frame, and only where something is to be seen, against a fresh shot.
        if i % 25 == 0 && mean_brightness(&frame) > 0.5 {
            let shot = universe
                .render_shot(gpu(), &f.camera, SIZE, settings, false)
                .expect("shot");
            assert_eq!(
                frame, shot,
                "frame {i} differs from a shot at the same pose"
            );
            checked += 1;
        }
    }
    assert!(
        checked >= 5,
        "only {checked} frames had something to compare"
    );
}

/// Set in the child process that runs the soak itself.
const SOAK_CHILD: &str = "NEBULON_SOAK_CHILD";
/// The line the child prints after each lap: `SOAK_RSS_ANON_KIB <lap> <KiB>`.
const RSS_LINE: &str = "SOAK_RSS_ANON_KIB";

#[test]
fn issue_7_soak_the_grand_tour() {
    if std::env::var_os(SOAK_CHILD).is_some() {
        soak();
        return;
    }
    let exe = std::env::current_exe().expect("the test binary's path");
    let out = Command::new(exe)
        .args([
            "--exact",
            "issue_7_soak_the_grand_tour",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(SOAK_CHILD, "1")
        .output()
        .expect("runs the soak in a child process");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the soak failed:\n{stdout}\n{stderr}");
    // The child ran the soak, and only it.
    assert!(
        stdout.contains("running 1 test") && stdout.contains("test result: ok. 1 passed"),
        "{stdout}"
    );
    let rss: Vec<u64> = stdout
        .lines()
        // libtest may print the test's name on the same line before the first.
        .filter_map(|l| l.split_once(RSS_LINE).map(|(_, rest)| rest))
        .map(|l| {
            let v: Vec<u64> = l
                .split_whitespace()
                .map(|x| x.parse().expect("a number"))
                .collect();
            v[1]
        })
        .collect();
    eprintln!("RssAnon after each lap (KiB): {rss:?}");
    assert_eq!(rss.len(), 4, "one reading per lap:\n{stdout}");
    assert!(
        rss.iter().all(|&k| k > 1024),
        "{rss:?}: implausible RssAnon"
    );
    let (second, last) = (rss[1], rss[3]);
    assert!(
        last < second + 16 * 1024,
        "RssAnon grew from {second} KiB after lap 2 to {last} KiB after lap 4"
    );
}

/// The soak itself, in the child: 4 laps of the grand tour, printing RssAnon after each.
fn soak() {
    let (universe, timeline) = demo_tour("grand.tour", 16);
    let mut headless = Headless::new(&universe, gpu(), SIZE).expect("headless frames");
    let fps = 1.0;
    let mut rss = Vec::new();
    let mut max_resident = 0;
    for _lap in 0..4 {
        for i in 0..timeline.frame_count(fps) {
            let f = timeline.at(i as f64 / fps);
            let settings = |id| f.settings.render_settings(universe.catalog_intensity(id));
            headless.render(&f.camera, settings, false).expect("frame");
            max_resident = max_resident.max(headless.residency().status().resident_count());
        }
        // Leave the galaxy: everything must unload.
        let away = Camera::look_at(DVec3::splat(1e6), DVec3::ZERO, DVec3::Y, 1.0);
        headless
            .render(&away, |_| Default::default(), false)
            .expect("away");
        assert_eq!(
            headless.residency().status().resident_bytes,
            0,
            "resident bytes back at zero"
        );
        let kib = nebulon::bench::rss_anon_kib()
            .expect("RssAnon in /proc/self/status: the memory check needs it");
        println!("{RSS_LINE} {} {kib}", rss.len());
        rss.push(kib);
    }
    let c = headless.residency().status().counters;
    // Every load started ended one way or another (a nebula has one slot, so a volume is
    // never loaded twice at once: tests/residency.rs checks that with a gated loader).
    assert_eq!(
        c.loads_started,
        c.loads_completed + c.loads_cancelled + c.loads_failed,
        "{c:?}"
    );
    assert!(
        c.loads_completed >= 4 * 7,
        "volumes streamed in and out: {c:?}"
    );
    assert_eq!(
        c.loads_completed,
        c.unloads + c.evictions,
        "every load was unloaded: {c:?}"
    );
    assert!(
        max_resident <= 2,
        "at most two nebulae near each other: {max_resident}"
    );
    assert_eq!(rss.len(), 4);
}
