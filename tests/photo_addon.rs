//! Issue 24: `nebulon addon photo`. A FITS file with a TAN WCS made from a real photograph
//! places itself; PNG, TIFF and JPEG give the same volume; placement by flags; the four demo
//! photo nebulae come from the same path as a user's add-on; broken inputs exit 1 and
//! leave no folder. Expected values come from the WCS standard's formulas and the hand-made
//! demo entries, written out here.

mod common;

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use nebulon::catalog::astro::{J2000_OBLIQUITY_DEG, universe_from_equatorial};
use nebulon::imagery::{self, Kind, Stretch};
use nebulon::universe::Universe;
use nebulon::view::scene::{View, nebula_camera};
use nebulon::view::{Camera, RenderSettings};
use nebulon::volume::VolumeLocation;
use nebulon::volume::reconstruct::{self, Options};

use common::gpu;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nebulon-issue24-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

fn photo(stem: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("catalogs/{stem}.png"))
}

fn addon(image: &Path, args: &[&str], out: &Path) -> (i32, String, String) {
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned());
    let cache = out.with_file_name(format!("{}.cache", name.unwrap_or_default()));
    let o = common::nebulon_with_cache(&cache)
        .args(["addon", "photo"])
        .arg(image)
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .expect("runs");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Equatorial unit vector, and the universe frame's rotation of it (SPEC §2), by hand.
fn eq_unit(ra_deg: f64, dec_deg: f64) -> DVec3 {
    let (a, d) = (ra_deg.to_radians(), dec_deg.to_radians());
    DVec3::new(d.cos() * a.cos(), d.cos() * a.sin(), d.sin())
}

fn universe_from_eq(v: DVec3) -> DVec3 {
    let e = J2000_OBLIQUITY_DEG.to_radians();
    DVec3::new(
        v.x,
        e.cos() * v.z - e.sin() * v.y,
        -(e.sin() * v.z + e.cos() * v.y),
    )
}

fn eq_from_universe(u: DVec3) -> DVec3 {
    let e = J2000_OBLIQUITY_DEG.to_radians();
    // The transpose of the rotation above.
    DVec3::new(
        u.x,
        -e.sin() * u.y - e.cos() * u.z,
        e.cos() * u.y - e.sin() * u.z,
    )
}

fn arcsec(a: DVec3, b: DVec3) -> f64 {
    a.angle_between(b).to_degrees() * 3600.0
}

/// A TAN WCS written out from Calabretta & Greisen (2002): pixel → sky through the
/// standard's spherical formulas, sky → pixel through the gnomonic tangent plane.
struct TanWcs {
    crval: [f64; 2],
    crpix: [f64; 2],
    cd: [[f64; 2]; 2],
}

impl TanWcs {
    fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let (a, d) = (self.crval[0].to_radians(), self.crval[1].to_radians());
        let r0 = eq_unit(self.crval[0], self.crval[1]);
        let east = DVec3::new(-a.sin(), a.cos(), 0.0);
        let north = DVec3::new(-d.sin() * a.cos(), -d.sin() * a.sin(), d.cos());
        (r0, east, north)
    }

    fn pixel_to_sky(&self, p: [f64; 2]) -> DVec3 {
        let d = [p[0] - self.crpix[0], p[1] - self.crpix[1]];
        let x = self.cd[0][0] * d[0] + self.cd[0][1] * d[1];
        let y = self.cd[1][0] * d[0] + self.cd[1][1] * d[1];
        let r = x.hypot(y);
        let phi = x.atan2(-y);
        let theta = if r == 0.0 {
            std::f64::consts::FRAC_PI_2
        } else {
            (180.0 / std::f64::consts::PI / r).atan()
        };
        let (ap, dp) = (self.crval[0].to_radians(), self.crval[1].to_radians());
        let dphi = phi - std::f64::consts::PI;
        let ra = ap
            + (-theta.cos() * dphi.sin())
                .atan2(theta.sin() * dp.cos() - theta.cos() * dp.sin() * dphi.cos());
        let dec = (theta.sin() * dp.sin() + theta.cos() * dp.cos() * dphi.cos()).asin();
        eq_unit(ra.to_degrees(), dec.to_degrees())
    }

    fn sky_to_pixel(&self, v: DVec3) -> [f64; 2] {
        let (r0, e, n) = self.basis();
        let w = v.dot(r0);
        let x = (v.dot(e) / w).to_degrees();
        let y = (v.dot(n) / w).to_degrees();
        let cd = self.cd;
        let det = cd[0][0] * cd[1][1] - cd[0][1] * cd[1][0];
        [
            self.crpix[0] + (cd[1][1] * x - cd[0][1] * y) / det,
            self.crpix[1] + (-cd[1][0] * x + cd[0][0] * y) / det,
        ]
    }

    fn cards(&self) -> Vec<(&'static str, String)> {
        vec![
            ("CTYPE1", "'RA---TAN'".to_owned()),
            ("CTYPE2", "'DEC--TAN'".to_owned()),
            ("CRVAL1", format!("{:.10}", self.crval[0])),
            ("CRVAL2", format!("{:.10}", self.crval[1])),
            ("CRPIX1", format!("{}", self.crpix[0])),
            ("CRPIX2", format!("{}", self.crpix[1])),
            ("CD1_1", format!("{:.12E}", self.cd[0][0])),
            ("CD1_2", format!("{:.12E}", self.cd[0][1])),
            ("CD2_1", format!("{:.12E}", self.cd[1][0])),
            ("CD2_2", format!("{:.12E}", self.cd[1][1])),
        ]
    }
}

