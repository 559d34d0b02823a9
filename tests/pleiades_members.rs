//! The Pleiades at their cluster's distance (`catalogs/stars-nebulae.stc`, issue 28): every
//! member listed there is drawn at 444.2 ly (Melis et al. 2014's VLBI distance) in the
//! direction Hipparcos 2 gives it, with the apparent magnitude from the Sun it has in
//! `stars.dat` alone; and the list is exactly the members that the file's stated criterion
//! selects from `hip2.dat` (that test reads the whole catalog from `../shared`, so it is
//! ignored; `.ci/run` runs it).
//!
//! The list is read here from the file's text, not through Nebulon's `.stc` parser, and
//! the selection is written here from the file's comment.

use std::collections::BTreeSet;
use std::path::Path;

use nebulon::catalog::Catalog;
use nebulon::catalog::stars::StarDatabase;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
/// The cluster's distance the members are put at (ly).
const CLUSTER_LY: f64 = 444.2;

/// The HIP numbers of `stars-nebulae.stc`'s `Modify N { Distance 444.2 … }` entries.
fn listed_members() -> BTreeSet<u32> {
    let text = std::fs::read_to_string(Path::new(ROOT).join("catalogs/stars-nebulae.stc"))
        .expect("catalogs/stars-nebulae.stc");
    let mut members = BTreeSet::new();
    let mut current: Option<u32> = None;
    for line in text.lines().map(str::trim) {
        if let Some(rest) = line.strip_prefix("Modify ") {
            current = rest.split_whitespace().next().and_then(|n| n.parse().ok());
        } else if line.starts_with("Distance") && line.split_whitespace().nth(1) == Some("444.2") {
            members.extend(current.take());
        }
    }
    members
}

fn stars_of(files: &[&str]) -> Catalog {
    let mut c = Catalog::new();
    for f in files {
        let reports = c
            .load_path(&Path::new(ROOT).join("catalogs").join(f))
            .expect("a bundled file");
        for r in reports {
            assert_eq!(r.errors().count(), 0, "{}", r.path.display());
        }
    }
    c
}

fn app_mag(db: &StarDatabase, hip: u32) -> (f64, glam::DVec3) {
    let i = db.index_of(hip).expect("a Hipparcos star");
    let s = &db.stars()[i];
    let d = s.pos_ly.length();
    (
        f64::from(s.abs_mag) + 5.0 * (d / 32.615_637_8).log10(),
        s.pos_ly,
    )
}

#[test]
fn the_pleiades_are_at_the_cluster_distance_and_look_the_same_from_the_sun() {
    let members = listed_members();
    assert!(members.len() >= 30, "{} members", members.len());
    for bright in [17702, 17499, 17608, 17573, 17847, 17531] {
        assert!(
            members.contains(&bright),
            "HIP {bright} (issue 28's lights)"
        );
    }
    let alone = stars_of(&["stars.dat"]);
    let moved = stars_of(&["stars.dat", "starnames.dat", "stars-nebulae.stc"]);
    for &hip in &members {
        let (m0, p0) = app_mag(alone.stars(), hip);
        let (m1, p1) = app_mag(moved.stars(), hip);
        assert!(
            (p1.length() - CLUSTER_LY).abs() < 1e-6,
            "HIP {hip} at {} ly",
            p1.length()
        );
        assert!(
            p0.normalize().angle_between(p1.normalize()) < 1e-9,
            "HIP {hip} moved on the sky"
        );
        // The file gives V to 3 decimals.
        assert!((m1 - m0).abs() <= 6e-4, "HIP {hip}: V {m0} became {m1}");
    }
}

#[test]
#[ignore = "reads the whole hip2.dat (32 MB, not in the repository) from ../shared/data/stars/; \
            .ci/run runs it (cargo test --release -- --ignored)"]
fn the_listed_pleiades_are_hip2s_members() {
    let text = std::fs::read_to_string(Path::new(ROOT).join("../shared/data/stars/hip2.dat"))
        .expect("../shared/data/stars/hip2.dat");
    // Bytes (1-based, the CDS ReadMe of I/311): 1–6 HIP, 16–28 RA and 30–42 Dec (rad),
    // 44–50 parallax, 52–59 and 61–68 proper motion (mas/yr), 84–89 parallax error (mas).
    struct Row {
        hip: u32,
        ra: f64,
        dec: f64,
        plx: f64,
        pm: [f64; 2],
        e_plx: f64,
    }
    let rows: Vec<Row> = text
        .lines()
        .filter_map(|l| {
            let f = |a: usize, b: usize| l.get(a - 1..b)?.trim().parse::<f64>().ok();
            Some(Row {
                hip: l.get(0..6)?.trim().parse().ok()?,
                ra: f(16, 28)?,
                dec: f(30, 42)?,
                plx: f(44, 50)?,
                pm: [f(52, 59)?, f(61, 68)?],
                e_plx: f(84, 89)?,
            })
        })
        .collect();
    assert_eq!(rows.len(), 117_955);
    // The proper motion of the twelve brightest, their median per axis.
    let bright = [
        17489, 17499, 17531, 17573, 17579, 17588, 17608, 17702, 17776, 17847, 17851, 17900,
    ];
    let median = |axis: usize| {
        let mut v: Vec<f64> = rows
            .iter()
            .filter(|r| bright.contains(&r.hip))
            .map(|r| r.pm[axis])
            .collect();
        v.sort_by(f64::total_cmp);
        0.5 * (v[5] + v[6])
    };
    let pm0 = [median(0), median(1)];
    let (ra0, dec0) = (56.75f64.to_radians(), 24.12f64.to_radians());
    let selected: BTreeSet<u32> = rows
        .iter()
        .filter(|r| {
            let cos_sep = r.dec.sin() * dec0.sin() + r.dec.cos() * dec0.cos() * (r.ra - ra0).cos();
            let within = cos_sep.clamp(-1.0, 1.0).acos().to_degrees() < 2.0;
            let moving = (r.pm[0] - pm0[0]).hypot(r.pm[1] - pm0[1]) < 6.0;
            within && moving && (r.plx - 8.32).abs() < 3.0 * r.e_plx
        })
        .map(|r| r.hip)
        .collect();
    assert_eq!(listed_members(), selected);
}
