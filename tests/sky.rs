//! Issue 22: the sky as `nebulon shot` draws it from the bundled star catalogs, checked
//! against Hipparcos itself: from the Sun towards Orion its bright stars stand where their
//! catalogued RA/Dec put them and nothing bright stands anywhere else; from a point 50 ly
//! away they move as their parallaxes say. The expected pixels come from `hip2.dat` read by
//! the tests' own reader with SPEC §2's frame (`common::hipparcos`) and SPEC §6's
//! pixel-centre rule, written out again in this file.

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;

use common::hipparcos::{self, HipStar};

const SIZE: [u32; 2] = [320, 240];
const FOV_DEG: f64 = 40.0;

/// Orion's seven brightest (V ≤ 2.3, Bright Star Catalogue), by HIP number.
const ORION: [(u32, &str); 7] = [
    (27989, "Betelgeuse"),
    (24436, "Rigel"),
    (25336, "Bellatrix"),
    (26311, "Alnilam"),
    (26727, "Alnitak"),
    (27366, "Saiph"),
    (25930, "Mintaka"),
];

/// A look-at camera (forward to the target, right = forward × up) and SPEC §6's ray
/// through a pixel centre, inverted: the continuous pixel coordinates (column, row) of
/// `p`, `None` behind the camera.
struct Pinhole {
    eye: DVec3,
    right: DVec3,
    up: DVec3,
    forward: DVec3,
    tan_half: f64,
}

impl Pinhole {
    fn new(eye: DVec3, target: DVec3) -> Self {
        let forward = (target - eye).normalize();
        let right = forward.cross(DVec3::Y).normalize();
        Self {
            eye,
            right,
            up: right.cross(forward),
            forward,
            tan_half: (FOV_DEG.to_radians() / 2.0).tan(),
        }
    }

    /// Pixel (i, j) holds the ray with x = (2(i+0.5)/W − 1)·tan·W/H, y = (1 − 2(j+0.5)/H)·tan.
    fn pixel(&self, p: DVec3) -> Option<(f64, f64)> {
        let d = p - self.eye;
        let z = d.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let (w, h) = (f64::from(SIZE[0]), f64::from(SIZE[1]));
        let x = d.dot(self.right) / z / (self.tan_half * w / h);
        let y = d.dot(self.up) / z / self.tan_half;
        Some(((x + 1.0) * w / 2.0 - 0.5, (1.0 - y) * h / 2.0 - 0.5))
    }
}

fn out_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nebulon-sky-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn arg(v: DVec3) -> String {
    format!("{:.17e},{:.17e},{:.17e}", v.x, v.y, v.z)
}

/// `nebulon shot` of the bundled star catalogs (the shipped Hipparcos catalog, Celestia's
/// `.stc` files and names; no deep-sky sprites) from `eye` towards `target`.
fn shot(eye: DVec3, target: DVec3, name: &str) -> image::RgbaImage {
    let dir = out_dir();
    let out = dir.join(name);
    let catalogs = Path::new(env!("CARGO_MANIFEST_DIR")).join("catalogs");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_nebulon"));
    cmd.args([
        "shot",
        "--goto",
        "Betelgeuse",
        "--size",
        "320x240",
        "--fov",
        "40",
    ]);
    for file in std::fs::read_dir(&catalogs).expect("catalogs/").flatten() {
        let name = file.file_name().to_string_lossy().into_owned();
        if name.starts_with("star") {
            cmd.arg("--catalog").arg(file.path());
        }
    }
    let status = cmd
        .arg(format!("--camera={}", arg(eye)))
        .arg(format!("--target={}", arg(target)))
        .arg("--up=0,1,0")
        .arg("--out")
        .arg(&out)
        .env("NEBULON_CACHE_DIR", dir.join("cache"))
        .env("RUST_LOG", "error")
        .status()
        .expect("run nebulon shot");
    assert!(status.success(), "nebulon shot failed: {status}");
    image::open(&out).expect("the shot").to_rgba8()
}

fn luma(img: &image::RgbaImage, x: i64, y: i64) -> f64 {
    if x < 0 || y < 0 || x >= i64::from(img.width()) || y >= i64::from(img.height()) {
        return 0.0;
    }
    let p = img.get_pixel(x as u32, y as u32);
    (f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])) / 3.0
}