/// NGC 7009's photograph as a 3-plane float FITS with a TAN WCS: the pixel's up turned
/// `rot`° from north towards east, 145.4″ across, the reference pixel off the centre.
fn saturn_fits(rot: f64) -> (PathBuf, TanWcs, image::RgbaImage) {
    saturn_fits_as(rot, false)
}

/// [`saturn_fits`], or with `mirror` the same sky stored mirrored: columns reversed and the
/// WCS's first axis turned round (`CD·1` negated, `CRPIX1 → W + 1 − CRPIX1`).
fn saturn_fits_as(rot: f64, mirror: bool) -> (PathBuf, TanWcs, image::RgbaImage) {
    let mut src = image::open(photo("ngc7009")).expect("photo").to_rgba8();
    if mirror {
        image::imageops::flip_horizontal_in_place(&mut src);
    }
    let (w, h) = (src.width() as usize, src.height() as usize);
    let s = 145.4 / 3600.0 / w as f64;
    let (sn, c) = rot.to_radians().sin_cos();
    // Pixel up → (east, north) = s·(sin, cos); pixel right → s·(−cos, sin) (west, turned).
    let mut wcs = TanWcs {
        crval: [316.0455, -11.3635],
        crpix: [100.5, 140.25],
        cd: [[-s * c, s * sn], [s * sn, s * c]],
    };
    if mirror {
        wcs.crpix[0] = w as f64 + 1.0 - wcs.crpix[0];
        wcs.cd[0][0] = -wcs.cd[0][0];
        wcs.cd[1][0] = -wcs.cd[1][0];
    }
    let planes: Vec<Vec<f32>> = (0..3)
        .map(|ch| src.pixels().map(|p| 10.0 + 3.0 * p[ch] as f32).collect())
        .collect();
    let bytes = common::fits::float_image(w, h, &planes, &wcs.cards());
    let path = tmp(&format!(
        "saturn-{rot}{}.fits",
        if mirror { "-m" } else { "" }
    ));
    std::fs::write(&path, bytes).expect("write");
    (path, wcs, src)
}

