//! The shipped Celestia catalogs (in `catalogs/`, byte for byte Celestia's, and the
//! community add-on in `tests/data/celestia/community/`) load exactly, with every quirk of
//! the reference's list. Expected values come from an independent line-based reader written
//! here (the real files put one key per line), and positions from Celestia's own step-by-step
//! formula rather than the closed form the library uses.

mod common;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::OnceLock;

use glam::DVec3;
use nebulon::catalog::{Catalog, GalaxyType, LoadReport, ObjectKind, ObjectType};

/// Celestia's load order: the DeepSkyCatalogs list of celestia.cfg, then extras.
const FILES: [&str; 4] = [
    "galaxies.dsc",
    "globulars.dsc",
    "openclusters.dsc",
    "community/LukeCEL-spritestest/nebulae.dsc",
];

/// Celestia's three catalogs from `catalogs/`, the community add-on from `tests/data/`.
fn path(file: &str) -> PathBuf {
    if file.starts_with("community/") {
        common::data("celestia").join(file)
    } else {
        common::catalogs(file)
    }
}

fn read(file: &str) -> String {
    std::fs::read_to_string(path(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// All four files loaded once, in Celestia's order.
fn loaded() -> &'static (Catalog, Vec<LoadReport>) {
    static LOADED: OnceLock<(Catalog, Vec<LoadReport>)> = OnceLock::new();
    LOADED.get_or_init(|| {
        let mut catalog = Catalog::new();
        let mut reports = Vec::new();
        for f in FILES {
            reports.extend(catalog.load_path(&path(f)).expect("readable"));
        }
        (catalog, reports)
    })
}

/// One entry as the independent reader sees it.
#[derive(Debug)]
struct RawEntry {
    kind: String,
    name: String,
    line: u32,
    keys: HashMap<String, String>,
}

/// Reads `Type "name"` headers and `Key value # comment` body lines; enough for these files.
fn scan(text: &str) -> Vec<RawEntry> {
    let mut out: Vec<RawEntry> = Vec::new();
    let mut in_body = false;
    for (i, raw_line) in text.split('\n').enumerate() {
        let line = raw_line.trim_end_matches('\r');
        let trimmed = line.trim();
        if !in_body {
            for kind in ["Galaxy", "Globular", "OpenCluster", "Nebula"] {
                if let Some(rest) = line.strip_prefix(kind).and_then(|r| r.strip_prefix(" \"")) {
                    let name = rest.rsplit_once('"').expect("closing quote").0;
                    out.push(RawEntry {
                        kind: kind.into(),
                        name: name.into(),
                        line: i as u32 + 1,
                        keys: HashMap::new(),
                    });
                }
            }
            if trimmed == "{" {
                in_body = true;
            }
            continue;
        }
        if trimmed == "}" {
            in_body = false;
            continue;
        }
        // Strip a comment outside quotes.
        let mut quoted = false;
        let mut end = line.len();
        for (k, c) in line.char_indices() {
            match c {
                '"' => quoted = !quoted,
                '#' if !quoted => {
                    end = k;
                    break;
                }
                _ => {}
            }
        }
        let content = line[..end].trim();
        if content.is_empty() {
            continue;
        }
        let (key, value) = content.split_once([' ', '\t']).expect("key and value");
        let entry = out.last_mut().expect("a body follows a header");
        entry
            .keys
            .entry(key.to_owned())
            .or_insert_with(|| value.trim().to_owned());
    }
    out
}

fn num(e: &RawEntry, key: &str) -> Option<f64> {
    e.keys.get(key).map(|v| {
        v.parse()
            .unwrap_or_else(|_| panic!("{key} {v:?} at line {}", e.line))
    })
}

fn unquote(v: &str) -> &str {
    v.strip_prefix('"')
        .and_then(|v| v.strip_suffix('"'))
        .expect("a quoted string")
}

/// Celestia's steps (astro.cpp): θ = RA/24·2π + π, φ = (Dec/90 − 1)·π/2, then a rotation
/// about x by −ε (J2000 obliquity).
fn celestia_position(ra_h: f64, dec_deg: f64, d: f64) -> DVec3 {
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    let theta = ra_h / 24.0 * TAU + PI;
    let phi = (dec_deg / 90.0 - 1.0) * FRAC_PI_2;
    let (x, y, z) = (
        theta.cos() * phi.sin() * d,
        phi.cos() * d,
        -theta.sin() * phi.sin() * d,
    );
    let e = -23.4392911f64.to_radians();
    DVec3::new(x, y * e.cos() - z * e.sin(), y * e.sin() + z * e.cos())
}

/// The only diagnostics of the shipped files: the community nebulae name Celestia 3D models,
/// which Nebulon draws as points, with a warning at each `Mesh` value (issue 11; the
/// positions counted by hand: a tab and `Mesh` and six spaces before the quote).
fn expected_diagnostics(file: &str) -> Vec<&'static str> {
    // The community nebulae's Meshes are Celestia sprite models, which become volumes
    // (issue 15): no "not a volume" warning (issue 11) for them any more.
    let _ = file;
    Vec::new()
}

#[test]
fn counts_and_no_diagnostics() {
    let (catalog, reports) = loaded();
    let expect = [
        (ObjectType::Galaxy, 10_937),
        (ObjectType::Globular, 196),
        (ObjectType::OpenCluster, 6_476),
        (ObjectType::Nebula, 2),
    ];
    for (i, report) in reports.iter().enumerate() {
        let found: Vec<String> = report
            .diagnostics
            .iter()
            .map(|d| format!("{}:{}: {}: {}", d.line, d.col, d.severity, d.message))
            .collect();
        let want = expected_diagnostics(FILES[i]);
        assert!(
            found.len() == want.len() && found.iter().zip(&want).all(|(f, w)| f.starts_with(w)),
            "{}: {:?}",
            FILES[i],
            &found[..found.len().min(5)]
        );
        let (t, n) = expect[i];
        assert_eq!(report.counts[&t], n, "{}", FILES[i]);
        assert_eq!(report.total(), n, "{}: only {t}", FILES[i]);
    }
    assert_eq!(catalog.len(), 10_937 + 196 + 6_476 + 2);
    for (i, o) in catalog.objects().iter().enumerate() {
        assert_eq!(
            o.catalog_number as usize, i,
            "auto numbers run across files"
        );
    }
}

#[test]
fn the_files_use_only_keys_the_parser_reads() {
    // Unknown keys are silently ignored, as in Celestia; make sure that hides nothing here.
    let known: &[&str] = &[
        "Type",
        "CustomTemplate",
        "RA",
        "Dec",
        "Distance",
        "Radius",
        "AbsMag",
        "Axis",
        "Angle",
        "InfoURL",
        "CoreRadius",
        "KingConcentration",
        "Mesh",
    ];
    for f in FILES {
        for e in scan(&read(f)) {
            for k in e.keys.keys() {
                assert!(known.contains(&k.as_str()), "{f}:{}: key {k}", e.line);
            }
        }
    }
}

/// Every object, every value, against the independent reader.
#[test]
fn every_object_matches_the_independent_reader() {
    let (catalog, _) = loaded();
    let greek_words: &[&str] = &[
        "ALF", "BET", "GAM", "DEL", "EPS", "ZET", "ETA", "TET", "IOT", "KAP", "LAM", "MU", "NU",
        "XI", "OMI", "PI", "RHO", "SIG", "TAU", "UPS", "PHI", "CHI", "PSI", "OME", "ALPHA", "BETA",
        "GAMMA", "DELTA", "EPSILON", "ZETA", "THETA", "IOTA", "KAPPA", "LAMBDA", "OMICRON",
        "SIGMA", "UPSILON", "OMEGA",
    ];
    let mut objects = catalog.objects().iter();
    let mut rewritten = Vec::new();
    for f in FILES {
        let entries = scan(&read(f));
        for e in &entries {
            let o = objects.next().expect("as many objects as headers");
            let at = format!("{f}:{}", e.line);
            assert_eq!(o.object_type().to_string(), e.kind, "{at}");
            assert_eq!(o.source.line, e.line, "{at}");
            assert!(o.source.path.ends_with(f), "{at}");
            let parts: Vec<&str> = e.name.split(':').filter(|p| !p.is_empty()).collect();
            assert_eq!(o.names.len(), parts.len(), "{at}");
            for (got, raw) in o.names.iter().zip(&parts) {
                if got != raw {
                    let word = raw
                        .split(' ')
                        .next()
                        .unwrap_or("")
                        .trim_end_matches(|c: char| c.is_ascii_digit());
                    assert!(
                        raw.starts_with(|c: char| c.is_ascii_uppercase())
                            && greek_words.contains(&word.to_ascii_uppercase().as_str()),
                        "{at}: {raw:?} became {got:?}"
                    );
                    rewritten.push((raw.to_string(), got.clone()));
                }
            }

            let want = celestia_position(
                num(e, "RA").unwrap_or(0.0),
                num(e, "Dec").unwrap_or(0.0),
                num(e, "Distance").unwrap_or(1.0),
            );
            let err = (o.position_ly - want).length();
            assert!(
                err <= 1e-9 * want.length().max(1.0),
                "{at}: {} vs {want} ({err} ly)",
                o.position_ly
            );
            assert_eq!(o.radius_ly, num(e, "Radius").unwrap_or(1.0), "{at}");
            assert_eq!(
                o.abs_mag,
                num(e, "AbsMag").map(|v| v as f32).filter(|&m| m > -1000.0),
                "{at}"
            );
            assert_eq!(o.angle_deg, num(e, "Angle").unwrap_or(0.0), "{at}");
            let axis = e.keys.get("Axis").map_or(DVec3::X, |a| {
                let v: Vec<f64> = a
                    .trim_matches(['[', ']'])
                    .split_whitespace()
                    .map(|x| x.parse().expect("number"))
                    .collect();
                let v = DVec3::new(v[0], v[1], v[2]);
                v / v.length()
            });
            assert!(
                (o.axis - axis).length() < 1e-15,
                "{at}: {} vs {axis}",
                o.axis
            );
            assert_eq!(
                o.info_url.as_deref(),
                e.keys.get("InfoURL").map(|u| unquote(u)),
                "{at}"
            );
            assert!(o.visible && o.clickable && o.categories.is_empty(), "{at}");
            match &o.kind {
                ObjectKind::Galaxy {
                    galaxy_type,
                    detail,
                    custom_template,
                } => {
                    assert_eq!(galaxy_type.to_string(), unquote(&e.keys["Type"]), "{at}");
                    assert_eq!(*detail, 1.0);
                    assert_eq!(
                        custom_template.as_deref(),
                        e.keys.get("CustomTemplate").map(|u| unquote(u)),
                        "{at}"
                    );
                }
                ObjectKind::Globular {
                    core_radius_arcmin,
                    king_concentration,
                    detail,
                } => {
                    assert_eq!(
                        *core_radius_arcmin,
                        num(e, "CoreRadius").expect("present") as f32,
                        "{at}"
                    );
                    assert_eq!(
                        *king_concentration,
                        num(e, "KingConcentration").expect("present") as f32,
                        "{at}"
                    );
                    assert_eq!(*detail, 1.0);
                }
                ObjectKind::Nebula { mesh, .. } => {
                    let m = unquote(&e.keys["Mesh"]);
                    // SPEC §1.1: the catalog's folder, then its models/ subfolder; a path
                    // found in neither is kept as written (and fails when it is loaded).
                    let dir = path(f).parent().expect("dir").to_path_buf();
                    let expected = [dir.join(m), dir.join("models").join(m)]
                        .into_iter()
                        .find(|p| p.exists())
                        .unwrap_or_else(|| dir.join(m));
                    assert_eq!(mesh.as_deref(), Some(expected.as_path()), "{at}");
                }
                ObjectKind::OpenCluster => {}
            }
        }
    }
    assert!(objects.next().is_none());
    rewritten.sort();
    let expected: Vec<(String, String)> = [
        ("Alpha Per", "α Per"),
        ("Alpha Persei", "α Persei"),
        // Not in the reference's list, but the same rule: Celestia rewrites these too.
        ("Chi For Group", "χ For Group"),
        ("Del L", "δ L"),
        ("Delta Cephei Cluster", "δ Cephei Cluster"),
        ("OME Cen", "ω Cen"),
        ("Sigma Ori", "σ Ori"),
        ("Sigma Orionis", "σ Orionis"),
        ("XI Tuc", "ξ Tuc"),
    ]
    .iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    // Any rewrite other than these would show up here.
    assert_eq!(rewritten, expected);
}

#[test]
fn sample_positions_from_the_reference() {
    let (catalog, _) = loaded();
    let m31 = &catalog.objects()[catalog.find("M 31").expect("M 31")];
    assert!(
        (m31.position_ly - DVec3::new(1_900_405.0, 1_414_487.1, -1_004_000.0))
            .abs()
            .max_element()
            < 1.0,
        "{}",
        m31.position_ly
    );
    let mw = &catalog.objects()[catalog.find("Milky Way").expect("Milky Way")];
    // The reference's centre check uses 27,720 ly; the file writes 2.772e+04.
    assert!(
        (mw.position_ly - DVec3::new(-1521.5, -2674.3, 27548.7))
            .abs()
            .max_element()
            < 0.1,
        "{}",
        mw.position_ly
    );
    assert_eq!(mw.radius_ly, 5e4);
    assert!(
        mw.position_ly.length() < mw.radius_ly,
        "the Sun is inside the Milky Way"
    );
    assert_eq!(
        mw.kind,
        ObjectKind::Galaxy {
            galaxy_type: GalaxyType::SBc,
            detail: 1.0,
            custom_template: Some("MilkyWay.png".into())
        }
    );
}

#[test]
fn line_endings_and_trailing_comments() {
    // globulars.dsc and openclusters.dsc are CRLF throughout; galaxies.dsc is LF.
    assert!(read("globulars.dsc").contains("\r\n") && read("openclusters.dsc").contains("\r\n"));
    assert!(!read("galaxies.dsc").contains('\r'));
    let (catalog, _) = loaded();
    for o in catalog.objects() {
        for n in &o.names {
            assert!(!n.contains(['\r', '\n']), "{n:?}");
        }
    }
    // galaxies.dsc:83 `Distance   3.001e+06 # method: rgb` (the galaxy at RA 0.0328, Dec -15.4611).
    let wlm = &catalog.objects()[catalog.find("WLM").expect("WLM")];
    assert_eq!(wlm.source.line, 78);
    assert!((wlm.position_ly.length() - 3.001e6).abs() < 1e-3);
    // globulars.dsc:1841 `AbsMag -6.11 # From http://…`
    let text = read("globulars.dsc");
    let header_line = text
        .split('\n')
        .take(1841)
        .enumerate()
        .filter(|(_, l)| l.starts_with("Globular "))
        .last()
        .expect("header")
        .0 as u32
        + 1;
    let g = catalog
        .objects()
        .iter()
        .find(|o| o.object_type() == ObjectType::Globular && o.source.line == header_line)
        .expect("object");
    assert_eq!(g.abs_mag, Some(-6.11));
}

#[test]
fn double_spaces_in_names_are_significant() {
    let (catalog, _) = loaded();
    let i = catalog.find("And  IV").expect("two spaces");
    assert_eq!(catalog.objects()[i].name(), "And  IV");
    assert_eq!(
        catalog.find("And IV"),
        None,
        "as in Celestia, one space does not match"
    );
    assert_eq!(catalog.find("and  iv"), Some(i), "case-insensitive");
    for n in ["LeG  1", "LeG  9", "FS 1"] {
        assert!(catalog.find(n).is_some(), "{n}");
    }
}

#[test]
fn shared_aliases_resolve_to_the_last_loaded() {
    let (catalog, _) = loaded();
    // Independently: the last header in galaxies.dsc that carries the alias.
    let entries = scan(&read("galaxies.dsc"));
    for alias in [
        "AM 7-571", "NGC 2442", "NGC 2443", "UGC 5889", "DDO 88", "NGC 7294", "IC 5225",
    ] {
        let last = entries
            .iter()
            .rfind(|e| e.name.split(':').any(|p| p == alias))
            .expect(alias);
        let o = &catalog.objects()[catalog.find(alias).expect(alias)];
        assert_eq!(o.source.line, last.line, "{alias}");
    }
    // The swapped pair: both entries carry both names, so both names select the later entry,
    // whose display name is NGC 2443.
    assert_eq!(
        catalog.objects()[catalog.find("NGC 2442").expect("found")].name(),
        "NGC 2443"
    );
    assert_eq!(catalog.find("NGC 2443"), catalog.find("NGC 2442"));
    assert_eq!(
        catalog.objects()[catalog.find("AM 7-571").expect("found")].name(),
        "NGC 37"
    );
    assert_eq!(
        catalog.objects()[catalog.find("DDO 88").expect("found")].name(),
        "NGC 3377A"
    );
    // The cross-type clash: the open cluster (loaded after the globulars) wins.
    let fsr = &catalog.objects()[catalog.find("FSR 1735").expect("found")];
    assert_eq!(fsr.object_type(), ObjectType::OpenCluster);
    assert_eq!(
        catalog
            .objects()
            .iter()
            .filter(|o| o.name() == "FSR 1735")
            .count(),
        2
    );
}

#[test]
fn greek_names() {
    let (catalog, _) = loaded();
    let omega = catalog.find("OME Cen").expect("abbreviation");
    assert_eq!(catalog.objects()[omega].name(), "ω Cen");
    assert_eq!(catalog.find("ω Cen"), Some(omega));
    assert_eq!(catalog.find("Omega Cen"), Some(omega));
    assert_eq!(catalog.find("NGC 5139"), Some(omega));
    let tuc = catalog.find("47 Tuc").expect("47 Tuc");
    assert!(catalog.objects()[tuc].names.contains(&"ξ Tuc".to_owned()));
    assert_eq!(catalog.find("XI Tuc"), Some(tuc));
    let per = catalog.find("Alpha Persei").expect("Alpha Persei");
    assert_eq!(catalog.find("α Persei"), Some(per));
    // The false positive and the lower-case spelling that is left alone.
    let st = &catalog.objects()[catalog.find("Stephenson 1").expect("Stephenson 1")];
    assert!(
        st.names.contains(&"δ L".to_owned()) && st.names.contains(&"delta Lyr".to_owned()),
        "{:?}",
        st.names
    );
    assert!(catalog.completions("ω", 10).contains(&"ω Cen".to_owned()));
    assert!(catalog.completions("OME", 10).contains(&"ω Cen".to_owned()));
}

#[test]
fn completions_over_the_real_catalog() {
    let (catalog, _) = loaded();
    let c = catalog.completions("m 3", 1000);
    assert!(
        c.contains(&"M 31".to_owned()) && c.contains(&"M 3".to_owned()),
        "{c:?}"
    );
    let lower: Vec<String> = c.iter().map(|s| s.to_lowercase()).collect();
    let mut sorted = lower.clone();
    sorted.sort();
    assert_eq!(lower, sorted, "sorted case-insensitively");
    assert!(lower.iter().all(|s| s.starts_with("m 3")));
    assert_eq!(catalog.completions("m 3", 3).len(), 3);
}

#[test]
fn tidal_radius_of_a_globular() {
    let (catalog, _) = loaded();
    // ω Cen: CoreRadius 2.722 arcmin, KingConcentration 1.686, Distance 17710.291 ly.
    let o = &catalog.objects()[catalog.find("NGC 5139").expect("ω Cen")];
    let want = (2.722f64 / 60.0).to_radians().tan() * 17710.291 * 10f64.powf(1.686);
    // The object stores r_c and c as f32 (as Celestia does), hence the loose tolerance.
    assert!(
        (o.bounding_radius_ly() - want).abs() < 1e-5 * want,
        "{} vs {want}",
        o.bounding_radius_ly()
    );
    assert_eq!(o.radius_ly, 680.362);
    let g = &catalog.objects()[catalog.find("M 31").expect("M 31")];
    assert_eq!(
        g.bounding_radius_ly(),
        g.radius_ly,
        "other types use Radius"
    );
}

#[test]
fn community_nebula_file() {
    let text = std::fs::read(path(FILES[3])).expect("readable");
    assert!(!text.ends_with(b"\n"), "no final newline");
    assert!(
        text.windows(2).any(|w| w == b"\r\n")
            && text.windows(2).any(|w| w[1] == b'\n' && w[0] != b'\r'),
        "mixed endings"
    );
    let (catalog, _) = loaded();
    let abell = &catalog.objects()[catalog.find("Abell 39").expect("Abell 39")];
    assert!(
        (abell.position_ly - celestia_position(16.4594058, 27.9093056, 3297.84)).length() < 1e-9
    );
    assert_eq!(abell.radius_ly, 2.54);
    assert_eq!(
        abell.info_url.as_deref(),
        Some("http://simbad.u-strasbg.fr/simbad/sim-id?Ident=PN+A66+39")
    );
    assert_eq!(abell.abs_mag, None);
    let disk = &catalog.objects()[catalog.find("Disk Test").expect("Disk Test")];
    assert_eq!(disk.info_url, None);
    assert_eq!(
        disk.orientation(),
        glam::DQuat::from_axis_angle(DVec3::X, 0.0)
    );
}

#[test]
fn loading_the_folder_walks_it_in_sorted_order() {
    let dir = common::TestDir::new("celestia-tree");
    let data = common::celestia_tree(&dir);
    let mut catalog = Catalog::new();
    let reports = catalog.load_path(&data).expect("readable");
    let names: Vec<String> = reports
        .iter()
        .map(|r| {
            r.path
                .strip_prefix(&data)
                .expect("inside")
                .display()
                .to_string()
        })
        .collect();
    // Issue 22: the star catalogs in `stars/` load too, first, in Celestia's order (names,
    // then `.stc` files); `tests/stars.rs` checks them.
    assert_eq!(
        names,
        [
            "stars/starnames.dat",
            "stars/stars-named.stc",
            "stars/stars-near.stc",
            "stars/stars-revised.stc",
            "stars/stars-spectbins.stc",
            "stars/stars-visualbins.stc",
            "community/LukeCEL-spritestest/nebulae.dsc",
            "galaxies.dsc",
            "globulars.dsc",
            "openclusters.dsc"
        ]
    );
    assert_eq!(catalog.len(), 17_611);
    for r in &reports {
        let file = r
            .path
            .strip_prefix(&data)
            .expect("inside")
            .display()
            .to_string();
        if file.starts_with("stars/") {
            assert_eq!(r.errors().count(), 0, "{file}");
            continue;
        }
        assert_eq!(
            r.diagnostics.len(),
            expected_diagnostics(&file).len(),
            "{file}"
        );
    }
    // Sorted, the open clusters still come after the globulars.
    assert_eq!(
        catalog.objects()[catalog.find("FSR 1735").expect("found")].object_type(),
        ObjectType::OpenCluster
    );
    let err = catalog
        .load_path(&data.join("missing.dsc"))
        .expect_err("missing");
    assert!(
        err.to_string().starts_with("cannot read catalog: ")
            && err.to_string().ends_with("missing.dsc"),
        "{err}"
    );
}
