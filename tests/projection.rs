//! Issue 27 item 4: whole-sky images (`shot --projection equirect|fisheye`, SPEC §6). The
//! bright stars of the Sun's sky stand where Hipparcos' RA/Dec put them, turned into the
//! galactic frame here from SPEC §1.4's pole and centre (not from the code's matrix); the
//! fisheye puts the target at the centre and 90° on the inscribed circle; a camera at the
//! centre of a uniform box sees the closed-form path length in every direction, so the
//! cube map's seams do not show.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::DVec3;

use common::hipparcos::{self, HipStar, spec_direction};

/// Bright stars away from the galactic and celestial poles (where equirect smears a
/// star sideways) and from the images' left and right edges, by HIP number.
const BRIGHT: [(u32, &str); 8] = [
    (32349, "Sirius"),
    (30438, "Canopus"),
    (24436, "Rigel"),
    (91262, "Vega"),
    (24608, "Capella"),
    (97649, "Altair"),
    (80763, "Antares"),
    (27989, "Betelgeuse"),
];

fn out_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nebulon-projection-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn arg(v: DVec3) -> String {
    format!("{:.17e},{:.17e},{:.17e}", v.x, v.y, v.z)
}

fn nebulon(args: &[String]) -> Output {
    let dir = out_dir();
    Command::new(env!("CARGO_BIN_EXE_nebulon"))
        .args(args)
        .env("NEBULON_CACHE_DIR", dir.join("cache"))
        .env("RUST_LOG", "error")
        .output()
        .expect("run nebulon")
}

/// `nebulon shot` of the bundled star catalogs from the Sun with `extra` flags.
fn sky_shot(name: &str, extra: &[&str]) -> image::RgbaImage {
    let out = out_dir().join(name);
    let catalogs = Path::new(env!("CARGO_MANIFEST_DIR")).join("catalogs");
    let mut args: Vec<String> = vec!["shot".into()];
    for file in std::fs::read_dir(&catalogs).expect("catalogs/").flatten() {
        if file.file_name().to_string_lossy().starts_with("star") {
            args.push("--catalog".into());
            args.push(file.path().display().to_string());
        }
    }
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    args.push("--out".into());
    args.push(out.display().to_string());
    let run = nebulon(&args);
    assert!(
        run.status.success(),
        "nebulon shot failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    image::open(&out).expect("the shot").to_rgba8()
}

fn luma(img: &image::RgbaImage, x: i64, y: i64) -> f64 {
    if x < 0 || y < 0 || x >= i64::from(img.width()) || y >= i64::from(img.height()) {
        return 0.0;
    }
    let p = img.get_pixel(x as u32, y as u32);
    (f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])) / 3.0
}

/// The centre of the light near `want` (continuous pixel coordinates, pixel centres at
/// integers): the brightness-weighted centre of the pixels within 3 px that reach half of
/// the brightest of them; that brightest value; and the window's summed light.
fn light_near(img: &image::RgbaImage, want: (f64, f64)) -> ((f64, f64), f64, f64) {
    let (cx, cy) = (want.0.round() as i64, want.1.round() as i64);
    let window = || (-3..=3).flat_map(|dy| (-3..=3).map(move |dx| (cx + dx, cy + dy)));
    let top = window().map(|(x, y)| luma(img, x, y)).fold(0.0, f64::max);
    let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
    for (x, y) in window() {
        let v = luma(img, x, y);
        if v >= 0.5 * top {
            sx += v * x as f64;
            sy += v * y as f64;
            sw += v;
        }
    }
    let total: f64 = window().map(|(x, y)| luma(img, x, y)).sum();
    ((sx / sw, sy / sw), top, total)
}

/// Whether the light near `want` is a bright star's, centred within 1.5 px of it: a peak
/// above 200/255 and more than 3,000 summed over the 7×7 window (the bright stars here
/// reach 3,800 to 11,800; with the galactic rotation inverted, the same windows hold
/// 2,900 to 6,200, so the position decides most). Says how it went on stderr.
fn star_at(img: &image::RgbaImage, want: (f64, f64), name: &str, what: &str) -> bool {
    let (got, top, total) = light_near(img, want);
    let off = (got.0 - want.0).hypot(got.1 - want.1);
    let ok = top > 200.0 && total > 3000.0 && off <= 1.5;
    eprintln!(
        "{what}: {name} expected at ({:.1}, {:.1}); light centred at ({:.1}, {:.1}), {off:.2} px \
         off, peak {top:.0}/255, {total:.0} in all{}",
        want.0,
        want.1,
        got.0,
        got.1,
        if ok { "" } else { ": WRONG" }
    );
    ok
}

/// Every one of `stars` is where it should be (each is checked, and all the misses told).
fn assert_stars_at(img: &image::RgbaImage, stars: &[(&str, (f64, f64))], what: &str) {
    let misses: Vec<&str> = stars
        .iter()
        .filter(|(name, want)| !star_at(img, *want, name, what))
        .map(|(name, _)| *name)
        .collect();
    assert!(
        misses.is_empty(),
        "{what}: not where they should be: {misses:?}"
    );
}