#[test]
fn issue_24_a_fits_with_a_tan_wcs_becomes_an_addon_with_no_placement_flags() {
    common::in_process_cache();
    let (fits, wcs, src) = saturn_fits(25.0);
    let out = tmp("saturn-addon");
    let _ = std::fs::remove_dir_all(&out);
    let (code, stdout, stderr) = addon(
        &fits,
        &[
            "--name",
            "Test Saturn:TS 1",
            "--distance",
            "3000",
            "--size",
            "64",
            "--json",
        ],
        &out,
    );
    assert_eq!(code, 0, "{stderr}");
    let doc: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    assert_eq!(doc["placed_by"], "wcs");
    assert_eq!(doc["image"]["kind"], "linear");
    assert_eq!(doc["image"]["bits"], -32);
    // 25° at CRVAL; at the image's centre, 27 pixels (15″) from it, north has turned by
    // Δα·sin δ ≈ 3″ (the meridians converge).
    assert!((doc["rotation_deg"].as_f64().expect("rot") - 25.0).abs() < 0.01);
    assert!(out.join("Test Saturn.dsc").exists() && out.join("saturn-25.fits").exists());

    let universe = Universe::load(std::slice::from_ref(&out), Some(64)).expect("the add-on loads");
    let id = universe.catalog.find("TS 1").expect("by alias");
    assert!(
        matches!(&universe.volumes[&id], VolumeLocation::Reconstructed { image, .. } if image.ends_with("saturn-25.fits"))
    );
    let o = universe.catalog.get(id).expect("object");
    let p = universe.placement(id).expect("placement");
    let (w, h) = (src.width() as f64, src.height() as f64);
    // The position is the central star (or the centre), through the WCS, within 2″, at
    // 3000 ly.
    assert!((o.position_ly.length() - 3000.0).abs() < 1e-6);
    let cs = o_central_star(&universe, id);
    let star_px = [cs.x * w / 2.0 + w / 2.0, h / 2.0 - cs.y * w / 2.0];
    let star_sky = wcs.pixel_to_sky([star_px[0] + 0.5, h - star_px[1] + 0.5]);
    let pos_sky = eq_from_universe(o.position_ly.normalize());
    let off = arcsec(star_sky, pos_sky);
    assert!(off < 2.0, "position {off}\" from the WCS's star");
    // The box centre lies where the WCS puts the image's centre pixel.
    let centre_sky = wcs.pixel_to_sky([(w + 1.0) / 2.0, (h + 1.0) / 2.0]);
    let off = arcsec(centre_sky, eq_from_universe(p.center_ly.normalize()));
    assert!(off < 2.0, "box centre {off}\" from the WCS centre");
    eprintln!(
        "star at {star_px:?} px; position {:.3}\" off",
        arcsec(star_sky, pos_sky)
    );

    // Seen from the Sun's side with north up, the nebula lies on the sky as the image does
    // through its WCS.
    let dims = universe.volume_dims(id).expect("dims");
    let earth = nebula_camera(&p, dims, View::Earth, None, 30f64.to_radians());
    let north = universe_from_eq(DVec3::Z);
    let camera = Camera::look_at(earth.position_ly, p.center_ly, north, 30f64.to_radians());
    let size = [128u32, 128];
    let settings = |i| RenderSettings {
        intensity: universe.catalog_intensity(i),
        ..RenderSettings::default()
    };
    let shot = universe
        .render_shot(gpu(), &camera, size, settings, false)
        .expect("render");
    let resampled = resample_through_wcs(&src, &wcs, &camera, p.center_ly, size);
    let lum = |img: &image::RgbaImage| -> Vec<f64> {
        img.pixels()
            .map(|q| (q[0] as f64 + q[1] as f64 + q[2] as f64) / 3.0)
            .collect()
    };
    let r = correlation(&lum(&shot), &resampled);
    eprintln!("north-up shot vs the image through its WCS: correlation {r:.4}");
    assert!(r >= 0.9, "correlation {r}");
    // And the same shot turned 30° disagrees (the test can fail).
    let turned = Camera::look_at(
        earth.position_ly,
        p.center_ly,
        DQuat::from_axis_angle((p.center_ly).normalize(), 0.5) * north,
        30f64.to_radians(),
    );
    let other = universe
        .render_shot(gpu(), &turned, size, settings, false)
        .expect("render");
    let r_turned = correlation(&lum(&other), &resampled);
    assert!(r_turned < r - 0.05, "turned {r_turned} vs {r}");

    // shot --view earth reproduces the image.
    let earth = nebula_camera(&p, dims, View::Earth, None, 45f64.to_radians());
    let img = universe
        .render_shot(gpu(), &earth, [src.width(), src.height()], settings, false)
        .expect("render");
    let d = common::diff(&img, &prepared_rgba(&fits));
    eprintln!(
        "earth view vs the image: mean {:.2}/255, max {}",
        d.mean, d.max
    );
    assert!(d.mean < 12.0, "{d:?}");
}

