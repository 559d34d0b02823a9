//! Issue 29: a nebula with a volume but no `AbsMag` shines with its volume's own light
//! (`nebulon::volume::light`), and the zero point of that magnitude is the demo's eight
//! nebulae's. Every number here is worked from the `.vol` bytes and the formula as the module
//! states it, not through the module's own functions (its zero point excepted, which is what
//! the calibration test checks).

mod common;

use std::path::Path;

use glam::DVec3;
use nebulon::universe::{Universe, demo_catalog_path};
use nebulon::view::Camera;
use nebulon::view::starlight::{FaintestMag, StarLight, apparent_magnitude, star_look};
use nebulon::volume::light::ZERO_POINT_MAG;

/// How far a demo nebula's magnitude from its volume's light may lie from its catalog
/// AbsMag: the calibration's largest residual, measured 5.69 mag (M2-9; rms 2.9 over the
/// eight, `issue_29_demo_zero_point` prints them).
const DEMO_SCATTER_MAG: f64 = 5.75;

/// The light `intensity · R² · V_box · mean` of a `.vol` file, read from its bytes: the
/// header's dims, the box `Π 2·dims/max`, the BT.709-weighted mean voxel value / 255.
fn light_from_bytes(path: &Path, intensity: f64, radius_ly: f64) -> f64 {
    let bytes = std::fs::read(path).expect("the volume is there");
    let dim = |i: usize| u32::from_le_bytes(bytes[4 * i..4 * i + 4].try_into().expect("4 bytes"));
    let dims = [dim(0), dim(1), dim(2)];
    let n = dims.iter().map(|&d| d as usize).product::<usize>();
    let voxels = &bytes[12..];
    assert_eq!(voxels.len(), 3 * n, "{}", path.display());
    let mut y = 0.0f64;
    for v in voxels.chunks_exact(3) {
        y += 0.2126 * f64::from(v[0]) + 0.7152 * f64::from(v[1]) + 0.0722 * f64::from(v[2]);
    }
    let mean = y / 255.0 / n as f64;
    let max = f64::from(*dims.iter().max().expect("three"));
    let box_volume: f64 = dims.iter().map(|&d| 2.0 * f64::from(d) / max).product();
    intensity * radius_ly * radius_ly * box_volume * mean
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The zero point is the median over the demo's eight of AbsMag + 2.5·log10(L), each L from
/// its volume at the demo size (128) and the intensity it is drawn with; each nebula's
/// magnitude from its light then lies within the calibration's scatter of its catalog's.
#[test]
fn issue_29_demo_zero_point() {
    // In-process work and the child share this binary's own cache, never the user's.
    common::in_process_cache();
    let universe = Universe::load(&[demo_catalog_path()], Some(128)).expect("demo catalog");
    let mut fitted = Vec::new();
    for (&id, loc) in &universe.volumes {
        let o = universe.catalog.get(id).expect("listed");
        let catalog_mag = f64::from(o.abs_mag.expect("every demo nebula has an AbsMag"));
        loc.materialize().expect("the demo volume is made");
        let intensity = f64::from(universe.catalog_intensity(id));
        let l = light_from_bytes(loc.path(), intensity, o.radius_ly);
        let zp = catalog_mag + 2.5 * l.log10();
        eprintln!(
            "{:<40} AbsMag {catalog_mag:+.2}  intensity {intensity:8.4}  L {l:.4e}  ZP {zp:+.3}",
            o.name()
        );
        fitted.push((o.name().to_owned(), zp));
    }
    assert_eq!(fitted.len(), 8, "the demo's eight nebulae");
    let mut zps: Vec<f64> = fitted.iter().map(|f| f.1).collect();
    let zp = median(&mut zps);
    let residuals: Vec<f64> = fitted.iter().map(|f| f.1 - zp).collect();
    let rms = (residuals.iter().map(|r| r * r).sum::<f64>() / 8.0).sqrt();
    let worst = residuals.iter().fold(0.0f64, |a, r| a.max(r.abs()));
    eprintln!(
        "zero point {zp:.3} (median of the eight), residual rms {rms:.3} mag, largest {worst:.3}"
    );
    assert!(
        (zp - ZERO_POINT_MAG).abs() < 0.01,
        "the fitted zero point {zp:.4} is not ZERO_POINT_MAG {ZERO_POINT_MAG}"
    );
    for (name, z) in &fitted {
        // The derived magnitude ZP − 2.5·log10(L) minus the catalog's is ZP − zp_i.
        let off = ZERO_POINT_MAG - z;
        assert!(
            off.abs() <= DEMO_SCATTER_MAG,
            "{name}: its light gives a magnitude {off:+.2} from its catalog AbsMag"
        );
    }
}

/// A catalog with one volume nebula and no AbsMag, 5000 ly away: its magnitude is its
/// light's, worked here from the `.vol` bytes, and its point from the Sun carries no more
/// light than a star of that magnitude.
#[test]
fn issue_29_a_volume_without_absmag_shines_with_its_own_light() {
    // In-process work and the child share this binary's own cache, never the user's.
    common::in_process_cache();
    let dir = std::env::temp_dir().join(format!("nebulon-volume-light-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    // 24×12×6, a blob brighter in green, so the weights and the box both matter.
    let dims = [24u32, 12, 6];
    let mut bytes = Vec::new();
    for d in dims {
        bytes.extend_from_slice(&d.to_le_bytes());
    }
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let r2 = (x as f64 - 12.0).powi(2) + (y as f64 - 6.0).powi(2) * 4.0;
                let v = (255.0 * (-r2 / 30.0).exp()) as u8;
                bytes.extend_from_slice(&[v / 2, v, (z * 10) as u8]);
            }
        }
    }
    std::fs::write(dir.join("blob.vol"), &bytes).expect("write the volume");
    std::fs::write(
        dir.join("far.dsc"),
        "Nebula \"Far Blob\"\n{\n\tMesh \"blob.vol\"\n\tRA 5.5\n\tDec -5\n\tDistance 5000\n\
         \tRadius 3\n\tIntensity 2\n}\n",
    )
    .expect("write the catalog");

    let universe = Universe::load(&[dir.join("far.dsc")], None).expect("loads");
    let id = universe.catalog.find("Far Blob").expect("the nebula");
    assert_eq!(universe.catalog.get(id).and_then(|o| o.abs_mag), None);
    universe.settle_light();
    let got = f64::from(universe.abs_mag(id).expect("its light is measured"));
    let want = ZERO_POINT_MAG - 2.5 * light_from_bytes(&dir.join("blob.vol"), 2.0, 3.0).log10();
    assert!(got.is_finite());
    assert!((got - want).abs() < 1e-4, "{got} vs {want}");

    // From the Sun (5000 ly away, far outside residency), at the brightest limit.
    let o = universe.catalog.get(id).expect("the nebula");
    let camera = Camera::look_at(DVec3::ZERO, o.position_ly, DVec3::Y, 45f64.to_radians());
    let size = [640, 360];
    let faintest = FaintestMag::MAX;
    let light = StarLight {
        faintest_mag: FaintestMag::clamped(faintest),
        ..StarLight::default()
    };
    let app = apparent_magnitude(want, o.position_ly.length()) as f32;
    let star = star_look(app, &light);
    let sprite = universe.sprite_of(id, &camera, size, faintest);
    // A star's light: its core profile integrates to peak·πR²/3, its glare's to
    // peak·πR²/10 (`nebulon::view::starlight`); the sprite has the core's profile.
    let star_light = star.map_or(0.0, |s| {
        s.core_peak * s.core_radius_px.powi(2) / 3.0
            + s.glare_peak * s.glare_radius_px.powi(2) / 10.0
    });
    let sprite_light = sprite.map_or(0.0, |s| s.colour[3] * s.position_radius[3].powi(2) / 3.0);
    eprintln!(
        "M {got:.3}, m {app:.3} from the Sun: star light {star_light:.4e}, point light {sprite_light:.4e}"
    );
    assert!(
        star.is_some(),
        "m {app} is brighter than the limit {faintest}, so the point must be drawn"
    );
    assert!(sprite_light > 0.0, "the point is drawn");
    assert!(
        sprite_light <= star_light * (1.0 + 1e-5),
        "the point ({sprite_light}) is brighter than a star of m {app} ({star_light})"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `nebulon addon photo` writes the magnitude of the image's light into the entry, with a
/// comment that says so: the formula on the cached volume's bytes, and what the universe
/// derives for the same entry without the line.
#[test]
fn issue_29_addon_photo_writes_the_derived_absmag() {
    // In-process work and the child share this binary's own cache, never the user's.
    common::in_process_cache();
    let dir = std::env::temp_dir().join(format!("nebulon-addon-light-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("addon");
    let photo = Path::new(env!("CARGO_MANIFEST_DIR")).join("catalogs/ngc6826.png");
    let run = common::nebulon_with_cache(common::in_process_cache())
        .args(["addon", "photo"])
        .arg(&photo)
        .args([
            "--name",
            "Light Test",
            "--distance",
            "2000",
            "--ra",
            "19.7",
            "--dec",
            "50.5",
            "--field",
            "33",
            "--size",
            "32",
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(0), "{err}");
    let doc: serde_json::Value = serde_json::from_slice(&run.stdout).expect("json");
    let cache = Path::new(doc["cache"].as_str().expect("cache path")).to_owned();
    let text = std::fs::read_to_string(out.join("Light Test.dsc")).expect("the entry");
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("AbsMag"))
        .unwrap_or_else(|| panic!("no AbsMag in\n{text}"));
    assert!(line.contains("derived from the image's light"), "{line}");
    let written: f64 = line
        .split_whitespace()
        .nth(1)
        .expect("a value")
        .parse()
        .expect("a number");
    let radius: f64 = text
        .lines()
        .find_map(|l| l.trim_start().strip_prefix("Radius"))
        .and_then(|r| r.split_whitespace().next())
        .expect("Radius")
        .parse()
        .expect("a number");
    let intensity: f64 = std::fs::read_to_string(cache.with_extension("intensity"))
        .expect("the intensity beside the volume")
        .trim()
        .parse()
        .expect("a number");
    let want = ZERO_POINT_MAG - 2.5 * light_from_bytes(&cache, intensity, radius).log10();
    assert!(
        (written - want).abs() <= 0.005 + 1e-9,
        "{written} vs {want}"
    );

    // The same entry without the line: the universe derives the same magnitude.
    let bare: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("AbsMag"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(out.join("Light Test.dsc"), bare).expect("rewrite");
    let universe = Universe::load(std::slice::from_ref(&out), Some(32)).expect("loads");
    let id = universe.catalog.find("Light Test").expect("the add-on");
    universe.settle_light();
    let derived = f64::from(universe.abs_mag(id).expect("measured"));
    assert!((derived - want).abs() < 1e-4, "{derived} vs {want}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Until a volume's light is measured (here: a photograph not reconstructed yet), its
/// nebula's point is the faintest choice, none at all, where it used to be drawn at full
/// brightness; once the volume is made, the next settle measures it and the point shows. A
/// nebula with neither a volume nor a magnitude is drawn as before.
#[test]
fn issue_29_an_unmeasured_volume_draws_no_point() {
    // In-process work and the child share this binary's own cache, never the user's.
    common::in_process_cache();
    let dir = std::env::temp_dir().join(format!("nebulon-unmeasured-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    // A blob no other run has drawn (the cache is keyed by the image's bytes).
    let seed = (std::process::id() % 200) as f64;
    let img = image::RgbImage::from_fn(48, 48, |x, y| {
        let r2 = (x as f64 - 24.0).powi(2) + (y as f64 - 24.0).powi(2);
        let v = (250.0 * (-r2 / (60.0 + seed)).exp()) as u8;
        image::Rgb([v, v, v / 2])
    });
    img.save(dir.join("blob.png"))
        .expect("write the photograph");
    std::fs::write(
        dir.join("two.dsc"),
        "Nebula \"Not Yet\"\n{\n\tMesh \"blob.png\"\n\tRA 5.5\n\tDec -5\n\tDistance 500\n\
         \tRadius 3\n}\nNebula \"No Volume\"\n{\n\tRA 5.5\n\tDec -5.5\n\tDistance 500\n\
         \tRadius 3\n}\n",
    )
    .expect("write the catalog");
    let universe = Universe::load(&[dir.join("two.dsc")], Some(16)).expect("loads");
    universe.settle_light();
    let not_yet = universe.catalog.find("Not Yet").expect("listed");
    let no_volume = universe.catalog.find("No Volume").expect("listed");
    let loc = universe.volumes.get(&not_yet).expect("a volume nebula");
    assert!(!loc.is_made(), "{loc:?} is already in the cache");
    assert_eq!(universe.abs_mag(not_yet), None);
    let target = universe.catalog.get(not_yet).expect("listed").position_ly;
    let camera = Camera::look_at(DVec3::ZERO, target, DVec3::Y, 45f64.to_radians());
    let size = [640, 360];
    assert_eq!(
        universe.sprite_of(not_yet, &camera, size, FaintestMag::MAX),
        None
    );
    let s = universe
        .sprite_of(no_volume, &camera, size, FaintestMag::MAX)
        .expect("drawn as before");
    assert!(s.colour[3] > 0.0);
    // Made (as the residency loader makes it on approach), then measured.
    loc.materialize().expect("reconstructs");
    universe.settle_light();
    let m = universe.abs_mag(not_yet).expect("measured once made");
    assert!(m.is_finite(), "{m}");
    assert!(
        universe
            .sprite_of(not_yet, &camera, size, FaintestMag::MAX)
            .is_some()
    );
    for f in loc.cache_files() {
        let _ = std::fs::remove_file(f);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