/// The unit vector of RA/Dec (radians) in equatorial axes (x to RA 0, z to the pole).
fn equatorial(ra: f64, dec: f64) -> DVec3 {
    DVec3::new(dec.cos() * ra.cos(), dec.cos() * ra.sin(), dec.sin())
}

/// (l, b) in radians from RA/Dec in radians, with the galactic axes built from SPEC §1.4's
/// two defining directions: z to the north galactic pole, x to (l, b) = (0, 0).
fn galactic(ra: f64, dec: f64) -> (f64, f64) {
    let z = equatorial(192.859_48f64.to_radians(), 27.128_25f64.to_radians());
    let gc = equatorial(266.404_99f64.to_radians(), (-28.936_17f64).to_radians());
    let x = (gc - z * gc.dot(z)).normalize();
    let y = z.cross(x);
    let d = equatorial(ra, dec);
    (d.dot(y).atan2(d.dot(x)), d.dot(z).asin())
}

/// SPEC §6: pixel (i, j) has λ = 180° − 360°·(i+0.5)/W, β = 90° − 180°·(j+0.5)/H; the
/// inverse, with λ wrapped to (−180°, 180°].
fn equirect_pixel(size: [u32; 2], lon: f64, lat: f64) -> (f64, f64) {
    let mut lon = lon.to_degrees();
    if lon > 180.0 {
        lon -= 360.0;
    }
    let (w, h) = (f64::from(size[0]), f64::from(size[1]));
    (
        (180.0 - lon) / 360.0 * w - 0.5,
        (90.0 - lat.to_degrees()) / 180.0 * h - 0.5,
    )
}

fn bright(hip: &std::collections::HashMap<u32, HipStar>) -> Vec<(&'static str, HipStar)> {
    BRIGHT
        .iter()
        .map(|&(n, name)| (name, *hip.get(&n).expect("a bright star in hip2.dat")))
        .collect()
}

#[test]
fn issue_27_galactic_equirect_puts_bright_stars_at_their_l_b() {
    let size = [256, 128];
    let img = sky_shot(
        "galactic.png",
        &["--target=1,0,0", "--projection=equirect", "--size=256x128"],
    );
    // SPEC §6's pixel rule at known pixels: the centre is (l, b) = (0, 0), the left
    // quarter l = 90°, the top row b near 90°.
    assert_eq!(equirect_pixel(size, 0.0, 0.0), (127.5, 63.5));
    assert_eq!(equirect_pixel(size, 90f64.to_radians(), 0.0).0, 63.5);
    let want: Vec<_> = bright(&hipparcos::stars())
        .into_iter()
        .map(|(name, s)| {
            let (l, b) = galactic(s.ra_rad, s.dec_rad);
            (name, equirect_pixel(size, l, b))
        })
        .collect();
    assert_stars_at(&img, &want, "galactic");
}

#[test]
fn issue_27_equatorial_equirect_puts_bright_stars_at_their_ra_dec() {
    let size = [256, 128];
    let img = sky_shot(
        "equatorial.png",
        &[
            "--target=1,0,0",
            "--projection=equirect",
            "--frame=equatorial",
            "--size=256x128",
        ],
    );
    let want: Vec<_> = bright(&hipparcos::stars())
        .into_iter()
        .map(|(name, s)| (name, equirect_pixel(size, s.ra_rad, s.dec_rad)))
        .collect();
    assert_stars_at(&img, &want, "equatorial");
}

/// Target Sirius, up the universe's +y: Sirius at the centre; α Centauri, 88.5° from
/// Sirius, just inside the inscribed circle where the equidistant rule puts it; nothing outside
/// the circle.
#[test]
fn issue_27_fisheye_is_an_equidistant_dome_around_the_target() {
    let n = 256u32;
    let hip = hipparcos::stars();
    let dir = |h: u32| {
        let s = hip[&h];
        spec_direction(s.ra_rad, s.dec_rad)
    };
    let forward = dir(32349);
    let img = sky_shot(
        "fisheye.png",
        &[
            &format!("--target={}", arg(forward)),
            "--up=0,1,0",
            "--projection=fisheye",
            "--size=256x256",
        ],
    );
    let right = forward.cross(DVec3::Y).normalize();
    let up = right.cross(forward);
    let radius = f64::from(n) / 2.0;
    let pixel = |d: DVec3| {
        let theta = d.dot(forward).clamp(-1.0, 1.0).acos();
        let (x, y) = (d.dot(right), d.dot(up));
        let r = theta / std::f64::consts::FRAC_PI_2 * radius / x.hypot(y);
        (radius + x * r - 0.5, radius - y * r - 0.5)
    };
    let alpha_cen = dir(71683);
    let theta = alpha_cen.dot(forward).acos().to_degrees();
    eprintln!("α Cen is {theta:.2}° from Sirius");
    assert!((85.0..90.0).contains(&theta), "α Cen is {theta}° away");
    let mut want = vec![
        ("Sirius", (radius - 0.5, radius - 0.5)),
        ("α Centauri", pixel(alpha_cen)),
    ];
    for (n, name) in [(30438, "Canopus"), (24436, "Rigel"), (27989, "Betelgeuse")] {
        want.push((name, pixel(dir(n))));
    }
    assert_stars_at(&img, &want, "fisheye");
    let mut outside = 0;
    for (x, y, p) in img.enumerate_pixels() {
        let r = (f64::from(x) + 0.5 - radius).hypot(f64::from(y) + 0.5 - radius);
        if r > radius + 0.5 {
            assert_eq!(p.0, [0, 0, 0, 255], "pixel ({x}, {y}) outside the circle");
            outside += 1;
        }
    }
    assert!(outside > 10_000, "{outside} pixels outside the circle");
}