#[test]
fn issue_24_a_mirrored_wcs_places_the_same_sky_the_same_way() {
    common::in_process_cache();
    let place = |mirror: bool| {
        let (fits, _, _) = saturn_fits_as(-40.0, mirror);
        let out = tmp(&format!("mirror-{mirror}"));
        let _ = std::fs::remove_dir_all(&out);
        let (code, stdout, stderr) = addon(
            &fits,
            &[
                "--name",
                "M",
                "--distance",
                "3000",
                "--size",
                "32",
                "--json",
            ],
            &out,
        );
        assert_eq!(code, 0, "{stderr}");
        let doc: serde_json::Value = serde_json::from_str(&stdout).expect("json");
        assert_eq!(doc["image"]["mirrored"], mirror);
        let u = Universe::load(std::slice::from_ref(&out), Some(32)).expect("loads");
        let id = u.catalog.find("M").expect("found");
        let p = u.placement(id).expect("placement");
        let camera = nebula_camera(&p, u.volume_dims(id).expect("dims"), View::Earth, None, 0.6);
        let shot = u
            .render_shot(
                gpu(),
                &camera,
                [96, 96],
                |i| RenderSettings {
                    intensity: u.catalog_intensity(i),
                    ..RenderSettings::default()
                },
                false,
            )
            .expect("render");
        (p, shot)
    };
    let (a, shot_a) = place(false);
    let (b, shot_b) = place(true);
    // The same box on the sky, turned the same way: a mirrored image is turned back before
    // it is reconstructed, so the orientation stays a rotation.
    assert!(a.orientation.angle_between(b.orientation).to_degrees() < 0.01);
    let sep = arcsec(a.center_ly, b.center_ly);
    assert!(sep < 0.5, "{sep}\"");
    assert!((a.radius_ly / b.radius_ly - 1.0).abs() < 1e-9);
    let d = common::diff(&shot_a, &shot_b);
    eprintln!("mirrored vs plain FITS from Earth: {d:?}");
    assert!(d.mean < 0.5, "{d:?}");
}

#[test]
fn issue_24_a_stretch_is_written_as_the_image_beside_the_entry() {
    let out = tmp("stretched-addon");
    let _ = std::fs::remove_dir_all(&out);
    let src = photo("ngc6826");
    let (code, stdout, stderr) = addon(
        &src,
        &[
            "--name",
            "Stretched",
            "--distance",
            "2000",
            "--ra",
            "19.7",
            "--dec",
            "50.5",
            "--field",
            "33",
            "--stretch",
            "asinh",
            "--size",
            "32",
            "--json",
        ],
        &out,
    );
    assert_eq!(code, 0, "{stderr}");
    let doc: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    assert_eq!(doc["image"]["stretch"], "asinh");
    assert_eq!(doc["image"]["emission"], "stretched");
    let mesh = out.join("Stretched.png");
    let img = imagery::load(&mesh).expect("the stretched image");
    assert_eq!(img.bits, 16);
    let orig = image::open(&src).expect("photo").to_rgb8();
    for (p, q) in img.plane.data.iter().zip(orig.pixels()).step_by(97) {
        for c in 0..3 {
            // asinh(10 v)/asinh(10), by hand.
            let v = q[c] as f64 / 255.0;
            let want = (10.0 * v).asinh() / 10f64.asinh();
            assert!(
                (p[c] as f64 - want).abs() < 1.0 / 65535.0,
                "{p:?} vs {want}"
            );
        }
    }
    assert!(out.join("Stretched.dsc").exists());
}

/// The CentralStar of object `id`.
fn o_central_star(u: &Universe, id: usize) -> DVec3 {
    match &u.catalog.get(id).expect("object").kind {
        nebulon::catalog::ObjectKind::Nebula { central_star, .. } => *central_star,
        other => panic!("{other:?}"),
    }
}

fn prepared_rgba(path: &Path) -> image::RgbaImage {
    imagery::load(path)
        .expect("reads")
        .prepared(Stretch::Linear)
        .to_rgba8()
}