/// The bright peaks of `img`: pixels brighter than `floor` that are the brightest of their
/// 5×5 neighbourhood, a connected plateau of them (a saturated core) counted once at its
/// centre.
fn peaks(img: &image::RgbaImage, floor: f64) -> Vec<(f64, f64)> {
    let (w, h) = (i64::from(img.width()), i64::from(img.height()));
    let mut top = vec![false; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let v = luma(img, x, y);
            top[(y * w + x) as usize] = v > floor
                && (-2..=2)
                    .flat_map(|dy| (-2..=2).map(move |dx| (dx, dy)))
                    .all(|(dx, dy)| luma(img, x + dx, y + dy) <= v);
        }
    }
    let mut out = Vec::new();
    for start in 0..top.len() {
        if !top[start] {
            continue;
        }
        top[start] = false;
        let (mut stack, mut sum, mut n) = (vec![start as i64], (0.0, 0.0), 0.0);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            sum = (sum.0 + x as f64, sum.1 + y as f64);
            n += 1.0;
            for (dx, dy) in (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (dx, dy))) {
                let (nx, ny) = (x + dx, y + dy);
                if (0..w).contains(&nx) && (0..h).contains(&ny) && top[(ny * w + nx) as usize] {
                    top[(ny * w + nx) as usize] = false;
                    stack.push(ny * w + nx);
                }
            }
        }
        out.push((sum.0 / n, sum.1 / n));
    }
    out
}

/// Where the brightest pixel within 3 px of `(x, y)` lies, and how bright it is (the belt's
/// stars are 6–7 px apart here).
fn brightest_near(img: &image::RgbaImage, (x, y): (f64, f64)) -> ((f64, f64), f64) {
    let (cx, cy) = (x.round() as i64, y.round() as i64);
    let mut best = ((x, y), -1.0);
    for dy in -3..=3 {
        for dx in -3..=3 {
            let v = luma(img, cx + dx, cy + dy);
            if v > best.1 {
                best = (((cx + dx) as f64, (cy + dy) as f64), v);
            }
        }
    }
    best
}

/// Every one of Orion's seven has its light centred within 1.5 px of where Hipparcos puts
/// it, and every bright peak of the image lies within 2.5 px of a Hipparcos star brighter
/// than Hp 5.5 (so nothing is drawn where there is no star).
fn check_sky(img: &image::RgbaImage, cam: &Pinhole, hip: &HashMap<u32, HipStar>, what: &str) {
    for (n, name) in ORION {
        let s = hip.get(&n).expect("an Orion star in hip2.dat");
        let want = cam.pixel(s.position_ly()).expect("in front");
        // A saturated core is a plateau: the brightness-weighted centre of the pixels
        // within 90 % of the local maximum.
        let (_, top) = brightest_near(img, want);
        let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
        for dy in -3..=3 {
            for dx in -3..=3 {
                let (x, y) = (want.0.round() as i64 + dx, want.1.round() as i64 + dy);
                let v = luma(img, x, y);
                if v >= 0.9 * top {
                    sx += v * x as f64;
                    sy += v * y as f64;
                    sw += v;
                }
            }
        }
        let got = (sx / sw, sy / sw);
        let off = (got.0 - want.0).hypot(got.1 - want.1);
        assert!(
            top > 100.0 && off <= 1.5,
            "{what}: {name} should be at ({:.1}, {:.1}); its light peaks at ({:.1}, {:.1}), {top:.0}/255",
            want.0,
            want.1,
            got.0,
            got.1
        );
    }
    let known: Vec<(f64, f64)> = hip
        .values()
        .filter(|s| s.hp_mag < 5.5 && s.plx_mas > 0.0)
        .filter_map(|s| cam.pixel(s.position_ly()))
        .collect();
    let peaks = peaks(img, 100.0);
    assert!(peaks.len() >= ORION.len(), "{what}: {} peaks", peaks.len());
    for (x, y) in peaks {
        let near = known.iter().any(|&(kx, ky)| (kx - x).hypot(ky - y) <= 2.5);
        assert!(
            near,
            "{what}: a bright peak at ({x}, {y}) where Hipparcos has no star"
        );
    }
}

#[test]
fn issue_22_orion_from_the_sun_and_from_50_ly_away_matches_hipparcos() {
    let hip = hipparcos::stars();
    // Between the belt and Betelgeuse, so the whole constellation is in the 40° view.
    let belt = hip[&26311].position_ly();
    let target = belt.normalize() * 100.0;
    let sun = Pinhole::new(DVec3::ZERO, target);
    let from_sun = shot(DVec3::ZERO, target, "orion-sun.png");
    check_sky(&from_sun, &sun, &hip, "from the Sun");

    // 50 ly sideways (perpendicular to the view): the nearer a star, the more it moves.
    let eye = sun.right * 50.0;
    let moved = Pinhole::new(eye, eye + target);
    let from_afar = shot(eye, eye + target, "orion-50ly.png");
    check_sky(&from_afar, &moved, &hip, "from 50 ly away");
    // The parallax is visible: Bellatrix (250 ly) moves by many pixels, against the
    // 1.5 px the checks above allow.
    let bellatrix = hip[&25336].position_ly();
    let (a, b) = (
        sun.pixel(bellatrix).expect("seen"),
        moved.pixel(bellatrix).expect("seen"),
    );
    assert!((a.0 - b.0).hypot(a.1 - b.1) > 20.0, "{a:?} → {b:?}");
}
