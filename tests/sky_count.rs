//! Issue 27, item 3: `nebulon sky count` through the built binary. From the Sun the
//! catalog plus the generated stars have the real sky's counts (Hipparcos, Tycho-2 and
//! NOMAD, as the issue tabulates: V ≤ 6 about 5,000; 6–7.5 about 22,000; 7.5–9 about
//! 150,000; 9–10.5 about 430,000), each within 25 %; the counts rise towards b = 0; from
//! NGC 6826 the sky to 6.5 holds thousands of stars; without a `Milky Way` entry nothing
//! is generated; `catalog find` never finds a generated star. The catalog column is
//! checked against a brute-force scan of catalogs/stars.dat read here.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::DVec3;
use nebulon::catalog::stars::celstars;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn nebulon(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nebulon"))
        .args(args)
        .env("RUST_LOG", "error")
        .env(
            "NEBULON_CACHE_DIR",
            std::env::temp_dir().join("nebulon-sky-count-cache"),
        )
        .output()
        .expect("run nebulon")
}

fn count(from: &str, faintest: f64, catalogs: &[&Path]) -> serde_json::Value {
    let f = faintest.to_string();
    let mut args = vec!["sky", "count", "--from", from, "--faintest", &f, "--json"];
    let cats: Vec<String> = catalogs.iter().map(|p| p.display().to_string()).collect();
    for c in &cats {
        args.push("--catalog");
        args.push(c);
    }
    let out = nebulon(&args);
    assert!(
        out.status.success(),
        "{:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON document")
}

/// Catalog + generated with V in (lo, hi], from the half-magnitude bins.
fn between(c: &serde_json::Value, lo: f64, hi: f64) -> (u64, u64) {
    let mut prev = f64::NEG_INFINITY;
    let (mut cat, mut gen_) = (0, 0);
    for b in c["bins"].as_array().expect("bins") {
        let max = b["max"].as_f64().expect("max");
        if prev >= lo - 1e-9 && max <= hi + 1e-9 {
            cat += b["catalog"].as_u64().expect("catalog");
            gen_ += b["generated"].as_u64().expect("generated");
        }
        prev = max;
    }
    (cat, gen_)
}

fn within(got: u64, want: f64, tol: f64) -> bool {
    (got as f64 / want - 1.0).abs() <= tol
}

/// Stars of catalogs/stars.dat seen from the Sun at V in (lo, hi] (no dust: the
/// catalog's magnitudes hold it), barycenters (no light) excepted.
fn catalog_scan(lo: f64, hi: f64) -> u64 {
    let bytes = std::fs::read(Path::new(ROOT).join("catalogs/stars.dat")).expect("stars.dat");
    let cat = celstars::read(&bytes);
    cat.records
        .iter()
        .filter(|(r, _)| {
            let d = r.pos_ly().length();
            let v = f64::from(r.abs_mag()) + 5.0 * (d / 32.6156).log10();
            d > 0.0 && v > lo && v <= hi
        })
        .count() as u64
}

fn assert_bands_rise_towards_the_plane(c: &serde_json::Value) {
    let density: Vec<f64> = c["bands"]
        .as_array()
        .expect("bands")
        .iter()
        .map(|b| b["per_square_degree"].as_f64().expect("density"))
        .collect();
    assert_eq!(density.len(), 7, "{density:?}");
    for i in 0..3 {
        assert!(density[i] < density[i + 1], "south {i}: {density:?}");
        assert!(density[6 - i] < density[5 - i], "north {i}: {density:?}");
    }
}

#[test]
fn from_the_sun_to_9_the_sky_has_the_real_skys_counts_and_rises_to_the_band() {
    let c = count("0,0,0", 9.0, &[]);
    assert_eq!(c["galaxy"], true);
    let bins = [
        (f64::NEG_INFINITY, 6.0, 5_000.0),
        (6.0, 7.5, 22_000.0),
        (7.5, 9.0, 150_000.0),
    ];
    for (lo, hi, want) in bins {
        let (cat, gen_) = between(&c, lo, hi);
        eprintln!(
            "V {lo}..{hi}: {cat} catalog + {gen_} generated = {} (real sky {want})",
            cat + gen_
        );
        assert!(
            within(cat + gen_, want, 0.25),
            "V {lo}..{hi}: {cat} + {gen_} vs {want}"
        );
    }
    // Never twice: from the Sun nothing brighter than 7.5 is generated.
    assert_eq!(between(&c, f64::NEG_INFINITY, 7.5).1, 0);
    // The catalog column is the catalog's own sky: stars.dat plus the few stars the
    // bundled .stc files add (138 to V 9), so within 0.5 %.
    let (cat_all, _) = between(&c, f64::NEG_INFINITY, 9.0);
    let scan = catalog_scan(f64::NEG_INFINITY, 9.0);
    assert!(
        cat_all.abs_diff(scan) <= scan / 200,
        "{cat_all} vs scan {scan}"
    );
    assert_bands_rise_towards_the_plane(&c);
}

/// Counting to 10.5 generates about 400,000 stars (~15 s in release on one core).
#[test]
fn from_the_sun_9_to_10_5_has_the_real_skys_count() {
    let c = count("0,0,0", 10.5, &[]);
    let (cat, gen_) = between(&c, 9.0, 10.5);
    eprintln!("V 9..10.5: {cat} catalog + {gen_} generated (real sky 430000)");
    assert!(within(cat + gen_, 430_000.0, 0.25), "{cat} + {gen_}");
    assert_bands_rise_towards_the_plane(&c);
}

#[test]
fn from_ngc_6826_the_sky_to_6_5_holds_thousands_of_stars() {
    let c = count("NGC 6826", 6.5, &[]);
    let total = c["catalog"].as_u64().expect("catalog") + c["generated"].as_u64().expect("gen");
    eprintln!(
        "from NGC 6826 to 6.5: {total} stars ({} generated)",
        c["generated"]
    );
    // From 2,000 ly the Hipparcos clump alone is a few hundred stars.
    assert!(total >= 2_000, "{c}");
    assert!(c["generated"].as_u64().expect("gen") > c["catalog"].as_u64().expect("cat"));
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("nebulon-sky-count-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

#[test]
fn a_catalog_without_the_milky_way_generates_nothing() {
    let dir = temp_dir("nomw");
    let dsc = dir.join("one.dsc");
    std::fs::write(
        &dsc,
        "Galaxy \"Not the Milky Way\"\n{\n Type \"E0\"\n RA 1\n Dec 2\n Distance 2.772e4\n Radius 5e4\n AbsMag -20\n}\n",
    )
    .expect("write");
    let c = count("100,0,0", 9.0, &[&dsc]);
    assert_eq!(c["galaxy"], false);
    assert_eq!(c["generated"], 0);
    for b in c["bins"].as_array().expect("bins") {
        assert_eq!(b["generated"], 0, "{b}");
    }
    // The same place with the bundled universe (which has the entry) generates stars.
    let with = count("100,0,0", 9.0, &[]);
    assert!(with["generated"].as_u64().expect("gen") > 1000, "{with}");
}

#[test]
fn catalog_find_never_returns_a_generated_star() {
    // A generated star's name, from the generator itself (the name a click shows).
    use nebulon::galaxy::{GalaxyModel, StarGenerator};
    let g = StarGenerator::new(GalaxyModel::bundled());
    let seen = g.visible(DVec3::new(-1500.0, 800.0, 300.0), 6.5);
    let name = seen.first().expect("a generated star").name();
    assert!(name.starts_with("Generated "), "{name}");
    let out = nebulon(&["catalog", "find", &name, "--json"]);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "null");
}