#[test]
fn issue_27_projection_and_frame_outside_their_lists_are_usage_errors() {
    for bad in [
        ["--projection", "foo"],
        ["--frame", "foo"],
        ["--projection", "Equirectangular"],
    ] {
        let mut args: Vec<String> = ["shot", "--target=1,0,0", "--out", "/dev/null"]
            .iter()
            .map(|s| (*s).to_owned())
            .collect();
        args.extend(bad.iter().map(|s| (*s).to_owned()));
        let out = nebulon(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {err}");
        assert!(err.contains("possible values"), "{bad:?}: {err}");
    }
}

/// The camera at the centre of a uniform all-255 box of radius 1 with the exact integral:
/// a pixel is 255 · 0.5 / max|d_i| (the path from the centre to the face, in units of the
/// box's edge; SPEC §3), a smooth function, so every pixel near a face's edge agrees with
/// it as well as those in the middle, and no neighbour jumps more than it does.
#[test]
fn issue_27_uniform_box_equirect_has_no_seams() {
    let dir = out_dir();
    let vol = dir.join("full.vol");
    let mut bytes = Vec::new();
    for d in [4u32, 4, 4] {
        bytes.extend(d.to_le_bytes());
    }
    bytes.extend(std::iter::repeat_n(255u8, 3 * 64));
    std::fs::write(&vol, bytes).expect("write the volume");
    let out = dir.join("box.png");
    let (w, h) = (256u32, 128u32);
    let run = nebulon(&[
        "shot".into(),
        "--vol".into(),
        vol.display().to_string(),
        "--camera=0,0,0".into(),
        "--target=0,0,-1".into(),
        "--method=exact".into(),
        "--projection=equirect".into(),
        "--frame=equatorial".into(),
        format!("--size={w}x{h}"),
        "--out".into(),
        out.display().to_string(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let img = image::open(&out).expect("the shot").to_rgba8();
    // The closed form, and how far (in units of tan) the direction is from the box's
    // edges, where the scene itself has a crease.
    let reference = |i: u32, j: u32| {
        let ra = (180.0 - 360.0 * (f64::from(i) + 0.5) / f64::from(w)).to_radians();
        let dec = (90.0 - 180.0 * (f64::from(j) + 0.5) / f64::from(h)).to_radians();
        let d = spec_direction(ra, dec).abs();
        let mut c = [d.x, d.y, d.z];
        c.sort_by(f64::total_cmp);
        (255.0 * 0.5 / c[2], (c[2] - c[1]) / c[2])
    };
    // Half a face pixel (the face is 64 px across 2 units of tan) from a crease, bilinear
    // reads mix both sides of it.
    let crease = 2.0 / 64.0;
    let (mut worst, mut worst_crease, mut worst_jump, mut ref_jump) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for j in 0..h {
        for i in 0..w {
            let v = f64::from(img.get_pixel(i, j)[1]);
            let (want, from_crease) = reference(i, j);
            if from_crease < crease {
                worst_crease = worst_crease.max((v - want).abs());
            } else {
                worst = worst.max((v - want).abs());
            }
            if i + 1 < w {
                let next = f64::from(img.get_pixel(i + 1, j)[1]);
                worst_jump = worst_jump.max((next - v).abs());
                ref_jump = ref_jump.max((reference(i + 1, j).0 - want).abs());
            }
            if j + 1 < h {
                let next = f64::from(img.get_pixel(i, j + 1)[1]);
                worst_jump = worst_jump.max((next - v).abs());
                ref_jump = ref_jump.max((reference(i, j + 1).0 - want).abs());
            }
        }
    }
    eprintln!(
        "uniform box: worst pixel {worst:.2} levels off the closed form ({worst_crease:.2} at \
         the box's edges); neighbour jumps up to {worst_jump:.1} levels (closed form {ref_jump:.1})"
    );
    assert!(
        worst <= 1.0,
        "a pixel is {worst:.2} levels off the closed form"
    );
    assert!(
        worst_crease <= 3.0,
        "a pixel at the box's edges is {worst_crease:.2} levels off the closed form"
    );
    assert!(
        worst_jump <= ref_jump + 2.0,
        "a neighbour jump of {worst_jump} levels; the closed form's largest is {ref_jump:.1}"
    );
}