/// The image's luminance seen through `camera` at the nebula's distance: each pixel's ray
/// meets the plane through the box centre across the line of sight; that point's direction
/// from the Sun goes through the WCS back to an image pixel (bilinear, 0 outside).
fn resample_through_wcs(
    src: &image::RgbaImage,
    wcs: &TanWcs,
    camera: &Camera,
    centre: DVec3,
    size: [u32; 2],
) -> Vec<f64> {
    let (w, h) = (src.width() as f64, src.height() as f64);
    let eye = camera.position_ly;
    let f = (centre - eye).normalize();
    let right = camera.orientation * DVec3::X;
    let up = camera.orientation * DVec3::Y;
    let t = (camera.fov_y_rad / 2.0).tan();
    let aspect = size[0] as f64 / size[1] as f64;
    let lum = |c: f64, r: f64| -> f64 {
        if c < 0.0 || r < 0.0 || c >= w || r >= h {
            return 0.0;
        }
        let q = src.get_pixel(c as u32, r as u32);
        (q[0] as f64 + q[1] as f64 + q[2] as f64) / 3.0
    };
    let mut out = Vec::new();
    for j in 0..size[1] {
        for i in 0..size[0] {
            let x = (2.0 * (i as f64 + 0.5) / size[0] as f64 - 1.0) * t * aspect;
            let y = (1.0 - 2.0 * (j as f64 + 0.5) / size[1] as f64) * t;
            let d = (f + right * x + up * y).normalize();
            let s = (centre - eye).dot(f) / d.dot(f);
            let sky = eq_from_universe((eye + d * s).normalize());
            let p = wcs.sky_to_pixel(sky);
            // FITS pixel (1-based, from the bottom) → picture position (centres at +0.5).
            let (px, py) = (p[0] - 0.5, h - p[1] + 0.5);
            let (x0, y0) = ((px - 0.5).floor(), (py - 0.5).floor());
            let (fx, fy) = (px - 0.5 - x0, py - 0.5 - y0);
            let v = lum(x0, y0) * (1.0 - fx) * (1.0 - fy)
                + lum(x0 + 1.0, y0) * fx * (1.0 - fy)
                + lum(x0, y0 + 1.0) * (1.0 - fx) * fy
                + lum(x0 + 1.0, y0 + 1.0) * fx * fy;
            out.push(v);
        }
    }
    out
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

/// Emission per voxel in the photograph's units: byte × intensity.
fn emission(r: &reconstruct::Reconstruction) -> Vec<f64> {
    r.voxels
        .iter()
        .map(|&b| b as f64 * r.view.intensity as f64)
        .collect()
}

#[test]
fn issue_24_png_tiff_and_jpeg_give_the_same_volume_and_16_bit_tiff_reconstructs() {
    let png = photo("ngc7009");
    let src = image::open(&png).expect("photo").to_rgb8();
    let tif = tmp("saturn.tif");
    src.save_with_format(&tif, image::ImageFormat::Tiff)
        .expect("tiff");
    let jpg = tmp("saturn.jpg");
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 95)
        .encode_image(&src)
        .expect("jpeg");
    std::fs::write(&jpg, bytes).expect("write");
    let opts = Options {
        size: 64,
        ..Options::default()
    };
    let make = |p: &Path| {
        let img = imagery::load(p).expect("reads");
        reconstruct::reconstruct(&img.prepared(Stretch::Linear), &opts, &|_| {}).expect("made")
    };
    let a = make(&png);
    let scale = a.view.intensity as f64;
    let ea = emission(&a);
    for (name, path, limit) in [("TIFF", &tif, 0.05), ("JPEG", &jpg, 1.5)] {
        let b = make(path);
        assert_eq!(a.dims, b.dims, "{name}");
        let eb = emission(&b);
        // Mean over the voxels either volume lights, in bytes of the PNG's volume.
        let (mut sum, mut n) = (0.0, 0usize);
        for (x, y) in ea.iter().zip(&eb) {
            if *x > 0.0 || *y > 0.0 {
                sum += (x - y).abs() / scale;
                n += 1;
            }
        }
        let mean = sum / n.max(1) as f64;
        eprintln!("{name} vs PNG: mean {mean:.4}/255 over {n} lit voxels");
        assert!(mean <= limit, "{name}: {mean}");
    }
    // 16-bit TIFF: linear data, reconstructed.
    let t16 = tmp("saturn16.tif");
    let wide = image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::from_fn(
        src.width(),
        src.height(),
        |x, y| image::Rgb(src.get_pixel(x, y).0.map(|v| v as u16 * 200)),
    );
    image::DynamicImage::ImageRgb16(wide)
        .save_with_format(&t16, image::ImageFormat::Tiff)
        .expect("tiff16");
    let img = imagery::load(&t16).expect("reads");
    assert_eq!((img.bits, img.kind), (16, Kind::Linear));
    let r = make(&t16);
    assert_eq!(r.dims[..2], a.dims[..2]);
}

