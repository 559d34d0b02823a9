//! Issue 28, item 3: "The Pleiades' dust lies mostly just in front of the stars as seen from
//! the Sun, which is why it is bright from here; seen from beyond Merope it must be much
//! fainter." The shipped Merope Nebula (NGC 1435), rendered by `nebulon shot` from 3 radii
//! on the Sun's side and from 3 radii on the far side, the stars and the galaxy left out so
//! that every pixel's light is the dust's scattered starlight.
//!
//! **Known to fail, so ignored** (`cargo test --release --test pleiades_phase -- --ignored
//! --nocapture`): on 2026-12-24 the shipped nebula was about 5× *brighter* from beyond
//! (51,484 against 278,875). The march's phase is right where it is tested (the thin
//! half-shell Henyey–Greenstein ratio, CPU and GPU), and the frames agree: the Sun-side
//! camera is at box +z, where the preset's sheet lies in front of the stars. Hipparcos 2
//! scatters the cluster's members over ±25 ly in depth, putting Celaeno and Asterope on the
//! Sun's side of the sheet; but moving every lit member to the cluster's VLBI distance (444
//! ly, Melis et al. 2014, Science 345, 1029) with the nebula left it 1.7× brighter from
//! beyond (165,958 against 286,772), so that is not the whole cause. Not traced yet.

mod common;

use glam::DVec3;
use nebulon::catalog::Catalog;

/// The total of every channel of a `nebulon shot` of the bundled universe from `camera`
/// (ly, universe frame) towards `target`, with only the nebulae drawn.
fn light_from(dir: &common::TestDir, name: &str, camera: DVec3, target: DVec3) -> u64 {
    let out = dir.join(format!("{name}.png"));
    let mut cmd = common::nebulon_with_cache(&dir.join("cache"));
    cmd.args(["shot", "--size", "160x120", "--no-galaxy", "--no-stars"])
        .args(["--goto", "Merope Nebula", "--intensity", "30"])
        .args(&common::pose_args(camera, target, DVec3::Z)[..2]);
    let img = common::run_shot(&mut cmd, &out);
    img.pixels()
        .flat_map(|p| [p.0[0], p.0[1], p.0[2]])
        .map(u64::from)
        .sum::<u64>()
}

#[test]
#[ignore = "known to fail: the shipped Merope Nebula is brighter from beyond (module docs)"]
fn measure_merope_nebula_from_both_sides() {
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
        near > 3 * far,
        "{near} from the Sun's side, {far} from beyond"
    );
}
