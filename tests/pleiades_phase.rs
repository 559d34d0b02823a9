//! Issue 28, item 3: "The Pleiades' dust lies mostly just in front of the stars as seen from
//! the Sun, which is why it is bright from here; seen from beyond Merope it must be much
//! fainter." The shipped Merope Nebula (NGC 1435), rendered by `nebulon shot` from 3 radii
//! on the Sun's side and from 3 radii on the far side, the stars and the galaxy left out.
//! The nebula's light is what a frame gains when the nebulae are drawn (`--no-nebulae`
//! gives the frame without them), so that no other object in view counts.
//!
//! This test once failed the other way (51,484 from the Sun's side against 278,875 from
//! beyond). The nebula was right; the far-side frame, which looks towards Sagittarius, held
//! the Milky Way's catalog entry drawn as a 64 px sprite from inside it (`--no-galaxy`
//! turns off the glow that replaces it). `gpu::points` now draws no sprite for an object
//! the camera is inside, and this measurement subtracts whatever else is in view.

mod common;

use glam::DVec3;
use nebulon::catalog::Catalog;

/// The total of every channel of a `nebulon shot` of the bundled universe from `camera`
/// (ly, universe frame) towards `target`, stars and galaxy left out, with the nebulae
/// drawn or hidden (`--no-nebulae`).
fn frame_total(dir: &common::TestDir, name: &str, pose: &[String], nebulae: bool) -> i64 {
    let out = dir.join(format!("{name}-{nebulae}.png"));
    let mut cmd = common::nebulon_with_cache(&dir.join("cache"));
    cmd.args(["shot", "--size", "160x120", "--no-galaxy", "--no-stars"])
        .args(["--goto", "Merope Nebula", "--intensity", "30"])
        .args(pose);
    if !nebulae {
        cmd.arg("--no-nebulae");
    }
    let img = common::run_shot(&mut cmd, &out);
    img.pixels()
        .flat_map(|p| [p.0[0], p.0[1], p.0[2]])
        .map(i64::from)
        .sum()
}

/// The light the nebulae add to the frame from `camera` towards `target`.
fn light_from(dir: &common::TestDir, name: &str, camera: DVec3, target: DVec3) -> i64 {
    let pose = common::pose_args(camera, target, DVec3::Z);
    frame_total(dir, name, &pose, true) - frame_total(dir, name, &pose, false)
}

#[test]
fn the_merope_nebula_is_much_fainter_from_beyond_merope() {
    let dir = common::TestDir::new("pleiades-phase");
    // The bundled catalogs as this test binary's own cache holds them (never the user's).
    common::in_process_cache();
    let mut catalog = Catalog::new();
    catalog
        .load_path(&nebulon::bundled::catalog_dir())
        .expect("the bundled catalogs load");
    let neb = catalog
        .get(catalog.find("Merope Nebula").expect("shipped"))
        .expect("found");
    let centre = neb.position_ly;
    let towards_sun = -centre.normalize();
    let reach = 3.0 * neb.radius_ly;
    let near = light_from(&dir, "sun-side", centre + towards_sun * reach, centre);
    let far = light_from(&dir, "far-side", centre - towards_sun * reach, centre);
    println!(
        "Merope Nebula's scattered light: {near} from the Sun's side, {far} from beyond ({:.1}x)",
        near as f64 / far.max(1) as f64
    );
    assert!(
        near > 20_000,
        "the nebula is lit from the Sun's side: {near}"
    );
    assert!(
        near > 5 * far,
        "{near} from the Sun's side, {far} from beyond"
    );
}
