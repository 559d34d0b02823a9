//! Issue 27, the ground room: the generated stars against the real sky's counts, the sky
//! from the nebulae, and how long generating it takes.
//!
//! The model does not know the catalog; these tests count the bundled catalog
//! (catalogs/stars.dat) with the project's own loader and add it to the generated stars,
//! and compare with the real sky's counts (Hipparcos, Tycho-2, NOMAD: V ≤ 6 about 5,000;
//! 6–7.5 about 22,000; 7.5–9 about 150,000; 9–10.5 about 430,000). Positions of the
//! nebulae are catalogs/nebulae.dsc's RA, Dec and distance, through SPEC §2's formula.

use std::path::Path;
use std::sync::OnceLock;
use std::time::Instant;

use glam::DVec3;
use nebulon::catalog::stars::celstars;
use nebulon::galaxy::frame::universe_from_equatorial;
use nebulon::galaxy::{GalaxyModel, StarGenerator};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// (position ly, absolute magnitude) of every star of catalogs/stars.dat.
fn catalog() -> &'static Vec<(DVec3, f64)> {
    static C: OnceLock<Vec<(DVec3, f64)>> = OnceLock::new();
    C.get_or_init(|| {
        let bytes = std::fs::read(Path::new(ROOT).join("catalogs/stars.dat")).expect("stars.dat");
        let cat = celstars::read(&bytes);
        cat.records
            .iter()
            .map(|(r, _)| (r.pos_ly(), f64::from(r.abs_mag())))
            .collect()
    })
}

/// Catalog stars seen from `from` at V in (lo, hi] (no dust: from the Sun the catalog's
/// magnitudes already hold it).
fn catalog_count(from: DVec3, lo: f64, hi: f64) -> u64 {
    catalog()
        .iter()
        .filter(|(p, m)| {
            let d = (*p - from).length();
            if d <= 0.0 {
                return false;
            }
            let v = m + 5.0 * (d / 32.6156).log10();
            v > lo && v <= hi
        })
        .count() as u64
}

#[test]
fn from_the_sun_the_sky_has_the_real_skys_star_counts() {
    let g = StarGenerator::new(GalaxyModel::bundled());
    let t = Instant::now();
    let c = g.count(DVec3::ZERO, 10.5);
    eprintln!(
        "sky count from the Sun to V 10.5: {} generated stars in {:.2} s, cache {:.1} MiB",
        c.generated,
        t.elapsed().as_secs_f64(),
        g.cache_bytes() as f64 / f64::from(1 << 20)
    );
    assert!(g.cache_bytes() <= 256 << 20);
    let real = [
        (f64::NEG_INFINITY, 6.0, 5_000.0),
        (6.0, 7.5, 22_000.0),
        (7.5, 9.0, 150_000.0),
        (9.0, 10.5, 430_000.0),
    ];
    let mut bad = Vec::new();
    for (lo, hi, want) in real {
        let cat = catalog_count(DVec3::ZERO, lo, hi);
        let gen_n = c.between(lo, hi);
        let total = (cat + gen_n) as f64;
        eprintln!(
            "V ({lo}, {hi}]: catalog {cat} + generated {gen_n} = {total} (real sky {want}, {:+.1} %)",
            100.0 * (total / want - 1.0)
        );
        if (total / want - 1.0).abs() > 0.25 {
            bad.push((lo, hi, total, want));
        }
    }
    for b in &c.bands {
        eprintln!(
            "b [{:+.0}, {:+.0}]: {} generated, {:.2} per square degree",
            b.b_min_deg, b.b_max_deg, b.generated, b.per_square_degree
        );
    }
    assert!(bad.is_empty(), "{bad:?}");
    // The counts rise towards the band and fall towards the poles, north and south.
    let d: Vec<f64> = c.bands.iter().map(|b| b.per_square_degree).collect();
    assert!(d[3] > d[2] && d[2] > d[1] && d[1] > d[0], "south: {d:?}");
    assert!(d[3] > d[4] && d[4] > d[5] && d[5] > d[6], "north: {d:?}");
}

