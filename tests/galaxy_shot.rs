//! Issue 27, item 3: generated stars drawn like the catalog's. `nebulon shot` from
//! 10,000 ly towards the galactic centre, looking along the band, has many more star
//! pixels than with `--no-galaxy` (from there the Hipparcos stars are all fainter than
//! 6.5), and the brightest generated stars peak where `StarGenerator::for_each_visible`
//! puts them, projected here with a pinhole written out independently (as tests/sky.rs).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use nebulon::galaxy::constants::SUN_ABOVE_PLANE_PC;
use nebulon::galaxy::frame::universe_from_equatorial;
use nebulon::galaxy::{GalacticFrame, GalaxyModel, StarGenerator};

const W: u32 = 480;
const H: u32 = 320;
const FOV_DEG: f64 = 50.0;

fn out_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("nebulon-galaxy-shot-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The bundled star catalogs and the bundled `Milky Way` entry alone (no nebulae, whose
/// volumes would load, and no other galaxies).
fn catalogs(dir: &Path) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("catalogs");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&root)
        .expect("catalogs/")
        .flatten()
        .filter(|f| f.file_name().to_string_lossy().starts_with("star"))
        .map(|f| f.path())
        .collect();
    let mw = dir.join("milky-way.dsc");
    std::fs::write(
        &mw,
        "Galaxy \"Milky Way\"\n{\n Type \"SBc\"\n RA 17.760278\n Dec -28.936111\n Distance 2.772e+04\n Radius 5e+04\n AbsMag -20.6\n}\n",
    )
    .expect("write");
    v.push(mw);
    v
}

fn shot(eye: DVec3, target: DVec3, up: DVec3, galaxy: bool, name: &str) -> image::RgbaImage {
    let dir = out_dir();
    let out = dir.join(name);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_nebulon"));
    cmd.args([
        "shot",
        "--size",
        &format!("{W}x{H}"),
        "--fov",
        &FOV_DEG.to_string(),
    ]);
    for c in catalogs(&dir) {
        cmd.arg("--catalog").arg(c);
    }
    if galaxy {
        // The generated stars alone: the glow (on with the galaxy) would light the band's
        // pixels between them.
        cmd.args(["--glow-brightness", "0"]);
    } else {
        cmd.arg("--no-galaxy");
    }
    cmd.args(common::pose_args(eye, target, up))
        .env("NEBULON_CACHE_DIR", dir.join("cache"));
    common::run_shot(&mut cmd, &out)
}

fn lit(p: &image::Rgba<u8>) -> bool {
    p.0[..3].iter().any(|&c| c > 24)
}

fn luma(img: &image::RgbaImage, x: i64, y: i64) -> f64 {
    if x < 0 || y < 0 || x >= i64::from(W) || y >= i64::from(H) {
        return -1.0;
    }
    let p = img.get_pixel(x as u32, y as u32).0;
    f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])
}

#[test]
fn from_10000_ly_towards_the_centre_the_band_is_full_of_generated_stars_where_they_are() {
    let centre = universe_from_equatorial(17.760278, -28.936111, 2.772e4);
    let eye = centre.normalize() * 10_000.0;
    let frame = GalacticFrame::new(centre, SUN_ABOVE_PLANE_PC);
    // Along the band: towards l = 90°, the pole up.
    let forward = frame.galactic_y;
    let up = frame.galactic_z;
    let target = eye + forward * 1000.0;
    let with = shot(eye, target, up, true, "with.png");
    let without = shot(eye, target, up, false, "without.png");
    let n_with = with.pixels().filter(|p| lit(p)).count();
    let n_without = without.pixels().filter(|p| lit(p)).count();
    eprintln!("lit pixels: {n_with} with the galaxy, {n_without} without");
    assert!(n_with > 200, "{n_with}");
    assert!(n_with > 5 * n_without.max(1), "{n_with} vs {n_without}");

    // The brightest generated stars in view, projected by an independent pinhole.
    let g = StarGenerator::new(GalaxyModel::new(frame));
    let right = forward.cross(up).normalize();
    let true_up = right.cross(forward);
    let f_px = 0.5 * f64::from(H) / (0.5 * FOV_DEG.to_radians()).tan();
    let mut seen: Vec<(f64, f64, f64)> = g
        .visible(eye, 6.5)
        .iter()
        .filter_map(|s| {
            let rel = s.pos_ly - eye;
            let z = rel.dot(forward);
            if z <= 0.0 {
                return None;
            }
            // Pixel coordinates with pixel i's centre at i (so i = x − 0.5 of the edges).
            let x = 0.5 * f64::from(W) + f_px * rel.dot(right) / z - 0.5;
            let y = 0.5 * f64::from(H) - f_px * rel.dot(true_up) / z - 0.5;
            let inside = (10.0..f64::from(W) - 10.0).contains(&x)
                && (10.0..f64::from(H) - 10.0).contains(&y);
            inside.then_some((s.app_mag_v, x, y))
        })
        .collect();
    seen.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(seen.len() >= 20, "{} generated stars in view", seen.len());
    let mut checked = 0;
    for &(mag, x, y) in seen.iter().take(8) {
        // The brightest pixel within 3 px of the prediction.
        let (xi, yi) = (x.round() as i64, y.round() as i64);
        let mut best = (-1.0, 0, 0);
        for dy in -3..=3 {
            for dx in -3..=3 {
                let l = luma(&with, xi + dx, yi + dy);
                if l > best.0 {
                    best = (l, xi + dx, yi + dy);
                }
            }
        }
        let d = ((best.1 as f64 - x).powi(2) + (best.2 as f64 - y).powi(2)).sqrt();
        eprintln!(
            "V {mag:.2} at ({x:.1}, {y:.1}): peak {} at {} px",
            best.0, d
        );
        assert!(best.0 > 100.0, "V {mag} at ({x}, {y}) is dark");
        assert!(d <= 1.5, "V {mag} at ({x:.1}, {y:.1}): peak {d:.2} px away");
        checked += 1;
    }
    assert_eq!(checked, 8);
}