#[test]
fn issue_24_placement_by_flags_is_within_4_arcsec_and_turned_as_asked() {
    common::in_process_cache();
    let out = tmp("flags-addon");
    let _ = std::fs::remove_dir_all(&out);
    let (ra_h, dec, rot): (f64, f64, f64) = (5.5, -20.25, 40.0);
    let (code, _, stderr) = addon(
        &photo("ngc6826"),
        &[
            "--name",
            "Flagged",
            "--distance",
            "1500",
            "--ra",
            "5.5",
            "--dec",
            "-20.25",
            "--field",
            "60",
            "--rotation",
            "40",
            "--size",
            "32",
        ],
        &out,
    );
    assert_eq!(code, 0, "{stderr}");
    let universe = Universe::load(std::slice::from_ref(&out), Some(32)).expect("loads");
    let id = universe.catalog.find("Flagged").expect("found");
    let p = universe.placement(id).expect("placement");
    let want = eq_unit(ra_h * 15.0, dec);
    let got = eq_from_universe(p.center_ly.normalize());
    let off = arcsec(want, got);
    eprintln!("box centre {off:.4}\" from --ra/--dec");
    assert!(off < 4.0, "{off}");
    // +y is north turned 40° towards east; +z to the Sun; Radius half of 60″ (a square
    // image) at 1500 ly.
    let (a, d) = ((ra_h * 15.0f64).to_radians(), dec.to_radians());
    let east = DVec3::new(-a.sin(), a.cos(), 0.0);
    let north = DVec3::new(-d.sin() * a.cos(), -d.sin() * a.sin(), d.cos());
    let up = universe_from_eq(north * rot.to_radians().cos() + east * rot.to_radians().sin());
    assert!((p.orientation * DVec3::Y).angle_between(up).to_degrees() < 0.01);
    let to_sun = -universe_from_eq(want);
    assert!(
        (p.orientation * DVec3::Z)
            .angle_between(to_sun)
            .to_degrees()
            < 0.01
    );
    let radius = 1500.0 * (30f64 / 3600.0).to_radians().tan();
    assert!((p.radius_ly / radius - 1.0).abs() < 1e-6);
}