/// Catalog + generated stars to V 6.5 from `from`, the share of the generated within 20°
/// of b = 0 as seen from there, and the latitude band with the most stars per square
/// degree.
fn sky_from(g: &StarGenerator, from: DVec3) -> (u64, u64, f64, (f64, f64)) {
    let c = g.count(from, 6.5);
    let cat = catalog_count(from, f64::NEG_INFINITY, 6.5);
    let frame = g.model().frame;
    let mut near = 0u64;
    let mut all = 0u64;
    g.for_each_visible(from, 6.5, |s| {
        all += 1;
        if frame.galactic_from_direction(s.pos_ly - from).1.abs() < 20.0 {
            near += 1;
        }
    });
    assert_eq!(all, c.generated, "count counts what is drawn");
    let densest = c
        .bands
        .iter()
        .max_by(|a, b| a.per_square_degree.total_cmp(&b.per_square_degree))
        .map(|b| (b.b_min_deg, b.b_max_deg))
        .expect("bands");
    (cat, c.generated, near as f64 / all.max(1) as f64, densest)
}

#[test]
fn from_anywhere_in_the_disk_the_sky_to_6_5_is_full() {
    let model = GalaxyModel::bundled();
    let centre = model.frame.centre_ly;
    // (name, position, height above the plane in pc, from the dsc's b and distance).
    let places = [
        (
            "NGC 6826",
            universe_from_equatorial(19.746_725_38, 50.525_117_3, 2000.0),
        ),
        (
            "Cat's Eye",
            universe_from_equatorial(17.9759, 66.6331, 3300.0),
        ),
        (
            "10,000 ly towards the centre",
            centre.normalize() * 10_000.0,
        ),
    ];
    let g = StarGenerator::new(model);
    for (name, at) in places {
        let t = Instant::now();
        let (cat, gen_n, band, densest) = sky_from(&g, at);
        let z_pc = g.model().frame.cylindrical(at).z_pc;
        eprintln!(
            "from {name} ({z_pc:+.0} pc from the plane): catalog {cat} + generated {gen_n} stars to V 6.5, \
             {:.0} % of the generated within 20° of b = 0, densest band b {densest:?} ({:.2} s)",
            band * 100.0,
            t.elapsed().as_secs_f64()
        );
        // A full sky: about the Sun's 9,000 (V ≤ 6.5); more in the denser inner disk
        // (3× the Sun's density at R = 5.5 kpc), less 0.5 kpc above the plane where the
        // young stars thin out (scale heights 100–150 pc).
        let total = cat + gen_n;
        assert!((1_000..=40_000).contains(&total), "{name}: {total}");
        if z_pc.abs() < 50.0 {
            // In the plane, the sky's stars crowd along the band: more within 20° of it
            // than the sin 20° = 34 % of the sky there.
            assert!(band > 1.2 * 20f64.to_radians().sin(), "{name}: {band}");
            assert_eq!(densest, (-10.0, 10.0), "{name}");
        } else {
            // Above the plane, the disk's stars lie below: the densest band is on the
            // plane's side of the sky.
            let towards_plane = if z_pc > 0.0 {
                densest.1 <= 10.0
            } else {
                densest.0 >= -10.0
            };
            assert!(towards_plane, "{name}: {densest:?}");
        }
    }
}

#[test]
fn generating_the_sky_to_6_5_takes() {
    for (name, at) in [
        ("the Sun", DVec3::ZERO),
        (
            "NGC 6826",
            universe_from_equatorial(19.746_725_38, 50.525_117_3, 2000.0),
        ),
    ] {
        let g = StarGenerator::new(GalaxyModel::bundled());
        let t = Instant::now();
        let n = g.visible(at, 6.5).len();
        let cold = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let again = g.visible(at, 6.5).len();
        let warm = t.elapsed().as_secs_f64();
        assert_eq!(n, again);
        eprintln!(
            "sky to V 6.5 from {name}: {n} generated stars, cold {:.0} ms, cached {:.0} ms, cache {:.1} MiB",
            cold * 1e3,
            warm * 1e3,
            g.cache_bytes() as f64 / f64::from(1 << 20)
        );
    }
}