/// The four demo photo nebulae: the hand-made entries this issue replaced (catalog before
/// issue 24), and the flags their footprints give (`catalogs/CREDITS.md`, read as in
/// `tests/demo_photos.rs`: centre, field across the width, rotation of up from north
/// towards east).
struct Demo {
    name: &'static str,
    stem: &'static str,
    distance: f64,
    flags: [&'static str; 4],
    /// RA h, Dec °, Radius, Axis, Angle, CentralStar of the hand-made entry.
    old: (f64, f64, f64, [f64; 3], f64, [f64; 3]),
}

const DEMOS: [Demo; 4] = [
    Demo {
        name: "Calabash Nebula",
        stem: "calabash",
        distance: 5000.0,
        flags: ["7.7046333", "-14.716300", "70.088", "-0.2021"],
        old: (
            7.7047,
            -14.7139,
            0.8495,
            [-0.82227, 0.56711, -0.04756],
            45.672,
            [-0.100, 0.246, 0.0],
        ),
    },
    Demo {
        name: "Red Rectangle",
        stem: "red-rectangle",
        distance: 2300.0,
        flags: ["6.3328467", "-10.637400", "28.907", "-0.2108"],
        old: (
            6.3328,
            -10.6375,
            0.1612,
            [-0.98927, 0.14440, -0.02234],
            34.434,
            [0.171, -0.024, 0.0],
        ),
    },
    Demo {
        name: "NGC 6826",
        stem: "ngc6826",
        distance: 2000.0,
        flags: ["19.7467191", "50.525366", "33.338", "31.4510"],
        old: (
            19.7467,
            50.5250,
            0.1616,
            [-0.16000, -0.76439, 0.62459],
            173.888,
            [-0.008, -0.088, 0.0],
        ),
    },
    Demo {
        name: "NGC 7009",
        stem: "ngc7009",
        distance: 3000.0,
        flags: ["21.0697000", "-11.363500", "145.426", "0.0054"],
        old: (
            21.0697,
            -11.3633,
            1.0576,
            [-0.12612, -0.98651, 0.10437],
            136.175,
            [0.0, 0.010, 0.0],
        ),
    },
];

#[test]
fn issue_24_the_demo_photo_nebulae_are_what_addon_photo_writes_for_them() {
    common::in_process_cache();
    let universe = Universe::load(&[], Some(48)).expect("demo");
    for demo in DEMOS {
        let id = universe.catalog.find(demo.name).expect(demo.name);
        let o = universe.catalog.get(id).expect("object");
        let p = universe.placement(id).expect("placement");
        // Against the hand-made entry: the same box, turned the same way, the same size.
        let (ra, dec, radius, axis, angle, star) = demo.old;
        let q_old = DQuat::from_axis_angle(DVec3::from_array(axis).normalize(), angle.to_radians());
        let centre_old = universe_from_equatorial(ra, dec, demo.distance)
            - q_old * (DVec3::from_array(star) * radius);
        let turn = p.orientation.angle_between(q_old).to_degrees();
        let moved = p.center_ly.distance(centre_old) / radius;
        eprintln!(
            "{}: turned {turn:.4}° from the hand-made entry, box moved {moved:.5} radii, \
             Radius {:.5} vs {radius}",
            demo.name, p.radius_ly
        );
        assert!(turn < 0.05, "{}: {turn}°", demo.name);
        assert!(moved < 3e-3, "{}: {moved}", demo.name);
        assert!((p.radius_ly / radius - 1.0).abs() < 2e-3, "{}", demo.name);

        // And the entry is what `nebulon addon photo` writes from the footprint's flags.
        let out = tmp(&format!("demo-{}", demo.stem));
        let _ = std::fs::remove_dir_all(&out);
        let [ra_f, dec_f, field, rot] = demo.flags;
        let d = demo.distance.to_string();
        let (code, stdout, stderr) = addon(
            &photo(demo.stem),
            &[
                "--name",
                demo.name,
                "--distance",
                &d,
                "--ra",
                ra_f,
                "--dec",
                dec_f,
                "--field",
                field,
                "--rotation",
                rot,
                "--size",
                "48",
                "--json",
            ],
            &out,
        );
        assert_eq!(code, 0, "{stderr}");
        let doc: serde_json::Value = serde_json::from_str(&stdout).expect("json");
        let w = &doc["placement"];
        let f = |k: &str| w[k].as_f64().expect(k);
        let v = |k: &str, i: usize| w[k][i].as_f64().expect(k);
        let pos = universe_from_equatorial(f("ra_hours"), f("dec_deg"), demo.distance);
        assert!(arcsec(pos, o.position_ly) < 0.01, "{}: position", demo.name);
        assert!(
            (f("radius_ly") / o.radius_ly - 1.0).abs() < 1e-6,
            "{}",
            demo.name
        );
        let q = DQuat::from_axis_angle(
            DVec3::new(v("axis", 0), v("axis", 1), v("axis", 2)),
            f("angle_deg").to_radians(),
        );
        assert!(
            q.angle_between(o.orientation()).to_degrees() < 1e-4,
            "{}",
            demo.name
        );
        let cs = o_central_star(&universe, id);
        for (i, c) in cs.to_array().iter().enumerate() {
            assert!(
                (v("central_star", i) - c).abs() < 1e-5,
                "{}: star",
                demo.name
            );
        }
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
fn issue_24_broken_inputs_exit_1_with_the_file_and_leave_no_folder() {
    use common::fits::{header, padded, primary};
    let full = [header(&primary(16, &[8, 6], &[])), padded(vec![0u8; 96])].concat();
    let files: Vec<(&str, Vec<u8>)> = vec![
        ("trunc.fits", full[..2900].to_vec()),
        ("naxis0.fits", header(&primary(16, &[], &[]))),
        ("text.jpg", b"hello, I am text, not a JPEG".to_vec()),
        ("zero.tif", zero_width_tiff()),
        (
            "sin.fits",
            [
                header(&primary(
                    -32,
                    &[8, 6],
                    &[
                        ("CTYPE1", "'RA---SIN'".to_owned()),
                        ("CTYPE2", "'DEC--SIN'".to_owned()),
                    ],
                )),
                padded(vec![0; 192]),
            ]
            .concat(),
        ),
    ];
    let good = photo("ngc6826");
    let mut cases: Vec<(PathBuf, Vec<&str>, &str)> = Vec::new();
    for (name, bytes) in &files {
        let p = tmp(name);
        std::fs::write(&p, bytes).expect("write");
        let want = match *name {
            "trunc.fits" => "truncated data",
            "naxis0.fits" => "NAXIS 0",
            "text.jpg" => "not an image",
            "zero.tif" => "zero.tif",
            _ => "RA---SIN",
        };
        cases.push((p, vec!["--ra", "1", "--dec", "2", "--field", "30"], want));
    }
    // Out-of-range placement flags are usage errors (exit 2, tests/cli_trust.rs).
    cases.push((good.clone(), vec![], "no world coordinates"));
    for (image, extra, want) in cases {
        let out = tmp("broken-addon");
        let _ = std::fs::remove_dir_all(&out);
        let mut args = vec!["--name", "Broken", "--distance", "100"];
        args.extend(extra.iter().copied());
        let (code, stdout, stderr) = addon(&image, &args, &out);
        assert_eq!(code, 1, "{image:?} {extra:?}: {stderr}");
        assert!(stderr.contains(want), "{image:?} {extra:?}: {stderr}");
        assert!(stderr.contains(&image.display().to_string()), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(stdout.is_empty());
        assert!(!out.exists(), "{image:?}: a folder was left");
        let leftovers: Vec<_> = std::fs::read_dir(out.parent().expect("parent"))
            .expect("dir")
            .filter_map(Result::ok)
            .filter(|e| e.file_name().to_string_lossy().starts_with(".broken-addon"))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }
    let out = tmp("broken-addon");
    let (code, _, stderr) = addon(
        &good,
        &[
            "--name",
            "Broken",
            "--distance",
            "-5",
            "--ra",
            "1",
            "--dec",
            "2",
            "--field",
            "30",
        ],
        &out,
    );
    // A usage error now (issue 29), before anything is made.
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("distance -5 is outside"), "{stderr}");
    assert!(!out.exists());
    // A picture that decodes but holds nothing fails in the reconstruction, after the
    // folder was begun: it is removed.
    let black = tmp("black.png");
    image::RgbImage::new(64, 64).save(&black).expect("write");
    let (code, _, stderr) = addon(
        &black,
        &[
            "--name",
            "Broken",
            "--distance",
            "5",
            "--ra",
            "1",
            "--dec",
            "2",
            "--field",
            "30",
        ],
        &out,
    );
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("nothing in the photograph"), "{stderr}");
    assert!(stderr.contains(&black.display().to_string()), "{stderr}");
    assert!(!out.exists());
    let leftovers = std::fs::read_dir(out.parent().expect("parent"))
        .expect("dir")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with(".broken-addon"))
        .count();
    assert_eq!(leftovers, 0);
}

/// A little-endian baseline TIFF whose ImageWidth is 0.
fn zero_width_tiff() -> Vec<u8> {
    let entries: [(u16, u16, u32); 9] = [
        (256, 3, 0),
        (257, 3, 10),
        (258, 3, 8),
        (259, 3, 1),
        (262, 3, 1),
        (273, 4, 8),
        (277, 3, 1),
        (278, 3, 10),
        (279, 4, 0),
    ];
    let mut b = b"II*\0".to_vec();
    b.extend(8u32.to_le_bytes());
    b.extend((entries.len() as u16).to_le_bytes());
    for (tag, ty, value) in entries {
        b.extend(tag.to_le_bytes());
        b.extend(ty.to_le_bytes());
        b.extend(1u32.to_le_bytes());
        if ty == 3 {
            b.extend((value as u16).to_le_bytes());
            b.extend([0, 0]);
        } else {
            b.extend(value.to_le_bytes());
        }
    }
    b.extend(0u32.to_le_bytes());
    b
}
